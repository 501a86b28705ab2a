"""Paper section 4 baselines: Figure 7 curves and Table 1 (issue 14, item 4; HER and MAP-UGR).

Figure 7: success rate of ten test episodes (bottom-left start, fixed random goals, 400-step
limit) every 2,000 training steps, per method and plan. Table 1: on Ant Maze, success from the
bottom-left start to goals drawn at random at 20 / 40 / 60 / 80 m geodesic distance, for the
trained HER / MAP-UGR learners and the SNAP agent with the given map (shipped portable
controller, the true map's SR / ARR / subgoals, 6,000-step limit: the paper's 3,000 one-cell
steps at 0.5 m), beside the paper's values. Every row says ``learned-map`` or ``given-map``.

One ``(method, plan)`` training per process keeps each run short; ``--assemble`` joins the parts.
Run niced and single-threaded (the CPU is shared)::

    OMP_NUM_THREADS=1 nice -n 15 python benchmarks/section4.py --method her --plan fourroom \\
        --steps 6000 --out benchmarks/results/section4
    ...  (her / mapugr x fourroom / antmaze / deepmind; --table1 with --plan antmaze)
    OMP_NUM_THREADS=1 nice -n 15 python benchmarks/section4.py --snap-table1 --out ...
    python benchmarks/section4.py --assemble --out benchmarks/results/section4

Long runs span several sittings: ``--checkpoint-every N`` saves every N environment steps
(HER / MAP-UGR) or episodes (``--snap-learned``) into ``--checkpoint-dir``/<run>/ (default
``runs/section4-checkpoints``, outside the shipped results; safetensors, npz and JSON, no
pickle), ``--stop-at S`` ends a sitting after S steps / episodes, and the same command with
``--resume`` continues; the finished run writes the same curves and tables as one sitting.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd

PAPER_TABLE1 = {  # paper Table 1: mean (std) success at 20 / 40 / 60 / 80 one-cell steps
    "SNAP (paper, learned-map)": [(1.0, 0.0), (1.0, 0.0), (0.835, 0.163), (0.307, 0.305)],
    "MAP-UGR (paper, learned-map)": [(0.985, 0.034), (0.907, 0.138), (0.0, 0.0), (0.0, 0.0)],
}
DISTANCES = (20, 40, 60, 80)


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def distance_goals(env, n: int, seed: int, tol: float = 1.0) -> dict[int, np.ndarray]:
    """``n`` random usable cell centres at geodesic distance ``D +- tol`` m from the start."""
    from snap_behav.spatial.paths import distance_field

    grid = env.world.grid
    field = distance_field(grid, env.start[None])
    centres = grid.xy_of_state(env.usable)
    rc = grid.world_to_cell(centres)
    d = field[rc[:, 0], rc[:, 1]]
    rng = np.random.default_rng(seed)
    out = {}
    for D in DISTANCES:
        pool = np.flatnonzero(np.abs(d - D) <= tol)
        if len(pool) == 0:
            continue
        out[D] = centres[rng.choice(pool, size=n, replace=len(pool) < n)]
    return out


def n_landmarks(env) -> int:
    return int(np.clip(env.world.layout.free_area.area / 12.0, 32, 128))


def _checkpoint(ck_dir: Path | None, stem: str, every: int | None, resume: bool):
    """The run's checkpoint settings (None: no checkpoints)."""
    if every is None and not resume:
        return None
    from snap_behav.agent.incremental_checkpoint import CheckpointConfig
    from snap_behav.io.safe import safe_child

    return CheckpointConfig(safe_child(ck_dir, stem), every or 1, resume=resume)


