"""Work units of ``analyze``, ``simulate``, ``evaluate`` and ``sweep``, and what each one runs.

The kernels are the toolkit's own functions, unchanged, so both engines compute the same thing:

- **analysis**: a unit is a file of at most N trials (a file of a dataset, or N trials of a
  single table); the kernel is :func:`snap_behav.analysis.pipeline.per_trial` (the per-trial
  metrics and similarity to A*). A second, small pass gathers the samples of the trials the
  between-source similarity and the figures need (:data:`FIGURE_TRIALS` per layout, task and
  source, and the pairs :func:`~snap_behav.analysis.similarity.draw_source_pairs` draws);
  statistics and tables are computed from the per-trial table alone.
- **rollouts**: a unit is one task of one plan for one agent setting and seed: all its ``n``
  agents in one batch (:func:`snap_behav.agent.simulate.simulate_agents` on that task), since
  the controller's forward pass rounds differently in a different batch.

Per worker process, the cognitive maps and worlds of at most :data:`PLANS_IN_MEMORY` plans are
kept (the simulate module's caches are emptied when a unit of a further plan arrives).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.errors import SchemaError, UsageError
from snap_behav.io.tables import KEY
from snap_behav.study.engine import Unit, unit_key

log = logging.getLogger(__name__)

#: Trials per analysis unit of a single-file table (a dataset's units are its files).
DEFAULT_UNIT_TRIALS = 5_000
#: Trials drawn per (layout, task, source) in the trajectory figures: the first ones by key.
FIGURE_TRIALS = 200
#: Plans whose cognitive maps and worlds a worker process keeps in memory at once.
PLANS_IN_MEMORY = 4


# --------------------------------------------------------------------------------- analysis


@dataclass(frozen=True, eq=False)
class AnalysisPayload:
    """What one analysis unit reads: a dataset file, or a chunk of a single table's trials."""

    name: str
    file: Any = None                 # snap_behav.io.dataset.DatasetFile
    samples: pd.DataFrame | None = None
    tasks: tuple[str, ...] | None = None


@dataclass
class AnalysisInputs:
    """The units of an analysis and what the driver needs to know of them.

    Attributes
    ----------
    units
        In a fixed order (inputs as given, then file path, then trial order).
    layouts
        Layout ids the inputs name.
    scales
        Metres per block of MAGELLAN layouts (``magellan_block_m`` in the tables' metadata).
    fingerprint
        Inputs (path, size, modification time) for ``--resume``.
    """

    units: list[Unit] = field(default_factory=list)
    layouts: set[str] = field(default_factory=set)
    scales: dict[str, float] = field(default_factory=dict)
    fingerprint: list = field(default_factory=list)


def _block(meta: Mapping, layouts, scales: dict[str, float]) -> None:
    block = meta.get("magellan_block_m")
    if isinstance(block, int | float) and not isinstance(block, bool):
        for name in layouts:
            if str(name).startswith("magellan-"):
                scales[str(name)] = float(block)


def _stat(path: Path) -> list:
    st = path.stat()
    return [str(path), st.st_size, st.st_mtime_ns]


