"""``simulate`` on work units: one task's batch per unit, either engine, same bytes.

The tables are assembled from the finished units in task order: a single ``FILE.parquet``
(+ ``FILE.trials.parquet``) as ``simulate`` always wrote, or a dataset folder written unit by
unit (:class:`~snap_behav.io.dataset.DatasetWriter`), so this process holds one task's
trajectories at a time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from snap_behav.study.engine import (
    EngineConfig,
    PartialStore,
    Unit,
    engine_session,
    run_units,
)
from snap_behav.study.kernels import rollout_kernel, rollout_units


def write_rollouts(units: Sequence[Unit], store: PartialStore, out: str | Path,
                   metadata: dict[str, Any]) -> pd.DataFrame:
    """Write the units' trajectories and trials to ``out`` (file or dataset folder); return the
    trials table."""
    from snap_behav.io.dataset import DatasetWriter, dataset_target
    from snap_behav.io.safe import atomic_dir
    from snap_behav.io.tables import write_trajectories

    out = Path(out)
    trials = []
    if dataset_target(out):
        with atomic_dir(out) as tmp:
            w = DatasetWriter(tmp, metadata)
            for u in units:
                r = store.load(u.key)
                w.add(r["samples"], r["trials"], source=u.label)
                trials.append(r["trials"])
            w.close()
    else:
        samples = []
        for u in units:
            r = store.load(u.key)
            samples.append(r["samples"])
            trials.append(r["trials"])
        write_trajectories(pd.concat(samples, ignore_index=True), out,
                           pd.concat(trials, ignore_index=True), metadata)
    return pd.concat(trials, ignore_index=True)


def simulate_units(venue, tasks, n: int, seed: int, sim, out: str | Path, *,
                   controller=None, starts: Mapping[str, Sequence] | None = None,
                   engine: EngineConfig = EngineConfig(), metadata: dict[str, Any] | None = None
                   ) -> tuple[pd.DataFrame, dict]:
    """Roll out ``n`` agents on every task (one unit per task) and write ``out``.

    Returns the trials table and the units run per worker.
    """
    from snap_behav.io.dataset import dataset_target
    from snap_behav.io.safe import check_file_target, check_replaceable

    out = Path(out)
    if dataset_target(out):
        check_replaceable(out)
    else:
        check_file_target(out)
    units = rollout_units(venue, tasks, n, seed, sim, controller="given" if controller else None,
                          starts=starts)
    fp = {"command": "simulate", "metadata": metadata or {}, "units": [u.key for u in units]}
    store = PartialStore(out, fp, resume=engine.resume)
    with engine_session(engine) as session:
        run_units(session, rollout_kernel, units, store,
                  shared=({venue.name: venue}, {"given": controller} if controller else {}),
                  desc="simulate")
        ran = dict(session.ran)
    trials = write_rollouts(units, store, out, metadata or {})
    store.remove()
    return trials, ran


def local_kernel(venues, controllers, p: tuple) -> dict[str, pd.DataFrame | None]:
    """One plan's local-target episodes for one controller (``evaluate``)."""
    from snap_behav.agent.evaluate import local_target_success
    from snap_behav.agent.targets import TargetConfig
    from snap_behav.agent.world import NavWorld

    plan, cname, n, seed, env = p
    ctrl = controllers[cname]
    world = NavWorld(venues[plan].layout, ctrl.env_config(env))
    df = local_target_success(world, ctrl, n=n, seed=seed,
                              targets=TargetConfig(tau=16.0, p_los=0.5))
    return {"local": df}


def evaluate_units(venues, config, controller=None, paper_controller=None, *, out: str | Path,
                   engine: EngineConfig = EngineConfig(), fingerprint: dict | None = None):
    """:func:`snap_behav.study.evaluate.evaluate` on work units: one unit per plan, agent and
    task (trials and metrics only), and one per plan and controller for the local targets.
    Returns the same :class:`~snap_behav.study.evaluate.EvalResult` under both engines
    (``seconds``: the run's wall time shared equally among the plans)."""
    import time
    from dataclasses import replace

    from snap_behav.agent.policy import default_controller
    from snap_behav.io.tables import KEY
    from snap_behav.study.engine import unit_key
    from snap_behav.study.evaluate import (
        EvalResult,
        _agent_rows,
        _agent_setup,
        _local_controllers,
        plan_kind,
    )

    controller = controller or default_controller()
    ctrls: dict[str, Any] = {}
    units: list[Unit] = []
    plan_units: dict[tuple[str, str], list[Unit]] = {}
    for v in venues:
        for name in config.agents:
            ctrl, sim = _agent_setup(name, config, controller, paper_controller)
            ctrls[name] = ctrl
            us = rollout_units(v, v.tasks, config.n, config.seed, replace(sim, source=name),
                               controller=name, metrics=True, samples=False)
            plan_units[(v.name, name)] = us
            units += us
    local_units: list[Unit] = []
    if config.local_n:
        lc = _local_controllers(controller, paper_controller)
        for cname, c in lc.items():
            ctrls[f"local:{cname}"] = c
        for v in venues:
            for cname in lc:
                local_units.append(Unit(unit_key("local", v.name, cname, config.local_n,
                                                 config.seed),
                                        f"plan {v.name} controller {cname} local targets",
                                        (v.name, f"local:{cname}", config.local_n, config.seed,
                                         config.sim.env)))
    by_name = {v.name: v for v in venues}
    fp = {"command": "evaluate", "config": repr(config), "units": [u.key for u in units],
          "local": [u.key for u in local_units], **(fingerprint or {})}
    store = PartialStore(out, fp, resume=engine.resume)
    with engine_session(engine) as session:
        t0 = time.perf_counter()
        run_units(session, rollout_kernel, units, store, shared=(by_name, ctrls),
                  desc="evaluate")
        if local_units:
            run_units(session, local_kernel, local_units, store, shared=(by_name, ctrls),
                      desc="evaluate (local targets)")
        wall = time.perf_counter() - t0
    frames, local = [], []
    for v in venues:
        kind = plan_kind(v)
        for name in config.agents:
            parts = [store.load(u.key) for u in plan_units[(v.name, name)]]
            m = pd.concat([r["metrics"] for r in parts], ignore_index=True)
            m = m.sort_values(list(KEY), kind="mergesort").reset_index(drop=True)
            tr = pd.concat([r["trials"] for r in parts], ignore_index=True)
            frames.append(_agent_rows(m, tr, name, v.name, kind))
        for u in local_units:
            if u.payload[0] == v.name:
                df = store.load(u.key)["local"]
                df["controller"] = u.payload[1].split(":", 1)[1]
                df["plan"] = v.name
                df["plan_kind"] = kind
                local.append(df)
    trials = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    loc = pd.concat(local, ignore_index=True) if local else pd.DataFrame()
    seconds = {v.name: wall / max(len(venues), 1) for v in venues}
    return EvalResult(trials, loc, seconds), store