def train_one(method: str, plan: str, steps: int, seed: int, out: Path, table1: bool,
              n_goals: int, checkpoint=None, stop_at: int | None = None) -> None:
    import torch

    from snap_behav.agent.goalenv import GoalNavEnv
    from snap_behav.agent.her import HERConfig, greedy_action, run_episodes, train_her
    from snap_behav.agent.mapugr import MapUGRConfig, train_mapugr

    torch.set_num_threads(1)
    cfg = HERConfig()
    env = GoalNavEnv(plan, n_headings=cfg.headings, max_steps=cfg.max_steps)
    t0 = time.perf_counter()
    stem = f"{method}_{plan}_s{seed}"
    if method == "her":
        curve, model = train_her(plan, steps, seed=seed, config=cfg, env=env,
                                 checkpoint=checkpoint, stop_at=stop_at)
        act = lambda o, g: greedy_action(model, o)  # noqa: E731
        extra = {}
    else:
        mc = MapUGRConfig(n_landmarks=n_landmarks(env))
        curve, model = train_mapugr(plan, steps, seed=seed, config=cfg, map_config=mc, env=env,
                                    checkpoint=checkpoint, stop_at=stop_at)
        planner = model.planner
        planner.rebuild(model, np.random.default_rng(seed + 30_000))
        act = lambda o, g: greedy_action(model, planner.redirect(o))  # noqa: E731
        extra = {"map_config": curve.attrs["map_config"]}
    if model.num_timesteps < steps:  # a sitting that stopped early: only its checkpoint
        print(f"{stem}: sitting ended at {model.num_timesteps} of {steps} steps "
              f"({time.perf_counter() - t0:.0f} s); rerun with --resume to continue")
        return
    wall = time.perf_counter() - t0
    if checkpoint is not None and checkpoint.resume:  # every sitting's time
        wall = float(curve.attrs.get("elapsed_s", wall))
    out.mkdir(parents=True, exist_ok=True)
    curve.to_csv(out / f"curve_{stem}.csv", index=False)
    meta = {"method": method, "plan": plan, "seed": seed, "steps": steps, "wall_s": round(wall, 1),
            "eval_s": round(curve.attrs["eval_s"], 1), "config": curve.attrs["config"],
            "test_goal_seed": seed + 10_000, "commit": _commit(), **extra}
    if checkpoint is not None:
        meta["checkpoint_every"] = checkpoint.every
        meta["resumed"] = bool(checkpoint.resume)
    if table1:
        rows = []
        for D, goals in distance_goals(env, n_goals, seed=1234).items():
            ok, _ = run_episodes(env, goals, act)
            rows.append({"method": method, "map": "learned-map", "distance_m": D,
                         "mean": float(ok.mean()), "std": float(ok.std()), "n": len(ok),
                         "train_steps": steps, "max_steps": env.max_steps, "seed": seed})
        pd.DataFrame(rows).to_csv(out / f"table1_{stem}.csv", index=False)
        meta["table1_goal_seed"] = 1234
    (out / f"meta_{stem}.json").write_text(json.dumps(meta, indent=2, default=str))
    print(curve.to_string(index=False))
    print(f"{stem}: {steps} steps in {wall:.0f} s")


def snap_table1(out: Path, n_goals: int, seed: int) -> None:
    """SNAP with the given map (true-map SR/ARR, shipped portable controller) on Table 1's goals."""
    from snap_behav.agent.goalenv import GoalNavEnv
    from snap_behav.agent.navigator import run_agents
    from snap_behav.agent.planner import AdaptivePlanner
    from snap_behav.agent.policy import default_controller
    from snap_behav.agent.simulate import subgoal_count
    from snap_behav.agent.world import EnvConfig, NavWorld
    from snap_behav.cognition.cogmap import CognitiveMapConfig, build_cognitive_map

    genv = GoalNavEnv("antmaze")
    ctrl = default_controller()
    world = NavWorld(genv.world.layout, ctrl.env_config(EnvConfig()))
    k = subgoal_count(world.grid.n_free)
    cmap = build_cognitive_map(world.grid, CognitiveMapConfig(k=k))
    max_steps = 6000
    rows = []
    t0 = time.perf_counter()
    for D, goals in distance_goals(genv, n_goals, seed=1234).items():
        ok = []
        for i, g in enumerate(goals):
            planner = AdaptivePlanner(cmap, g, step_length=world.config.step_length)
            r = run_agents(world, [planner], genv.start[None], g, world.config.target_radius,
                           max_steps, ctrl, [np.random.default_rng([seed, D, i])])
            ok.append(bool(np.asarray(r.reached).reshape(-1)[0]))
        ok = np.array(ok)
        rows.append({"method": "snap", "map": "given-map", "distance_m": D,
                     "mean": float(ok.mean()), "std": float(ok.std()), "n": len(ok),
                     "train_steps": 0, "max_steps": max_steps, "seed": seed})
    out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(out / "table1_snap_given.csv", index=False)
    (out / "meta_snap_given.json").write_text(json.dumps(
        {"k": k, "max_steps": max_steps, "controller_observation": ctrl.observation,
         "seed": seed, "table1_goal_seed": 1234,
         "wall_s": round(time.perf_counter() - t0, 1), "commit": _commit()}, indent=2))
    print(pd.DataFrame(rows).to_string(index=False))


