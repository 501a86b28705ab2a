"""Paired comparison of agents on the same tasks (how a candidate is decided on the dev suite).

Each agent's per-task measures (reached %, and detour success % or shortcut taken % where the
task has one) are compared with a base agent's on the tasks both ran; the score is
:func:`snap_behav.study.evaluate`'s ablation score (the mean of reached % over all tasks,
detour success % and shortcut taken %, tasks weighing equally), with a paired 95 % bootstrap
interval over tasks (2,000 resamples, seed 0). Printed with the problem size; ``--out`` writes
the table as CSV.

Usage::

    python benchmarks/compare_agents.py BASE_TRIALS[,MORE]:AGENT NEW_TRIALS[,MORE]:AGENT ... \\
        [--out FILE.csv]
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from snap_behav.study.evaluate import (
    KEEP_POINTS,
    _score,
    _task_scores,
    paired_score_difference,
)


def _load(spec: str) -> tuple[str, pd.DataFrame]:
    paths, agent = spec.rsplit(":", 1)
    t = pd.concat([pd.read_parquet(p) for p in paths.split(",")], ignore_index=True)
    t = t[t["agent"] == agent]
    if t.empty:
        raise SystemExit(f"{paths}: no trials of agent {agent!r}")
    return agent, _task_scores(t).set_index(["plan", "task"])


def _parts(s: pd.DataFrame) -> tuple[float, float, float]:
    return (float(s["reached"].mean()), float(s.loc[s["kind"] == "detour", "measure"].mean()),
            float(s.loc[s["kind"] == "shortcut", "measure"].mean()))


def compare(base: pd.DataFrame, new: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> dict:
    """Score of ``new`` minus ``base`` on their common tasks, with a paired bootstrap CI."""
    common = base.index.intersection(new.index)
    b, a = base.loc[common].reset_index(), new.loc[common].reset_index()
    diff, lo, hi = paired_score_difference(a, b, np.random.default_rng(seed), n_boot)
    (br, bd, bs), (nr, nd, ns) = _parts(b), _parts(a)
    return {"tasks": len(common), "base_reached_pct": br, "base_detour_success_pct": bd,
            "base_shortcut_taken_pct": bs, "reached_pct": nr, "detour_success_pct": nd,
            "shortcut_taken_pct": ns, "base_score": _score(b), "score": _score(a),
            "minus_base": diff, "ci_low": float(lo), "ci_high": float(hi),
            "tasks_changed": int((a["measure"].fillna(a["reached"]).to_numpy()
                                  != b["measure"].fillna(b["reached"]).to_numpy()).sum()),
            "gains_keep_line": bool(diff >= KEEP_POINTS)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="+")
    ap.add_argument("--out")
    a = ap.parse_args()
    base_name, base = _load(a.base)
    rows = []
    for spec in a.new:
        name, new = _load(spec)
        rows.append({"agent": name, "base": base_name, **compare(base, new)})
    df = pd.DataFrame(rows)
    print(f"problem: {len(base)} tasks of {base_name}; {len(a.new)} agents compared")
    with pd.option_context("display.width", 160, "display.max_columns", 30):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    if a.out:
        df.to_csv(a.out, index=False)


if __name__ == "__main__":
    main()
