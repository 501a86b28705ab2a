"""Benchmark: the behavioural study's 1,000 agent trajectories (2 layouts x 5 tasks x 100).

Ours: :func:`snap_behav.agent.simulate.simulate_agents` (one batched numpy forward of the actor
for all agents per step, numpy state). Baseline, in the same run: the same rollouts with one
stable-baselines3 ``model.predict`` call per agent per step (the policy loaded into an SB3 PPO
model), on a subset (``--naive-n`` agents of every task), extrapolated per agent-step to the full
study.

``--processes`` (issue 18): the study in a new process, twice: first with an empty disk cache
(cold: cognitive maps and world tables built and stored), then in another new process reading
them (warm). Each child reports wall and CPU seconds of its imports, set-up (maps + worlds)
and rollouts, and its peak RSS; the parent prints the whole process's wall and CPU time and
checks that the two runs' trajectory tables are byte-identical.

``--processes --workers 2`` (issue 18): the same, the new process building or reading every
layout's maps and worlds (:func:`~snap_behav.agent.simulate.prepare`: the seeds' clustering
and the worlds in threads), then forking two worker processes (one core each) that share them
and run the ten (layout, task) units, the longest first; the new process writes each layout's
tables from the units in task order (the same bytes as one process: checked against
``--workers 1`` when both run, see :func:`processes`). ``--setup workers``: session 9's way,
each worker building or reading one layout's maps and worlds.

``--rollouts`` (issue 18): the study's rollouts in one process (maps and worlds built first),
three ways in the same run: ``landed`` (one planner step per agent, the grid-cell read-out one
module at a time: the rollout loop as the issue measured it), ``per-agent`` (one planner step
per agent, the stacked read-out) and ``batched`` (:func:`~snap_behav.agent.batch.
run_agents_batched`). For each: rollout CPU and wall seconds, and the planner's CPU time
(inside ``AdaptivePlanner.step`` per agent, or inside ``BatchPlanner.step`` for all of them,
events included) per agent-step; the trajectory bytes of the three are compared.

``--agents`` (issue 18): the warm rollouts' CPU per agent-step with the paper's agent (the
section 3.5 planner; one forward pass per step) beside the default one (its extensions; the
quarter-turn mean's four passes): :func:`agents`.

``--kernels`` (issue 18): the part of those rollouts whose bits fix their cost (numpy's tanh,
cos and sin, and matrix products whose shapes cannot change), alone: :func:`kernels`.

Usage::

    python benchmarks/bench_simulate.py [--n 100] [--naive-n 10]
    python benchmarks/bench_simulate.py --processes [--n 100] [--workers 1,2]
    python benchmarks/bench_simulate.py --rollouts [--n 100]
    python benchmarks/bench_simulate.py --kernels
    python benchmarks/bench_simulate.py --agents [--n 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from snap_behav import rasters
from snap_behav.agent import simulate as sim
from snap_behav.agent.policy import Controller, default_controller
from snap_behav.agent.world import NavWorld
from snap_behav.catalog import load_venue


class SB3PredictController(Controller):
    """The shipped actor inside an SB3 PPO model; ``heading`` calls ``model.predict`` per agent."""

    def __init__(self, ctrl: Controller) -> None:
        import torch
        from stable_baselines3 import PPO

        from snap_behav.agent.env import SnapNavEnv

        super().__init__(ctrl.layers, ctrl.log_std, ctrl.meta)
        env = SnapNavEnv("fourroom")
        arch = [int(w.shape[0]) for w, _ in ctrl.layers[:-1]]
        self.model = PPO("MlpPolicy", env, policy_kwargs=dict(
            net_arch=dict(pi=arch, vf=arch), activation_fn=torch.nn.Tanh), device="cpu")
        pol = self.model.policy
        lin = [m for m in pol.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
        lin.append(pol.action_net)
        with torch.no_grad():
            for m, (w, b) in zip(lin, ctrl.layers, strict=True):
                m.weight.copy_(torch.as_tensor(w))
                m.bias.copy_(torch.as_tensor(b))
            pol.log_std.copy_(torch.as_tensor(ctrl.log_std))
        self.calls = 0

    def sample(self, obs, rngs, deterministic=False):
        out = np.empty((len(obs), 2))
        for i, o in enumerate(obs):
            a, _ = self.model.predict(o.astype(np.float32), deterministic=deterministic)
            out[i] = a
            self.calls += 1
        return out


def _setup(name: str) -> None:
    """What ``simulate`` builds before its rollouts for layout ``name`` (its maps, its training
    world and one world per task), kept in this process (and on disk)."""
    from snap_behav.agent.simulate import SimConfig

    v = load_venue(name)
    cfg = SimConfig()
    env = default_controller().env_config(cfg.env)
    sim.agent_maps(v, cfg, 0)
    base = sim._world(v.layout, env)
    for task in v.tasks:
        sim._world(task.test_layout(v.layout), env, base)


def _unit(job: tuple[str, int, int]):
    """One (layout, task index, n) unit of the study: its samples and trials tables, and the
    worker's process id and CPU seconds for it."""
    import os

    name, j, n = job
    c = time.process_time()
    v = load_venue(name)
    s, t = sim.simulate_agents(v, [v.tasks[j]], n=n, seed=0, controller=default_controller())
    return s, t, os.getpid(), time.process_time() - c


