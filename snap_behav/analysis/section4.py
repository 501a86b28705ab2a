"""The paper's section 4 from a results folder of ``benchmarks/section4.py``: the tables and
the claims, computed (no figure, no file written).

- :func:`table1`: Table 1 (Ant Maze, success at 20 / 40 / 60 / 80 m goals), ours beside the
  paper's (:data:`snap_behav.paper.TABLE1`);
- :func:`figure7_curves`, :func:`figure7_final`: every Figure 7 curve with its test limit, and
  its last checkpoint;
- :func:`claim_a`, :func:`claim_a_lines`, :func:`claim_b_lines`: the paper's claims (a) and (b)
  on our runs;
- :func:`runs_table`: steps, wall time and test limit of every recorded run.

A results folder holds curves, tables and ``meta_*.json`` at its top level and may hold
subfolders of the same kind (``limit400/``: the same SNAP runs evaluated with another test
limit). Each curve's test limit is read from its run's meta file (``config.max_steps`` for HER /
MAP-UGR, ``eval_max_steps`` for SNAP). :mod:`snap_behav.study.section4` runs the study.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav import paper
from snap_behav.errors import InputError


def _read(path: Path, need: tuple[str, ...]) -> pd.DataFrame:
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable CSV ({exc})", source=path) from None
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"{path}: expected columns {', '.join(need)}; missing "
                         f"{', '.join(missing)}", source=path, field=missing[0])
    return df

def read_metas(folder: Path) -> dict[str, dict]:
    """Every ``meta_*.json`` of the folder (key: the stem after ``meta_``) and of its
    subfolders (key: ``<subfolder>/<stem>``)."""
    out = {}
    for p in sorted(folder.glob("meta_*.json")) + sorted(folder.glob("*/meta_*.json")):
        key = p.stem[5:] if p.parent == folder else f"{p.parent.name}/{p.stem[5:]}"
        try:
            out[key] = json.loads(p.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"{p}: not readable JSON ({exc})", source=p) from None
        if not isinstance(out[key], dict):
            raise InputError(f"{p}: expected a JSON object", source=p)
    return out

def _result_files(folder: Path, pattern: str) -> list[Path]:
    """``pattern`` files of the folder, then of its subfolders (other test limits)."""
    return sorted(folder.glob(pattern)) + sorted(folder.glob(f"*/{pattern}"))

def table1(folder: Path) -> pd.DataFrame:
    """Table 1 rows, ours and the paper's: ``source`` (ours / paper), ``method``, ``map``
    (learned-map / given-map), ``distance_m``, ``mean``, ``std`` (over goals, or the paper's),
    ``n`` (goals x seeds), ``seeds``, ``train_steps``, ``max_steps``, ``when``."""
    parts = []
    for p in _result_files(folder, "table1_*.csv"):
        if p.name == "table1.csv":
            continue
        df = _read(p, ("method", "map", "distance_m", "mean", "n", "train_steps", "max_steps",
                       "seed"))
        if "when" not in df.columns:
            df["when"] = "final"
        parts.append(df.assign(_file=str(p)))
    rows = []
    if parts:
        ours = pd.concat(parts, ignore_index=True)
        key = ["method", "map", "when", "distance_m", "max_steps", "seed"]
        dup = ours[ours.duplicated(key, keep=False)]
        if len(dup):
            files = sorted(set(dup["_file"]))
            raise InputError(f"{', '.join(files)}: the same Table 1 row ("
                             + ", ".join(f"{k}={dup.iloc[0][k]}" for k in key)
                             + ") in more than one file; expected each run once",
                             source=Path(files[0]), field="seed")
        for (m, mp, when, limit, d), g in ours.groupby(
                ["method", "map", "when", "max_steps", "distance_m"], sort=True):
            # pooled over seeds: each seed's n goals
            succ = np.repeat(g["mean"].to_numpy(), g["n"].astype(int).to_numpy())
            rows.append({"source": "ours", "method": paper.METHOD_NAMES.get(m, m), "map": mp,
                         "distance_m": int(d), "mean": float(g["mean"].mean()),
                         "std": float(g["mean"].std(ddof=0)) if len(g) > 1 else
                         float(np.sqrt(succ.mean() * (1 - succ.mean()))),
                         "n": int(g["n"].sum()), "seeds": len(g),
                         "train_steps": int(g["train_steps"].median()),
                         "max_steps": int(limit), "when": when})
    for m, vals in paper.TABLE1.items():
        for d, (mean, std) in zip(paper.TABLE1_DISTANCES, vals, strict=True):
            rows.append({"source": "paper", "method": paper.METHOD_NAMES[m], "map": "learned-map",
                         "distance_m": d, "mean": mean, "std": std, "n": np.nan,
                         "seeds": np.nan, "train_steps": 1_000_000, "max_steps": np.nan,
                         "when": "after 1 M steps"})
    return pd.DataFrame(rows)

def _test_limit(meta: dict | None, method: str) -> float:
    """A run's test-episode limit in steps from its meta file (NaN: not recorded)."""
    if not meta:
        return np.nan
    value = meta.get("eval_max_steps") if method == "snap" else (
        (meta.get("config") or {}).get("max_steps"))
    try:
        return float(value) if value is not None else np.nan
    except (TypeError, ValueError):
        return np.nan

def figure7_curves(folder: Path) -> pd.DataFrame:
    """Every Figure 7 curve of a results folder and its subfolders: ``method``, ``layout``,
    ``seed``, ``steps``, ``success``, ``wall_s``, ``test_limit`` (the test episodes' step
    limit, from the run's ``meta_<stem>.json`` beside the curve; NaN when there is none) and
    ``folder`` (``.`` or the subfolder's name).

    Raises
    ------
    InputError
        No curve, a curve missing a column, or one (method, plan, seed, test limit) in two
        files.
    """
    cols = ["method", "layout", "seed", "steps", "success", "wall_s"]
    parts = []
    for p in _result_files(folder, "curve_*.csv"):
        df = _read(p, tuple(cols))[cols].copy()
        meta_path = p.with_name(f"meta_{p.stem[6:]}.json")
        meta = None
        if meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text())
            except (OSError, ValueError) as exc:
                raise InputError(f"{meta_path}: not readable JSON ({exc})",
                                 source=meta_path) from None
        methods = set(df["method"])
        limit = _test_limit(meta if isinstance(meta, dict) else None,
                            next(iter(methods)) if len(methods) == 1 else "")
        df["test_limit"] = limit
        df["folder"] = "." if p.parent == folder else p.parent.name
        df["_file"] = str(p)
        parts.append(df)
    if not parts:
        raise InputError(f"{folder}: no curve_*.csv (Figure 7 curves) found", source=folder)
    curves = pd.concat(parts, ignore_index=True)
    key = ["method", "layout", "seed", "test_limit"]
    runs = curves.drop_duplicates(key + ["_file"])
    dup = runs[runs.fillna({"test_limit": -1}).duplicated(key, keep=False)]
    if len(dup):
        files = sorted(set(dup["_file"]))
        raise InputError(f"{', '.join(files)}: the same curve (method, plan, seed, test limit "
                         f"{dup.iloc[0]['test_limit']}) in more than one file; expected each run "
                         "once", source=Path(files[0]), field="seed")
    return curves.drop(columns="_file")

