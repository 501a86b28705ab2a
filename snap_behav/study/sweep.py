"""``snap-behav sweep SWEEP.yaml``: plans x tasks x seeds x agent settings, one unit per task.

A sweep file (YAML, read with the safe loader; every key is checked, unknown keys refused)::

    plans: [deepmind, fourroom, "gen:office:7"]   # layouts (shipped, files, gen:KIND:SEED),
    # suite: dev                                  #   or a suite of generated plans (not both)
    # limit: 20                                   # first N plans
    tasks: [T1, T2]                               # task ids (default: every task of a plan;
    # max_tasks: 5                                #   a plan lacking one is refused), or first N
    seeds: [0, 1, 2]                              # rollout seeds
    n: 20                                         # agents per task (one batch)
    study: sweep                                  # study column
    agents:                                       # agent settings, name -> settings
      snap: {}                                    #   the full agent, shipped controller
      paper-planner: {planner: paper}             #   section 3.5 planner only
      no-vector: {vector_navigation: false}       #   topological navigation only
      straight: {controller: straight}            #   straight heading (or random)
      snap-no-X: {without: [X]}                   #   a planner extension off

Agent settings: ``controller`` (shipped / straight / random), ``planner`` (default / paper),
``without`` (planner extensions to switch off), ``vector_navigation`` (bool), ``n_maps`` (int),
``deterministic`` (bool).

Output folder: ``trajectories/`` (a dataset: one partition per plan and agent setting; ``source``
is the setting's name, ``trial`` the seed), ``trials.parquet`` (per-trial metrics, the
rollouts' own columns, ``agent``, ``plan``, ``plan_kind``, ``seed``), ``summary.csv`` (by
agent setting and task kind, as ``evaluate``), ``sweep.json`` (the sweep as read).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.errors import InputError
from snap_behav.study.engine import EngineConfig, PartialStore, Unit, engine_session, run_units
from snap_behav.study.kernels import rollout_kernel, rollout_units

__all__ = ["AgentSetting", "Sweep", "load_sweep", "run_sweep"]

_TOP = ("plans", "suite", "limit", "tasks", "max_tasks", "seeds", "n", "study", "agents")
_AGENT = ("controller", "planner", "without", "vector_navigation", "n_maps", "deterministic")
CONTROLLERS = ("shipped", "straight", "random")


@dataclass(frozen=True)
class AgentSetting:
    """One agent setting of a sweep (see the module docstring)."""

    name: str
    controller: str = "shipped"
    planner: str = "default"
    without: tuple[str, ...] = ()
    vector_navigation: bool = True
    n_maps: int = 2
    deterministic: bool = False

    def sim(self, study: str):
        """The :class:`~snap_behav.agent.simulate.SimConfig` of this setting."""
        from snap_behav.agent.planner import PlannerConfig
        from snap_behav.agent.simulate import SimConfig

        planner = PlannerConfig.paper() if self.planner == "paper" else PlannerConfig()
        if self.without:
            planner = planner.without(*self.without)
        if not self.vector_navigation:
            planner = replace(planner, vector_navigation=False)
        return SimConfig(study=study, source=self.name, n_maps=self.n_maps, planner=planner,
                         deterministic=self.deterministic)


@dataclass(frozen=True)
class Sweep:
    """A sweep as read from its file (:func:`load_sweep`)."""

    source: str
    plans: tuple[str, ...]
    suite: str | None
    tasks: tuple[str, ...] | None
    max_tasks: int | None
    seeds: tuple[int, ...]
    n: int
    study: str
    agents: tuple[AgentSetting, ...]
    limit: int | None = None

    def as_dict(self) -> dict[str, Any]:
        """The sweep as plain data (lists and dicts), its agents keyed by name."""
        return {"plans": list(self.plans), "suite": self.suite,
                "tasks": list(self.tasks) if self.tasks else None, "max_tasks": self.max_tasks,
                "seeds": list(self.seeds), "n": self.n, "study": self.study,
                "limit": self.limit,
                "agents": {a.name: {"controller": a.controller, "planner": a.planner,
                                    "without": list(a.without),
                                    "vector_navigation": a.vector_navigation,
                                    "n_maps": a.n_maps, "deterministic": a.deterministic}
                           for a in self.agents}}


def _names(value: Any, source: str, field: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(
            isinstance(v, str) and v.strip() for v in value):
        raise InputError(f"expected a non-empty list of names, got {value!r}", source=source,
                         field=field)
    if len(set(value)) != len(value):
        raise InputError(f"names {sorted({v for v in value if value.count(v) > 1})} twice",
                         source=source, field=field)
    return tuple(value)


def _int(value: Any, source: str, field: str, minimum: int, maximum: float) -> int:
    from snap_behav.io.checks import number

    return int(number(value, source=source, field=field, minimum=minimum, maximum=maximum,
                      integer=True))


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (safe YAML; closed keys; errors name the file and field).

    Raises
    ------
    InputError
        Unknown or missing keys, wrong types, unknown controller / planner / extension names.
    """
    from snap_behav.agent.planner import EXTENSIONS
    from snap_behav.io.checks import closed_keys, flag
    from snap_behav.io.text import load_document

    src = str(path)
    doc = load_document(path, what="a sweep file (YAML)")
    if not isinstance(doc, dict):
        raise InputError(f"expected a mapping of {list(_TOP)}, got {type(doc).__name__}",
                         source=src)
    closed_keys(doc, _TOP, source=src)
    if ("plans" in doc) == ("suite" in doc):
        raise InputError("expected exactly one of 'plans' or 'suite'", source=src,
                         field="plans")
    suite = None
    if "suite" in doc:
        from snap_behav.layouts.suites import SUITE_NAMES

        suite = doc["suite"]
        if suite not in SUITE_NAMES:
            raise InputError(f"expected one of {list(SUITE_NAMES)}, got {suite!r}", source=src,
                             field="suite")
        plans: tuple[str, ...] = ()
    else:
        plans = _names(doc["plans"], src, "plans")
    for req in ("seeds", "agents"):
        if req not in doc:
            raise InputError(f"missing required key '{req}'", source=src, field=req)
    seeds = doc["seeds"]
    if not isinstance(seeds, list) or not seeds:
        raise InputError(f"expected a non-empty list of integers, got {seeds!r}", source=src,
                         field="seeds")
    seeds_t = tuple(_int(s, src, f"seeds[{i}]", 0, 2**31 - 1) for i, s in enumerate(seeds))
    if len(set(seeds_t)) != len(seeds_t):
        raise InputError("a seed is listed twice", source=src, field="seeds")
    tasks = _names(doc["tasks"], src, "tasks") if doc.get("tasks") is not None else None
    max_tasks = (_int(doc["max_tasks"], src, "max_tasks", 1, 1e6)
                 if doc.get("max_tasks") is not None else None)
    agents_doc = doc["agents"]
    if not isinstance(agents_doc, dict) or not agents_doc:
        raise InputError("expected a mapping of agent names to settings", source=src,
                         field="agents")
    agents = []
    for name, st in agents_doc.items():
        where = f"agents/{name}"
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"expected a name, got {name!r}", source=src, field="agents")
        st = {} if st is None else st
        if not isinstance(st, dict):
            raise InputError(f"expected a mapping of {list(_AGENT)}, got {st!r}", source=src,
                             field=where)
        closed_keys(st, _AGENT, source=src, item=where)
        ctrl = st.get("controller", "shipped")
        if ctrl not in CONTROLLERS:
            raise InputError(f"expected one of {list(CONTROLLERS)}, got {ctrl!r}", source=src,
                             field=f"{where}/controller")
        planner = st.get("planner", "default")
        if planner not in ("default", "paper"):
            raise InputError(f"expected default or paper, got {planner!r}", source=src,
                             field=f"{where}/planner")
        raw = st.get("without") or []
        if isinstance(raw, str):
            raw = [raw]  # one name, not its letters
        if not isinstance(raw, list) or not all(isinstance(w, str) for w in raw):
            raise InputError(f"expected a list of planner extension names, got {raw!r}",
                             source=src, field=f"{where}/without")
        without = tuple(raw)
        bad = [w for w in without if w not in EXTENSIONS]
        if bad:
            raise InputError(f"unknown planner extension(s) {bad}; known: {sorted(EXTENSIONS)}",
                             source=src, field=f"{where}/without")
        agents.append(AgentSetting(
            name=name, controller=ctrl, planner=planner, without=without,
            vector_navigation=flag(st.get("vector_navigation", True), source=src, item=where,
                                   field="vector_navigation"),
            n_maps=_int(st.get("n_maps", 2), src, f"{where}/n_maps", 1, 100),
            deterministic=flag(st.get("deterministic", False), source=src, item=where,
                               field="deterministic")))
    study = doc.get("study", "sweep")
    if not isinstance(study, str) or not study.strip():
        raise InputError(f"expected a name, got {study!r}", source=src, field="study")
    limit = _int(doc["limit"], src, "limit", 1, 1e6) if doc.get("limit") is not None else None
    return Sweep(src, plans[:limit] if limit else plans, suite, tasks, max_tasks, seeds_t,
                 _int(doc.get("n", 20), src, "n", 1, 1e6), study, tuple(agents), limit)


