"""``snap-behav reproduce --study section4``: the paper's section 4 from the shipped runs.

Reads the results of ``benchmarks/section4.py`` (shipped in ``benchmarks/results/section4/``,
in a wheel ``snap_behav/_data/section4/``, or any folder the benchmark wrote) and writes, beside
the paper's numbers and clearly labelled *paper* vs *ours* with the budget each used:

- ``tables/table1.csv``: Table 1 (Ant Maze, success at 20 / 40 / 60 / 80 m goals) for SNAP
  learnt-map (Algorithm 1 from scratch), SNAP given-map (shipped controller + true map), HER,
  MAP-UGR (ours) and the paper's SNAP and MAP-UGR rows; every row with its test limit
  (``max_steps``);
- ``tables/figure7_final.csv``: the last checkpoint of every Figure 7 curve (method, plan, test
  limit, seeds, steps, wall time) and the success at the largest step count every method reached
  on the plan;
- ``tables/claim_a.csv``: claim (a) per plan, baseline and SNAP test limit (``equal_limit``
  marks the reading where SNAP's test episodes are as long as the baseline's: the primary one);
- ``figures/fig7_success.png`` (Figure 7: success of ten test episodes against environment
  steps; SNAP at every test limit it was evaluated at, the baselines' limit drawn solid),
  ``figures/fig6_distance.png`` (Figure 6 / Table 1: success per goal distance after training;
  the paper's Figure 6 draws it against training steps, our runs recorded it only at the end
  and at the baselines' budget), ``figures/fig5_arr_mse.png`` (Figure 5),
  ``figures/fig8_subgoal_methods.png`` (Figure 8), ``figures/fig9_planner.png`` (Figure 9): the
  last three from the learnt-map SNAP's Algorithm 1 logs;
- ``report.html`` (text escaped) and ``manifest.json`` (inputs, budgets, command).

A results folder holds curves, tables and ``meta_*.json`` at its top level and may hold
subfolders of the same kind (``limit400/``: the same SNAP runs evaluated with another test
limit). Each curve's test limit is read from its run's meta file (``config.max_steps`` for HER /
MAP-UGR, ``eval_max_steps`` for SNAP).

The tables and claims are computed by :mod:`snap_behav.analysis.section4`, the figures
drawn by :mod:`snap_behav.plots.section4`, the page written by :mod:`snap_behav.report.section4`.
Nothing is trained here: the numbers are the shipped runs' (regenerate them with the benchmark's
commands, listed in the report).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from snap_behav import paper
from snap_behav.analysis.section4 import (
    READINGS,
    claim_a,
    claim_a_lines,
    claim_b_lines,
    figure7_curves,
    figure7_final,
    read_metas,
    runs_table,
    table1,
)
from snap_behav.errors import InputError
from snap_behav.plots.section4 import episode_log_figure, figure6_distance, figure7_success
from snap_behav.report.section4 import write_section4_html

__all__ = ["Section4Result", "reproduce_section4", "section4_data_dir", "train_baseline"]


def section4_data_dir() -> Path:
    """The shipped section 4 results (wheel: ``snap_behav/_data/section4``; checkout:
    ``benchmarks/results/section4``)."""
    from importlib import resources

    packaged = Path(str(resources.files("snap_behav"))) / "_data" / "section4"
    if packaged.is_dir():
        return packaged
    repo = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "section4"
    if repo.is_dir():
        return repo
    raise FileNotFoundError("the section 4 results are not installed (expected "
                            "snap_behav/_data/section4 or benchmarks/results/section4)")

@dataclass(frozen=True)
class Section4Result:
    """What :func:`reproduce_section4` wrote."""

    out: Path
    files: tuple[str, ...]
    seconds: float
    claims: tuple[str, ...] = field(default_factory=tuple)

def reproduce_section4(out: str | Path, source: str | Path | None = None,
                       command: str | None = None) -> Section4Result:
    """Write section 4's tables, figures and report from a results folder (default: shipped).

    Parameters
    ----------
    out
        Output folder (created; its files replaced).
    source
        A folder written by ``benchmarks/section4.py``; default :func:`section4_data_dir`.
    command
        The command line recorded in the manifest.
    """
    t0 = time.perf_counter()
    folder = Path(source) if source is not None else section4_data_dir()
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder of section 4 results", source=folder)
    out = Path(out)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    curves = figure7_curves(folder)
    t1 = table1(folder)
    final = figure7_final(curves)
    ca = claim_a(curves)
    metas = read_metas(folder)
    files = []
    t1.to_csv(out / "tables" / "table1.csv", index=False)
    final.to_csv(out / "tables" / "figure7_final.csv", index=False)
    curves.to_csv(out / "tables" / "figure7_curves.csv", index=False)
    ca.to_csv(out / "tables" / "claim_a.csv", index=False)
    files += ["tables/table1.csv", "tables/figure7_final.csv", "tables/figure7_curves.csv",
              "tables/claim_a.csv"]
    figure7_success(curves, out / "figures" / "fig7_success.png")
    files.append("figures/fig7_success.png")
    if (t1["source"] == "ours").any():
        figure6_distance(t1, out / "figures" / "fig6_distance.png")
        files.append("figures/fig6_distance.png")
    logs = [pd.read_csv(p) for p in sorted(folder.glob("alg1log_*.csv"))]
    if logs:
        log = pd.concat(logs, ignore_index=True)
        spec = (("fig5_arr_mse.png", ("sr-entropy", "sr-options"), ("arr_mse",),
                 "Figure 5 (ours, SNAP learned-map): ARR error per episode, SR-entropy vs "
                 "SR-options"),
                ("fig8_subgoal_methods.png", ("sr-entropy", "sr-options"),
                 ("cumulative_reward", "length"),
                 "Figure 8 (ours, SNAP learned-map): subgoal methods (points: episodes; lines: "
                 "mean of 3)"),
                ("fig9_planner.png", ("sr-entropy", "sr-entropy, no planner"),
                 ("cumulative_reward", "length"),
                 "Figure 9 (ours, SNAP learned-map): with / without the planner (points: "
                 "episodes; lines: mean of 3)"))
        for name, runs, cols, title in spec:
            if episode_log_figure(log, runs, cols, title, out / "figures" / name):
                files.append(f"figures/{name}")
    plans = [p for p in paper.SECTION4_PLANS if p in set(curves["layout"])] + sorted(
        set(curves["layout"]) - set(paper.SECTION4_PLANS))
    a_lines, b_lines = claim_a_lines(ca, plans), claim_b_lines(t1)
    claims = tuple(c for r in READINGS for c in a_lines[r]) + tuple(b_lines)
    write_section4_html(out / "report.html", t1, final, ca, a_lines, b_lines, files, metas,
                        curves, runs_table(metas))
    files.append("report.html")
    manifest = {"study": "section4", "source": str(folder), "command": command,
                "inputs": sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                                 if p.is_file()),
                "runs": metas, "claims": list(claims), "files": files,
                "note": "no training here: the shipped runs' numbers; paper rows labelled "
                        "source=paper (1 M steps); every ours row states its map, steps, limit"}
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1, default=str))
    files.append("manifest.json")
    return Section4Result(out, tuple(files), time.perf_counter() - t0, claims)


def train_baseline(method: str, plan: str, steps: int, out: str | Path, *, seed: int = 0,
                   eval_every: int = 2000, learner: str = "dqn") -> tuple[pd.DataFrame, Path]:
    """Train HER or MAP-UGR (paper 4.1) on ``plan`` from the bottom-left start and write its
    Figure 7 curve (success of ten test episodes every ``eval_every`` steps) as
    ``out/curve_<method>_<plan>_s<seed>.csv`` with ``out/meta_<...>.json`` (steps, wall time,
    seeds, configs): one part of what :func:`reproduce_section4` reads.

    Returns the curve and the curve file's path.

    Examples
    --------
    >>> curve, path = train_baseline("her", "fourroom", 20000, "runs/section4")  # doctest: +SKIP
    """
    import numpy as np

    from snap_behav.agent.goalenv import GoalNavEnv
    from snap_behav.agent.her import HERConfig, train_her
    from snap_behav.agent.mapugr import MapUGRConfig, train_mapugr

    out = Path(out)
    cfg = HERConfig(learner=learner)
    env = GoalNavEnv(plan, n_headings=cfg.headings, max_steps=cfg.max_steps)
    t0 = time.perf_counter()
    if method == "her":
        curve, _ = train_her(plan, steps, seed=seed, config=cfg, eval_every=eval_every, env=env)
    else:
        n_lm = int(np.clip(env.world.layout.free_area.area / 12.0, 32, 128))
        curve, _ = train_mapugr(plan, steps, seed=seed, config=cfg,
                                map_config=MapUGRConfig(n_landmarks=n_lm),
                                eval_every=eval_every, env=env)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{method}_{plan}_s{seed}"
    curve.insert(2, "map", "learned-map")
    path = out / f"curve_{stem}.csv"
    curve.to_csv(path, index=False)
    meta = {"method": method, "plan": plan, "seed": seed, "steps": steps,
            "wall_s": round(time.perf_counter() - t0, 1), "test_goal_seed": seed + 10_000,
            "config": curve.attrs.get("config"), "map_config": curve.attrs.get("map_config")}
    (out / f"meta_{stem}.json").write_text(json.dumps(meta, indent=2, default=str))
    return curve, path