def figure7_final(curves: pd.DataFrame) -> pd.DataFrame:
    """Per plan, method and test limit: seeds, the steps each reached (min over seeds), the
    last checkpoint's success (mean over seeds), the wall time (mean), and the success at the
    largest step count every method reached on that plan (``common_steps``, the checkpoint at
    or below it). ``equal_limit``: the test limit is the plan's baselines' (HER / MAP-UGR)
    limit."""
    if "test_limit" not in curves.columns:
        curves = curves.assign(test_limit=np.nan)
    rows = []
    for plan, gp in curves.groupby("layout", sort=True):
        common = int(gp.groupby(["method", "seed", "test_limit"], dropna=False)["steps"]
                     .max().min())
        base = set(gp.loc[gp["method"] != "snap", "test_limit"].dropna())
        for (m, limit), g in gp.groupby(["method", "test_limit"], sort=True, dropna=False):
            last = g.sort_values("steps").groupby("seed").tail(1)
            at = g[g["steps"] <= common].sort_values("steps").groupby("seed").tail(1)
            rows.append({"method": paper.METHOD_NAMES.get(m, m), "layout": plan,
                         "map": "learned-map", "test_limit": limit,
                         "equal_limit": bool(limit in base) if m == "snap" else True,
                         "seeds": int(g["seed"].nunique()),
                         "steps_reached": int(last["steps"].min()),
                         "final_success": float(last["success"].mean()),
                         "wall_s": float(last["wall_s"].mean()), "common_steps": common,
                         "success_at_common_steps": float(at["success"].mean())
                         if len(at) else np.nan})
    return pd.DataFrame(rows)