def _venues(sw: Sweep):
    from snap_behav.catalog import load_venue

    if sw.suite:
        from snap_behav.layouts.suites import suite_venues

        venues = suite_venues(sw.suite)
        return venues[: sw.limit] if sw.limit else venues
    return [load_venue(p) for p in sw.plans]


def sweep_units(sw: Sweep, venues) -> list[Unit]:
    """Units in a fixed order: plan, agent setting, seed, task."""
    units: list[Unit] = []
    for v in venues:
        tasks = v.select(list(sw.tasks)) if sw.tasks else v.tasks
        if sw.max_tasks:
            tasks = tasks[: sw.max_tasks]
        for a in sw.agents:
            sim = a.sim(sw.study)
            for seed in sw.seeds:
                units += rollout_units(v, tasks, sw.n, seed, sim,
                                       controller=None if a.controller == "shipped"
                                       else a.controller, metrics=True, samples=True,
                                       label=f"agent {a.name} ")
    return units


def run_sweep(sw: Sweep, out: str | Path, engine: EngineConfig = EngineConfig()
              ) -> tuple[pd.DataFrame, dict]:
    """Run a sweep and write its folder (:mod:`module docstring <snap_behav.study.sweep>`).

    Returns the trials table and the units run per worker.
    """
    from snap_behav.agent.baselines import RandomController, StraightController
    from snap_behav.io.dataset import DatasetWriter
    from snap_behav.io.safe import atomic_dir, check_replaceable
    from snap_behav.study.evaluate import plan_kind, summary_table

    out = Path(out)
    check_replaceable(out)
    venues = _venues(sw)
    units = sweep_units(sw, venues)
    fp = {"command": "sweep", "sweep": sw.as_dict(), "units": [u.key for u in units]}
    store = PartialStore(out, fp, resume=engine.resume)
    controllers = {"straight": StraightController(), "random": RandomController()}
    by_name = {v.name: v for v in venues}
    with engine_session(engine) as session:
        run_units(session, rollout_kernel, units, store, shared=(by_name, controllers),
                  desc="sweep")
        ran = dict(session.ran)
    meta = {"generator": "snap-behav sweep", "sweep": sw.as_dict()}
    rows = []
    with atomic_dir(out) as tmp:
        w = DatasetWriter(Path(tmp) / "trajectories", meta)
        for u in units:
            r = store.load(u.key)
            p = u.payload
            s = r["samples"].assign(trial=np.int64(p.seed))
            w.add(s, r["trials"].assign(trial=np.int64(p.seed)), source=u.label)
            m = r["metrics"].assign(trial=np.int64(p.seed))
            t = r["trials"].set_index("subject")
            for c in ("steps", "replans", "mode_switches", "edges_removed", "vector_share",
                      "subgoal_seed"):
                m[c] = t.loc[m["subject"], c].to_numpy()
            m["agent"] = p.sim.source
            m["plan"] = p.plan
            m["plan_kind"] = plan_kind(by_name[p.plan])
            m["seed"] = np.int64(p.seed)
            rows.append(m)
        w.close()
        trials = pd.concat(rows, ignore_index=True)
        trials.to_parquet(Path(tmp) / "trials.parquet", index=False)
        summary_table(trials, by=("agent", "kind")).to_csv(Path(tmp) / "summary.csv",
                                                           index=False, float_format="%.4f")
        (Path(tmp) / "sweep.json").write_text(json.dumps(sw.as_dict(), indent=1,
                                                         sort_keys=True) + "\n")
    store.remove()
    return trials, ran