def _child(n: int, layouts: str, out: str, workers: int = 1, setup: str = "here") -> None:
    """One study run in this (new) process: phase times, peak RSS, trajectory hash as JSON.
    With ``workers`` > 1 the (layout, task) units run in that many forked worker processes
    and the tables are written here; the set-up (every layout's maps and worlds,
    :func:`~snap_behav.agent.simulate.prepare`) runs here before the fork (``setup="here"``)
    or one layout per worker (``"workers"``, session 9's way: a unit of the other layout then
    reads that layout's maps again, from the disk cache)."""
    import hashlib
    import json
    import multiprocessing
    import resource

    c0, w0 = time.process_time(), time.perf_counter()
    from pathlib import Path

    import pandas as pd

    import snap_behav

    src = hashlib.sha256()  # the package's code as this run read it (a shared tree may change)
    for f in sorted(Path(snap_behav.__file__).parent.rglob("*.py")):
        src.update(f.read_bytes())
    from snap_behav.io.tables import write_trajectories

    names = layouts.split(",")
    venues = [load_venue(v) for v in names]
    c1, w1 = time.process_time(), time.perf_counter()
    pool = None
    if setup == "workers" and workers > 1:  # session 9: one layout per worker
        pool = multiprocessing.get_context("fork").Pool(workers)
        pool.map(_setup, names, chunksize=1)
    else:  # every layout's maps and worlds here (the workers, forked after, share them)
        sim.prepare(venues, seed=0, controller=default_controller())
        if workers > 1:
            pool = multiprocessing.get_context("fork").Pool(workers)
    c2, w2 = time.process_time(), time.perf_counter()
    jobs = [(v.name, j, n) for v in venues for j in range(len(v.tasks))]
    if pool is not None:  # the longest units first (step limit x the layout's free cells)
        cost = {(v.name, j): t.time_limit * v.grid().n_free for v in venues
                for j, t in enumerate(v.tasks)}
        order = sorted(range(len(jobs)), key=lambda u: -cost[jobs[u][:2]])
        got = pool.map(_unit, [jobs[u] for u in order], chunksize=1)
        pool.close()
        pool.join()
        parts = dict(zip(order, got, strict=True))
        results = [parts[u] for u in range(len(jobs))]
    else:
        results = [None] * len(jobs)
    h = hashlib.sha256()
    steps = 0
    units: list = []  # (task, layout, worker pid, CPU-s, agent-steps) with workers
    for v in venues:
        if pool is None:
            s, t = sim.simulate_agents(v, n=n, seed=0, controller=default_controller())
        else:
            mine = [r for job, r in zip(jobs, results, strict=True) if job[0] == v.name]
            s = pd.concat([r[0] for r in mine], ignore_index=True)
            t = pd.concat([r[1] for r in mine], ignore_index=True)
            for job, r in zip(jobs, results, strict=True):
                if job[0] == v.name:
                    units.append((v.tasks[job[1]].id, v.name, r[2], r[3],
                                  int(r[1]["steps"].sum())))
        steps += int(t["steps"].sum())
        path = write_trajectories(s, f"{out}.{v.name}.parquet", t, {"seed": 0})
        h.update(path.read_bytes())
        h.update(path.with_name(path.name.replace(".parquet", ".trials.parquet")).read_bytes())
    c3, w3 = time.process_time(), time.perf_counter()
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(json.dumps({"import_cpu": c1 - c0, "import_wall": w1 - w0, "setup_cpu": c2 - c1,
                      "setup_wall": w2 - w1, "rollout_cpu": c3 - c2, "rollout_wall": w3 - w2,
                      "agent_steps": steps, "sha256": h.hexdigest(),
                      "code_sha256": src.hexdigest(), "workers": workers, "setup": setup,
                      "units": units,
                      "workers_cpu": kids.ru_utime + kids.ru_stime,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "worker_peak_rss_mb": kids.ru_maxrss / 1024}))