def plan_analysis(files: Sequence[str | Path], tasks: Sequence[str] | None = None,
                  unit_trials: int = DEFAULT_UNIT_TRIALS) -> AnalysisInputs:
    """Cut the inputs into analysis units.

    A dataset folder gives one unit per file (read by the worker); a single ``.parquet`` table
    is read here (as ``analyze`` always did) and cut into chunks of ``unit_trials`` whole trials
    in key order. A trial found in two single tables is refused here; one found in two dataset
    files is refused when the per-trial tables are gathered (:func:`gather_trials`).
    """
    import pyarrow.parquet as pq

    from snap_behav.io.dataset import list_dataset
    from snap_behav.io.tables import read_trajectories

    if int(unit_trials) < 1:
        raise UsageError(f"--unit-trials: expected at least 1, got {unit_trials}")
    out = AnalysisInputs()
    want = tuple(tasks) if tasks else None
    seen: dict[tuple, str] = {}
    for f in map(Path, files):
        if f.is_dir():
            dfiles, meta = list_dataset(f)
            for df in dfiles:
                lay = df.partition.get("layout")
                names = {lay} if lay is not None else set(
                    pq.read_table(df.path, columns=["layout"]).column(0).unique().to_pylist())
                out.layouts |= {str(x) for x in names}
                _block(meta, names, out.scales)
                out.fingerprint.append(_stat(df.path))
                rel = df.path.relative_to(f.resolve()) if df.path.is_absolute() else df.path
                out.units.append(Unit(unit_key("file", *_stat(df.path), want),
                                      f"file {f / rel}", AnalysisPayload(str(f / rel), df,
                                                                         tasks=want)))
            continue
        samples, _, meta = read_trajectories(f)
        out.fingerprint.append(_stat(f))
        names = set(samples["layout"].unique())
        _block(meta, names, out.scales)
        out.layouts |= {str(x) for x in names}
        if want:
            samples = samples[samples["task"].isin(want)]
        if not len(samples):
            continue
        codes = samples.groupby(list(KEY), sort=True, observed=True).ngroup().to_numpy()
        keys = samples[list(KEY)].drop_duplicates()
        for k in keys.itertuples(index=False, name=None):
            if k in seen:
                raise SchemaError(f"trial {dict(zip(KEY, k, strict=True))} is also in "
                                  f"{seen[k]}; expected each trial in one file only",
                                  source=f, field="trial")
            seen[k] = str(f)
        chunk = codes // int(unit_trials)
        order = np.argsort(chunk, kind="stable")
        bounds = np.flatnonzero(np.diff(chunk[order])) + 1
        for c, rows in enumerate(np.split(order, bounds)):
            part = samples.iloc[np.sort(rows)].reset_index(drop=True)
            out.units.append(Unit(unit_key("table", *_stat(f), c, unit_trials, want),
                                  f"file {f} trials {c * unit_trials}-"
                                  f"{c * unit_trials + part[list(KEY)].drop_duplicates().shape[0]}",
                                  AnalysisPayload(str(f), samples=part, tasks=want)))
    return out


def unit_samples(p: AnalysisPayload) -> pd.DataFrame:
    """The samples of one analysis unit (read and checked on the worker for a dataset file)."""
    if p.file is not None:
        from snap_behav.io.dataset import read_dataset_file

        s = read_dataset_file(p.file)[0]
    else:
        s = p.samples
    if p.tasks:
        s = s[s["task"].isin(p.tasks)].reset_index(drop=True)
    return s


def analysis_kernel(venues, config, p: AnalysisPayload) -> dict[str, pd.DataFrame | None]:
    """One unit's per-trial table (:func:`~snap_behav.analysis.pipeline.per_trial`)."""
    from snap_behav.analysis.pipeline import per_trial

    s = unit_samples(p)
    if not len(s):
        return {"trials": None}
    missing = sorted(set(s["layout"].unique()) - set(venues))  # not set() of every sample
    if missing:
        raise UsageError(f"{p.name}: names layout(s) {missing}, not given to the analysis")
    return {"trials": per_trial(s, venues, config, source=p.name)}


def select_kernel(p: tuple[AnalysisPayload, pd.DataFrame]) -> dict[str, pd.DataFrame | None]:
    """The samples of the trials ``keys`` of one unit (for the figures and the pairs)."""
    payload, keys = p
    s = unit_samples(payload)
    have = pd.MultiIndex.from_frame(s[list(KEY)].astype({"trial": np.int64}))
    want = pd.MultiIndex.from_frame(keys[list(KEY)].astype({"trial": np.int64}))
    return {"samples": s[have.isin(want)].reset_index(drop=True)}


def gather_trials(units: Sequence[Unit], store) -> tuple[pd.DataFrame, np.ndarray]:
    """The per-trial tables of the units, in key order, and the unit (position) of each row.

    Raises
    ------
    SchemaError
        A trial in two units (two files of a dataset), naming both.
    UsageError
        No trial at all.
    """
    parts = []
    for i, u in enumerate(units):
        t = store.load(u.key)["trials"]
        if t is not None and len(t):
            t["_unit"] = i
            parts.append(t)
    if not parts:
        raise UsageError("the inputs hold no trials to analyse (after --tasks)")
    trials = pd.concat(parts, ignore_index=True)
    dup = trials.duplicated(list(KEY), keep=False).to_numpy()
    if dup.any():
        rows = trials[dup].sort_values(list(KEY), kind="mergesort")
        k = tuple(rows.iloc[0][list(KEY)])
        a, b = (units[int(x)].payload.name for x in rows["_unit"].iloc[:2])
        raise SchemaError(f"trial {dict(zip(KEY, k, strict=True))} is also in {b}; expected "
                          "each trial in one file only", source=a, field="trial")
    trials = trials.sort_values(list(KEY), kind="mergesort").reset_index(drop=True)
    unit_of = trials.pop("_unit").to_numpy()
    return trials, unit_of


