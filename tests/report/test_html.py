"""The HTML report: self-contained, escaped, renders in headless Chromium without console errors."""

from __future__ import annotations

import re

from snap_behav.report.html import render_html, write_html

from .browser import render


def test_user_values_are_escaped_everywhere(report_factory):
    html = render_html(report_factory())
    assert "<script" not in html.lower()
    assert html.count("&lt;script&gt;alert(1)&lt;/script&gt;") >= 4  # table, note, method, summary


def test_self_contained_figures_inline_and_no_external_loads(report_factory):
    report = report_factory(n_figures=3)
    html = render_html(report)
    assert len(re.findall(r'<img src="data:image/png;base64,', html)) == 3
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "<link" not in html and "@import" not in html


def test_sections_and_synthetic_warning_in_words(report_factory):
    html = render_html(report_factory(synthetic=True))
    for sid in ("provenance", "methods", "results", "statistics", "figures", "caveats"):
        assert f'id="{sid}"' in html
    assert "The human side is SYNTHETIC" in html
    assert "The human side is SYNTHETIC" not in render_html(report_factory(synthetic=False))


def test_paper_values_and_small_p_values_shown(report_factory):
    html = render_html(report_factory())
    assert "18.12 ± 5.63" in html       # paper value beside ours
    assert "18.12<" in html             # ours, 2 decimals
    assert "0.00012" in html            # p-value keeps its digits


def test_chromium_renders_without_console_errors(report_factory, tmp_path):
    path = write_html(report_factory(), tmp_path / "report.html")
    dom, console = render(path)
    assert console == [], console
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in dom
    assert "<script" not in dom.lower()


def test_console_capture_can_fail(tmp_path):
    """The console check sees a script error (so the test above can fail)."""
    bad = tmp_path / "bad.html"
    bad.write_text('<!DOCTYPE html><html><body><script>console.error("boom")</script>'
                   "</body></html>")
    _, console = render(bad)
    assert any("boom" in ln for ln in console)
