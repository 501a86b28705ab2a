"""The PDF report: the same :class:`~snap_behav.report.content.Report` as the HTML, drawn with
matplotlib's ``PdfPages`` (no system dependencies).

Pages, in order: title page (warnings, summary, data provenance), methods, one or more pages per
table, one page per figure, caveats. Text flows down A4 portrait pages and wraps; long tables
continue on the next page with their header repeated. The PDF's ``CreationDate`` and ``ModDate`` are
the manifest's fixed time, so the same inputs give the same bytes.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_agg import RendererAgg  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402
from matplotlib.font_manager import FontProperties  # noqa: E402

from snap_behav import __version__  # noqa: E402
from snap_behav.io.safe import atomic_path  # noqa: E402
from snap_behav.report.content import Report, ReportTable, format_cell  # noqa: E402

PAGE = (8.27, 11.69)          # A4 portrait, inches
MARGIN = 0.6                  # inches
WARN_COLOUR = "#d62728"


@lru_cache(maxsize=1)
def _renderer() -> RendererAgg:
    return RendererAgg(10, 10, 72)


def text_width(text: str, size: float, bold: bool = False) -> float:
    """Width (inches) of ``text`` set in DejaVu Sans at ``size`` points.

    Measured at 100 pt and scaled: at table sizes (5-7 pt) the 72-dpi raster's glyph hinting
    misreads widths by up to 5 % either way (a long file name then ran into the next column).
    """
    return _width_at_100pt(text, bold) * size / 100.0


@lru_cache(maxsize=20000)
def _width_at_100pt(text: str, bold: bool) -> float:
    prop = FontProperties(family="DejaVu Sans", size=100.0, weight="bold" if bold else "normal")
    w, _, _ = _renderer().get_text_width_height_descent(text, prop, ismath=False)
    return w / 72.0


def _wrap(text: str, width: float, size: float, max_lines: int) -> list[str]:
    """Greedy word wrap of a header cell to ``width`` inches (bold), at most ``max_lines``."""
    words = text.split(" ")
    lines: list[str] = []
    for w in words:
        if lines and text_width(f"{lines[-1]} {w}", size, True) <= width:
            lines[-1] = f"{lines[-1]} {w}"
        else:
            lines.append(w)
    if len(lines) > max_lines:
        lines = [*lines[: max_lines - 1], " ".join(lines[max_lines - 1:])]
    return lines


class _PageFlow:
    """Writes headings, paragraphs, tables and images down pages, opening new pages as needed."""

    def __init__(self, pdf: PdfPages, footer: str) -> None:
        self.pdf = pdf
        self.footer = footer
        self.fig = None
        self.page = PAGE
        self.y = 0.0          # cursor, inches from the bottom
        self.pages = 0

    # -- page handling -------------------------------------------------------------------------
    def new_page(self, landscape: bool = False) -> None:
        """Finish the current page and start a new one (``landscape`` turns it) with its footer."""
        self.finish_page()
        self.page = (PAGE[1], PAGE[0]) if landscape else PAGE
        self.fig = plt.figure(figsize=self.page)
        self.pages += 1
        self.y = self.page[1] - MARGIN
        self.fig.text(0.5, MARGIN / 2 / self.page[1], f"{self.footer} · page {self.pages}",
                      ha="center", va="center", fontsize=7, color="#666")

    def finish_page(self) -> None:
        """Save the current page into the PDF and close it, if any."""
        if self.fig is not None:
            self.pdf.savefig(self.fig)
            plt.close(self.fig)
            self.fig = None

    def need(self, height: float) -> None:
        """Open a new page unless ``height`` inches fit above the bottom margin."""
        if self.fig is None or self.y - height < MARGIN:
            self.new_page()

    # -- content -------------------------------------------------------------------------------
    def _lines(self, text: str, size: float, bold: bool, indent: float, pad: float) -> list[str]:
        width_in = self.page[0] - 2 * MARGIN - indent - 2 * pad
        chars = max(20, int(width_in * 72 / (size * (0.62 if bold else 0.55))))
        lines = []
        for para in str(text).splitlines() or [""]:
            lines.extend(textwrap.wrap(para, chars, break_long_words=True) or [""])
        return lines

    def text_height(self, text: str, *, size: float = 9.0, bold: bool = False,
                    indent: float = 0.0) -> float:
        """Height (inches) the lines of :meth:`text` take on the current page (gap excluded)."""
        return len(self._lines(text, size, bold, indent, 0.0)) * size * 1.45 / 72

    def text(self, text: str, *, size: float = 9.0, bold: bool = False, colour: str = "#222",
             indent: float = 0.0, gap: float = 0.06, box: str | None = None) -> None:
        """Write ``text``, wrapped to the page width, below what is there (new pages as needed).

        ``size`` in points, ``bold``, ``colour``, ``indent`` (inches), ``gap`` (inches after it);
        ``box`` (an edge colour) draws it in a shaded box.
        """
        pad = 0.08 if box else 0.0
        lines = self._lines(text, size, bold, indent, pad)
        line_h = size * 1.45 / 72
        if box:
            block = len(lines) * line_h + 2 * pad
            self.need(block)
            self.fig.patches.append(plt.Rectangle(
                ((MARGIN + indent) / self.page[0], (self.y - block) / self.page[1]),
                (self.page[0] - 2 * MARGIN - indent) / self.page[0], block / self.page[1],
                transform=self.fig.transFigure, facecolor="#fff3cd", edgecolor=box, lw=1.2,
                figure=self.fig))
            self.y -= pad
        for line in lines:
            self.need(line_h)
            self.fig.text((MARGIN + indent + pad) / self.page[0], self.y / self.page[1], line,
                          fontsize=size,
                          fontweight="bold" if bold else "normal", color=colour, va="top",
                          ha="left")
            self.y -= line_h
        self.y -= gap + pad

    def heading(self, text: str, level: int = 1) -> None:
        """Write a bold heading of ``level`` 0, 1 or 2 (largest first), with room for it below."""
        size = {0: 17, 1: 13, 2: 10.5}[level]
        self.need(size * 3.5 / 72)
        self.y -= 0.08 if level else 0
        self.text(text, size=size, bold=True, colour="#1f4e79" if level else "#111", gap=0.08)

    def table(self, title: str, columns: Sequence[str], rows: Sequence[Sequence[str]],
              caption: str = "", size: float = 7.0) -> None:
        """A table drawn as text cells; continues on new pages with the header repeated.

        Header cells wrap at spaces (up to three lines) so a column is as wide as its data or
        its longest header word; a table still wider than the page gets a smaller font, and one
        that would need less than 5.5 pt moves to a landscape page.
        """
        columns = [str(c) for c in columns]
        rows = [[str(v) if len(str(v)) <= 60 else str(v)[:59] + "…" for v in r] for r in rows]
        pad = 0.12

        def layout(size: float) -> tuple[list[float], list[list[str]]]:
            widths, heads = [], []
            for i, c in enumerate(columns):
                data = max([text_width(r[i], size) for r in rows], default=0.0)
                word = max(text_width(w, size, True) for w in c.split(" ") or [c])
                w = max(data, word)
                heads.append(_wrap(c, w, size, 3))
                widths.append(max(w, *(text_width(h, size, True) for h in heads[-1])) + pad)
            return widths, heads

        col_w, heads = layout(size)
        avail = self.page[0] - 2 * MARGIN
        if sum(col_w) > avail and size * avail / sum(col_w) < 5.5 and self.page == PAGE:
            self.new_page(landscape=True)
            avail = self.page[0] - 2 * MARGIN
        fixed = pad * len(columns)
        for _ in range(12):             # shrink the font until the table fits the page width
            if sum(col_w) <= avail:
                break
            size *= max(0.5, min(0.95, (avail - fixed) / max(sum(col_w) - fixed, 1e-9)))
            col_w, heads = layout(size)
        row_h = size * 1.7 / 72
        n_head = max(len(h) for h in heads) if heads else 1
        # the title stays with the header and the first rows (no title alone at a page's foot)
        self.need(10.5 * 3.5 / 72 + row_h * (n_head + 2))
        self.heading(title, 2)
        # the caption stays with the last rows: it never falls alone onto a page of its own
        cap_h = self.text_height(caption, size=7.5) + 0.05 if caption else 0.0
        part = 0
        i = 0
        while i < len(rows) or (part == 0 and not rows):
            self.need(row_h * (n_head + 2))
            if part:
                self.text(f"{title} (continued)", size=8, colour="#555")
            n_fit = max(1, int((self.y - MARGIN) / row_h) - n_head)
            left = len(rows) - i
            if caption and left <= n_fit:
                head_h = row_h * (n_head * 0.8 + 0.4)  # as _header draws it
                with_caption = int((self.y - MARGIN - head_h - cap_h) / row_h)
                if with_caption < left:  # the caption would not fit below the last row
                    n_fit = max(1, min(with_caption, left - 1))
            chunk = rows[i:i + n_fit]
            self._header(heads, col_w, row_h, size, n_head)
            for r in chunk:
                self._row(r, col_w, row_h, size)
            i += len(chunk)
            part += 1
            if not rows:
                break
            if i < len(rows):  # the rest (and the caption) continue on the next page
                self.new_page()
        if caption:
            self.y -= 0.05
            self.text(caption, size=7.5, colour="#444")
        self.y -= 0.1

    def _header(self, heads, col_w, row_h, size, n_head) -> None:
        pw, ph = self.page
        h = row_h * (n_head * 0.8 + 0.4)
        self.fig.patches.append(plt.Rectangle(
            (MARGIN / pw, (self.y - h) / ph), sum(col_w) / pw, h / ph,
            transform=self.fig.transFigure, facecolor="#eef3f8", edgecolor="none",
            figure=self.fig))
        x = MARGIN
        for lines, w in zip(heads, col_w, strict=False):
            self.fig.text((x + 0.05) / pw, (self.y - h + row_h * 0.2) / ph, "\n".join(lines),
                          fontsize=size, va="bottom", ha="left", fontweight="bold",
                          family="DejaVu Sans", linespacing=1.1)
            x += w
        self.fig.lines.append(plt.Line2D(
            [MARGIN / pw, x / pw], [(self.y - h) / ph] * 2, transform=self.fig.transFigure,
            color="#999", lw=0.6, figure=self.fig))
        self.y -= h

    def _row(self, cells, col_w, row_h, size) -> None:
        pw, ph = self.page
        x = MARGIN
        for c, w in zip(cells, col_w, strict=False):
            self.fig.text((x + 0.05) / pw, (self.y - row_h / 2) / ph, c, fontsize=size,
                          va="center", ha="left", family="DejaVu Sans")
            x += w
        self.fig.lines.append(plt.Line2D(
            [MARGIN / pw, x / pw], [(self.y - row_h) / ph] * 2, transform=self.fig.transFigure,
            color="#ccc", lw=0.5, figure=self.fig))
        self.y -= row_h

    def image(self, path: Path, title: str, caption: str) -> None:
        """One figure on its own page (landscape for wide figures), scaled to fit."""
        img = mpimg.imread(str(path))
        h_px, w_px = img.shape[:2]
        self.new_page(landscape=w_px > 1.3 * h_px)
        self.heading(title, 2)
        avail_w = self.page[0] - 2 * MARGIN
        avail_h = self.y - MARGIN - 0.9
        w = avail_w
        h = w * h_px / w_px
        if h > avail_h:
            h = avail_h
            w = h * w_px / h_px
        left = MARGIN + (avail_w - w) / 2
        pw, ph = self.page
        ax = self.fig.add_axes((left / pw, (self.y - h) / ph, w / pw, h / ph))
        ax.imshow(img, interpolation="lanczos")
        ax.set_axis_off()
        self.y -= h + 0.15
        if caption:
            self.text(caption, size=8, colour="#333")


def table_rows(table: ReportTable) -> list[list[str]]:
    """The cells of a :class:`ReportTable` as text, as the HTML shows them."""
    return [[format_cell(v) for v in row] for row in table.frame.itertuples(index=False)]


def write_pdf(report: Report, path: str | Path) -> Path:
    """Write ``report`` as a PDF (see module docstring) atomically; returns the path."""
    manifest = report.manifest
    meta = {"Title": report.title, "Creator": f"snap-behav {__version__}",
            "CreationDate": manifest.created, "ModDate": manifest.created}
    with atomic_path(path) as tmp, PdfPages(tmp, metadata=meta) as pdf:
        flow = _PageFlow(pdf, f"{report.title} · snap-behav {manifest.version}")
        flow.new_page()
        flow.heading(report.title, 0)
        flow.text(f"snap-behav {manifest.version} · report time {manifest.created.isoformat()} "
                  f"(fixed) · command: {manifest.command}", size=8, colour="#555")
        for w in report.warnings:
            flow.text(w, size=9.5, bold=True, colour=WARN_COLOUR, box=WARN_COLOUR, gap=0.12)
        for line in report.summary:
            flow.text(f"• {line}", size=9, indent=0.1)
        flow.heading("1. Data provenance")
        flow.table("Inputs", ["role", "file", "sha256", "synthetic", "note"],
                   [[r.role, r.path or "(generated)", (r.sha256 or "–")[:16],
                     "SYNTHETIC" if r.synthetic else "no", r.note] for r in report.inputs],
                   "Full hashes and every parameter: manifest.json beside this file.")
        flow.heading("2. Methods")
        for name, params in report.methods:
            flow.table(name, ["parameter", "value"], [[k, str(v)] for k, v in params.items()])
        flow.new_page()
        flow.heading("3. Results")
        for t in report.results_tables:
            flow.table(t.title, list(t.frame.columns), table_rows(t), t.caption)
        if not report.results_tables:
            flow.text("No result tables were produced.")
        flow.heading("4. Statistics")
        for t in report.statistics_tables:
            flow.table(t.title, list(t.frame.columns), table_rows(t), t.caption)
        if not report.statistics_tables:
            flow.text("No statistics were produced.")
        if report.likeness_tables:
            flow.heading("4b. Human-likeness (route prediction)")
            for t in report.likeness_tables:
                flow.table(t.title, list(t.frame.columns), table_rows(t), t.caption)
        for f in report.figures:
            flow.image(f.path, f"5. Figure: {f.title}", f.caption)
        flow.new_page()
        flow.heading("6. Caveats")
        for c in report.caveats:
            flow.text(f"• {c}", size=9, indent=0.1)
        if not report.caveats:
            flow.text("None: nothing in this run's data called for a caveat.", size=9)
        flow.finish_page()
    return Path(path)