def figure_rows(trials: pd.DataFrame, limit: int = FIGURE_TRIALS) -> np.ndarray:
    """Rows of the trials drawn in the figures: the first ``limit`` by key of each (layout,
    task, source)."""
    rank = trials.groupby(["layout", "task", "source"], sort=False).cumcount().to_numpy()
    return np.flatnonzero(rank < limit)


def selection_units(units: Sequence[Unit], trials: pd.DataFrame, unit_of: np.ndarray,
                    rows: np.ndarray) -> list[Unit]:
    """One unit per analysis unit holding some of ``rows``: its payload and those keys."""
    rows = np.unique(rows)
    out = []
    for i in np.unique(unit_of[rows]):
        sel = rows[unit_of[rows] == i]
        keys = trials.iloc[sel][list(KEY)].reset_index(drop=True)
        digest = hashlib.sha256(pd.util.hash_pandas_object(keys, index=False).to_numpy()
                                .tobytes()).hexdigest()[:12]
        u = units[int(i)]
        out.append(Unit(f"{u.key}-sel-{digest}", f"{u.label} (figure and pair trials)",
                        (u.payload, keys)))
    return out


# --------------------------------------------------------------------------------- rollouts


@dataclass(frozen=True, eq=False)
class RolloutPayload:
    """One task of one plan, ``n`` agents in one batch.

    Attributes
    ----------
    plan
        Venue name (a key of the shared venues mapping).
    task
        Task id.
    n, seed
        Agents and seed (:func:`~snap_behav.agent.simulate.simulate_agents`).
    sim
        :class:`~snap_behav.agent.simulate.SimConfig`.
    controller
        Key of the shared controllers mapping (``None``: the shipped one).
    starts
        ``simulate --like``: this task's ``(x, y, subject, trial)`` starts.
    metrics
        Also return the trial metrics (:func:`~snap_behav.analysis.metrics.trial_metrics`)
        of the rollouts (``evaluate`` and ``sweep``).
    samples
        Return the trajectories (``simulate`` and ``sweep``); else the trials only.
    """

    plan: str
    task: str
    n: int
    seed: int
    sim: Any
    controller: str | None = None
    starts: tuple | None = None
    metrics: bool = False
    samples: bool = True


_PLANS: list[str] = []


def _bound_caches(plan: str) -> None:
    """Keep the maps and worlds of at most :data:`PLANS_IN_MEMORY` plans in this process."""
    from snap_behav.agent.simulate import clear_caches

    if plan in _PLANS:
        return
    if len(_PLANS) >= PLANS_IN_MEMORY:
        clear_caches()
        _PLANS.clear()
    _PLANS.append(plan)


def rollout_kernel(venues, controllers, p: RolloutPayload) -> dict[str, pd.DataFrame | None]:
    """Run one task's batch: its trajectories, trials (and metrics) tables."""
    from snap_behav.agent.simulate import simulate_agents

    venue = venues[p.plan]
    _bound_caches(venue.name)
    task = venue.task(p.task)
    starts = {task.id: list(p.starts)} if p.starts else None
    samples, trials = simulate_agents(venue, [task], n=p.n, seed=p.seed, config=p.sim,
                                      controller=(controllers or {}).get(p.controller),
                                      starts=starts)
    out: dict[str, pd.DataFrame | None] = {"trials": trials}
    if p.metrics:
        from snap_behav.analysis.metrics import trial_metrics

        out["metrics"] = trial_metrics(samples, {venue.name: venue},
                                       source=f"{venue.name} {p.sim.source}")
    out["samples"] = samples if p.samples else None
    return out


def rollout_units(venue, tasks, n: int, seed: int, sim, *, controller: str | None = None,
                  starts: Mapping[str, Sequence] | None = None, metrics: bool = False,
                  samples: bool = True, label: str = "") -> list[Unit]:
    """One unit per task (in the order given)."""
    out = []
    for t in tasks:
        like = tuple(tuple(s) for s in starts[t.id]) if starts and t.id in starts else None
        key = unit_key("roll", venue.name, t.id, sim.source, seed, n,
                       hashlib.sha256(repr((sim, controller, like, metrics, samples)).encode())
                       .hexdigest()[:12])
        out.append(Unit(key, f"{label}plan {venue.name} task {t.id} seed {seed}",
                        RolloutPayload(venue.name, t.id, n, seed, sim, controller, like,
                                       metrics, samples)))
    return out