#: Subgoals per plan (paper 4.2: Four Room 10, Ant Maze 10, DeepMind 16).
PAPER_K = {"fourroom": 10, "antmaze": 10, "deepmind": 16}
#: The three Algorithm 1 runs (Figures 5, 8, 9); the first also gives Figure 7 and Table 1.
SNAP_RUNS = ("sr-entropy", "sr-options", "sr-entropy, no planner")
RUN_ALIASES = {"sr-entropy": SNAP_RUNS[0], "sr-options": SNAP_RUNS[1],
               "no-planner": SNAP_RUNS[2]}


def snap_learned(plan: str, out: Path, seed: int, episodes: int, max_steps: int,
                 ppo_steps: int, eval_every: int, eval_max_steps: int, table1: bool,
                 n_goals: int, table1_at: int, runs: tuple[str, ...],
                 agent_out: Path | None, ck_dir: Path | None = None,
                 checkpoint_every: int | None = None, resume: bool = False,
                 stop_at: int | None = None) -> None:
    """SNAP learning its plan from scratch (Algorithm 1, paper observation, a fresh PPO
    policy, no true map): the Figure 7 curve (ten test goals every ``eval_every`` episodes,
    steps = exploration + PPO environment steps), the per-episode logs of Figures 5, 8, 9 and,
    with ``table1``, Table 1's Ant Maze goals at the last checkpoint at or below ``table1_at``
    steps (the baselines' budget) and after the last episode. Every row ``learned-map``.

    With ``checkpoint_every`` / ``resume`` each run saves into ``ck_dir/<stem>_<run>/`` (the
    curve and the Table 1 rows so far travel with it); ``stop_at`` ends the sitting after that
    many episodes (nothing but the checkpoint is written then)."""
    import torch

    from snap_behav.agent.goalenv import GoalNavEnv
    from snap_behav.agent.her import test_goals
    from snap_behav.agent.perplan import PlanAgent, plan_agent_config, train_plan_agent
    from snap_behav.agent.world import EnvConfig, NavWorld
    from snap_behav.study.incremental import RUNS

    torch.set_num_threads(1)
    genv = GoalNavEnv(plan)
    goals = test_goals(genv, 10, seed + 10_000)  # the baselines' test goals
    world = NavWorld(genv.world.layout, EnvConfig(observation="paper"))  # built once
    t1_goals = distance_goals(genv, n_goals, seed=1234) if table1 else {}
    out.mkdir(parents=True, exist_ok=True)
    stem = f"snap_{plan}_s{seed}"
    logs, curve, t1_rows, metas = [], [], [], {}
    stopped = False
    for run in runs:
        sitting = episodes if stop_at is None else min(stop_at, episodes)
        cfg = plan_agent_config(episodes=sitting, max_steps=max_steps, ppo_steps=ppo_steps,
                                k=PAPER_K.get(plan, 16), seed=seed, **RUNS[run])
        main = run == SNAP_RUNS[0]
        t0 = time.perf_counter()
        state: dict = {"eval_s": 0.0, "at_budget": [], "t0": t0}
        tag = run.replace(", ", "_").replace(" ", "_")
        checkpoint = _checkpoint(ck_dir, f"{stem}_{tag}", checkpoint_every, resume)

        def table1_rows(agent: PlanAgent, steps: int, when: str) -> list[dict]:
            cmap = agent.cognitive_map(world.grid)
            rows = []
            for D, g in t1_goals.items():
                ok, _ = agent.run(genv.world.layout, g, start=genv.start,
                                  max_steps=eval_max_steps, seed=seed, world=world, cmap=cmap)
                rows.append({"method": "snap", "map": "learned-map", "distance_m": D,
                                "mean": float(ok.mean()), "std": float(ok.std()),
                                "n": len(ok), "train_steps": steps,
                                "max_steps": eval_max_steps, "seed": seed, "when": when})
            return rows

        def on_knowledge(ep, controller, k, cfg=cfg, main=main, t0=t0, state=state, run=run):
            if not main or (ep + 1) % eval_every:
                return
            t = time.perf_counter()
            agent = PlanAgent(controller, k, cfg, controller.env_config(None))
            steps = int(k.explore_steps + controller.meta.get("timesteps", 0))
            ok, _ = agent.run(genv.world.layout, goals, start=genv.start,
                              max_steps=eval_max_steps, seed=seed, world=world)
            curve.append({"method": "snap", "layout": plan, "seed": seed, "steps": steps,
                          "success": float(ok.mean()),
                          "wall_s": round(time.perf_counter() - state["t0"], 2),
                          "episode": ep + 1})
            if table1 and steps <= table1_at:  # the last checkpoint within the baselines' budget
                state["at_budget"] = table1_rows(agent, steps,
                                                 f"last checkpoint <= {table1_at} steps")
            state["eval_s"] += time.perf_counter() - t
            print(f"{run} ep {ep + 1}: {steps} steps, success {ok.mean():.1f}", flush=True)

        def extra(state=state, main=main) -> dict:  # the caller's state in the checkpoint
            return {"curve": list(curve) if main else [], "eval_s": state["eval_s"],
                    "at_budget": state["at_budget"],
                    "elapsed_s": time.perf_counter() - state["t0"]}

        def on_resume(e: dict, state=state, main=main) -> None:
            if main:
                curve[:] = list(e.get("curve", []))
            state["eval_s"] = float(e.get("eval_s", 0.0))
            state["at_budget"] = list(e.get("at_budget", []))
            state["t0"] = time.perf_counter() - float(e.get("elapsed_s", 0.0))

        agent, log = train_plan_agent(plan, cfg, on_knowledge=on_knowledge,
                                      checkpoint=checkpoint, checkpoint_extra=extra,
                                      on_resume=on_resume)
        wall = time.perf_counter() - state["t0"]
        if sitting < episodes:
            print(f"{stem} {run}: sitting ended after {sitting} of {episodes} episodes; rerun "
                  "with --resume and --stop-at larger (or none) to continue", flush=True)
            stopped = True
            continue
        steps = int(agent.knowledge.explore_steps + agent.controller.meta.get("timesteps", 0))
        if main and table1:
            t = time.perf_counter()
            t1_rows.extend(state["at_budget"])
            t1_rows.extend(table1_rows(agent, steps, "final"))
            state["eval_s"] += time.perf_counter() - t
        logs.append(log.assign(run=run, layout=plan, seed=seed))
        metas[run] = {"wall_s": round(wall, 1), "eval_s": round(state["eval_s"], 1),
                      "steps": steps, "explore_steps": int(agent.knowledge.explore_steps),
                      "ppo_steps": int(agent.controller.meta.get("timesteps", 0)),
                      "incremental_config": json.loads(json.dumps(
                          agent.controller.meta["incremental_config"], default=str))}
        if agent_out is not None:
            from snap_behav.io.safe import safe_child

            agent.save(safe_child(agent_out / stem, run))
        print(f"{stem} {run}: {steps} steps in {wall:.0f} s", flush=True)
    if stopped:
        return
    # one log per run (runs can be made in separate sittings)
    for log in logs:
        tag = str(log["run"].iloc[0]).replace(", ", "_").replace(" ", "_")
        log.to_csv(out / f"alg1log_{stem}_{tag}.csv", index=False)
    # fixed column order (rows restored from a checkpoint's JSON come with sorted keys)
    if curve:
        pd.DataFrame(curve)[["method", "layout", "seed", "steps", "success", "wall_s",
                             "episode"]].to_csv(out / f"curve_{stem}.csv", index=False)
    if t1_rows:
        pd.DataFrame(t1_rows)[["method", "map", "distance_m", "mean", "std", "n", "train_steps",
                               "max_steps", "seed", "when"]].to_csv(out / f"table1_{stem}.csv",
                                                                     index=False)
    meta = {"method": "snap", "map": "learned-map", "plan": plan, "seed": seed,
            "controller_init": "scratch", "observation": "paper",
            "episodes": episodes, "max_steps_per_episode": max_steps,
            "ppo_steps_per_episode": ppo_steps, "eval_every_episodes": eval_every,
            "eval_max_steps": eval_max_steps, "test_goal_seed": seed + 10_000,
            "steps_counted": "exploration episodes + PPO environment steps (evaluation not "
                             "counted, as for HER / MAP-UGR)",
            "runs": metas, "commit": _commit()}
    if table1:
        meta["table1_goal_seed"] = 1234
        meta["table1_at"] = table1_at
    name = f"meta_{stem}.json" if SNAP_RUNS[0] in runs else f"meta_{stem}_extra_runs.json"
    (out / name).write_text(json.dumps(meta, indent=2, default=str))


