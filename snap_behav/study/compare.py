"""``compare`` and ``reproduce``: humans + SNAP agents -> analysis -> tables, figures, report.

A study: it sits above humans, agent, analysis, plots and report, so it may import them all;
the CLI commands ``snap-behav compare`` / ``reproduce`` and the notebooks call it. It
orchestrates only: loading is the humans package's, simulation the agent package's, every
metric and table the analysis package's (:func:`snap_behav.analysis.pipeline.run_analysis`),
every figure the plots package's (asked for by :mod:`snap_behav.study.figures`), and the
report's HTML / PDF / manifest the report package's (:mod:`snap_behav.report`).

Everything is written into a temporary folder beside ``out`` that is renamed onto ``out`` only
when complete (:func:`snap_behav.io.safe.atomic_dir`): an interrupted run leaves no ``out``.

Output layout::

    out/tables/            Table 2, Table 3, rates, statistics (CSV, Markdown, LaTeX)
    out/figures/           trajectory figures and distributions (PNG, SVG, PDF)
    out/trials.parquet     per-trial metrics (the analysis's)
    out/trajectories/      the agents' trajectories table when simulated here (and imported
                           humans when raw logs were given)
    out/report.html        self-contained report; out/report.pdf the same content
    out/manifest.json      version, seeds, parameters, input sha256, synthetic flags, fixed time
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.catalog import Venue, load_venue
from snap_behav.errors import InputError, UsageError
from snap_behav.io.checks import ON_ERROR_DEFAULT
from snap_behav.io.jsonable import jsonable
from snap_behav.io.safe import atomic_dir, safe_child, safe_filename
from snap_behav.io.tables import read_trajectories, write_trajectories
from snap_behav.layouts.tasks import Task
from snap_behav.report.build import (
    build_report,
    headline_lines,
    tables_from_analysis,
    write_report,
)
from snap_behav.report.caveats import CaveatInputs, agent_goal_shortfalls, data_caveats
from snap_behav.report.manifest import InputRecord, Manifest, sha256_file

log = logging.getLogger(__name__)

#: Agents per task in the paper's behavioural study (SNAP paper, section 5: 100 episodes per task).
PAPER_N_AGENTS = 100
#: The layouts of the paper's behavioural study (section 5).
PAPER_LAYOUTS = ("deepmind", "fep")

AnalysisFn = Callable[..., Any]
SimulateFn = Callable[..., tuple[pd.DataFrame, pd.DataFrame | None]]


@dataclass(frozen=True)
class Side:
    """One side of a comparison (humans or agents) as loaded: samples, trials, provenance."""

    samples: pd.DataFrame
    trials: pd.DataFrame | None
    inputs: tuple[InputRecord, ...]
    parameters: dict[str, Any] = field(default_factory=dict)
    seeds: dict[str, int] = field(default_factory=dict)
    import_result: Any = None   # humans.importer.ImportResult when raw logs were imported
    simulated: bool = False     # agents simulated in this run (their parameters are ours)
    #: ``(layout, task) -> "human"`` where agents started at the human trials' own first
    #: samples, ``"task"`` where at the task's start (simulated agents only)
    starts: dict[tuple[str, str], str] = field(default_factory=dict)
    #: ``(layout, task) -> (moved, skipped, largest move in m)``: human starts off the free
    #: training grid moved onto it or skipped (``starts_like``; simulated agents only)
    start_adjustments: dict[tuple[str, str], tuple[int, int, float]] = field(
        default_factory=dict)


@dataclass(frozen=True)
class ComparisonResult:
    """What a :func:`compare` / :func:`reproduce` run wrote."""

    out: Path
    files: tuple[Path, ...]
    manifest: dict[str, Any]
    seconds: float
    #: ``(layout, task, percent, n)`` where fewer than 95% of the agents reached the goal
    agent_shortfalls: tuple[tuple[str, str, float, int], ...] = ()
    #: one line per compared task whose door change changes nothing (``Venue.warnings``)
    task_warnings: tuple[str, ...] = ()


class _Progress:
    """A tqdm bar over the named steps of a run (silent with ``quiet``)."""

    def __init__(self, steps: Sequence[str], quiet: bool) -> None:
        from tqdm.auto import tqdm

        # a bar on a terminal; on a log (CI, `make demo > log`) one plain line per step instead
        self.plain = not quiet and not sys.stderr.isatty()
        self.n, self.k = len(steps), 0
        self.bar = tqdm(total=len(steps), disable=quiet or self.plain, unit="step", leave=False,
                        bar_format="{desc:<34} {bar} {n_fmt}/{total_fmt} [{elapsed}]")

    def step(self, name: str) -> None:
        """Announce step ``name`` (the bar's label, or one plain line on a log) and log it."""
        self.k += 1
        if self.plain:
            print(f"[{self.k}/{self.n}] {name}", file=sys.stderr, flush=True)
        self.bar.set_description_str(name)
        log.info(name)

    def done(self) -> None:
        """Advance the bar by one finished step."""
        self.bar.update(1)

    def close(self) -> None:
        """Close the bar."""
        self.bar.close()


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------
def read_side(paths: Sequence[str | Path], role: str) -> Side:
    """Read one or more trajectories tables (``X.parquet`` with optional ``X.trials.parquet``)."""
    if not paths:
        raise UsageError(f"no {role} file given")
    samples, trials, inputs, seeds = [], [], [], {}
    for p in paths:
        p = Path(p)
        if not p.exists():
            raise UsageError(f"{role} file not found: {p}")
        if p.suffix.lower() != ".parquet" and not p.is_dir():  # a folder: a dataset
            raise InputError("expected a trajectories table (.parquet); for raw logs pass a "
                             "column mapping with --mapping", source=p)
        s, t, meta = read_trajectories(p)
        samples.append(s)
        if t is not None:
            trials.append(t)
        synthetic = bool(s["synthetic"].any()) if len(s) else False
        note = f"{s[['subject']].drop_duplicates().shape[0]} subjects, {len(s)} samples"
        if "seed" in meta:
            seeds[f"{role}:{p.name}"] = int(meta["seed"])
            note += f", generated with seed {meta['seed']}"
        if meta.get("kind") == "synthetic-cohort":  # which parameter set made the cohort
            note += f", parameter set {meta.get('parameter_set', 'indoor')}"
        inputs.append(InputRecord.from_file(role, p, synthetic=synthetic, note=note))
    return Side(pd.concat(samples, ignore_index=True),
                pd.concat(trials, ignore_index=True) if trials else None,
                tuple(inputs), seeds=seeds)


def import_side(paths: Sequence[str | Path], venue: Venue, mapping: str | Path,
                on_error: str = ON_ERROR_DEFAULT,
                max_quarantined_share: float | None = None) -> Side:
    """Import raw logs through the humans importer (a column mapping) into a trajectories table.

    Refused (before any agent runs) when no row was kept or more than
    ``max_quarantined_share`` of the rows were quarantined
    (:data:`snap_behav.humans.importer.MAX_QUARANTINED_SHARE` when None).

    The imported table, its validation report and any quarantined rows are written into the
    output folder's ``trajectories/`` by :func:`compare`.
    """
    from snap_behav.humans.importer import (
        MAX_QUARANTINED_SHARE,
        import_logs,
        require_kept_rows,
        require_quarantine_share,
    )
    from snap_behav.humans.readers import expand_files

    result = import_logs([str(p) for p in paths], venue, mapping, on_error=on_error)
    require_kept_rows(result)
    share = MAX_QUARANTINED_SHARE if max_quarantined_share is None else max_quarantined_share
    require_quarantine_share(result, share)
    files = expand_files([str(p) for p in paths])
    synthetic = bool(result.samples["synthetic"].any())
    inputs = [InputRecord.from_file("humans (raw log)", p, synthetic=synthetic,
                                    note=f"imported with mapping {mapping}") for p in files]
    mp = Path(str(mapping))
    if mp.is_file():
        inputs.append(InputRecord.from_file("column mapping", mp))
    totals = result.report.get("totals", {})
    params = {"mapping": str(mapping), "on_error": on_error, "max_quarantined_share": share,
              **{f"rows {k}": v for k, v in totals.items() if isinstance(v, int | float)}}
    return Side(result.samples, result.trials, tuple(inputs), parameters=params,
                import_result=result)


def _for_venue(side: Side, venue: Venue, tasks: Sequence[Task], role: str) -> Side:
    """The part of ``side`` on ``venue``'s layout and the selected tasks; refuse an empty one."""
    s = side.samples
    layouts = sorted(s["layout"].unique().tolist())
    keep = s["layout"] == venue.name
    if not keep.any():
        raise UsageError(f"the {role} table holds no trajectories on layout '{venue.name}'; "
                         f"its layouts are {layouts}")
    ids = [t.id for t in tasks]
    keep &= s["task"].isin(ids)
    if not keep.any():
        raise UsageError(f"the {role} table holds no trajectories for tasks {ids} on layout "
                         f"'{venue.name}'; its tasks are {sorted(s['task'].unique().tolist())}")
    trials = side.trials
    if trials is not None:
        trials = trials[(trials["layout"] == venue.name) & trials["task"].isin(ids)]
    return dataclasses.replace(side, samples=s[keep].reset_index(drop=True), trials=trials)


# --------------------------------------------------------------------------------------------
# Agents
# --------------------------------------------------------------------------------------------
def _default_simulate(quiet: bool = True) -> SimulateFn:
    """The agent package's ``simulate_agents`` (the optimal SR/ARR agent of paper section 5)."""
    from snap_behav.agent.simulate import simulate_agents

    def run(venue: Venue, tasks: Sequence[Task], n: int, seed: int, *, config: Any = None,
            starts: Any = None) -> tuple[pd.DataFrame, pd.DataFrame | None]:
        return simulate_agents(venue, tuple(tasks), n=n, seed=seed, config=config,
                               starts=starts, progress=not quiet)
    return run


def default_agent_config() -> Any:
    """The default :class:`~snap_behav.agent.simulate.SimConfig` of the compared SNAP agents."""
    from snap_behav.agent.simulate import SimConfig

    return SimConfig()


def simulate_side(venue: Venue, tasks: Sequence[Task], n_agents: int, seed: int, out_dir: Path,
                  simulate: SimulateFn | None = None, config: Any = None,
                  quiet: bool = True, humans: pd.DataFrame | None = None) -> Side:
    """Simulate ``n_agents`` SNAP agents on ``tasks`` and write their table into ``out_dir``.

    With ``humans`` (their trajectories), the agents of every task whose human starts differ from
    the task's start by more than its goal radius start at those trials' own first samples
    (:func:`agent_starts`, the agent's ``simulate --like`` mode); other tasks start at the task's
    start.
    """
    if n_agents < 1:
        raise UsageError(f"--n-agents must be at least 1, got {n_agents}")
    fn = simulate or _default_simulate(quiet)
    if config is None and simulate is None:
        config = default_agent_config()
    starts, how = agent_starts(venue, tasks, humans) if humans is not None else (None, {})
    adjust = ({(venue.name, t): v for t, v in starts.per_task().items()}
              if starts is not None else {})
    if starts:
        samples, trials = fn(venue, tuple(tasks), n_agents, seed, config=config, starts=starts)
    else:
        samples, trials = fn(venue, tuple(tasks), n_agents, seed, config=config)
    path = safe_child(Path(out_dir) / "trajectories", f"agents-{venue.name}", suffix=".parquet")
    write_trajectories(samples, path, trials, metadata={"seed": seed, "n_agents": n_agents,
                                                        "layout": venue.name})
    rec = InputRecord(f"agents {venue.name}", f"trajectories/{path.name}", sha256_file(path),
                      False, f"simulated here: {n_agents} SNAP agents x {len(tasks)} tasks, "
                             f"seed {seed}")
    return Side(samples, trials, (rec,), parameters=config_dict(config),
                seeds={f"agents:{venue.name}": seed}, simulated=True, starts=how,
                start_adjustments=adjust)


def human_start_offsets(venue: Venue, humans: pd.DataFrame) -> pd.DataFrame:
    """Per human trial on ``venue``: task, subject, trial, first sample and its distance (m) from
    the task's start."""
    h = humans[humans["layout"] == venue.name]
    if not len(h):
        return pd.DataFrame(columns=["task", "subject", "trial", "x", "y", "offset_m"])
    first = (h.sort_values(["task", "subject", "trial", "t"], kind="mergesort")
             .groupby(["task", "subject", "trial"], sort=True).head(1))
    known = {t.id: t for t in venue.tasks}
    first = first[first["task"].isin(known)]
    sx = first["task"].map(lambda k: known[k].start[0]).astype(float)
    sy = first["task"].map(lambda k: known[k].start[1]).astype(float)
    return first[["task", "subject", "trial", "x", "y"]].assign(
        offset_m=np.hypot(first["x"] - sx, first["y"] - sy).to_numpy()).reset_index(drop=True)


def agent_starts(venue: Venue, tasks: Sequence[Task], humans: pd.DataFrame
                 ) -> tuple[Any, dict[tuple[str, str], str]]:
    """Where the agents of each task start: the human trials' own first samples when any of
    them lies farther than the task's goal radius from the task's start, else the task's start.

    Returns the ``starts`` argument of ``simulate_agents`` (the agent package's ``starts_like``,
    the ``simulate --like`` mode, a :class:`~snap_behav.agent.simulate.LikeStarts`; only the
    tasks that need it; None when none does) and ``(layout, task) -> "human" | "task"``. A human
    first sample off the training layout's free grid starts its agents at the nearest free cell
    centre within :data:`~snap_behav.agent.simulate.START_SNAP_M` (1 m); farther ones are
    skipped; both are listed in the returned starts (``snapped``, ``skipped``), logged, and
    counted in the report's methods and caveats.
    """
    from snap_behav.agent.simulate import START_SNAP_M, starts_like

    off = human_start_offsets(venue, humans)
    how: dict[tuple[str, str], str] = {}
    need = []
    for task in tasks:
        o = off[off["task"] == task.id]
        moved = bool(len(o)) and bool((o["offset_m"] > task.goal_radius).any())
        how[(venue.name, task.id)] = "human" if moved else "task"
        if moved:
            need.append(task.id)
    if not need:
        return None, how
    h = humans[(humans["layout"] == venue.name) & humans["task"].isin(need)]
    starts = starts_like(h, venue, source="human trajectories", snap_m=START_SNAP_M,
                         skip_off_grid=True)
    for tid in need:
        if tid not in starts:
            how[(venue.name, tid)] = "task"
    if not len(starts) and not starts.skipped:
        return None, how
    return starts, how


def simulate_at_trial_starts(venue: Venue, humans: pd.DataFrame, per_trial: int, seed: int, *,
                             source: str, label: str, quiet: bool = True):
    """SNAP agents started at every human trial's first sample (the agent's ``--like`` mode):
    ``per_trial`` agents per human trial of each task of ``venue``.

    ``source`` names the humans in the starts' log lines; ``label`` opens the error when no
    trial starts within :data:`~snap_behav.agent.simulate.START_SNAP_M` of the free grid
    (``"no seek trip of magellan-A"`` -> ``"no seek trip of magellan-A starts within 1 m of
    the free grid (3 skipped)"``).

    Returns
    -------
    samples, trials, starts
        The agents' tables and the :class:`~snap_behav.agent.simulate.LikeStarts` they ran
        (``starts.per_task()``: the starts moved onto the grid or skipped).
    """
    from snap_behav.agent.simulate import START_SNAP_M, simulate_agents, starts_like

    starts = starts_like(humans, venue, source=source, snap_m=START_SNAP_M, skip_off_grid=True)
    if not len(starts):
        raise UsageError(f"{label} starts within {START_SNAP_M:g} m of the free grid "
                         f"({len(starts.skipped)} skipped)")
    tasks = tuple(t for t in venue.tasks if t.id in starts)
    n = per_trial * max(len(v) for v in starts.values())
    samples, trials = simulate_agents(venue, tasks, n=n, seed=seed, starts=starts,
                                      progress=not quiet)
    return samples, trials, starts


def _start_text(how: str, adjust: tuple[int, int, float] | None) -> str:
    """The Methods entry of one task's agent starts."""
    text = ("each human trial's own first sample (simulate --like)" if how == "human"
            else "the task's start")
    if adjust:
        moved, skipped, largest = adjust
        text += (f"; {moved} human start(s) off the free grid moved to the nearest free cell "
                 f"(up to {largest:.2f} m), {skipped} skipped (farther than the snap distance)")
    return text


def config_dict(config: Any) -> dict[str, Any]:
    """A config as the plain dict a run records (manifest ``parameters``, the Methods table).

    A config with a ``settings()`` method (:meth:`~snap_behav.agent.simulate.SimConfig.settings`)
    says itself what it records; another dataclass is recorded field by field, a dict key by
    key; anything else by its ``repr``.
    """
    if config is None:
        return {}
    if callable(getattr(config, "settings", None)):  # a config that says what it records
        return {k: jsonable(v) for k, v in config.settings().items()}
    if dataclasses.is_dataclass(config):
        return {k: jsonable(v) for k, v in dataclasses.asdict(config).items()}
    if isinstance(config, dict):
        return {k: jsonable(v) for k, v in config.items()}
    return {"config": repr(config)}


def flatten(params: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"metrics": {"tol": 1}}`` -> ``{"metrics.tol": 1}`` (for the report's Methods tables)."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, f"{key}."))
        else:
            out[key] = v
    return out


# --------------------------------------------------------------------------------------------
# Analysis and report
# --------------------------------------------------------------------------------------------
def _default_analysis() -> AnalysisFn:
    """The analysis step: the analysis package's tables, then the figures the study asks the
    plots package for (:func:`snap_behav.study.figures.analyse_and_draw`)."""
    from snap_behav.study.figures import analyse_and_draw

    return analyse_and_draw


def analysis_config(seed: int, **overrides: Any) -> Any:
    """The analysis settings of a comparison: the analysis defaults with our ``seed``."""
    from snap_behav.analysis.pipeline import AnalysisConfig

    return AnalysisConfig(seed=seed, **overrides)


def _load_venue(spec: str | Path) -> Venue:
    """:func:`snap_behav.catalog.load_venue`, plus MAGELLAN towns (``magellan:A[:BLOCK_M]``)."""
    from snap_behav.humans.magellan import load_any_venue

    return load_any_venue(str(spec))


def layout_inputs(spec: str | Path, venue: Venue) -> list[InputRecord]:
    """Hash the files a venue was loaded from (a shipped name, a layout file or a folder, a
    MAGELLAN town's file)."""
    from snap_behav.catalog import shipped_names
    from snap_behav.humans.magellan import town_file
    from snap_behav.resources import resource_dir

    s = str(spec)
    path = Path(s)
    town = town_file(s)
    if town is not None:
        path = town
    if s in shipped_names() and not path.exists():
        path = resource_dir("layouts") / s
    files = sorted(p for p in path.iterdir() if p.is_file()) if path.is_dir() else [path]
    note = "stand-in plan (approximation)" if venue.layout.approximation else ""
    return [InputRecord.from_file(f"layout {venue.name}", f, note=note,
                                  shown_as=display_path(f)) for f in files if f.exists()]


def display_path(path: str | Path) -> str:
    """Show shipped files relative to the package data, user files as given."""
    from snap_behav.resources import resource_dir

    p = Path(path).resolve()
    for kind in ("layouts", "magellan"):
        try:
            root = resource_dir(kind).resolve()
        except FileNotFoundError:
            continue
        if root in p.parents:
            return f"(shipped) {kind}/{p.relative_to(root)}"
    return str(path)


def run_comparison(
    *,
    out: Path,
    command: str,
    title: str,
    venues: Sequence[Venue],
    layout_records: Sequence[InputRecord],
    tasks: dict[str, tuple[Task, ...]],
    humans: Side,
    agents_for: Callable[[Venue, Path], Side],
    seed: int,
    parameters: dict[str, Any],
    summary_extra: Sequence[str] = (),
    caveats: Sequence[str] = (),
    analysis: AnalysisFn | None = None,
    analysis_overrides: dict[str, Any] | None = None,
    quiet: bool = False,
    extra_tables: Callable[[Path, Any], list] | None = None,
) -> ComparisonResult:
    """The one comparison run under :func:`compare`, :func:`reproduce` and
    :func:`snap_behav.study.magellan.reproduce_magellan`.

    Inside ``atomic_dir(out)``: ``agents_for(venue, tmp)`` per venue (simulate or load), the
    analysis on humans + agents, ``extra_tables(tmp, result)`` (more
    :class:`~snap_behav.analysis.tables.ResultTable` s, written by the caller), then the report
    and the manifest. ``out`` appears only when all of it succeeded.
    """
    t0 = time.perf_counter()
    task_notes = tuple(w for v in venues for tid, w in v.warnings
                       if tid in {t.id for t in tasks.get(v.name, v.tasks)})
    steps = [f"agents on {v.name}" for v in venues] + ["analysis", "report", "manifest"]
    bar = _Progress(steps, quiet)
    analysis = analysis or _default_analysis()
    try:
        with _terminate_cleanly(), atomic_dir(out) as tmp:
            agent_sides = []
            for v in venues:
                bar.step(f"agents on {v.name}")
                agent_sides.append(agents_for(v, tmp))
                bar.done()
            bar.step("analysis")
            samples = pd.concat([humans.samples] + [a.samples for a in agent_sides],
                                ignore_index=True)
            if humans.import_result is not None:
                from snap_behav.humans.importer import write_import

                write_import(humans.import_result, tmp / "trajectories" / "humans.parquet")
            cfg = analysis_config(seed, **(analysis_overrides or {}))
            result = analysis(samples, {v.name: v for v in venues}, tmp, cfg,
                              provenance=[r.path or r.role for r in humans.inputs])
            more = extra_tables(tmp, result) if extra_tables else []
            bar.done()

            bar.step("report")
            human_synthetic = bool(humans.samples["synthetic"].any())
            agent_params: dict[str, Any] = {}
            for a in agent_sides:
                agent_params.update(a.parameters)
            seeds = {"seed": seed, **humans.seeds}
            for a in agent_sides:
                seeds.update(a.seeds)
            inputs = (*layout_records, *humans.inputs,
                      *[r for a in agent_sides for r in a.inputs])
            if any(a.simulated for a in agent_sides):  # the agents ran the shipped controller
                from snap_behav.agent.policy import DEFAULT_CONTROLLER, DEFAULT_FRAME

                inputs = (*inputs, InputRecord.from_file(
                    "controller", DEFAULT_CONTROLLER,
                    note=f"shipped portable controller, applied in the {DEFAULT_FRAME} frame",
                    shown_as=f"(shipped) agent/models/{DEFAULT_CONTROLLER.name}"))
                agent_params = {**agent_params, "controller_frame": DEFAULT_FRAME}
            analysis_params = config_dict(cfg)
            params = {"run": parameters, "agent": agent_params, "analysis": analysis_params,
                      "humans": humans.parameters,
                      "tasks": {k: [t.id for t in ts] for k, ts in tasks.items()}}
            flags = {"human_synthetic": human_synthetic,
                     "stand_in_layouts": [v.name for v in venues if v.layout.approximation]}
            manifest = Manifest(command=command, seeds=seeds, parameters=params,
                                inputs=tuple(inputs), flags=flags)
            summary = [*_summary(humans.samples, [a.samples for a in agent_sides], venues),
                       *summary_extra, *headline_lines(result)]
            methods = [("Run", parameters)]
            if agent_params:
                methods.append(("SNAP agent (paper sections 3.1-3.5, 5)", flatten(agent_params)))
            start_modes = {k: v for a in agent_sides for k, v in a.starts.items()}
            start_adjust = {k: v for a in agent_sides
                            for k, v in a.start_adjustments.items()}
            if start_modes or start_adjust:
                methods.append(("Agent starts (per task)", {
                    f"{lay} {task}": _start_text(how, start_adjust.get((lay, task)))
                    for (lay, task), how in sorted(
                        {**dict.fromkeys(start_adjust, "task"), **start_modes}.items())}))
            if analysis_params:
                methods.append(("Analysis (metrics and statistics)", flatten(analysis_params)))
            if humans.parameters:
                methods.append(("Human data import", flatten(humans.parameters)))
            agent_tables = [a.trials for a in agent_sides if a.trials is not None]
            cav = CaveatInputs(
                trials=getattr(result, "trials", None),
                agent_trials=(pd.concat(agent_tables, ignore_index=True) if agent_tables
                              else None),
                layouts=[v.layout for v in venues],
                import_report=(humans.import_result.report if humans.import_result is not None
                               else None),
                rates=(result.tables["rates"].data
                       if "rates" in (getattr(result, "tables", None) or {}) else None),
                overlap_tolerance=getattr(getattr(cfg, "metrics", None), "overlap_tolerance",
                                          None),
                agents_simulated=any(a.simulated for a in agent_sides),
                agent_starts=start_modes, start_adjustments=start_adjust,
                human_trials=humans.trials, task_warnings=task_notes)
            shortfalls = tuple(agent_goal_shortfalls(cav.trials, cav.agent_trials))
            report = build_report(title=title, manifest=manifest, analysis_dir=tmp,
                                  layouts=[v.layout for v in venues],
                                  human_synthetic=human_synthetic, methods=methods,
                                  summary=summary, caveats=[*caveats, *data_caveats(cav)],
                                  tables=_with_extra(tables_from_analysis(result), more))
            write_report(report, tmp)
            bar.done()
            bar.step("manifest")
            manifest.write(tmp / "manifest.json")
            bar.done()
            files = tuple(sorted(p.relative_to(tmp) for p in tmp.rglob("*") if p.is_file()))
    finally:
        bar.close()
    return ComparisonResult(out, tuple(out / f for f in files), manifest.to_dict(),
                            time.perf_counter() - t0, shortfalls, task_notes)


@contextlib.contextmanager
def _terminate_cleanly() -> Iterator[None]:
    """Turn SIGTERM (``kill``, a CI timeout) into ``SystemExit`` while a run writes its temporary
    folder, so the folder is removed like on Ctrl-C instead of being left behind."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _with_extra(tables: list | None, extra: list) -> list | None:
    if not extra:
        return tables
    from snap_behav.report.content import describe_table

    return [*(tables or []), *(describe_table(t.name, t.data, t.caption) for t in extra)]


def _summary(humans: pd.DataFrame, agents: Sequence[pd.DataFrame],
             venues: Sequence[Venue]) -> list[str]:
    lines = []
    for v in venues:
        h = humans[humans["layout"] == v.name]
        a = pd.concat([x[x["layout"] == v.name] for x in agents], ignore_index=True)
        kind = "synthetic humans" if h["synthetic"].any() else "humans"
        n_h = h.groupby(["task", "subject", "trial"]).ngroups if len(h) else 0
        n_a = a.groupby(["task", "subject", "trial"]).ngroups if len(a) else 0
        studies = sorted(str(x) for x in h["study"].dropna().unique()) if "study" in h else []
        study = f"study {', '.join(repr(x) for x in studies)}; " if studies else ""
        lines.append(
            f"{v.name}: {h['subject'].nunique()} {kind} ({study}{n_h} trials) and "
            f"{a['subject'].nunique()} SNAP agents ({n_a} trials) on tasks "
            f"{', '.join(sorted(h['task'].unique()))}"
            + (" (stand-in plan)" if v.layout.approximation else ""))
    return lines


# --------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------
def compare(
    layout: str | Path,
    humans: Sequence[str | Path],
    out: str | Path,
    *,
    agents: Sequence[str | Path] | None = None,
    n_agents: int = PAPER_N_AGENTS,
    tasks: str | Sequence[str] | None = None,
    seed: int = 0,
    mapping: str | Path | None = None,
    on_error: str = ON_ERROR_DEFAULT,
    max_quarantined_share: float | None = None,
    agent_config: Any = None,
    quiet: bool = False,
    analysis: AnalysisFn | None = None,
    analysis_overrides: dict[str, Any] | None = None,
    simulate: SimulateFn | None = None,
    command: str | None = None,
    likeness_routes: int | None = None,
) -> ComparisonResult:
    """Compare humans with SNAP agents on one layout and write tables, figures and the report.

    Parameters
    ----------
    layout
        Shipped layout name, layout file or folder (:func:`snap_behav.catalog.load_venue`).
    humans
        Trajectories tables (``.parquet``), or raw logs when ``mapping`` is given.
    out
        Output folder (replaced atomically; see module docstring).
    agents
        Agent trajectories tables; when None, ``n_agents`` agents are simulated with ``seed``.
    n_agents
        Agent instances, each running every task once (paper section 5: 100).
    tasks
        Comma-separated task ids (or a list); all the layout's tasks when None.
    seed
        Seed of the agents' simulation and of the analysis's bootstrap.
    mapping, on_error
        Column mapping and error policy for raw logs (the humans importer's).
    max_quarantined_share
        Raw logs: refuse the run when more than this share of the rows is quarantined
        (default :data:`snap_behav.humans.importer.MAX_QUARANTINED_SHARE`).
    analysis, simulate
        Replace the analysis step (:func:`snap_behav.study.figures.analyse_and_draw`: the
        analysis's tables, then the figures) / the agent's
        ``simulate_agents`` (for tests and experiments; the defaults are the package's).
    analysis_overrides
        Fields of :class:`snap_behav.analysis.pipeline.AnalysisConfig` to change (e.g.
        ``{"n_boot": 1000}``); ``seed`` is always ``seed``.
    likeness_routes
        When given, the report's human-likeness section (:func:`likeness_tables`): each human
        trial scored against this many SNAP routes and the A* route (issue 19); off when None.

    Examples
    --------
    The shipped synthetic cohort of ``deepmind`` against 5 simulated agents on task T1 (the
    simulation and the report take about half a minute, so the call is skipped under doctest):

    >>> import tempfile
    >>> from pathlib import Path
    >>> from snap_behav.study.compare import compare, shipped_cohort
    >>> shipped_cohort("deepmind").name
    'synthetic-deepmind.parquet'
    >>> with tempfile.TemporaryDirectory() as tmp:  # doctest: +SKIP
    ...     result = compare("deepmind", [shipped_cohort("deepmind")], Path(tmp) / "cmp",
    ...                      n_agents=5, tasks="T1", seed=0, quiet=True)
    ...     print(sorted(p.name for p in result.files if p.suffix in (".html", ".json")))
    ['manifest.json', 'report.html']
    """
    out = Path(out)
    venue = _load_venue(layout)
    selected = venue.select(list(tasks) if isinstance(tasks, list | tuple) else tasks)
    if mapping is not None:
        side = import_side(humans, venue, mapping, on_error, max_quarantined_share)
    else:
        side = read_side(humans, "humans")
    side = _for_venue(side, venue, selected, "humans")
    if agents:
        agent_side = _for_venue(read_side(agents, "agents"), venue, selected, "agents")

        def agents_for(v: Venue, tmp: Path) -> Side:
            return agent_side
    else:
        def agents_for(v: Venue, tmp: Path) -> Side:
            return simulate_side(v, selected, n_agents, seed, tmp, simulate, agent_config,
                                 quiet, humans=side.samples)

    params = {"layout": venue.name, "tasks": ",".join(t.id for t in selected), "seed": seed,
              "n_agents": n_agents if not agents else "from file",
              "agent speed (m/s)": 1.0}
    extra = None
    if likeness_routes is not None:
        params["likeness routes per model"] = likeness_routes
        made: list[Side] = []
        inner = agents_for

        def agents_for(v: Venue, tmp: Path) -> Side:  # noqa: F811 - keeps the side for below
            made.append(inner(v, tmp))
            return made[-1]

        def extra(tmp: Path, result: Any) -> list:
            return likeness_tables(side.samples, made, {venue.name: venue}, likeness_routes,
                                   seed, tmp / "tables")
    return run_comparison(
        out=out, command=command or "compare", title=f"Humans vs SNAP agents: {venue.name}",
        venues=[venue], layout_records=layout_inputs(layout, venue),
        tasks={venue.name: selected}, humans=side, agents_for=agents_for, seed=seed,
        parameters=params, analysis=analysis, analysis_overrides=analysis_overrides, quiet=quiet,
        extra_tables=extra)


def likeness_tables(humans: pd.DataFrame, agent_sides: Sequence[Side],
                    venues: dict[str, Venue], n_routes: int, seed: int,
                    folder: Path | None = None) -> list:
    """The human-likeness section of a comparison (issue 19): every human trial scored against
    ``n_routes`` SNAP routes on its own start and goal and against the A* route
    (:func:`snap_behav.analysis.likeness.likeness`: energy score, Frechet and DTW), as two
    :class:`~snap_behav.analysis.tables.ResultTable` s (``likeness_summary``,
    ``likeness_difference``), written to ``folder`` when given. The report only renders them.
    """
    from snap_behav.analysis.likeness import LikenessConfig, astar_routes, likeness
    from snap_behav.analysis.tables import ResultTable
    from snap_behav.analysis.writers import write_result_table

    agents = pd.concat([with_like(a) for a in agent_sides], ignore_index=True)
    people = humans[humans["source"] == "human"] if "source" in humans else humans
    cfg = LikenessConfig(n_routes=n_routes, seed=seed, n_boot=2000)
    res = likeness(people, {"snap": agents[agents["source"] != "human"],
                            "astar": astar_routes(people, venues)}, venues, cfg)
    n_part = int(people["subject"].nunique())
    summary = res.summary.assign(win_pct=100.0 * res.summary["win_share"]).drop(
        columns="win_share")
    tabs = [ResultTable(
        "likeness_summary", summary,
        f"Energy score (m, lower is better) of each model's routes against each person's route "
        f"(discrete Frechet and DTW on routes resampled every {cfg.step_m:g} m, cut at the goal "
        f"radius), {res.scores.attrs.get('n_routes', n_routes)} routes per model (A*: its one "
        "route repeated); mean over the trials every model scored; win_pct: share of trials "
        "where the model scored best (ties split).")]
    if len(res.difference):
        diff = res.difference.copy()
        tabs.append(ResultTable(
            "likeness_difference", diff,
            f"Paired difference SNAP - A* of the per-participant mean scores (negative: SNAP "
            f"predicts people's routes better), with a percentile bootstrap over participants "
            f"and a t interval on participant means; {n_part} participants give "
            f"{int(diff['boot_distinct_resamples'].iloc[0])} distinct bootstrap resamples "
            "(with fewer than about 20 participants read the t interval)."))
    if folder is not None:
        for t in tabs:
            write_result_table(t, folder)
    return tabs


def with_like(side: Side) -> pd.DataFrame:
    """An agent side's samples with ``like_subject`` / ``like_trial`` from its trials table."""
    from snap_behav.analysis.likeness import with_like_columns

    return with_like_columns(side.samples, side.trials)


def shipped_cohort(layout: str) -> Path:
    """Path of the shipped synthetic cohort of ``layout`` (``data/cohorts/synthetic-L.parquet``)."""
    from snap_behav.resources import resource_dir

    try:
        root = resource_dir("cohorts")
    except (KeyError, FileNotFoundError):
        raise UsageError("the shipped synthetic cohorts (data/cohorts) are not installed") from None
    path = root / safe_filename(f"synthetic-{layout}", suffix=".parquet")
    if not path.exists():
        raise UsageError(f"no shipped synthetic cohort for layout '{layout}' ({path.name}); run "
                         f"snap-behav synth-humans --layout {layout} --out FILE")
    return path


def reproduce(
    out: str | Path,
    *,
    n_agents: int = PAPER_N_AGENTS,
    seed: int = 0,
    layouts: Sequence[str] = PAPER_LAYOUTS,
    tasks: str | None = None,
    quiet: bool = False,
    analysis: AnalysisFn | None = None,
    analysis_overrides: dict[str, Any] | None = None,
    simulate: SimulateFn | None = None,
    command: str | None = None,
) -> ComparisonResult:
    """The paper's behavioural study (section 5) on ``deepmind`` and ``fep``.

    Humans are the shipped SYNTHETIC cohorts (27 participants x 5 tasks); agents are ``n_agents``
    SNAP agents per task (100 in the paper). Tables 2-3 stand beside the paper's numbers.

    Examples
    --------
    A small rerun (5 agents per task instead of 100; too slow for a doctest, so skipped):

    >>> import tempfile
    >>> from pathlib import Path
    >>> from snap_behav.study.compare import reproduce
    >>> with tempfile.TemporaryDirectory() as tmp:  # doctest: +SKIP
    ...     result = reproduce(Path(tmp) / "paper", n_agents=5, seed=0, quiet=True)
    ...     print((result.out / "report.html").exists())
    True
    """
    venues = [load_venue(name) for name in layouts]
    selected = {v.name: v.select(tasks) for v in venues}
    cohort_sides = []
    for v in venues:
        side = read_side([shipped_cohort(v.name)], "humans")
        side = dataclasses.replace(side, inputs=tuple(
            dataclasses.replace(r, path=_display_path_cohort(r.path)) for r in side.inputs))
        cohort_sides.append(_for_venue(side, v, selected[v.name], "humans"))
    humans = Side(pd.concat([s.samples for s in cohort_sides], ignore_index=True),
                  None, tuple(r for s in cohort_sides for r in s.inputs),
                  seeds={k: val for s in cohort_sides for k, val in s.seeds.items()})

    def agents_for(v: Venue, tmp: Path) -> Side:
        return simulate_side(v, selected[v.name], n_agents, seed, tmp, simulate, quiet=quiet,
                             humans=humans.samples)

    params = {"study": "paper (section 5)", "layouts": ",".join(layouts), "seed": seed,
              "n_agents per task": n_agents, "agent speed (m/s)": 1.0}
    summary = ["Reproduces the SNAP paper's behavioural study (section 5): Tables 2-3, the "
               "detour and shortcut rates and the trajectory figures, beside the paper's numbers."]
    return run_comparison(
        out=Path(out), command=command or "reproduce",
        title="SNAP behavioural study (paper section 5), reproduced", venues=venues,
        layout_records=[r for n, v in zip(layouts, venues, strict=True)
                        for r in layout_inputs(n, v)],
        tasks=selected, humans=humans, agents_for=agents_for, seed=seed, parameters=params,
        summary_extra=summary, analysis=analysis, analysis_overrides=analysis_overrides,
        quiet=quiet)


def _display_path_cohort(path: str | None) -> str | None:
    if path is None:
        return None
    return f"(shipped) data/cohorts/{Path(path).name}"
