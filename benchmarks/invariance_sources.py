"""Where the moved-and-turned DeepMind plan can differ from the original (issue 13, session 11).

Three checks beside ``bench_invariance.py`` (which compares outcomes):

1. ``--rasters``: the turned plan's 1 m grid and collision raster are the original's turned
   cell for cell, the SR entropies and rows agree after the cell permutation, and the
   observation at each task's start agrees with the original's turned
   (:func:`snap_behav.agent.world.symmetry`); a start on a 1 m cell centre lies on a corner
   of the 0.25 m BVC raster, where the look-up's floor picks another of the four lattice
   points once the plan is turned.
2. ``--maps M``: over ``M`` K-means seeds, how often each cell is a subgoal on the original and
   on the turned plan (mapped back): a chi-square test of one distribution, the cells that
   differ most, and how many clusters' picks were ties (:data:`ENTROPY_TIE`).
3. ``--carried N``: ``N`` agents on one task of the turned plan given the ORIGINAL plan's maps
   carried over cell for cell, against the original and the turned plan's own maps: the
   shares, the share of agents with the same outcome and step count, and the largest distance
   between an original trajectory (turned) and the turned plan's. ``--rate-noise 0`` and
   ``--nudge`` (every start moved by (1.3, 0.7) mm, the same point in both frames: off the
   raster's edges) leave only what the agent itself does.

Same arguments, same output. Usage::

    python benchmarks/invariance_sources.py --rasters --maps 200
    python benchmarks/invariance_sources.py --carried 1000 --task T5 --n-maps 5 \
        --without retry_margin [--rate-noise 0] [--nudge]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import pandas as pd
from scipy.stats import chi2_contingency

from snap_behav.agent import simulate as sim
from snap_behav.agent.planner import PlannerConfig
from snap_behav.agent.policy import default_controller
from snap_behav.agent.world import symmetry
from snap_behav.analysis.metrics import trial_metrics
from snap_behav.catalog import Venue, load_venue
from snap_behav.cognition.cogmap import CognitiveMap, _features
from snap_behav.cognition.subgoals import ENTROPY_TIE, Subgoals
from snap_behav.cognition.topograph import TopologicalGraph
from snap_behav.layouts.transform import moved

OFFSET = np.array([1000.0, -500.0])
TURN = np.array([[0.0, -1.0], [1.0, 0.0]])  # 90 degrees counter-clockwise
NUDGE = np.array([0.0013, 0.0007])


def plans(nudge: bool = False) -> tuple[Venue, Venue]:
    """The original DeepMind venue and the moved-and-turned one (starts nudged if asked)."""
    base = load_venue("deepmind")
    lay, tasks = moved(base.layout, base.tasks, offset=tuple(OFFSET), rotation_deg=90.0)
    if nudge:
        base = Venue(base.layout, tuple(replace(t, start=tuple((np.array(t.start) + NUDGE)
                                                               .tolist())) for t in base.tasks))
        tasks = tuple(replace(t, start=tuple((np.array(t.start) + TURN @ NUDGE).tolist()))
                      for t in tasks)
    return base, Venue(replace(lay, name="deepmind-moved"), tasks)


def permutation(base: Venue, turned: Venue) -> np.ndarray:
    """Original state id -> turned plan's state id of the same (moved) cell."""
    g0, g1 = base.grid(), turned.grid()
    perm = g1.state_of_xy(g0.xy_of_state(np.arange(g0.n_free)) @ TURN.T + OFFSET)
    if (perm < 0).any() or len(np.unique(perm)) != g0.n_free or g1.n_free != g0.n_free:
        raise AssertionError("the turned plan's free cells are not the original's, one to one")
    return perm


