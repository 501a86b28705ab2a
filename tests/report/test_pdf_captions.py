"""A table's caption stays on the page of its last rows (stranger check s8, item 6: page 4 of
an 8-page report held one caption line and nothing else).

The cause: a table that filled its page to the last row left no room for its caption, whose
lines then opened a page of their own. Every table length around a page's capacity is drawn,
with a one-line and a three-line caption, and every page holding caption text must hold a row.
"""

from __future__ import annotations

import subprocess

import pytest
from matplotlib.backends.backend_pdf import PdfPages

from snap_behav.report.pdf import _PageFlow

from .browser import pdf_pages, poppler

ONE = "CAPTIONSTART short caption."
THREE = "CAPTIONSTART " + "a caption long enough to wrap over three lines " * 5 + "CAPTIONEND"


def _page_texts(pdf) -> list[str]:
    exe = poppler("pdftotext")
    return [subprocess.run([exe, "-f", str(k), "-l", str(k), str(pdf), "-"],
                           capture_output=True, text=True, check=True).stdout
            for k in range(1, pdf_pages(pdf) + 1)]


def _draw(path, n_rows: int, caption: str, lead_rows: int = 0) -> None:
    with PdfPages(path) as pdf:
        flow = _PageFlow(pdf, "footer")
        flow.new_page()
        if lead_rows:  # another table above, so the long one starts mid-page
            flow.table("Lead", ["a"], [[f"lead{i}"] for i in range(lead_rows)])
        flow.table("T", ["name", "value"], [[f"row{i}", "1.0"] for i in range(n_rows)],
                   caption)
        flow.new_page()  # a figure page follows, as in the report
        flow.text("NEXT")
        flow.finish_page()


#: Table lengths around a page's capacity: before the fix, on a fresh page 59-60 rows left a
#: one-line caption alone and 57-60 a three-line one; below the lead table 32-33 and 30-33.
SIZES = {0: range(56, 62), 23: range(29, 35)}


@pytest.mark.parametrize("caption", [ONE, THREE], ids=["one-line", "three-line"])
@pytest.mark.parametrize("lead", [0, 23])
def test_caption_never_alone_on_a_page(tmp_path, caption, lead):
    bad = []
    for n in SIZES[lead]:
        pdf = tmp_path / f"t{n}.pdf"
        _draw(pdf, n, caption, lead)
        pages = _page_texts(pdf)
        for k, text in enumerate(pages, 1):
            words = text.split()
            rows = [w for w in words if w.startswith("row") and w[3:].isdigit()]
            if any(w.startswith("CAPTION") for w in words) and not rows:
                bad.append((n, k))
        found = sorted(int(w[3:]) for t in pages for w in t.split()
                       if w.startswith("row") and w[3:].isdigit())
        assert found == list(range(n)), n  # every row drawn once
    assert bad == [], f"(rows, page) with the caption alone: {bad}"