def assemble(out: Path) -> None:
    """``figure7.csv`` (every curve of ``out`` and its subfolders, e.g. ``limit400/``, with its
    test limit from the run's meta file) and ``table1.csv`` (with the paper's values)."""
    from snap_behav.analysis.section4 import figure7_curves

    if any(out.glob("curve_*.csv")) or any(out.glob("*/curve_*.csv")):
        fig7 = figure7_curves(out)
        fig7.insert(2, "map", "learned-map")
        fig7["test_limit"] = fig7["test_limit"].astype("Int64")  # NaN: no meta file
        fig7.to_csv(out / "figure7.csv", index=False)
    parts = [pd.read_csv(p).assign(folder="." if p.parent == out else p.parent.name)
             for p in sorted(out.glob("table1_*.csv")) + sorted(out.glob("*/table1_*.csv"))
             if p.name != "table1.csv"]
    paper = [{"method": name, "map": "learned-map (paper)", "distance_m": D, "mean": m,
              "std": s, "n": np.nan, "train_steps": 1_000_000, "max_steps": np.nan,
              "seed": np.nan}
             for name, vals in PAPER_TABLE1.items() for D, (m, s) in zip(DISTANCES, vals,
                                                                           strict=True)]
    t1 = pd.concat(parts + [pd.DataFrame(paper)], ignore_index=True)
    t1.to_csv(out / "table1.csv", index=False)
    print(t1.to_string(index=False))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", choices=("her", "mapugr"))
    ap.add_argument("--plan", default="fourroom")
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--table1", action="store_true", help="also evaluate Table 1's goals")
    ap.add_argument("--snap-table1", action="store_true")
    ap.add_argument("--n-goals", type=int, default=10)
    ap.add_argument("--snap-learned", action="store_true",
                    help="SNAP from scratch on --plan (Algorithm 1, paper observation)")
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--max-steps", type=int, default=1500, help="epsilon per training episode")
    ap.add_argument("--ppo-steps", type=int, default=2048, help="PPO steps per episode")
    ap.add_argument("--eval-every", type=int, default=2, help="episodes between checkpoints")
    ap.add_argument("--eval-max-steps", type=int, default=1200)
    ap.add_argument("--table1-at", type=int, default=20_000)
    ap.add_argument("--runs", default=",".join(RUN_ALIASES),
                    help="Algorithm 1 runs, comma-separated (sr-entropy gives the curve)")
    ap.add_argument("--agent-out", type=Path, default=None,
                    help="also save the per-plan agents here (not shipped)")
    ap.add_argument("--checkpoint-every", type=int, default=None,
                    help="save every N steps (HER / MAP-UGR) or episodes (--snap-learned)")
    ap.add_argument("--checkpoint-dir", type=Path, default=Path("runs/section4-checkpoints"))
    ap.add_argument("--resume", action="store_true", help="continue from --checkpoint-dir")
    ap.add_argument("--stop-at", type=int, default=None,
                    help="end this sitting after N steps / episodes (with checkpoints)")
    ap.add_argument("--assemble", action="store_true")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/section4"))
    a = ap.parse_args()
    if (a.stop_at is not None or a.resume) and a.checkpoint_every is None:
        ap.error("--stop-at and --resume need --checkpoint-every (the first sitting's)")
    if a.assemble:
        assemble(a.out)
    elif a.snap_learned:
        names = [r.strip() for r in a.runs.split(",") if r.strip()]
        bad = [r for r in names if r not in RUN_ALIASES]
        if bad or not names:
            ap.error(f"--runs: expected some of {', '.join(RUN_ALIASES)}, got {a.runs!r}")
        runs = tuple(RUN_ALIASES[r] for r in names)
        snap_learned(a.plan, a.out, a.seed, a.episodes, a.max_steps, a.ppo_steps, a.eval_every,
                     a.eval_max_steps, a.table1, a.n_goals, a.table1_at, runs, a.agent_out,
                     a.checkpoint_dir, a.checkpoint_every, a.resume, a.stop_at)
    elif a.snap_table1:
        snap_table1(a.out, a.n_goals, a.seed)
    elif a.method:
        stem = f"{a.method}_{a.plan}_s{a.seed}"
        train_one(a.method, a.plan, a.steps, a.seed, a.out, a.table1, a.n_goals,
                  _checkpoint(a.checkpoint_dir, stem, a.checkpoint_every, a.resume), a.stop_at)
    else:
        ap.error("give --method, --snap-table1 or --assemble")


if __name__ == "__main__":
    main()
