"""What a report says, independent of how it is drawn (HTML or PDF).

A :class:`Report` holds the sections every snap-behav report has, in this order: data provenance
(inputs with their hashes and what is synthetic or a stand-in), methods (parameter values used),
results tables (the paper's numbers beside ours), statistics, figures and caveats. The HTML and
PDF writers render the same :class:`Report`, so the two carry the same content.

:func:`collect_tables` and :func:`collect_figures` read what the analysis wrote into its output
folder (``tables/*.csv``, ``figures/*.png``) and give each a reader-facing title.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.report.manifest import InputRecord, Manifest

SYNTHETIC_HUMANS = (
    "The human side is SYNTHETIC: generated (by snap-behav's human-like wayfinding model, "
    "synth-humans, or logs whose import mapping says synthetic: true), not recorded from real "
    "participants. Agreement or disagreement with the paper's human columns says nothing about "
    "real people."
)
STAND_IN_PLAN = (
    "The {name} plan is a stand-in: the paper's floorplan is not public, so snap-behav ships an "
    "approximation of it. Numbers on it are comparable in kind, not in value, with the paper's."
)
TASKS_RECONSTRUCTED = (
    "The {name} grid is the best public match for the paper's environment, but its doors, starts "
    "and goal are snap-behav's reconstruction (the paper does not publish them). Numbers on it "
    "are comparable in kind, not in value, with the paper's."
)


@dataclass(frozen=True)
class ReportTable:
    """One table of the report.

    Parameters
    ----------
    key
        Stable identifier (the CSV's stem), used for anchors and ordering.
    title, caption
        Shown above / below the table.
    frame
        The values; every cell is rendered as text (escaped in HTML).
    kind
        ``results``, ``statistics`` or ``likeness``: the section the table belongs to.
    """

    key: str
    title: str
    frame: pd.DataFrame
    caption: str = ""
    kind: str = "results"


@dataclass(frozen=True)
class ReportFigure:
    """One figure (a PNG file inlined into the HTML, drawn onto a PDF page)."""

    key: str
    title: str
    path: Path
    caption: str = ""


@dataclass(frozen=True)
class Report:
    """The sections of a report (see module docstring)."""

    title: str
    manifest: Manifest
    summary: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    methods: tuple[tuple[str, dict[str, Any]], ...] = ()
    tables: tuple[ReportTable, ...] = ()
    figures: tuple[ReportFigure, ...] = ()
    caveats: tuple[str, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def inputs(self) -> tuple[InputRecord, ...]:
        """The input files recorded in the report's manifest."""
        return self.manifest.inputs

    @property
    def results_tables(self) -> tuple[ReportTable, ...]:
        """The tables of kind ``results``, in order."""
        return tuple(t for t in self.tables if t.kind == "results")

    @property
    def statistics_tables(self) -> tuple[ReportTable, ...]:
        """The tables of kind ``statistics``, in order."""
        return tuple(t for t in self.tables if t.kind == "statistics")

    @property
    def likeness_tables(self) -> tuple[ReportTable, ...]:
        """The human-likeness section (issue 19), when the run computed it."""
        return tuple(t for t in self.tables if t.kind == "likeness")


# Reader-facing titles of the analysis's tables and figures, matched on the file stem.
_TABLE_TITLES: tuple[tuple[str, str, str, str], ...] = (
    # (regex on stem, title, caption, kind); a report lists its tables in this order
    (r"street_paths|magellan_street",
     "MAGELLAN seek trips per town: human vs agent vs shortest street path", "", "results"),
    (r"magellan_trips", "MAGELLAN: each seek trip, human vs agent vs shortest street path", "",
     "results"),
    (r"table_?2", "Table 2: path length (m), mean ± SD",
     "Per layout, task and source; 'avg' is the mean of the five task means ± their SD (ddof 0), "
     "the paper's rule. Paper values (SNAP paper, Table 2) beside ours.", "results"),
    (r"table_?3", "Table 3: share of the path overlapping the A* path (%)",
     "Paper values (SNAP paper, Table 3) beside ours.", "results"),
    (r"rate", "Detour success and shortcut rates",
     "Detour success: T3/T4 trials that reached the goal with the door blocked. Shortcut: T5 "
     "trials whose path crosses the opened door. Paper: agent 99% (barrier) and 99.5% (shortcut);"
     " humans 64.28% shortcut.", "results"),
    (r"likeness_summary", "Human-likeness: how well SNAP and A* predict each person's route",
     "", "likeness"),
    (r"likeness_difference", "Human-likeness: SNAP - A* per participant", "", "likeness"),
    (r"mixed|lmm", "Linear mixed model: path length ~ source * task, random intercept per subject",
     "", "statistics"),
    (r"similarity", "Path similarity between sources (Frechet, DTW, Hausdorff)", "",
     "statistics"),
    (r"stats?_path", "Agent vs human per task: path length",
     "Welch t-test, Mann-Whitney U, Cohen's d and a bootstrap 95% CI of the difference; p-values "
     "Holm-corrected across tasks.", "statistics"),
    (r"stats?_overlap", "Agent vs human per task: A* overlap",
     "Welch t-test, Mann-Whitney U, Cohen's d and a bootstrap 95% CI of the difference; p-values "
     "Holm-corrected across tasks.", "statistics"),
    (r"stat|test|welch|mann", "Agent vs human per task",
     "Welch t-test, Mann-Whitney U, Cohen's d and a bootstrap 95% CI of the difference; p-values "
     "Holm-corrected across tasks.", "statistics"),
)
_FIGURE_TITLES: tuple[tuple[str, str, str], ...] = (
    (r"traj|figure_?(1|10)|paths", "Trajectories per task (paper Figures 1 and 10)",
     "Humans red, agents blue, A* path dashed; start triangle, goal star; doors green when open, "
     "red when closed; the door closed for a detour task is also crossed out, the door opened "
     "for the shortcut task outlined and labelled 'opened'; line opacity falls with the number "
     "of paths."),
    (r"distribution|overlap|length", "Path length and A* overlap per trial",
     "One box per task and source with the trials as points; black diamonds are the paper's "
     "means."),
    (r"heat|leave|depart", "Where humans first leave the A* path",
     "Per task: the points where human paths first leave the A* corridor (the overlap "
     "tolerance)."),
)


def humanise(stem: str) -> str:
    """``"table2_path_length"`` -> ``"Table2 path length"``."""
    words = re.sub(r"[_\-]+", " ", stem).strip()
    return words[:1].upper() + words[1:]


def _describe(stem: str, rules) -> tuple[str, ...] | None:
    low = stem.lower()
    for rule in rules:
        if re.search(rule[0], low):
            return rule[1:]
    return None


#: Columns the report shows of the analysis's wide statistics tables (the CSVs keep them all).
DISPLAY_COLUMNS: dict[str, tuple[str, ...]] = {
    "stats": ("layout", "task", "n_a", "n_b", "mean_a", "mean_b", "diff", "ci_low", "ci_high",
              "cohen_d", "welch_p_holm", "mwu_p_holm", "synthetic"),
    "similarity": ("layout", "task", "pair", "n_pairs", "frechet_m_mean", "dtw_m_mean",
                   "hausdorff_m_mean", "synthetic"),
}
#: Descriptive columns folded into the caption when they hold one value in every row
#: (never a result column: a constant p-value stays in its table).
FOLDABLE = ("layout", "metric", "method", "converged", "n_obs", "n_groups", "n_a", "n_b",
            "synthetic")


def fold_constant_columns(frame: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Move columns with one value in every row into a caption line (statistics tables), so a
    table shows what varies: ``layout: deepmind; n_obs: 75``."""
    if len(frame) < 2:
        return frame, ""
    const = [c for c in frame.columns if c in FOLDABLE and frame[c].nunique(dropna=False) == 1]
    if not const or len(const) == len(frame.columns):
        return frame, ""
    note = "; ".join(f"{c}: {format_cell(frame[c].iloc[0])}" for c in const)
    return frame.drop(columns=const), f"In every row: {note}."


def display_frame(key: str, frame: pd.DataFrame) -> pd.DataFrame:
    """The columns of ``frame`` the report shows (all of them unless :data:`DISPLAY_COLUMNS`
    names a subset for tables whose key starts with one of its keys)."""
    for prefix, cols in DISPLAY_COLUMNS.items():
        if key.startswith(prefix):
            keep = [c for c in cols if c in frame.columns]
            if len(keep) >= 4:
                return frame[keep]
    return frame


def describe_table(key: str, frame: pd.DataFrame, caption: str = "", *,
                   max_rows: int = 60) -> ReportTable:
    """A :class:`ReportTable` for a table named ``key``: reader-facing title, section, display
    columns; ``caption`` (e.g. the analysis's) replaces the default caption when given."""
    found = _describe(key, _TABLE_TITLES)
    title, default_caption, kind = found if found else (humanise(key), "", "results")
    caption = caption or default_caption
    frame = display_frame(key, frame)
    if kind == "statistics":
        frame, note = fold_constant_columns(frame)
        caption = f"{caption} {note}".strip()
    if len(frame) > max_rows:
        caption = (caption + " " if caption else "") + (
            f"First {max_rows} of {len(frame)} rows; the full table is tables/{key}.csv.")
        frame = frame.head(max_rows)
    return ReportTable(key, title, frame.reset_index(drop=True), caption, kind)


def order_tables(tables: list[ReportTable]) -> tuple[ReportTable, ...]:
    """Results first in the order of :data:`_TABLE_TITLES`, then the rest by key."""
    def rank(t: ReportTable) -> tuple[int, int, str]:
        for i, rule in enumerate(_TABLE_TITLES):
            if re.search(rule[0], t.key.lower()):
                return (0 if t.kind == "results" else 1, i, t.key)
        return (0 if t.kind == "results" else 1, len(_TABLE_TITLES), t.key)
    return tuple(sorted(tables, key=rank))


def collect_tables(folder: str | Path, *, max_rows: int = 60) -> tuple[ReportTable, ...]:
    """Read every ``*.csv`` in ``folder`` (sorted by name) as a :class:`ReportTable`.

    Tables longer than ``max_rows`` are cut, with the cut said in the caption (the CSV keeps all).
    """
    folder = Path(folder)
    return order_tables([describe_table(p.stem, pd.read_csv(p), max_rows=max_rows)
                         for p in sorted(folder.glob("*.csv"))])


def describe_figure(stem: str, path: Path) -> ReportFigure:
    """A :class:`ReportFigure` with a reader-facing title: ``trajectories_deepmind`` ->
    ``"Trajectories per task (paper Figures 1 and 10): deepmind"``."""
    found = _describe(stem, _FIGURE_TITLES)
    if found is None:
        return ReportFigure(stem, humanise(stem), path, "")
    title, caption = found
    rest = stem.split("_", 1)[1] if "_" in stem else ""
    return ReportFigure(stem, f"{title}: {rest}" if rest else title, path, caption)


def collect_figures(folder: str | Path) -> tuple[ReportFigure, ...]:
    """Every ``*.png`` in ``folder`` as a :class:`ReportFigure`, ordered as
    :data:`_FIGURE_TITLES` (trajectories, distributions, departures), then by name."""
    folder = Path(folder)
    figs = [describe_figure(p.stem, p) for p in sorted(folder.glob("*.png"))]

    def rank(f: ReportFigure) -> tuple[int, str]:
        for i, rule in enumerate(_FIGURE_TITLES):
            if re.search(rule[0], f.key.lower()):
                return (i, f.key)
        return (len(_FIGURE_TITLES), f.key)
    return tuple(sorted(figs, key=rank))


def is_number(value: Any) -> bool:
    """Whether a cell holds a number (right-aligned in tables)."""
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, int | float | np.integer | np.floating):
        return True
    return isinstance(value, str) and bool(re.fullmatch(r"[-+]?[\d.]+(e[-+]?\d+)?( ± [\d.]+)?%?",
                                                        value.strip()))


def format_cell(value: Any) -> str:
    """Text of one table cell: floats to 2 decimals (2 significant digits below 0.01, so small
    p-values stay readable), NaN and None as an en dash, the rest as ``str``."""
    if isinstance(value, float | np.floating):
        if value != value:
            return "–"
        if value != 0 and abs(value) < 0.01:
            return f"{value:.2g}"
        return f"{value:.2f}"
    if value is None:
        return "–"
    return str(value)
