"""The report of ``reproduce --study section4``: one self-contained HTML page (text escaped)
from the tables and claims :mod:`snap_behav.analysis.section4` computed and the figures
:mod:`snap_behav.plots.section4` drew; :mod:`snap_behav.study.section4` runs the study.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav import paper
from snap_behav.analysis.section4 import READINGS

REGENERATE = r"""# the shipped runs (HER / MAP-UGR: seed 0 on every plan, seed 1 on fourroom too)
B="OMP_NUM_THREADS=1 nice -n 19 python benchmarks/section4.py"
O=benchmarks/results/section4
for plan in fourroom antmaze deepmind; do for m in her mapugr; do
  T=''; [ $plan = antmaze ] && T=--table1
  $B --method $m --plan $plan --steps 20000 --seed 0 $T --out $O
done; done
for m in her mapugr; do $B --method $m --plan fourroom --steps 20000 --seed 1 --out $O; done
# SNAP learned-map (Algorithm 1 from scratch): test limit 1,200 (own) and 400 (the baselines')
for plan in fourroom antmaze deepmind; do
  T=''; E=2; [ $plan = antmaze ] && T=--table1 && E=3
  S="--snap-learned --plan $plan --episodes 12 --max-steps 1500 --ppo-steps 2048 --eval-every $E"
  $B $S $T --eval-max-steps 1200 --runs sr-entropy --out $O
  for s in 0 1 2; do
    $B $S $T --seed $s --eval-max-steps 400 --runs sr-entropy --out $O/limit400
  done
  $B $S --runs sr-options,no-planner --out $O          # Figures 5, 8, 9