def _mean_curve(g: pd.DataFrame, grid: np.ndarray) -> np.ndarray:
    """Seed-mean success on ``grid``: each seed's curve linearly interpolated between its
    checkpoints (held at its first value before the first one); ``grid`` must not pass any
    seed's last checkpoint."""
    vals = []
    for _, gs in g.groupby("seed"):
        gs = gs.sort_values("steps")
        vals.append(np.interp(grid, gs["steps"].to_numpy(float), gs["success"].to_numpy(float)))
    return np.mean(vals, axis=0)

#: The readings of claim (a): SNAP at the baselines' test limit with every seed shipped (the
#: primary one), SNAP at another (its own, longer) limit, and SNAP at the baselines' limit on
#: only the seeds the other limit has (so the two differ by the limit alone).
READINGS = ("equal limits", "own limit", "equal limits, own-limit seeds")

def claim_a(curves: pd.DataFrame) -> pd.DataFrame:
    """Claim (a) on the data: at equal environment steps SNAP's success above HER's and
    MAP-UGR's for most of training, per plan, baseline and reading (:data:`READINGS`).

    SNAP is compared at its own checkpoints (every seed's, as measured: SNAP is not
    interpolated) up to the largest step count every curve of the plan reached
    (``common_steps``); the baseline there is its seed-mean curve (every 2,000 steps) linearly
    interpolated at SNAP's step count. ``checkpoints``: (SNAP seed, checkpoint) pairs;
    ``above`` / ``equal``: pairs where SNAP's success is above / equal to the baseline's;
    ``mean_difference``: SNAP minus the baseline over the pairs; ``most``: SNAP above at more
    than half of them; ``equal_limit``: SNAP's test episodes as long as the baseline's (with a
    longer limit SNAP's test goals are easier to reach); ``seeds_used``: SNAP's seeds.
    """
    if "test_limit" not in curves.columns:
        curves = curves.assign(test_limit=np.nan)
    rows = []
    for plan, gp in curves.groupby("layout", sort=True):
        snap = gp[gp["method"] == "snap"]
        if snap.empty:
            continue
        common = int(gp.groupby(["method", "seed", "test_limit"], dropna=False)["steps"]
                     .max().min())
        base = {m: gp[gp["method"] == m] for m in ("her", "mapugr")}
        base = {m: g for m, g in base.items() if len(g)}
        b_lims = {m: sorted(set(g["test_limit"].dropna())) for m, g in base.items()}
        equal = {lim for v in b_lims.values() if len(v) == 1 for lim in v}
        readings = []
        for limit, gs in snap.groupby("test_limit", sort=True, dropna=False):
            readings.append(("equal limits" if limit in equal else "own limit", limit, gs))
        own_seeds = {frozenset(gs["seed"]) for r, _, gs in readings if r == "own limit"}
        for r, limit, gs in list(readings):
            if r == "equal limits":
                for seeds in own_seeds:
                    if seeds != frozenset(gs["seed"]) and seeds & set(gs["seed"]):
                        readings.append((READINGS[2], limit, gs[gs["seed"].isin(seeds)]))
        for reading, limit, gs in readings:
            pts = gs[gs["steps"] <= common].sort_values(["seed", "steps"])
            steps = pts["steps"].to_numpy(float)
            s = pts["success"].to_numpy(float)
            seeds = sorted(set(gs["seed"]))
            if len(seeds) > 1:
                where = "; ".join(f"seed {k}: " + " ".join(str(int(v)) for v in g["steps"])
                                  for k, g in pts.groupby("seed"))
            else:
                where = " ".join(str(int(v)) for v in steps)
            for m, gb in base.items():
                b = _mean_curve(gb, steps) if len(steps) else np.array([])
                rows.append({
                    "layout": plan, "baseline": paper.METHOD_NAMES[m], "reading": reading,
                    "snap_test_limit": limit,
                    "baseline_test_limit": b_lims[m][0] if len(b_lims[m]) == 1 else np.nan,
                    "equal_limit": bool(not np.isnan(limit) and b_lims[m] == [limit]),
                    "common_steps": common, "snap_seeds": len(seeds),
                    "seeds_used": " ".join(str(int(k)) for k in seeds),
                    "baseline_seeds": int(gb["seed"].nunique()), "checkpoints": len(steps),
                    "checkpoint_steps": where,
                    "snap_success": " ".join(f"{v:.2f}" for v in s),
                    "baseline_success": " ".join(f"{v:.2f}" for v in b),
                    "above": int(np.sum(s > b + 1e-9)),
                    "equal": int(np.sum(np.abs(s - b) <= 1e-9)),
                    "mean_difference": float(np.mean(s - b)) if len(steps) else np.nan,
                    "most": bool(len(steps) and np.sum(s > b + 1e-9) > len(steps) / 2)})
    return pd.DataFrame(rows)

