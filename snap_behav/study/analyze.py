"""``analyze`` on work units: per-trial tables from units (either engine), statistics and tables
from the per-trial table, figures from a bounded set of trials.

Memory: a worker holds one unit's samples at a time; this process holds the per-trial table (one
row per trial), the samples of the trials the figures and the between-source pairs need, and the
statistics' streaming summaries (the bootstrap draws its resamples in blocks).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.io.tables import KEY
from snap_behav.study.engine import EngineConfig, PartialStore, engine_session, run_units
from snap_behav.study.kernels import (
    AnalysisInputs,
    analysis_kernel,
    figure_rows,
    gather_trials,
    select_kernel,
    selection_units,
)


def analyse_units(inputs: AnalysisInputs, venues: Mapping, out: str | Path, config, *,
                  engine: EngineConfig = EngineConfig(), provenance: Sequence[str] = (),
                  fingerprint: dict | None = None):
    """Analyse the units of :func:`~snap_behav.study.kernels.plan_analysis` and write ``out``.

    Returns the :class:`~snap_behav.analysis.pipeline.AnalysisResult` (files under ``out``),
    the same, byte for byte, under both engines. ``out`` appears only when complete; finished
    units wait in ``out.partial/`` (``engine.resume`` continues from them).
    """
    from snap_behav.analysis.pipeline import SOURCE_PAIRS, summarise, write_analysis
    from snap_behav.analysis.similarity import draw_source_pairs, pair_similarity, trial_curves
    from snap_behav.io.safe import atomic_dir, check_replaceable
    from snap_behav.study.figures import write_figures

    out = Path(out)
    check_replaceable(out)
    fp = {"command": "analyze", "inputs": inputs.fingerprint, "config": repr(config),
          "units": [u.key for u in inputs.units], **(fingerprint or {})}
    store = PartialStore(out, fp, resume=engine.resume)
    clock = _Clock()
    with engine_session(engine) as session:
        clock.lap("start_s")
        run_units(session, analysis_kernel, inputs.units, store, shared=(venues, config),
                  desc="analyze")
        clock.lap("units_s")
        trials, unit_of = gather_trials(inputs.units, store)
        clock.lap("gather_s")
        rows = [figure_rows(trials)] if config.figures else []
        groups = []
        if config.similarity:
            groups = draw_source_pairs(trials[list(KEY)], max_pairs=SOURCE_PAIRS,
                                       seed=config.seed)
            rows += [g[4].ravel() for g in groups]
        sel_units = selection_units(inputs.units, trials, unit_of,
                                    np.concatenate(rows) if rows else np.zeros(0, np.int64))
        run_units(session, select_kernel, sel_units, store, desc="analyze (figure trials)")
        ran = dict(session.ran)
        clock.lap("select_s")
        if hasattr(session.client, "run"):  # the workers' own CPU seconds (dask engine)
            clock.workers_cpu_s = session.client.run(_cpu_seconds)
    parts = [store.load(u.key)["samples"] for u in sel_units]
    picked = (pd.concat(parts, ignore_index=True) if parts
              else trials.iloc[0:0][list(KEY)].assign(t=[], x=[], y=[]))
    sources_sim = None
    if config.similarity:
        pk, curves = trial_curves(picked, config.similarity_step) if len(picked) else (
            pd.DataFrame(columns=list(KEY)), [])
        at = {k: i for i, k in enumerate(pk.astype({"trial": np.int64})
                                         .itertuples(index=False, name=None))}
        keys = list(trials[list(KEY)].itertuples(index=False, name=None))
        sources_sim = pair_similarity(groups, lambda r: curves[at[keys[r]]])
    clock.lap("pairs_s")
    res = summarise(trials, config, sources_sim)
    clock.lap("summarise_s")
    fig = picked
    if config.figures and len(picked):
        want = pd.MultiIndex.from_frame(trials.iloc[figure_rows(trials)][list(KEY)])
        fig = picked[pd.MultiIndex.from_frame(picked[list(KEY)]).isin(want)]
        fig = fig.sort_values([*KEY, "t"], kind="mergesort").reset_index(drop=True)
    with atomic_dir(out) as tmp:
        write_analysis(res, tmp, config, provenance=provenance)
        if config.figures:
            write_figures(fig, venues, res, Path(tmp) / "figures", config)
        res.files = {k: out / Path(p).resolve().relative_to(Path(tmp).resolve())
                     for k, p in res.files.items()}
    store.remove()
    clock.lap("write_s")
    res.workers = ran  # units run per worker (this call)
    res.timings = clock.as_dict()  # wall seconds per phase, CPU seconds (benchmarks)
    return res


def _cpu_seconds() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


class _Clock:
    """Wall seconds of each phase of :func:`analyse_units` and this process's CPU seconds."""

    def __init__(self) -> None:
        import time

        self._time = time
        self._t = time.perf_counter()
        self._c = time.process_time()
        self.laps: dict[str, float] = {}
        self.workers_cpu_s: dict = {}

    def lap(self, name: str) -> None:
        """Record the wall seconds since the previous lap (or the start) under ``name``."""
        now = self._time.perf_counter()
        self.laps[name] = now - self._t
        self._t = now

    def as_dict(self) -> dict:
        """The laps, this process's CPU seconds since the start and the workers' CPU seconds."""
        return {**self.laps, "driver_cpu_s": self._time.process_time() - self._c,
                "workers_cpu_s": dict(self.workers_cpu_s)}