done
$B --snap-table1 --out $O                              # SNAP given-map (reference only)
python benchmarks/section4.py --assemble --out $O
snap-behav reproduce --study section4 --out out/section4"""

def _table_html(df: pd.DataFrame) -> str:
    """An escaped HTML table; a float column whose values are all whole numbers (counts,
    steps, limits) is written as integers, other floats with 3 decimals."""
    rates = {"mean", "std", "final_success", "success_at_common_steps", "mean_difference"}
    whole = {c for c in df.columns if df[c].dtype.kind == "f" and c not in rates
             and np.all(np.isnan(df[c]) | (df[c] == np.round(df[c])))}
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = []
    for r in df.itertuples(index=False):
        cells = []
        for c, v in zip(df.columns, r, strict=True):
            if isinstance(v, float):
                v = ("" if np.isnan(v) else f"{int(v):,}" if c in whole
                     else f"{v:.3f}" if abs(v) < 1000 else f"{v:,.0f}")
            elif isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
                v = f"{int(v):,}"
            cells.append(f"<td>{html.escape(str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"

def _limits_said(curves: pd.DataFrame) -> str:
    out = []
    for m in ("her", "mapugr", "snap"):
        lim = sorted(set(curves.loc[curves["method"] == m, "test_limit"].dropna()))
        if lim:
            out.append(f"{paper.METHOD_NAMES[m]} {' and '.join(f'{int(v):,}' for v in lim)}")
    return "; ".join(out) or "not recorded"

def write_section4_html(path: Path, t1: pd.DataFrame, final: pd.DataFrame, ca: pd.DataFrame,
                        a_lines: dict[str, list[str]], b_lines: list[str], files: list[str],
                        metas: dict, curves: pd.DataFrame, runs: pd.DataFrame) -> None:
    """Write section 4's ``report.html``: the claims first (claim (a) per reading of
    :data:`~snap_behav.analysis.section4.READINGS`, claim (b)), then Table 1, Figure 7's last
    checkpoints, the runs (``runs``: :func:`~snap_behav.analysis.section4.runs_table`), SNAP's
    learnt-map budgets (from ``metas``), the figures (``files`` ending ``.png``) and the
    commands that regenerate the runs. Every text is HTML-escaped."""
    e = html.escape
    snap_meta = {k: v for k, v in metas.items()
                 if k.rsplit("/", 1)[-1].startswith("snap_") and k != "snap_given"}
    budget = [f"{k}: {v.get('episodes')} episodes x (<= {v.get('max_steps_per_episode')} "
              f"exploration + {v.get('ppo_steps_per_episode')} PPO steps), test limit "
              f"{v.get('eval_max_steps')} steps" for k, v in sorted(snap_meta.items())]
    figs = "".join(f'<figure><img src="{e(f)}" style="max-width:100%"><figcaption>{e(f)}'
                   "</figcaption></figure>" for f in files if f.endswith(".png"))
    primary, beside, same_seeds = (a_lines[r] for r in READINGS)
    ca_show = ca.drop(columns=["common_steps"], errors="ignore")
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>SNAP section 4 (ours vs "
        "paper)</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse;font-size:13px;display:block;overflow-x:auto}"
        "td,th{border:1px solid #aaa;padding:2px 6px}</style></head><body>",
        "<h1>SNAP paper, section 4: our runs beside the paper's numbers</h1>",
        "<p><b>Read first.</b> Rows with source <i>paper</i> are the paper's (policies trained "
        "1 M steps). Ours are far smaller budgets on a shared 2-core CPU (steps in every row). "
        "<i>learned-map</i>: the method learnt the plan itself (HER, MAP-UGR, SNAP's Algorithm 1 "
        "from a random initialisation with the paper's observation). <i>given-map</i>: SNAP with "
        "the shipped portable controller and the plan's true SR / ARR / subgoals: not the "
        "paper's measurement, shown for reference only. Test-episode limits in our 0.5 m steps "
        f"(from the runs' meta files): {e(_limits_said(curves))}. The paper gave HER / MAP-UGR "
        "200 one-cell steps (400 of ours) and SNAP 3,000 (6,000 of ours); claim (a) is read "
        "first with SNAP's test episodes as long as the baselines' (equal limits), and SNAP at "
        "its own longer limit is shown beside it, labelled.</p>",
        "<h2>The paper's claims on our runs</h2>",
        "<h3>(a) At equal environment steps SNAP's success is above HER's and MAP-UGR's for most"
        " of training: equal test limits (the primary reading)</h3><ul>",
        "".join(f"<li>{e(c)}</li>" for c in primary) or "<li>no equal-limit reading</li>",
        "</ul><h3>(a) beside it: SNAP at its own test limit (not an equal comparison)</h3><ul>",
        "".join(f"<li>{e(c)}</li>" for c in beside) or "<li>none</li>",
        "</ul><h3>(a) at equal test limits on the own-limit run's seeds only (so it differs "
        "from the reading above by the limit alone)</h3><ul>",
        "".join(f"<li>{e(c)}</li>" for c in same_seeds) or "<li>none (the same seeds)</li>",
        "</ul><p>Per checkpoint (SNAP's own checkpoints, every seed's as measured, within the "
        "steps every curve reached; the baselines' seed-mean curves interpolated there):</p>",
        _table_html(ca_show),
        "<h3>(b) SNAP's success at 80 m is at least 0.8 of its success at 20 m (Table 1)</h3>"
        "<ul>", "".join(f"<li>{e(c)}</li>" for c in b_lines), "</ul>",
        "<h2>Table 1 (Ant Maze)</h2>", _table_html(t1),
        "<h2>Figure 7: last checkpoint per method, plan and test limit</h2>",
        _table_html(final),
        "<h2>Runs: steps reached and wall time</h2><p>Wall times on 2 shared cores, often "
        "loaded by other jobs: upper bounds. SNAP's steps are exploration + PPO environment "
        "steps (evaluation not counted, as for the baselines).</p>",
        _table_html(runs),
        "<h2>SNAP learned-map budgets</h2><ul>",
        "".join(f"<li>{e(b)}</li>" for b in budget), "</ul>",
        "<h2>Figures</h2>", figs,
        "<h2>Regenerate the runs</h2><pre>", e(REGENERATE), "</pre></body></html>"]
    path.write_text("".join(parts))