def claim_a_lines(ca: pd.DataFrame, plans: list[str]) -> dict[str, list[str]]:
    """The report's claim (a) sentences per reading (:data:`READINGS`), each made from
    :func:`claim_a`'s rows: a line per plan and a count; the primary reading also names the
    plans it could not test."""
    said: dict[str, list[str]] = {r: [] for r in READINGS}
    if ca.empty:
        said[READINGS[0]].append("claim (a) untested: no SNAP curve beside a baseline's")
        return said
    for reading in READINGS:
        out = said[reading]
        sel = ca[ca["reading"] == reading]
        verdicts = {}
        for (plan, limit), g in sel.groupby(["layout", "snap_test_limit"], sort=False,
                                            dropna=False):
            n = int(g["checkpoints"].iloc[0])
            b_lim = " / ".join(f"{r.baseline} {paper.limit_text(r.baseline_test_limit)}"
                               for r in g.itertuples())
            seeds = str(g["seeds_used"].iloc[0])
            seeds_txt = f"seed{'s' if ' ' in seeds else ''} {seeds}"
            head = (f"{plan}, SNAP ({seeds_txt}) tested with {paper.limit_text(limit)}-step "
                    "episodes " + ("(its own limit; baselines " + b_lim + ": NOT an equal "
                                   "comparison)" if reading == "own limit" else
                                   "(as the baselines: equal limits)"))
            if n == 0:
                out.append(f"{head}: no SNAP checkpoint within the "
                           f"{int(g['common_steps'].iloc[0]):,} steps every method reached: "
                           "claim (a) untested")
                continue
            parts = [f"above {r.baseline} ({r.baseline_seeds} seed"
                     f"{'s' if r.baseline_seeds > 1 else ''}) at {r.above} of {n} (equal at "
                     f"{r.equal}; mean difference {r.mean_difference:+.2f})"
                     for r in g.itertuples()]
            held = bool(g["most"].all())
            verdicts.setdefault(plan, []).append(held)
            thin = " (on fewer than 3 checkpoints: weak evidence)" if n < 3 else ""
            out.append(f"{head}, at SNAP's checkpoints {g['checkpoint_steps'].iloc[0]} (up to "
                       f"{int(g['common_steps'].iloc[0]):,} steps, the most every method "
                       f"reached): SNAP {', '.join(parts)}: claim (a) "
                       f"{'holds' if held else 'does not hold'} on this plan{thin}")
        if reading == READINGS[0]:
            for plan in plans:
                if plan in set(ca["layout"]) and plan not in set(sel["layout"]):
                    lim = ca.loc[ca["layout"] == plan, "baseline_test_limit"].dropna()
                    out.append(f"{plan}: no SNAP curve with the baselines' "
                               f"{paper.limit_text(lim.iloc[0]) if len(lim) else 'unknown'}-step "
                               "test limit: claim (a) at equal limits untested on this plan")
        tested = [p for p in plans if p in verdicts]
        holds = [p for p in tested if all(verdicts[p])]
        label = {READINGS[0]: "at equal test limits",
                 READINGS[1]: "with SNAP at its own (longer) test limit",
                 READINGS[2]: "at equal test limits on the own-limit run's seeds only"}[reading]
        if tested:
            out.append(f"claim (a) {label}: holds on {len(holds)} of {len(tested)} plans"
                       + (f" ({', '.join(holds)})" if holds else "")
                       + (f"; does not hold on {', '.join(p for p in tested if p not in holds)}"
                          if len(holds) < len(tested) else ""))
        elif reading == READINGS[0]:
            out.append("claim (a) at equal test limits untested: no SNAP curve with the "
                       "baselines' test limit (benchmarks/section4.py --snap-learned "
                       "--eval-max-steps <the baselines' limit>)")
    return said

