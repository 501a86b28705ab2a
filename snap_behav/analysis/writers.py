"""CSV, Markdown and LaTeX writers for result tables; all writes are atomic and deterministic."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.analysis.tables import ResultTable
from snap_behav.io.safe import atomic_path, safe_child, write_text_atomic

FORMATS = ("csv", "md", "tex")


def _fmt(v, decimals: int) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)) or v is pd.NA:
        return ""
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, float | np.floating):
        return f"{v:.{decimals}f}"
    return str(v)


def to_markdown(df: pd.DataFrame, caption: str = "", *, decimals: int = 3) -> str:
    """A pipe table, with the caption lines as paragraphs above it."""
    head = "| " + " | ".join(str(c) for c in df.columns) + " |"
    rule = "| " + " | ".join("---" for _ in df.columns) + " |"
    body = ["| " + " | ".join(_fmt(v, decimals).replace("|", "\\|") for v in row) + " |"
            for row in df.itertuples(index=False)]
    cap = "".join(f"{line}\n\n" for line in caption.splitlines() if line)
    return cap + "\n".join([head, rule, *body]) + "\n"


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
        "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
        "±": r"$\pm$"}


def tex_escape(text: str) -> str:
    """Escape LaTeX's special characters."""
    return "".join(_TEX.get(ch, ch) for ch in str(text))


def to_latex(df: pd.DataFrame, caption: str = "", label: str = "", *, decimals: int = 3) -> str:
    """A ``table`` environment with a booktabs ``tabular`` and the caption."""
    cols = "l" * len(df.columns)
    lines = [r"\begin{table}[ht]", r"\centering", r"\small"]
    if caption:
        lines.append(r"\caption{" + tex_escape(" ".join(caption.splitlines())) + "}")
    if label:
        lines.append(r"\label{" + tex_escape(label) + "}")
    lines += [r"\begin{tabular}{" + cols + "}", r"\toprule",
              " & ".join(tex_escape(c) for c in df.columns) + r" \\", r"\midrule"]
    for row in df.itertuples(index=False):
        lines.append(" & ".join(tex_escape(_fmt(v, decimals)) for v in row) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_csv(df: pd.DataFrame, path: str | Path, *, decimals: int = 4) -> Path:
    """CSV with fixed float formatting and ``\\n`` line ends (same frame, same bytes)."""
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format=f"%.{decimals}f", lineterminator="\n")
    return Path(path)


def write_result_table(table: ResultTable, folder: str | Path, *,
                       display: pd.DataFrame | None = None,
                       formats: tuple[str, ...] = FORMATS) -> dict[str, Path]:
    """Write ``table`` as ``folder/<name>.csv`` (tidy data), ``.md`` and ``.tex`` (``display``
    if given, else the tidy data), each with its caption. Returns ``format -> path``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shown = table.data if display is None else display
    out: dict[str, Path] = {}
    if "csv" in formats:
        out["csv"] = write_csv(table.data, safe_child(folder, table.name, suffix=".csv"))
    if "md" in formats:
        out["md"] = write_text_atomic(safe_child(folder, table.name, suffix=".md"),
                                      to_markdown(shown, table.caption))
    if "tex" in formats:
        out["tex"] = write_text_atomic(safe_child(folder, table.name, suffix=".tex"),
                                       to_latex(shown, table.caption, f"tab:{table.name}"))
    return out