def _timing(f, acc: dict, name: str, depth: dict | None = None, also: str | None = None):
    """``f`` wrapped to add the CPU seconds of each call to ``acc[name]`` (and to
    ``acc[also]``); with ``depth``, a call made while another timed call of the same ``depth``
    runs is not timed again (its time stays with the outer one)."""
    import functools

    @functools.wraps(f)
    def g(*a, **k):
        if depth is not None:
            if depth["n"]:
                return f(*a, **k)
            depth["n"] += 1
        c = time.process_time()
        try:
            return f(*a, **k)
        finally:
            dt = time.process_time() - c
            acc[name] = acc.get(name, 0.0) + dt
            if also is not None:
                acc[also] = acc.get(also, 0.0) + dt
            if depth is not None:
                depth["n"] -= 1
    return g


def rollouts(n: int, layouts: str, repeat: int = 2) -> None:
    """``--rollouts``: the landed, per-agent and batched rollout loops in one run (issue 18)."""
    import hashlib
    import io
    import os

    from snap_behav.agent import batch, planner

    batch.mirror_source_sha256()  # read the planner's source before it is wrapped below
    if not batch._mirror_ok():
        print("warning: the planner's step changed since batch.py mirrored it: the batched "
              "route runs every planner step per agent")
    ctrl = default_controller()
    venues = [load_venue(v) for v in layouts.split(",")]
    for v in venues:  # maps and worlds once, outside the timings
        sim.simulate_agents(v, n=2, seed=0, controller=ctrl)
    acc = {"cpu": 0.0}

    def timed(f):
        return _timing(f, acc, "cpu")

    step0, bstep0 = planner.AdaptivePlanner.step, batch.BatchPlanner.step
    print(f"study rollouts: {layouts} x all tasks x {n} agents, maps and worlds built; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
    print(f"{'route':>10} {'cpu s':>8} {'wall s':>8} {'agent-steps':>12} {'us/step':>8} "
          f"{'planner us/step':>16}  trajectory sha256")
    hashes: set = set()
    res: dict = {}
    order = ("landed", "per-agent", "batched")
    # rounds in alternating order; the fastest round of each route is kept (on a shared box a
    # process's CPU seconds grow with the load on the other hyperthread)
    plan = [r for k in range(repeat) for r in (order if k % 2 == 0 else order[::-1])]
    for route in plan:
        # the worlds kept with the rasters (read without touching the LRU order: iterating
        # the LRU mapping's values moves each entry while it is iterated)
        readouts = [v[0].readout for v in list(rasters._CACHE._d.values())
                    if isinstance(v[0], NavWorld)]
        stacked = [r._stack for r in readouts]
        for r in readouts:  # the landed read-out: one module at a time
            r._stack = r._stack and route != "landed"
        acc["cpu"] = 0.0
        if route == "batched":
            batch.BatchPlanner.step = timed(bstep0)
        else:
            planner.AdaptivePlanner.step = timed(step0)
        h = hashlib.sha256()
        steps = 0
        c0, w0 = time.process_time(), time.perf_counter()
        try:
            for v in venues:
                s, t = sim.simulate_agents(v, n=n, seed=0, controller=ctrl,
                                           batched=route == "batched")
                steps += int(t["steps"].sum())
                for df in (s, t):
                    buf = io.BytesIO()
                    df.to_parquet(buf)
                    h.update(buf.getvalue())
        finally:
            planner.AdaptivePlanner.step, batch.BatchPlanner.step = step0, bstep0
            for r, was in zip(readouts, stacked, strict=True):
                r._stack = was
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        run = (cpu, wall, acc["cpu"], h.hexdigest())
        hashes.add(run[3])
        if route not in res or run[0] < res[route][0]:
            res[route] = run
        print(f"{route:>10} {cpu:8.2f} {wall:8.2f} {steps:12d} {1e6 * cpu / steps:8.1f} "
              f"{1e6 * acc['cpu'] / steps:16.1f}  {h.hexdigest()[:16]}  (load "
              f"{os.getloadavg()[0]:.1f})", flush=True)
    same = len(hashes) == 1
    if repeat > 1:
        print(f"fastest of {repeat} rounds per route:")
        for route in order:
            cpu, wall, pl, _ = res[route]
            print(f"{route:>10} {cpu:8.2f} {wall:8.2f} {steps:12d} {1e6 * cpu / steps:8.1f} "
                  f"{1e6 * pl / steps:16.1f}")
    for base in ("landed", "per-agent"):
        b, o = res[base], res["batched"]
        print(f"batched vs {base}: rollouts {b[0] / o[0]:.2f}x less CPU ({b[1] / o[1]:.2f}x "
              f"wall), planner {b[2] / o[2]:.2f}x less CPU per agent-step")
    parts = budget(venues, ctrl, n)
    total = sum(parts.values())
    print(f"where the batched rollouts' CPU goes (one more round, each part timed; "
          f"{total:.2f} CPU-s in all):")
    for name, v in parts.items():
        print(f"{name:>48} {v:6.2f} CPU-s {100 * v / total:5.1f} %")
    pa = res["per-agent"]
    events = parts["planner: event steps (the planner's own step)"]
    scale = res["batched"][0] / total  # the timers' round against the fastest batched round
    print(f"bounds with the quiet steps free: planner <= {pa[2] / (events * scale):.2f}x "
          f"less CPU than per-agent; rollouts <= "
          f"{pa[0] / (pa[0] - pa[2] + events * scale):.2f}x (the event steps run the "
          f"planner's own code in both routes)")
    print(f"trajectory bytes identical across the three: {same}; load average "
          f"{os.getloadavg()[0]:.1f} at the end (targets: planner >= 4x, rollouts >= 1.5x)")
    if not same:
        raise SystemExit("the three routes differ")


def agents(n: int, layouts: str, repeat: int = 2) -> None:
    """``--agents`` (issue 18): the warm study's rollouts with the agent as the paper has it
    and as the default has it, in one run: CPU per agent-step of each, so the study's time can be
    read against what the agent does per step (not a speed-up: the agents differ, and their
    trajectories do). The paper's planner (section 3.5, :meth:`PlannerConfig.paper`) or the
    default (its extensions), with the controller's default frame (the quarter-turn mean: four
    forward passes per step) or the goal-quadrant frame (one)."""
    import os
    from dataclasses import replace

    from snap_behav.agent.planner import PlannerConfig

    base = default_controller()
    venues = [load_venue(v) for v in layouts.split(",")]
    arms = [("default planner, quarter-turn mean", sim.SimConfig(), base),
            ("default planner, goal quadrant", sim.SimConfig(), base.with_frame("goal-quadrant")),
            ("paper planner, quarter-turn mean",
             replace(sim.SimConfig(), planner=PlannerConfig.paper()), base),
            ("paper planner, goal quadrant",
             replace(sim.SimConfig(), planner=PlannerConfig.paper()),
             base.with_frame("goal-quadrant"))]
    for _, cfg, ctrl in arms:  # maps and worlds once, outside the timings
        for v in venues:
            sim.simulate_agents(v, n=2, seed=0, config=cfg, controller=ctrl)
    print(f"the warm study's rollouts by agent: {layouts} x all tasks x {n} agents; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; fastest of {repeat}")
    print(f"{'agent':>36} {'cpu s':>7} {'agent-steps':>12} {'us/step':>8} {'reached':>8}")
    best: dict = {}
    for r in range(repeat):
        for name, cfg, ctrl in (arms if r % 2 == 0 else arms[::-1]):
            c0 = time.process_time()
            steps, reached, trials = 0, 0, 0
            for v in venues:
                _, t = sim.simulate_agents(v, n=n, seed=0, config=cfg, controller=ctrl)
                steps += int(t["steps"].sum())
                reached += int(t["reached_goal"].sum())
                trials += len(t)
            cpu = time.process_time() - c0
            if name not in best or cpu < best[name][0]:
                best[name] = (cpu, steps, reached / trials)
    for name, _, _ in arms:
        cpu, steps, share = best[name]
        print(f"{name:>36} {cpu:7.2f} {steps:12d} {1e6 * cpu / steps:8.1f} {100 * share:7.1f}%")
    d = best[arms[0][0]]
    p = best[arms[-1][0]]
    print(f"per agent-step the default agent costs {d[0] / d[1] / (p[0] / p[1]):.2f}x the "
          f"paper's agent in the goal-quadrant frame; load average {os.getloadavg()[0]:.1f}")


def budget(venues, ctrl: Controller, n: int) -> dict[str, float]:
    """CPU seconds of the batched rollouts of ``venues`` x ``n`` agents by part: each part's
    function timed (a wrapper per call: a few microseconds each), the rest what is left."""
    import functools

    from snap_behav.agent import batch, navigator, planner
    from snap_behav.cognition.gridcells import GridVectorReadout

    acc: dict[str, float] = {}
    depth = {"n": 0}
    spots = [  # (owner, attribute, part); the first timer that is running takes the time
        (Controller, "act", "controller forward (quarter-turn mean)"),
        (GridVectorReadout, "decode", "grid-cell goal vector read-out"),
        (NavWorld, "observe", "observation (less the read-out)"),
        (batch.BatchPlanner, "_quiet", "planner: quiet steps (arrays)"),
        (planner.AdaptivePlanner, "step", "planner: event steps (the planner's own step)"),
        (planner.AdaptivePlanner, "sense", "planner: sensed changes (revaluation, openings)"),
        (navigator, "sensed_changes", "BVC rays against the training map"),
        (navigator, "percepts", "percepts (BVC rates, rays)"),
        (navigator.Steps, "move", "moves (collisions)"),
    ]
    saved = [(o, a, getattr(o, a)) for o, a, _ in spots]

    def listed(f):  # a generator whose work is done before its first item: all of it timed
        @functools.wraps(f)
        def g(*a, **k):
            return iter(list(f(*a, **k)))
        return g

    for o, a, name in spots:
        f = getattr(o, a)
        if a == "sensed_changes":
            f = listed(f)
        # the read-out runs inside the observation: its time moves from that part ("_inner")
        setattr(o, a, _timing(f, acc, name, also="_inner") if a == "decode"
                else _timing(f, acc, name, depth=depth))
    if hasattr(batch, "sensed_changes"):  # the batched loop imports these by name
        batch.sensed_changes = navigator.sensed_changes
    try:
        c0 = time.process_time()
        for v in venues:
            sim.simulate_agents(v, n=n, seed=0, controller=ctrl, batched=True)
        total = time.process_time() - c0
    finally:
        for o, a, f in saved:
            setattr(o, a, f)
        batch.sensed_changes = saved[6][2]
    obs = "observation (less the read-out)"
    acc[obs] = acc.get(obs, 0.0) - acc.pop("_inner", 0.0)
    out = {name: acc.get(name, 0.0) for _, _, name in spots}
    out["the rest (loop, noise, tables)"] = total - sum(out.values())
    return out


def kernels(steps: int = 1115, agent_steps: int = 93208, repeat: int = 3) -> None:
    """``--kernels``: the study's warm rollouts' bit-fixed kernels alone, at its sizes (issue 18).

    The controller's quarter-turn forward (numpy's tanh and the products of the 4 n views:
    their shapes fix the bits), the read-out's cos / sin of its three computed Gauss-Newton
    steps (:class:`~snap_behav.cognition.gridcells.GridVectorReadout`; the first is a table
    look-up), its template products and the two populations' rates, for ``steps`` loop steps
    of ``agent_steps / steps`` agents (the study: 1,115 steps, 93,208 agent-steps). What is
    left of the rollouts' CPU time is the rest (planner, percepts, moves, bookkeeping)."""
    import os

    from threadpoolctl import threadpool_limits

    ctrl = default_controller()
    rng = np.random.default_rng(0)
    n = max(1, round(agent_steps / steps))
    (w0, _), (w1, _), (w2, _) = ctrl.layers
    views = rng.uniform(0, 1, (4 * n, ctrl.obs_dim))
    arg = rng.uniform(-25, 25, (3, 8, n, 9))  # (directions, arrays x modules, agents, cells)
    rarg = rng.uniform(-25, 25, (n, 36, 3))
    r, t_t = rng.uniform(0, 8, (n, 9)), rng.uniform(0, 8, (9, 256))

    # every result into a buffer of its own: a loop of fresh temporaries of these sizes maps
    # and unmaps them at every call here (3.3 M page faults in 20 s), which the study's own
    # loop does not (72 k page faults in a whole warm run)
    z0, z1, z2 = np.empty((4 * n, len(w0))), np.empty((4 * n, len(w1))), np.empty((4 * n, 2))
    a1, a2, s1 = np.empty_like(arg), np.empty_like(arg), np.empty((n, 256))
    r1 = np.empty_like(rarg)

    def forward():
        np.tanh(np.matmul(views, w0.T, out=z0), out=z0)
        np.tanh(np.matmul(z0, w1.T, out=z1), out=z1)
        np.matmul(z1, w2.T, out=z2)

    def readout():
        for _ in range(3):
            np.cos(arg, out=a1)
            np.sin(arg, out=a2)

    def rest():
        for _ in range(8):
            np.matmul(r, t_t, out=s1)
        np.cos(rarg, out=r1)
        np.cos(rarg, out=r1)

    best: dict = {}
    with threadpool_limits(1):
        for _ in range(repeat):
            for name, f in (("controller forward (gemm + tanh)", forward),
                            ("read-out cos + sin (3 steps)", readout),
                            ("template products + rates' cos", rest)):
                c = time.process_time()
                for _ in range(steps):
                    f()
                best[name] = min(best.get(name, np.inf), time.process_time() - c)
    print(f"bit-fixed kernels of the study's warm rollouts: {steps} steps x {n} agents "
          f"({agent_steps} agent-steps); fastest of {repeat}; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for name, v in best.items():
        print(f"{name:>34} {v:6.2f} CPU-s {1e6 * v / agent_steps:6.1f} us/agent-step")
    print(f"{'sum':>34} {sum(best.values()):6.2f} CPU-s")


def rooms_venue(n_cells: int, room: int = 12, door: int = 2, hops: int = 3):
    """A synthetic rooms-and-doors plan of about ``n_cells`` free 1 m cells (the grids of
    ``bench_cogmap.py`` as geometry: ``room`` m rooms, 1 m walls, a ``door`` m opening to
    every neighbour) with one task: from the centre of the corner room to the room ``hops``
    rooms along both axes (time limit 3 x the Manhattan distance between the room centres at
    1 m/s)."""
    import math

    import shapely
    from shapely.geometry import box

    from snap_behav.catalog import Venue
    from snap_behav.layouts.model import Layout
    from snap_behav.layouts.tasks import Task

    p = room + 1
    side = max(2, int(round(math.sqrt(n_cells / (room * room + 2 * door)))))
    m = room / 2 - door / 2
    parts = []
    for i in range(side):
        for j in range(side):
            x0, y0 = 1 + j * p, 1 + i * p
            parts.append(box(x0, y0, x0 + room, y0 + room))
            if j + 1 < side:
                parts.append(box(x0 + room, y0 + m, x0 + room + 1, y0 + m + door))
            if i + 1 < side:
                parts.append(box(x0 + m, y0 + room, x0 + m + door, y0 + room + 1))
    walk = shapely.unary_union(parts)
    c = 1 + room / 2
    hops = min(hops, side - 1)
    start, goal = (c, c), (c + hops * p, c + hops * p)
    layout = Layout(f"rooms{side}", walk, points={"start": start, "goal": goal},
                    metadata={"synthetic": True, "note": "bench_simulate --big (issue 18)"})
    task = Task("T1", start, goal, goal_radius=1.0,
                time_limit=float(3 * 2 * hops * p), kind="shortest")
    return Venue(layout, (task,))


def _big_child(n_cells: int, n: int) -> None:
    """One task x ``n`` agents on :func:`rooms_venue` in this (new) process, as JSON."""
    import hashlib
    import io
    import json
    import resource

    from snap_behav.agent import batch
    from snap_behav.spatial.grid import cell_cap

    c0, w0 = time.process_time(), time.perf_counter()
    venue = rooms_venue(n_cells)
    ctrl = default_controller()
    with cell_cap(max(4_000_000, 2 * n_cells), "simulate", "--max-cells"):
        cells = venue.grid().n_free
        c1, w1 = time.process_time(), time.perf_counter()
        cfg = sim.SimConfig()
        env = ctrl.env_config(cfg.env)
        maps = sim.agent_maps(venue, cfg, 0)
        c2, w2 = time.process_time(), time.perf_counter()
        base = sim._world(venue.layout, env)
        task_world = sim._world(venue.tasks[0].test_layout(venue.layout), env, base)
        c3, w3 = time.process_time(), time.perf_counter()
        acc = {"planner": 0.0}
        bstep0 = batch.BatchPlanner.step
        batch.BatchPlanner.step = _timing(bstep0, acc, "planner")
        try:
            s, t = sim.simulate_agents(venue, n=n, seed=0, controller=ctrl)
        finally:
            batch.BatchPlanner.step = bstep0
        c4, w4 = time.process_time(), time.perf_counter()
    h = hashlib.sha256()
    for df in (s, t):
        buf = io.BytesIO()
        df.to_parquet(buf)
        h.update(buf.getvalue())
    print(json.dumps({
        "cells": cells, "k": len(maps[0].subgoals.states), "plan_cpu": c1 - c0,
        "maps_cpu": c2 - c1, "maps_wall": w2 - w1, "worlds_cpu": c3 - c2, "worlds_wall": w3 - w2,
        "worlds": 1 if task_world is base else 2,
        "rollout_cpu": c4 - c3, "rollout_wall": w4 - w3, "planner_cpu": acc["planner"],
        "sha256": h.hexdigest(), "total_cpu": c4 - c0,
        "total_wall": w4 - w0, "agent_steps": int(t["steps"].sum()),
        "reached": float(t["reached_goal"].mean()),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


def big(n_cells: int, n: int) -> None:
    """``--big``: one task x ``n`` agents on a rooms-and-doors plan of ``n_cells`` cells, cold
    (empty disk cache), in a new process (issue 18: 160,000 cells, 20 agents, < 10 min, 8 GB);
    then warm, in another new process reading what the first stored (maps, worlds, the graph
    links), and the two runs' trajectory bytes compared."""
    import json
    import os
    import subprocess
    import sys
    import tempfile

    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, SNAP_BEHAV_CACHE=os.path.join(tmp, "cache"),
                   OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        for state in ("cold", "warm"):
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, __file__, "--big-child", str(n_cells),
                                   "--n", str(n)], env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if proc.returncode != 0:
                raise SystemExit(f"--big child failed:\n{proc.stderr[-3000:]}")
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            runs.append(r)
            print(f"rooms-and-doors plan (synthetic), {r['cells']} cells, k = {r['k']}, 1 task "
                  f"x {n} agents, {state}, new process: {wall:.1f} s wall, "
                  f"{r['total_cpu']:.1f} CPU-s (plan {r['plan_cpu']:.1f}, 5 maps "
                  f"{r['maps_cpu']:.1f}, {r.get('worlds', 2)} world(s) {r['worlds_cpu']:.1f}, "
                  f"rollouts {r['rollout_cpu']:.1f} CPU-s for {r['agent_steps']} agent-steps, "
                  f"of them the planner {r['planner_cpu']:.1f}), peak {r['peak_rss_mb']:.0f} "
                  f"MB; reached {100 * r['reached']:.0f} %; trajectory sha256 "
                  f"{r['sha256'][:16]}; load average {os.getloadavg()[0]:.1f} on "
                  f"{os.cpu_count()} cores (target cold: < 10 min, 8 GB)", flush=True)
    same = runs[0]["sha256"] == runs[1]["sha256"]
    print(f"cold / warm: {runs[0]['total_cpu'] / runs[1]['total_cpu']:.1f}x less CPU warm; "
          f"trajectory bytes identical: {same}")
    if not same:
        raise SystemExit("the cold and warm runs differ")


def processes(n: int, layouts: str, workers: tuple[int, ...] = (1,), setup: str = "here"
              ) -> None:
    """``--processes``: the study cold, then warm, each in a new process (issue 18), for each
    worker count in ``workers`` (its own empty disk cache each); every run's trajectory
    bytes are compared. ``setup``: where a run with workers builds the maps and worlds
    (:func:`_child`)."""
    import json
    import os
    import resource
    import subprocess
    import sys
    import tempfile

    res = {}
    for w in workers:
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, SNAP_BEHAV_CACHE=os.path.join(tmp, "cache"),
                       OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
            for run in ("cold", "warm"):
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                load0 = os.getloadavg()[0]
                t0 = time.perf_counter()
                proc = subprocess.run([sys.executable, __file__, "--child",
                                       os.path.join(tmp, run), "--n", str(n), "--layouts",
                                       layouts, "--workers", str(w), "--setup", setup],
                                      env=env,
                                      capture_output=True, text=True, check=True)
                wall = time.perf_counter() - t0
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                r = json.loads(proc.stdout.strip().splitlines()[-1])
                r["process_wall"] = wall
                r["process_cpu"] = (after.ru_utime - before.ru_utime
                                    + after.ru_stime - before.ru_stime)
                res[(w, run)] = r
                kids = r["workers_cpu"] if w > 1 else 0.0
                here = r["import_cpu"] + r["setup_cpu"] + r["rollout_cpu"]
                print(f"{run}, {w} worker(s): new process {wall:6.1f} s wall, "
                      f"{r['process_cpu']:6.1f} CPU-s in all (imports before the clock "
                      f"{r['process_cpu'] - here - kids:.1f}, plans {r['import_cpu']:.1f}, "
                      f"set-up {r['setup_cpu']:.1f} + rollouts {r['rollout_cpu']:.1f} here, "
                      f"{kids:.1f} in the workers; set-up wall {r['setup_wall']:.1f} s, "
                      f"rollouts + writing wall {r['rollout_wall']:.1f} s), peak "
                      f"{r['peak_rss_mb']:.0f} MB here, {r['worker_peak_rss_mb']:.0f} MB "
                      f"largest worker, {r['agent_steps']} agent-steps, trajectory files "
                      f"sha256 {r['sha256'][:16]}; load average {load0:.1f} before, "
                      f"{os.getloadavg()[0]:.1f} after", flush=True)
                if r.get("units"):
                    per: dict = {}
                    for _, _, pid, cpu, _ in r["units"]:
                        per[pid] = per.get(pid, 0.0) + cpu
                    top = max(r["units"], key=lambda u: u[3])
                    print(f"    units: {len(r['units'])}, CPU-s per worker "
                          f"{', '.join(f'{c:.1f}' for c in sorted(per.values()))}; largest "
                          f"{top[1]} {top[0]} {top[3]:.1f} CPU-s ({top[4]} agent-steps)",
                          flush=True)
    hashes = {k: r["sha256"] for k, r in res.items()}
    same = len(set(hashes.values())) == 1
    print(f"study: {layouts} x all tasks x {n} agents; trajectory bytes identical across "
          f"{len(hashes)} runs (cold / warm, workers {','.join(map(str, workers))}): {same}; "
          f"{os.cpu_count()} cores (targets on a free 2-core box: warm < 8 s, cold < 20 s wall)")
    if len({r["code_sha256"] for r in res.values()}) > 1:
        print("note: the package's source changed between the runs (a shared working "
              "tree): the comparison is void, run it again")
    elif not same:
        raise SystemExit("the runs differ")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--naive-n", type=int, default=10)
    ap.add_argument("--layouts", default="deepmind,fep")
    ap.add_argument("--processes", action="store_true",
                    help="the study cold then warm, each in a new process (issue 18)")
    ap.add_argument("--rollouts", action="store_true",
                    help="landed / per-agent / batched rollout loops in one run (issue 18)")
    ap.add_argument("--repeat", type=int, default=2,
                    help="--rollouts: rounds per route, alternating order (fastest kept)")
    ap.add_argument("--big", type=int, default=0, metavar="CELLS",
                    help="one task x --n agents on a rooms-and-doors plan of CELLS cells, cold")
    ap.add_argument("--workers", default="1",
                    help="--processes: worker counts to run, comma-separated (1 = one process)")
    ap.add_argument("--agents", action="store_true",
                    help="the warm rollouts' CPU per agent-step, the paper's agent against the "
                         "default one (issue 18)")
    ap.add_argument("--kernels", action="store_true",
                    help="the warm rollouts' bit-fixed kernels alone, at the study's sizes")
    ap.add_argument("--setup", choices=("here", "workers"), default="here",
                    help="--processes with workers: maps and worlds built in the new process "
                         "before the fork (here) or one layout per worker (workers)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--big-child", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.big_child:
        return _big_child(args.big_child, args.n)
    if args.big:
        return big(args.big, args.n)
    workers = tuple(int(w) for w in str(args.workers).split(","))
    if args.child:
        return _child(args.n, args.layouts, args.child, workers[0], args.setup)
    if args.rollouts:
        return rollouts(args.n, args.layouts, args.repeat)
    if args.kernels:
        return kernels()
    if args.agents:
        return agents(args.n, args.layouts, args.repeat)
    if args.processes:
        return processes(args.n, args.layouts, workers, args.setup)
    import torch  # the SB3 baseline below only (a new process of the study does not need it)

    torch.set_num_threads(1)
    ctrl = default_controller()
    venues = [load_venue(n) for n in args.layouts.split(",")]
    # warm the layout loading only (cognitive maps and worlds are part of the timed run)
    t0 = time.perf_counter()
    steps = 0
    trials = 0
    for v in venues:
        _, tr = sim.simulate_agents(v, n=args.n, seed=0, controller=ctrl)
        steps += int(tr["steps"].sum())
        trials += len(tr)
    ours = time.perf_counter() - t0
    print(f"problem: {len(venues)} layouts x 5 tasks x {args.n} agents = {trials} trajectories, "
          f"{steps} agent-steps")
    print(f"ours (batched forward, incl. cognitive maps + worlds): {ours:.2f} s, "
          f"{steps / ours:,.0f} agent-steps/s")
    t0 = time.perf_counter()
    for v in venues:  # the same study again, maps and worlds cached: rollouts only
        sim.simulate_agents(v, n=args.n, seed=0, controller=ctrl)
    ours_warm = time.perf_counter() - t0
    print(f"ours, rollouts only (caches warm): {ours_warm:.2f} s, "
          f"{steps / ours_warm:,.0f} agent-steps/s")
    naive = SB3PredictController(ctrl)
    t0 = time.perf_counter()
    nsteps = 0
    for v in venues:  # maps and worlds are cached now: this times the rollouts only
        _, tr = sim.simulate_agents(v, n=args.naive_n, seed=0, controller=naive)
        nsteps += int(tr["steps"].sum())
    naive_t = time.perf_counter() - t0
    rate = nsteps / naive_t
    t0 = time.perf_counter()
    osteps = 0
    for v in venues:  # ours on the same subset, caches warm, for a like-for-like ratio
        _, tr = sim.simulate_agents(v, n=args.naive_n, seed=0, controller=ctrl)
        osteps += int(tr["steps"].sum())
    ours_sub = time.perf_counter() - t0
    print(f"naive (SB3 model.predict per agent per step) on {args.naive_n} agents/task: "
          f"{naive_t:.2f} s for {nsteps} agent-steps = {rate:,.0f} agent-steps/s; "
          f"extrapolated to the study: {steps / rate:.1f} s")
    print(f"ours on the same subset (warm caches): {ours_sub:.2f} s "
          f"({osteps / ours_sub:,.0f} agent-steps/s)")
    print(f"ratio, rollouts only (naive extrapolated / ours warm): {steps / rate / ours_warm:.1f}x;"
          f" naive extrapolated / ours full cold run: {steps / rate / ours:.1f}x")


if __name__ == "__main__":
    main()
