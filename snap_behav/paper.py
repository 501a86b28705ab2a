"""The SNAP paper's reported numbers, stored once; our output stands beside them.

Source: the SNAP paper (Successor eNtropy-based Adaptive Path-planning), section 5 "User study":
Table 2 (path distance in metres, mean +- SD), Table 3 (share of the path overlapping the A* path)
and the rates quoted in the text of section 5; section 4: Table 1 (Ant Maze success per goal
distance) and the names of its methods and plans.

Layout ids follow the shipped layouts: the paper's "FEP" (Far East Plaza) is ``fep`` and its
"DeepMind layout" is ``deepmind``; the paper's "Task k" is task id ``Tk``. This module sits below
:mod:`snap_behav.analysis` and :mod:`snap_behav.plots` (it imports neither), so both read the
paper's numbers from here.

Nothing here is ever used to compute or calibrate a result: these values are only printed beside
ours.
"""

from __future__ import annotations

import numpy as np

CITATION = "SNAP paper, section 5 (User study), Tables 2-3 and text"

TASKS = ("T1", "T2", "T3", "T4", "T5")

#: Table 2: path distance (m), mean and SD per (layout, source) for tasks T1..T5.
TABLE2: dict[tuple[str, str], tuple[tuple[float, float], ...]] = {
    ("fep", "agent"): ((35.87, 15.50), (40.53, 6.07), (34.19, 6.05), (30.48, 8.94), (20.52, 11.38)),
    ("fep", "human"): ((30.55, 9.24), (37.94, 12.22), (52.16, 23.04), (48.17, 19.27),
                       (30.17, 8.84)),
    ("deepmind", "agent"): ((18.12, 5.63), (31.92, 6.33), (45.30, 19.10), (31.37, 9.95),
                            (17.15, 2.93)),
    ("deepmind", "human"): ((22.49, 13.60), (30.38, 4.79), (39.15, 8.35), (36.05, 24.07),
                            (23.55, 4.65)),
}

#: Table 2's "Average" row as printed (mean +- SD of the five task means, ddof = 0).
TABLE2_AVERAGE: dict[tuple[str, str], tuple[float, float]] = {
    ("fep", "agent"): (32.33, 6.72),
    ("fep", "human"): (39.8, 8.99),
    ("deepmind", "agent"): (28.79, 10.37),
    ("deepmind", "human"): (30.32, 6.60),
}

#: Table 3: A* overlap (%) per (layout, source) for tasks T1..T5.
TABLE3: dict[tuple[str, str], tuple[float, ...]] = {
    ("fep", "agent"): (41, 48, 69, 46, 89),
    ("fep", "human"): (77, 38, 54, 77, 38),
    ("deepmind", "agent"): (88, 34, 84, 89, 98),
    ("deepmind", "human"): (64, 57, 64, 50, 64),
}

#: Table 3's "Average" row as printed (%).
TABLE3_AVERAGE: dict[tuple[str, str], float] = {
    ("fep", "agent"): 59, ("fep", "human"): 57,
    ("deepmind", "agent"): 79, ("deepmind", "human"): 60,
}

#: Rates quoted in section 5, pooled over both layouts (the paper gives no per-layout split):
#: ``(source, rate name) -> percent``. 64.28 % of humans took the shortcut (9/14: a share of
#: those with a valid Task 5 trial, not of the 27 analysed participants).
RATES: dict[tuple[str, str], float] = {
    ("agent", "detour_success"): 99.0,
    ("agent", "shortcut_taken"): 99.5,
    ("human", "shortcut_taken"): 64.28,
}

#: Participants analysed in the paper's study.
N_PARTICIPANTS = 27


def task_number(task: str) -> int | None:
    """Index 0..4 of a paper task id (``T1``..``T5``), None for other ids."""
    return TASKS.index(task) if task in TASKS else None


def table2_value(layout: str, task: str, source: str) -> tuple[float, float] | None:
    """Paper's Table 2 (mean, SD) in metres for one cell, None where the paper has none."""
    key = (layout.lower(), source)
    if key not in TABLE2:
        return None
    if task == "Average":
        return TABLE2_AVERAGE[key]
    i = task_number(task)
    return None if i is None else TABLE2[key][i]


def table3_value(layout: str, task: str, source: str) -> float | None:
    """Paper's Table 3 overlap (%) for one cell, None where the paper has none."""
    key = (layout.lower(), source)
    if key not in TABLE3:
        return None
    if task == "Average":
        return float(TABLE3_AVERAGE[key])
    i = task_number(task)
    return None if i is None else float(TABLE3[key][i])


def rate_value(source: str, rate: str) -> float | None:
    """Paper's pooled rate (%) for ``source`` and ``rate`` (``detour_success``,
    ``shortcut_taken``), None where the paper quotes none."""
    return RATES.get((source, rate))


def average_row(means: np.ndarray) -> tuple[float, float]:
    """The paper's "Average" row rule: mean of the task means and their SD with ddof = 0."""
    m = np.asarray(means, dtype=float)
    return float(m.mean()), float(m.std(ddof=0))


#: Section 4, Table 1 (Ant Maze): (mean, std) success at 20 / 40 / 60 / 80 one-cell steps from the
#: start, policies trained 1 M steps.
TABLE1: dict[str, list[tuple[float, float]]] = {
    "snap": [(1.0, 0.0), (1.0, 0.0), (0.835, 0.163), (0.307, 0.305)],
    "mapugr": [(0.985, 0.034), (0.907, 0.138), (0.0, 0.0), (0.0, 0.0)]}
#: Table 1's goal distances (paper: one-cell steps; ours: metres on the 1 m grid).
TABLE1_DISTANCES = (20, 40, 60, 80)
#: Display names of section 4's methods.
METHOD_NAMES = {"snap": "SNAP", "her": "HER", "mapugr": "MAP-UGR"}
#: Section 4's plans (Figure 7), in the paper's order.
SECTION4_PLANS = ("fourroom", "antmaze", "deepmind")


def limit_text(steps: float) -> str:
    """A step limit as the section-4 tables, figures and report print it (``"unknown"`` for
    NaN, thousands separated).

    Examples
    --------
    >>> from snap_behav.paper import limit_text
    >>> limit_text(6000.0), limit_text(float("nan"))
    ('6,000', 'unknown')
    """
    return "unknown" if np.isnan(steps) else f"{int(steps):,}"