def analysis_venues(specs: Sequence[str], inputs: AnalysisInputs) -> dict:
    """``layout id -> Venue`` for every layout the tables of ``inputs`` name: the ``specs``
    given (``--layout``: shipped name, file or folder, ``magellan:A[:BLOCK_M]``; a MAGELLAN
    spec without a scale takes the one its tables were imported with), then the shipped layouts
    and MAGELLAN towns the tables name. Refuses a spec the tables do not name and a layout that
    is neither shipped nor given.

    Examples
    --------
    >>> inputs = plan_analysis([Path("agents.parquet")], None, 5000)   # doctest: +SKIP
    >>> analysis_venues(["deepmind"], inputs)                          # doctest: +SKIP
    {'deepmind': Venue(...)}
    """
    from snap_behav.catalog import load_venue, shipped_names
    from snap_behav.errors import UsageError
    from snap_behav.humans.magellan import load_any_venue, parse_town_spec, town_venue

    scales = inputs.scales
    venues = {}
    named = inputs.layouts
    for spec in specs:
        v = load_any_venue(spec, block_m=_scale_of(spec, scales))
        if v.name not in named:
            raise UsageError(f"--layout {spec}: the tables hold no trials on layout '{v.name}' "
                             f"(they name {sorted(named)})")
        venues[v.name] = v
    for name in sorted(named):
        if name not in venues and name in shipped_names():
            venues[name] = load_venue(name)
        elif name not in venues and parse_town_spec(name) is not None:
            venues[name] = town_venue(name, scales.get(name))  # MAGELLAN: shipped towns
    missing = sorted(named - set(venues))
    if missing:
        raise UsageError(f"the tables name layout(s) {missing}, which are neither shipped nor "
                         f"given with --layout (given: {sorted(venues)})")
    return venues


def _scale_of(spec: str, scales: dict[str, float]) -> float | None:
    """The tables' metres per block for a MAGELLAN spec without its own (``magellan:A``)."""
    from snap_behav.humans.magellan import parse_town_spec

    parsed = parse_town_spec(spec)
    return None if parsed is None else scales.get(f"magellan-{parsed[0]}")


def load_tables(files: list[Path], scales: dict[str, float] | None = None):
    """Read and concatenate trajectories tables; refuse a trial present in two files.

    ``scales``, if given, receives the metres per block of each MAGELLAN layout the tables name
    (recorded by ``import --source magellan`` as ``magellan_block_m``)."""
    import pandas as pd

    from snap_behav.errors import SchemaError
    from snap_behav.io.tables import KEY, read_trajectories

    parts, seen = [], {}
    for f in files:
        samples, _, meta = read_trajectories(f)
        block = meta.get("magellan_block_m")
        if scales is not None and isinstance(block, int | float) and not isinstance(block, bool):
            for name in samples["layout"].unique():
                if str(name).startswith("magellan-"):
                    scales[str(name)] = float(block)
        keys = samples[list(KEY)].drop_duplicates()
        for k in keys.itertuples(index=False, name=None):
            if k in seen:
                raise SchemaError(f"trial {dict(zip(KEY, k, strict=True))} is also in {seen[k]}; "
                                  "expected each trial in one file only", source=f, field="trial")
            seen[k] = str(f)
        parts.append(samples)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
