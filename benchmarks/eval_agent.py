"""Evaluate the shipped SNAP controller and agent; print every number of the agent issue.

Usage::

    python benchmarks/eval_agent.py [--n 100] [--seed 0] [--local 400] [--quick] [--controller F]

Prints, for deepmind and fep (per task, within each task's time limit):
goal-reached rate (T1-T4, target >= 99 %), share of T5 trials through the opened shortcut door
(target >= 95 %), mean path length / A* length on T1-T2 (target <= 1.3); the same for two
baselines (heading straight at the goal; a random heading), and for the agent with vector
navigation off; controller success on local targets by distance band and line of sight, beside
the two baselines (target >= 95 % within tau); and Table 1 on antmaze (success at 20/40/60/80 m).
Metrics are the analysis module's (:func:`snap_behav.analysis.metrics.trial_metrics`).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import pandas as pd

from snap_behav.agent.evaluate import baseline_trajectories, local_target_success, success_table
from snap_behav.agent.policy import Controller, default_controller
from snap_behav.agent.simulate import SimConfig, simulate_agents
from snap_behav.agent.targets import TargetConfig
from snap_behav.agent.world import NavWorld
from snap_behav.analysis.metrics import trial_metrics
from snap_behav.catalog import load_venue

pd.set_option("display.width", 160)
pd.set_option("display.max_columns", 20)


def task_summary(samples: pd.DataFrame, venue) -> pd.DataFrame:
    m = trial_metrics(samples, {venue.name: venue})
    rows = []
    for (src, task), g in m.groupby(["source", "task"], sort=True):
        rows.append({"source": src, "task": task, "n": len(g),
                     "reached": g["reached_goal"].mean(),
                     "path_m": g["path_length_m"].mean(),
                     "astar_m": g["shortest_length_m"].mean(),
                     "len/A*": (g.loc[g["reached_goal"], "excess_ratio"].mean()
                                if g["reached_goal"].any() else np.nan),
                     "shortcut": (g["shortcut_taken"].astype(float).mean()
                                  if task == "T5" else np.nan)})
    return pd.DataFrame(rows)


def neuron_figures(folder: str) -> None:
    """Figure 3 (grid modules), BVC firing maps on deepmind, and the linear-readout error of the
    grid code vs. distance (per module and nested), printed and drawn."""
    from pathlib import Path

    from snap_behav.cognition.gridcells import GridCells, direction_readout_error
    from snap_behav.plots.base import save_figure
    from snap_behav.plots.neurons import plot_bvc_maps, plot_direction_readout, plot_grid_modules

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    gc = GridCells()
    save_figure(plot_grid_modules(gc), out / "fig3_grid_modules.png")
    v = load_venue("deepmind")
    save_figure(plot_bvc_maps(v.layout, v.grid()), out / "bvc_maps_deepmind.png")
    d = np.array([1, 2, 4, 6, 8, 12, 16, 24], dtype=float)
    errs = {"nested (4 modules)": direction_readout_error(gc, (0, 0, 30, 30), d)}
    for m, s in enumerate(gc.config.scales):
        errs[f"{s:g} m module"] = direction_readout_error(gc, (0, 0, 30, 30), d, modules=(m,))
    print("linear readout of the direction from GC(agent) - GC(target): mean angular error (deg)")
    print("distance (m): " + "  ".join(f"{x:5.0f}" for x in d))
    for k, e in errs.items():
        print(f"{k:20s} " + "  ".join(f"{x:5.1f}" for x in np.degrees(e)))
    save_figure(plot_direction_readout(d, errs).figure, out / "gridcode_readout.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--local", type=int, default=400, help="local-target episodes per layout")
    ap.add_argument("--layouts", default="deepmind,fep")
    ap.add_argument("--quick", action="store_true", help="n=20, 100 local episodes")
    ap.add_argument("--controller", default=None, help="controller file (default: the shipped)")
    ap.add_argument("--figures", default=None,
                    help="folder: write Figure 3, BVC maps, the grid-code readout curve and stop")
    args = ap.parse_args()
    if args.figures:
        neuron_figures(args.figures)
        return
    if args.quick:
        args.n, args.local = 20, 100
    ctrl = Controller.load(args.controller) if args.controller else default_controller()
    print(f"controller: {ctrl.meta.get('command', '?')} ({ctrl.meta.get('timesteps')} steps)")
    for name in args.layouts.split(","):
        venue = load_venue(name)
        t0 = time.perf_counter()
        s, trials = simulate_agents(venue, n=args.n, seed=args.seed, controller=ctrl)
        el = time.perf_counter() - t0
        cfg = SimConfig()
        cfg = replace(cfg, planner=replace(cfg.planner, vector_navigation=False))
        s_nv, _ = simulate_agents(venue, n=args.n, seed=args.seed, config=cfg, controller=ctrl)
        s_nv = s_nv.assign(source="agent-no-vector")
        base = [baseline_trajectories(venue, venue.tasks, args.n, args.seed, p)
                for p in ("straight", "random")]
        table = task_summary(pd.concat([s, s_nv, *base], ignore_index=True), venue)
        print(f"\n=== {name}: {args.n} agents x {len(venue.tasks)} tasks "
              f"(agent simulation {el:.1f} s) ===")
        print(table.round(3).to_string(index=False))
        extra = trials.groupby("task")[["edges_removed", "replans", "mode_switches",
                                         "vector_share", "policy_step_share"]].mean()
        print(extra.round(2).to_string())
        world = NavWorld(venue.layout)
        tcfg = TargetConfig(tau=SimConfig().cogmap.tau)
        print(f"\n--- {name}: local targets within tau = {tcfg.tau:g} m "
              f"({args.local} episodes, half in line of sight, 200 steps) ---")
        for pol in ("controller", "straight", "random"):
            df = local_target_success(world, ctrl, args.local, seed=args.seed, policy=pol,
                                      targets=tcfg)
            tab = success_table(df, bands=(0, 4, 8, 12, 16, 30))
            los = df.groupby("los")["reached"].mean()
            print(f"{pol:10s} overall {df['reached'].mean():.3f}  line of sight "
                  f"{los.get(True, np.nan):.3f}  hidden {los.get(False, np.nan):.3f}")
            print("   " + "  ".join(f"{r.distance}/{'los' if r.los else 'hid'}: "
                                    f"{r['mean']:.2f} (n={r['size']})"
                                    for _, r in tab.iterrows()))
    venue = load_venue("antmaze")
    s, _ = simulate_agents(venue, n=args.n, seed=args.seed, controller=ctrl)
    m = trial_metrics(s, {venue.name: venue})
    print("\n=== Table 1, antmaze: success rate (paper SNAP 1.0 / 1.0 / 0.835 / 0.307) ===")
    print(m.groupby("task")["reached_goal"].agg(["mean", "std", "size"]).round(3).to_string())


if __name__ == "__main__":
    main()