def check_rasters(base: Venue, turned: Venue, config: sim.SimConfig) -> None:
    """Check 1 (module docstring)."""
    g0, g1 = base.grid(), turned.grid()
    perm = permutation(base, turned)
    print(f"1 m grid: {g0.shape} -> {g1.shape}, turned cell for cell: "
          f"{bool((np.rot90(g0.free, 3) == g1.free).all())}; free cells one to one: "
          f"{g0.n_free} -> {g1.n_free}")
    c = config.cogmap.for_grid(g0.n_free)
    f0, f1 = _features(g0, c, False), _features(g1, c, False)
    de = np.abs(f0.entropy - f1.entropy[perm]).max()
    rows = (f"; SR rows {np.abs(f0.features - f1.features[np.ix_(perm, perm)]).max():.1e}"
            if f0.route == "rows" else "")
    print(f"SR entropy after the permutation: max |diff| {de:.1e}{rows}")
    env = default_controller().env_config(config.env)
    env = replace(env, rate_noise=0.0)
    for t0, t1 in zip(base.tasks, turned.tasks, strict=True):
        w0 = sim._world(t0.test_layout(base.layout), env)
        w1 = sim._world(t1.test_layout(turned.layout), env)
        same = bool((np.rot90(w0.collision.free, 3) == w1.collision.free).all())
        o0 = w0.observe(np.array([t0.start]), np.array([t0.goal]))
        o1 = w1.observe(np.array([t1.start]), np.array([t1.goal]))
        p = np.array([t0.start]) + np.array([[0.013, 0.007]])
        q = p @ TURN.T + OFFSET
        b0 = w0.observe(p, np.array([t0.goal]))
        b1 = w1.observe(q, np.array([t1.goal]))
        print(f"{t0.id}: collision raster turned cell for cell {same}; observation at the start "
              f"(noise off) vs the original's turned: max |diff| "
              f"{np.abs(symmetry(o0, None, 1, False)[0] - o1).max():.3g}; 13 mm / 7 mm off "
              f"the start: {np.abs(symmetry(b0, None, 1, False)[0] - b1).max():.1e}")


def map_frequencies(base: Venue, turned: Venue, n_maps: int, config: sim.SimConfig) -> None:
    """Check 2 (module docstring)."""
    perm = permutation(base, turned)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    cfg = replace(config, n_maps=n_maps)
    m0, m1 = sim.agent_maps(base, cfg, 0), sim.agent_maps(turned, cfg, 0)
    g0 = base.grid()
    c0, c1 = np.zeros(g0.n_free, int), np.zeros(g0.n_free, int)
    for m in m0:
        c0[m.subgoals.states] += 1
    for m in m1:
        c1[inv[m.subgoals.states]] += 1
    keep = (c0 + c1) > 0
    chi, p, dof, _ = chi2_contingency(np.stack([c0[keep], c1[keep]]))
    print(f"subgoal cells over {n_maps} seeds, original vs turned (mapped back): chi2 {chi:.1f}, "
          f"dof {dof}, p {p:.3g}; cells ever picked {int(keep.sum())}")
    top = np.argsort(-np.abs(c0 - c1), kind="stable")[:6]
    xy = g0.xy_of_state(top)
    print("largest differences (x, y: original, turned): " + ", ".join(
        f"({x:g}, {y:g}: {c0[s]}, {c1[s]})" for (x, y), s in zip(xy, top, strict=True)))
    ties = []
    for m in m0:
        lab, e = m.subgoals.labels, m.subgoals.entropy
        ties.append(sum(int((e[mem] >= e[mem].max() - ENTROPY_TIE).sum() > 1) for mem in
                        (np.flatnonzero(lab == c) for c in np.unique(lab[lab >= 0]))))
    print(f"clusters whose pick is a tie, per original map: mean {np.mean(ties):.1f} of "
          f"{len(m0[0].subgoals)} (min {min(ties)}, max {max(ties)})")


def carried_maps(base: Venue, turned: Venue, maps: list[CognitiveMap]) -> list[CognitiveMap]:
    """The original plan's maps moved onto the turned plan cell for cell (same subgoals)."""
    perm = permutation(base, turned)
    g1 = turned.grid()
    out = []
    for m in maps:
        s = m.subgoals
        st = perm[s.states]
        lab = np.empty_like(s.labels)
        lab[perm] = s.labels
        ent = np.empty_like(s.entropy)
        ent[perm] = s.entropy
        sub = Subgoals(states=st, xy=g1.xy_of_state(st), cells=g1.free_cells[st], labels=lab,
                       entropy=ent, method=s.method)
        arr = out[0].arr if out else type(m.arr)(g1, lam=m.config.lam)
        out.append(CognitiveMap(grid=g1, config=m.config, subgoals=sub, arr=arr,
                                graph=TopologicalGraph(g1, st, arr, tau=m.config.tau)))
    return out