def claim_b_lines(t1: pd.DataFrame) -> list[str]:
    """Claim (b): SNAP's success at 80 m at least 0.8 of its success at 20 m, per learned-map
    Table 1 reading (when, test limit); the given-map row is a labelled reference only."""
    out = []
    verdicts = []
    ours = t1[(t1["source"] == "ours") & (t1["method"] == "SNAP")]
    for (mp, when, limit), g in ours.groupby(["map", "when", "max_steps"], sort=True):
        s = g.set_index("distance_m")["mean"]
        if 20 in s and 80 in s:
            ratio = s[80] / s[20] if s[20] > 0 else np.nan
            if mp == "given-map":  # not the paper's measurement: a reference, not the claim
                out.append(f"reference only, SNAP given-map (true map, no training, "
                           f"{int(limit):,}-step limit): success 80 m / 20 m = "
                           f"{s[80]:.2f} / {s[20]:.2f}")
                continue
            held = bool(s[20] > 0 and s[80] >= 0.8 * s[20])
            verdicts.append(held)
            steps = int(g["train_steps"].median())
            out.append(f"SNAP learned-map ({when}, {steps:,} steps, {int(limit):,}-step test "
                       f"limit): success 80 m / 20 m = {s[80]:.2f} / {s[20]:.2f} (ratio "
                       f"{ratio:.2f}): claim (b) {'holds' if held else 'does not hold'}")
    if not verdicts:
        out.append("claim (b) untested: no learned-map SNAP row at 20 and 80 m")
    else:
        out.append(f"claim (b): holds in {sum(verdicts)} of {len(verdicts)} learned-map "
                   "readings")
    return out

def runs_table(metas: dict) -> pd.DataFrame:
    """One row per recorded run (meta file): steps, wall and evaluation seconds, test limit,
    commit: "state the steps and wall time" (issue 14, item 5)."""
    rows = []
    for key, v in sorted(metas.items()):
        runs = v.get("runs") if isinstance(v.get("runs"), dict) else None
        method = v.get("method", "snap" if "snap" in key else "")
        common = {"file": f"meta_{key}.json" if "/" not in key else
                  "{}/meta_{}.json".format(*key.split("/", 1)),
                  "method": paper.METHOD_NAMES.get(method, method),
                  "plan": v.get("plan", "antmaze"),
                  "seed": v.get("seed"), "map": v.get("map", "learned-map" if method != "snap"
                                                      else "given-map"),
                  "test_limit": _test_limit(v, method) if method else np.nan,
                  "commit": v.get("commit", "")}
        if runs:
            for run, r in runs.items():  # a run without test episodes has no test limit
                rows.append({**common, "run": run, "steps": r.get("steps"),
                             "wall_s": r.get("wall_s"), "eval_s": r.get("eval_s"),
                             "test_limit": common["test_limit"] if r.get("eval_s")
                             else np.nan})
        else:
            if common["map"] == "given-map":
                common["test_limit"] = v.get("max_steps", np.nan)
            rows.append({**common, "run": "", "steps": v.get("steps", 0),
                         "wall_s": v.get("wall_s"), "eval_s": v.get("eval_s")})
    return pd.DataFrame(rows)
