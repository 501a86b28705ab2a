"""The PDF report: expected pages, none blank, fixed dates, same bytes for the same report."""

from __future__ import annotations

import subprocess

from snap_behav.report.pdf import write_pdf

from .browser import pdf_page_ink, pdf_pages, poppler


def test_expected_pages_all_non_blank(report_factory, tmp_path):
    # title + provenance + methods | results + statistics | 2 figure pages | caveats
    pdf = write_pdf(report_factory(n_figures=2), tmp_path / "report.pdf")
    assert pdf_pages(pdf) == 5
    (tmp_path / "pages").mkdir()
    ink = pdf_page_ink(pdf, tmp_path / "pages")
    assert len(ink) == 5
    assert min(ink) > 0.002, ink
    assert max(ink[2:4]) > 0.05  # figure pages carry the drawing


def test_one_page_per_figure(report_factory, tmp_path):
    a = pdf_pages(write_pdf(report_factory(n_figures=1), tmp_path / "a.pdf"))
    b = pdf_pages(write_pdf(report_factory(n_figures=3), tmp_path / "b.pdf"))
    assert b - a == 2


def test_same_report_same_bytes_and_fixed_date(report_factory, tmp_path, monkeypatch):
    report = report_factory()
    a = write_pdf(report, tmp_path / "a.pdf").read_bytes()
    b = write_pdf(report, tmp_path / "b.pdf").read_bytes()
    assert a == b
    info = subprocess.run([poppler("pdfinfo"), str(tmp_path / "a.pdf")], capture_output=True,
                          text=True, check=True).stdout
    assert "2026" in next(ln for ln in info.splitlines() if ln.startswith("CreationDate"))


def test_pdf_text_carries_the_warning(report_factory, tmp_path):
    pdf = write_pdf(report_factory(synthetic=True), tmp_path / "r.pdf")
    text = subprocess.run([poppler("pdftotext"), str(pdf), "-"], capture_output=True, text=True,
                          check=True).stdout
    assert "SYNTHETIC" in text
    assert "<script>alert(1)</script>" in text  # shown as text, as the data say