def _run(venue: Venue, task: str, n: int, config: sim.SimConfig,
         maps: list[CognitiveMap] | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    real = sim.agent_maps
    if maps is not None:
        sim.agent_maps = lambda v, c, s: maps
    try:
        samples, trials = sim.simulate_agents(venue, tasks=venue.select(task), n=n, seed=0,
                                              config=config)
    finally:
        sim.agent_maps = real
    m = trial_metrics(samples, {venue.name: venue}).merge(
        trials[["subject", "steps"]], on="subject", validate="1:1")
    return m, samples


def check_carried(base: Venue, turned: Venue, task: str, n: int, config: sim.SimConfig) -> None:
    """Check 3 (module docstring)."""
    measure = {"shortest": "reached_goal", "detour": "detour_success",
               "shortcut": "shortcut_taken"}[base.task(task).kind]
    a, sa = _run(base, task, n, config, None)
    b, sb = _run(turned, task, n, config, carried_maps(base, turned,
                                                        sim.agent_maps(base, config, 0)))
    c, _ = _run(turned, task, n, config, None)
    print(f"{task} {measure}, {n} agents on {config.n_maps} maps: original "
          f"{100 * a[measure].mean():.1f} %, turned with the original's maps "
          f"{100 * b[measure].mean():.1f} %, turned with its own maps "
          f"{100 * c[measure].mean():.1f} %")
    for name, d in (("the original's maps", b), ("its own maps", c)):
        same = 100 * (a[measure].values == d[measure].values).mean()
        steps = 100 * (a["steps"].values == d["steps"].values).mean()
        print(f"  turned with {name}: same outcome {same:.1f} % of agents, same step count "
              f"{steps:.1f} %")
    xy = sa[["x", "y"]].to_numpy() @ TURN.T + OFFSET
    ta = sa.assign(x=xy[:, 0], y=xy[:, 1])
    j = ta.merge(sb, on=["subject", "t"], suffixes=("_a", "_b"))
    dev = np.hypot(j["x_a"] - j["x_b"], j["y_a"] - j["y_b"])
    first = j.assign(dev=dev)[dev > 1e-6].groupby("subject")["t"].min()
    step1 = dev[j["t"] == j["t"][j["t"] > 0].min()].max()
    print(f"  trajectories (original turned vs turned, the original's maps): largest distance "
          f"{dev.max():.2g} m; after the first step {step1:.2g} m; agents apart by more than "
          f"1 um: {len(first)} of {n}")


def main(argv: list[str] | None = None) -> None:
    """Run the checks asked for (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rasters", action="store_true")
    ap.add_argument("--maps", type=int, default=0, help="seeds for the subgoal frequencies")
    ap.add_argument("--carried", type=int, default=0, help="agents for the carried-maps run")
    ap.add_argument("--task", default="T5")
    ap.add_argument("--n-maps", type=int, default=5)
    ap.add_argument("--without", help="planner extensions to switch off (comma-separated)")
    ap.add_argument("--rate-noise", type=float, help="grid-cell rate noise SD (default: as is)")
    ap.add_argument("--nudge", action="store_true", help="starts off the raster's edges")
    a = ap.parse_args(argv)
    planner = PlannerConfig()
    if a.without:
        planner = planner.without(*[w.strip() for w in a.without.split(",")])
    config = sim.SimConfig(n_maps=a.n_maps, planner=planner)
    if a.rate_noise is not None:
        config = replace(config, env=replace(config.env, rate_noise=a.rate_noise))
    base, turned = plans(a.nudge)
    print(f"deepmind original vs moved (+1000, -500) m and turned 90 deg; n_maps {a.n_maps}, "
          f"rate noise {config.env.rate_noise}, starts nudged {a.nudge}"
          + (f", without {a.without}" if a.without else ""))
    t0 = time.process_time()
    if a.rasters:
        check_rasters(base, turned, config)
    if a.maps:
        map_frequencies(base, turned, a.maps, config)
    if a.carried:
        check_carried(base, turned, a.task, a.carried, config)
    import sys

    print(f"CPU {time.process_time() - t0:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
