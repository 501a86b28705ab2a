"""MAGELLAN taxi-driver data (Manning et al. 2014): towns as layouts, seek trips as trials.

Real human wayfinding data: participants drove a taxi through 8 virtual towns (6 x 6 city
blocks, one building per block), picked up passengers ("forage") and drove each to a named
store ("seek"). Source: Manning, Lew, Li, Sekuler & Kahana (2014), "MAGELLAN: a cognitive
map-based model of human wayfinding", J Exp Psychol Gen 143(3):1314-1330; pre-processed data of the
Contextual Dynamics Laboratory (ContextLab/magellan_data), MIT licence. Four participants and all
8 towns ship in ``data/magellan/`` (see its ABOUT.md).

How the data become our tables
------------------------------
Town -> :class:`~snap_behav.layouts.model.Layout` ``magellan-<town>``
    Streets run along the integer lines ``x = 0..6`` and ``y = 0..6`` (blocks). The walkable area
    is those lines buffered by ``street_half_width`` (0.45 block: drivers keep to lanes, and real
    samples lie up to about 0.44 block off a street's centre line, so a narrower street would
    flag real data as inside walls); what is left of each block is a solid building. Stores are
    named points. Metres come from ``block_m`` (see *Scale*).
(town, delivery) -> :class:`~snap_behav.layouts.tasks.Task` ``D01`` .. ``D15``
    The target order is the same for every participant, so each task has one trial per
    participant. Town files number deliveries from 1; participant files from 0: task ``D<k>`` is
    participant delivery ``k - 1``, and the importer checks that the participant's target is the
    town's store for delivery ``k``. The task's goal is a street point just south of the store's
    building (0.1 block from its centre), with a goal radius of 0.55 block, which contains every
    seek trip's end (measured: at most 0.444 block from the store's centre). The start is **per
    trial** (the trip's first valid seek sample) and lives in the trajectories; ``Task.start`` is
    that of the first participant loaded (sorted by id), a representative only.
Seek trip -> trial
    ``trial = 1``; ``t`` = seconds since the trip's first valid sample (the participant file's
    index is wall-clock milliseconds); heading: degrees counter-clockwise from north -> our
    radians counter-clockwise from east, ``radians(h) + pi/2``, wrapped to (-pi, pi].
NaN policy
    Each participant has 11-28 samples with NaN position inside seek trips. They are not
    interpolated (we never invent samples): they are set aside with reason ``non_finite``, counted
    in the report, and the trip's path joins the valid samples on either side. A trip that keeps
    fewer than two samples is reported like any other short or empty trial.
Scale
    The metres-per-block scale is not given in the data. We state 1 block = ``block_m`` = 100 m
    (the order of a city block: Manhattan's street-to-street blocks are about 80 m, many US and
    European blocks 100-200 m) and report scale-free ratios (path / shortest) beside metres.
    Speeds validate in blocks/s: ``max_speed_blocks_s`` (1.0; observed 99.9th percentile
    0.44 block/s, maximum 0.78).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
import shapely
from shapely.geometry import LineString

from snap_behav.catalog import Venue
from snap_behav.errors import InputError
from snap_behav.humans.clean import CleaningConfig, apply_cleaning
from snap_behav.humans.frame import to_canonical
from snap_behav.humans.importer import (
    ON_ERROR_DEFAULT,
    ImportResult,
    _quarantine_rows,
    goal_facts,
    record_written,
    summary_text,
)
from snap_behav.humans.mapping import parse_mapping
from snap_behav.humans.validate import RasterCache, ValidationConfig, check_file, describe
from snap_behav.io.tables import KEY, check_table
from snap_behav.layouts.model import Layout
from snap_behav.layouts.tasks import Task
from snap_behav.resources import resource_dir
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import shortest_path

STUDY = "magellan"
TOWNS = tuple("ABCDEFGH")
N_BLOCKS = 6
CITATION = ("Manning, J. R., Lew, T. F., Li, N., Sekuler, R., & Kahana, M. J. (2014). MAGELLAN: a "
            "cognitive map-based model of human wayfinding. Journal of Experimental Psychology: "
            "General, 143(3), 1314-1330. Data: ContextLab/magellan_data (MIT licence).")
PARTICIPANT_COLUMNS = ("time_ms", "x", "y", "heading", "mode", "target", "subj", "session", "env",
                       "env_num", "delivery")


@dataclass(frozen=True)
class MagellanConfig:
    """How MAGELLAN towns and trips are turned into metres (see the module docstring).

    Parameters
    ----------
    block_m
        Metres per city block (not given by the data; a stated scale).
    street_half_width
        Half-width of the drivable streets in blocks (0.45: real samples lie up to 0.44 block off
        a centre line).
    goal_offset, goal_radius
        Goal point: this many blocks south of the store's centre; radius in blocks.
    cell_blocks
        Grid cell edge in blocks for rasters and shortest paths (0.05: a street is 18 cells wide).
    max_speed_blocks_s
        Teleport threshold in blocks per second.
    wall_tolerance_blocks
        Tolerance of the inside-walls check in blocks.
    time_limit_s
        Task time limit (the study had none; an hour).
    """

    block_m: float = 100.0
    street_half_width: float = 0.45
    goal_offset: float = 0.1
    goal_radius: float = 0.55
    cell_blocks: float = 0.05
    max_speed_blocks_s: float = 1.0
    wall_tolerance_blocks: float = 0.02
    time_limit_s: float = 3600.0


def _towns_dir(towns: str | Path | None) -> Path:
    if towns is None:
        return resource_dir("magellan") / "towns"
    return Path(towns)


def read_town(path: str | Path) -> pd.DataFrame:
    """A town file: one row per building (index = name) with x, y (block centres), type, and the
    delivery numbers (from 1) at which a store is the target."""
    path = Path(path)
    try:
        df = pd.read_json(path)
    except (ValueError, OSError) as exc:
        raise InputError(f"not a readable MAGELLAN town file: {exc}", source=path) from None
    for col in ("x", "y", "type"):
        if col not in df.columns:
            raise InputError(f"missing column '{col}'; expected x, y, type, delivery 1..",
                             source=path, field=col)
    return df


def store_deliveries(town: pd.DataFrame) -> dict[int, str]:
    """Delivery number (from 1) -> store name."""
    out: dict[int, str] = {}
    for name, row in town[town["type"] == "store"].iterrows():
        for c in town.columns:
            if str(c).startswith("delivery") and pd.notna(row[c]):
                out[int(row[c])] = str(name)
    return dict(sorted(out.items()))


def town_layout(letter: str, town: pd.DataFrame, cfg: MagellanConfig) -> Layout:
    """The town as a layout in metres: buffered street lines walkable, buildings solid."""
    b, hw = cfg.block_m, cfg.street_half_width
    lines = [LineString([(i * b, 0), (i * b, N_BLOCKS * b)]) for i in range(N_BLOCKS + 1)]
    lines += [LineString([(0, i * b), (N_BLOCKS * b, i * b)]) for i in range(N_BLOCKS + 1)]
    streets = shapely.union_all([ln.buffer(hw * b, cap_style="square", join_style="mitre")
                                 for ln in lines])
    shift = hw * b  # world origin at the plan's lower-left (DESIGN.md)
    streets = shapely.affinity.translate(streets, shift, shift)
    points = {}
    for name, row in town[town["type"] == "store"].iterrows():
        points[str(name)] = (row["x"] * b + shift, (row["y"] - cfg.goal_offset) * b + shift)
    ext = (0.0, 0.0, (N_BLOCKS + 2 * hw) * b, (N_BLOCKS + 2 * hw) * b)
    return Layout(
        name=f"magellan-{letter}", walkable=streets, points=points,
        metadata={"title": f"MAGELLAN town {letter}", "provenance": CITATION,
                  "licence": "MIT (ContextLab/magellan_data)", "block_m": b,
                  "street_half_width_blocks": hw, "origin_shift_m": shift, "extent": ext,
                  "units": "metres = blocks * block_m, shifted by origin_shift_m",
                  "approximation": False},
    )


def block_to_world(xy_blocks: np.ndarray, cfg: MagellanConfig) -> np.ndarray:
    """Town coordinates (blocks) -> our metres."""
    return (np.asarray(xy_blocks, dtype=float) + cfg.street_half_width) * cfg.block_m


def read_participant(path: str | Path) -> pd.DataFrame:
    """A participant file, original JSON (index = wall-clock ms) or the shipped Parquet."""
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", source=path)
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            df = pd.read_parquet(path)
        else:
            df = pd.read_json(path)
            idx = df.index
            if pd.api.types.is_datetime64_any_dtype(idx):
                ms = idx.values.astype("datetime64[ms]").astype(np.int64)
            else:
                ms = np.asarray(idx, dtype=np.int64)
            df = df.reset_index(drop=True)
            df.insert(0, "time_ms", ms)
    except (ValueError, OSError) as exc:
        raise InputError(f"not a readable MAGELLAN participant file: {exc}", source=path) from None
    missing = [c for c in ("time_ms", "x", "y", "mode", "target", "subj", "env", "delivery")
               if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {missing}; expected the MAGELLAN participant "
                         "columns x, y, heading, mode, target, subj, env, delivery", source=path,
                         field=missing[0])
    return df


def compact_participant(src: str | Path, out: str | Path) -> Path:
    """Write the shipped compact form of a participant file (only the needed columns, Parquet)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = read_participant(src)
    df = df[[c for c in PARTICIPANT_COLUMNS if c in df.columns]].copy()
    for c in ("session", "env_num", "delivery"):
        if c in df.columns:
            df[c] = df[c].astype(np.int16)
    for c in ("mode", "target", "subj", "env"):
        df[c] = df[c].astype(str)
    table = pa.Table.from_pandas(df, preserve_index=False)
    pq.write_table(table, out, compression="zstd", use_dictionary=True)
    return Path(out)


def shipped_participants() -> list[Path]:
    """The shipped participant files (``data/magellan/participants/*.parquet``)."""
    return sorted((resource_dir("magellan") / "participants").glob("*.parquet"))


def magellan_mapping(cfg: MagellanConfig):
    """The column mapping of a seek-trip frame (blocks, ms, degrees CCW from north)."""
    return parse_mapping({
        "study": STUDY,
        "columns": {"t": "time_ms", "subject": "subj", "task": "task", "trial": "trial",
                    "heading": "heading"},
        "position": {"columns": {"x": "x", "y": "y"}, "ground": ["x", "y"], "unit": "m"},
        "time": {"unit": "ms", "zero": "trial"},
        "heading": {"unit": "deg", "zero": "north", "direction": "ccw"},
        "transform": {"scale": cfg.block_m,
                      "offset": [cfg.street_half_width * cfg.block_m] * 2},
    }, "<magellan mapping>")


def _town_venue(folder: Path, letter: str, cfg: MagellanConfig,
                starts: dict[tuple[str, str], tuple[float, float]]) -> Venue:
    path = folder / f"{letter}.json"
    if not path.is_file():
        raise InputError(f"town file {letter}.json not found; expected the 8 MAGELLAN towns "
                         "A..H", source=folder)
    town = read_town(path)
    layout = town_layout(letter, town, cfg)
    tasks = []
    for k, store in store_deliveries(town).items():
        tid = f"D{k:02d}"
        goal = layout.point(store)
        tasks.append(Task(id=tid, start=starts.get((letter, tid), goal), goal=goal,
                          goal_radius=cfg.goal_radius * cfg.block_m,
                          time_limit=cfg.time_limit_s, kind="shortest",
                          description=f"town {letter}, delivery {k}: drive to the {store}"))
    return Venue(layout, tuple(tasks))


def _town_venues(towns: str | Path | None, cfg: MagellanConfig,
                 starts: dict[tuple[str, str], tuple[float, float]]) -> dict[str, Venue]:
    folder = _towns_dir(towns)
    venues: dict[str, Venue] = {}
    for letter in TOWNS:
        v = _town_venue(folder, letter, cfg, starts)
        venues[v.name] = v
    return venues


#: ``magellan:A`` (or ``magellan-A``, the layout's own name) names town A at the importer's
#: default scale (100 m per block); ``magellan:A:10`` at 10 m per block (``--block-m 10``).
_TOWN_SPEC = re.compile(r"^magellan[:-]([A-Ha-h])(?::([0-9]+(?:\.[0-9]+)?))?$")


def parse_town_spec(spec: str | Path) -> tuple[str, float | None] | None:
    """``(letter, block_m or None)`` for a MAGELLAN town spec, None for anything else."""
    m = _TOWN_SPEC.match(str(spec))
    if m is None or Path(str(spec)).exists():
        return None
    return m.group(1).upper(), (float(m.group(2)) if m.group(2) else None)


def town_venue(spec: str, block_m: float | None = None,
               towns: str | Path | None = None) -> Venue:
    """The venue of one MAGELLAN town from ``magellan:A[:BLOCK_M]`` (tasks ``D01``..; each
    task's start is its goal: the trials' starts come from their data).

    ``block_m`` (metres per block) is used when the spec gives none; default 100, the
    importer's (``import --source magellan --block-m``). A table must be analysed at the scale
    it was imported with.
    """
    from snap_behav.errors import UsageError
    from snap_behav.io.checks import option

    parsed = parse_town_spec(spec)
    if parsed is None:
        raise UsageError(f"not a MAGELLAN town: {spec!r}; expected magellan:A .. magellan:H, "
                         "optionally :BLOCK_M (metres per block)")
    letter, given = parsed
    scale = option(given if given is not None else (block_m or 100.0), "magellan block size",
                   positive=True, maximum=1e4)
    return _cached_town(letter, float(scale), str(_towns_dir(towns)))


@lru_cache(maxsize=16)
def _cached_town(letter: str, block_m: float, folder: str) -> Venue:
    return _town_venue(Path(folder), letter, MagellanConfig(block_m=block_m), {})


def town_file(spec: str, towns: str | Path | None = None) -> Path | None:
    """The town JSON file a MAGELLAN spec reads (None for another spec)."""
    parsed = parse_town_spec(spec)
    return None if parsed is None else _towns_dir(towns) / f"{parsed[0]}.json"


def load_any_venue(spec: str | Path, block_m: float | None = None) -> Venue:
    """:func:`snap_behav.catalog.load_venue`, plus MAGELLAN towns (``magellan:A[:BLOCK_M]``)."""
    from snap_behav.catalog import load_venue

    if parse_town_spec(spec) is not None:
        return town_venue(str(spec), block_m)
    return load_venue(spec)


def seek_frame(df: pd.DataFrame, venues: dict[str, Venue], path: Path) -> pd.DataFrame:
    """The seek samples of one participant, with ``task`` (``D<delivery+1>``) and ``trial``.

    Raises :class:`InputError` when a trip's target is not the town's store for that delivery.
    """
    seek = df[df["mode"].astype(str) == "seek"].copy()
    seek["row"] = seek.index.to_numpy() + 1
    seek["task"] = [f"D{int(d) + 1:02d}" for d in seek["delivery"].to_numpy()]
    seek["trial"] = 1
    for (env, task), g in seek.groupby(["env", "task"], sort=True):
        venue = venues.get(f"magellan-{env}")
        if venue is None:
            raise InputError(f"unknown town {env!r}; expected one of {list(TOWNS)}", source=path,
                             item=f"row {int(g['row'].iloc[0])}", field="env")
        want = venue.task(task).description.split("drive to the ", 1)[-1]
        got = set(g["target"].astype(str))
        if got != {want}:
            raise InputError(f"target {sorted(got)} of delivery {int(task[1:]) - 1} (participant "
                             f"numbering from 0) is not the town's store for delivery "
                             f"{int(task[1:])} ({want!r})", source=path,
                             item=f"row {int(g['row'].iloc[0])}", field="target")
    return seek.reset_index(drop=True)


def import_magellan(files: list[str | Path] | None = None, towns: str | Path | None = None, *,
                    block_m: float = 100.0, on_error: str = ON_ERROR_DEFAULT,
                    cleaning: CleaningConfig | None = None, max_speed: float | None = None,
                    wall_tolerance: float | None = None, shortest: bool = True,
                    config: MagellanConfig | None = None) -> ImportResult:
    """Import MAGELLAN participant files (default: the four shipped) onto their towns.

    Returns an :class:`ImportResult` whose trials table adds ``town``, ``delivery`` (from 1),
    ``store``, ``start_x``, ``start_y`` and, with ``shortest``, ``shortest_m``: the shortest
    street path (A* on the town grid, then line-of-sight smoothing) from the trial's start to
    where it first enters the goal radius. ``report["venues"]`` is not set; use
    :func:`load_magellan` for the venues.
    """
    from snap_behav.humans.importer import check_on_error
    from snap_behav.humans.readers import expand_files

    check_on_error(on_error)
    cfg = config or MagellanConfig(block_m=block_m)
    paths = expand_files(list(files)) if files else shipped_participants()
    frames = [(p, read_participant(p)) for p in paths]
    venues = _town_venues(towns, cfg, {})
    seeks = [(p, seek_frame(df, venues, p)) for p, df in frames]
    starts = _first_starts(seeks, cfg)
    venues = _town_venues(towns, cfg, starts)
    m = magellan_mapping(cfg)
    vcfg = ValidationConfig(
        max_speed=max_speed if max_speed is not None else cfg.max_speed_blocks_s * cfg.block_m,
        wall_tolerance=wall_tolerance if wall_tolerance is not None else
        cfg.wall_tolerance_blocks * cfg.block_m,
        raster_cell=cfg.cell_blocks * cfg.block_m / 2)
    cache = RasterCache()
    kept, quarantined, file_reports = [], [], []
    for (path, full), (_, seek) in zip(frames, seeks, strict=True):
        counts: dict[str, int] = {}
        n_kept = n_bad = 0
        for env, g in seek.groupby("env", sort=True):
            venue = venues[f"magellan-{env}"]
            raw = g.reset_index(drop=True)
            can = to_canonical(raw, m, path)
            chk = check_file(can, path, venue, m, vcfg, {}, cache)
            bad = np.flatnonzero(chk.code != 0)
            if on_error == "raise" and len(bad):
                r = int(bad[0])
                col, msg = describe(chk, r, can, raw, venue, vcfg)
                from snap_behav.errors import ValidationError

                raise ValidationError(msg, source=path, item=f"row {int(raw['row'].iloc[r])}",
                                      field=col)
            if len(bad):
                q = _quarantine_rows(chk, bad, can, raw, venue, vcfg, path)
                q["row"] = raw["row"].to_numpy()[bad]
                quarantined.append(q)
            part = can.frame[chk.kept].copy()
            part["layout"] = venue.name
            kept.append(part)
            for k, v in chk.counts().items():
                counts[k] = counts.get(k, 0) + v
            n_kept += int(chk.kept.sum())
            n_bad += len(bad)
        n_all = len(full)
        n_forage = n_all - len(seek)
        assert len(seek) == n_kept + n_bad
        file_reports.append({"file": str(path), "rows_read": n_all, "rows_kept": n_kept,
                             "rows_quarantined": n_bad, "rows_not_seek": n_forage,
                             "reasons": counts, "trials_kept": int(
                                 seek.groupby(["env", "task"]).ngroups)})
    samples = pd.concat(kept, ignore_index=True)
    t0 = samples.groupby(["subject", "layout", "task", "trial"])["t"].transform("min")
    samples["t"] = samples["t"] - t0
    samples["source"] = "human"
    samples["synthetic"] = False
    cleaning = cleaning or CleaningConfig()
    n_validated = len(samples)
    parts = []
    for name, g in samples.groupby("layout", sort=True):
        if cleaning.active:
            g = apply_cleaning(g, venues[name], cleaning)
        parts.append(g)
    samples = check_table(pd.concat(parts, ignore_index=True), "trajectories", source="<magellan>")
    trials = _trials(samples, venues, cfg, shortest)
    quarantine = pd.concat(quarantined, ignore_index=True) if quarantined else pd.DataFrame()
    report = _report(file_reports, trials, cfg, vcfg, cleaning, on_error)
    record_written(report, n_validated, len(samples), cleaning.active)
    return ImportResult(samples, trials, report, quarantine)


def _first_starts(seeks, cfg: MagellanConfig) -> dict[tuple[str, str], tuple[float, float]]:
    """Task representative starts: the first valid seek sample of the first participant."""
    out: dict[tuple[str, str], tuple[float, float]] = {}
    for _, seek in sorted(seeks, key=lambda ps: str(ps[1]["subj"].iloc[0]) if len(ps[1]) else ""):
        ok = seek[np.isfinite(seek["x"]) & np.isfinite(seek["y"])]
        for (env, task), g in ok.groupby(["env", "task"], sort=True):
            if (env, task) not in out:
                xy = block_to_world(g[["x", "y"]].to_numpy()[0], cfg)
                out[(env, task)] = (float(xy[0]), float(xy[1]))
    return out


def _truncated_length(pts: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """Arc length of a polyline up to where it first comes within ``radius`` of ``centre``."""
    total = 0.0
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if np.hypot(*(a - centre)) <= radius:
            return total
        seg = b - a
        L = float(np.hypot(*seg))
        if L == 0:
            continue
        # first s in [0, L] with |a + s u - c| = radius
        u = seg / L
        w = a - centre
        bq = float(np.dot(u, w))
        disc = bq * bq - (float(np.dot(w, w)) - radius * radius)
        if disc >= 0:
            s = -bq - math.sqrt(disc)
            if 0 <= s <= L:
                return total + s
        total += L
    return total


def _trials(samples: pd.DataFrame, venues: dict[str, Venue], cfg: MagellanConfig,
            shortest: bool) -> pd.DataFrame:
    parts = []
    for name, g in samples.groupby("layout", sort=True):
        venue = venues[name]
        facts = goal_facts(g, venue)
        first = g.groupby(list(KEY), sort=True)[["x", "y"]].first().reset_index()
        facts = facts.merge(first.rename(columns={"x": "start_x", "y": "start_y"}), on=list(KEY))
        facts["town"] = name.split("-", 1)[1]
        facts["delivery"] = facts["task"].str[1:].astype(np.int64)
        facts["store"] = [venue.task(t).description.split("drive to the ", 1)[-1]
                          for t in facts["task"]]
        if shortest:
            grid = rasterize(venue.layout, cfg.cell_blocks * cfg.block_m)
            lengths = []
            for r in facts.itertuples(index=False):
                task = venue.task(r.task)
                res = shortest_path(grid, (r.start_x, r.start_y), task.goal)
                if res is None:
                    lengths.append(np.nan)
                    continue
                lengths.append(_truncated_length(res[0], np.asarray(task.goal),
                                                 task.goal_radius))
            facts["shortest_m"] = lengths
        parts.append(facts)
    return check_table(pd.concat(parts, ignore_index=True), "trials", source="<magellan>")


def _report(files, trials, cfg, vcfg, cleaning, on_error) -> dict:
    totals = {k: sum(f[k] for f in files) for k in ("rows_read", "rows_kept", "rows_quarantined",
                                                    "rows_not_seek")}
    reasons: dict[str, int] = {}
    for f in files:
        for k, v in f["reasons"].items():
            reasons[k] = reasons.get(k, 0) + v
    not_reached = trials.loc[~trials["reached_goal"], ["subject", "task", "trial", "layout"]]
    return {
        "layout": "magellan-A..H", "mapping": "magellan (blocks, ms, degrees CCW from north)",
        "on_error": on_error, "study": STUDY, "citation": CITATION,
        "scale": {"block_m": cfg.block_m, "note": "metres per block is a stated scale, not data"},
        "validation": {"max_speed_m_s": vcfg.max_speed, "wall_tolerance_m": vcfg.wall_tolerance},
        "cleaning": cleaning.record() if cleaning.active else None,
        "files": files, "totals": totals, "reasons": reasons, "trials": int(len(trials)),
        "trials_not_reaching_goal": [
            {"subject": str(s), "task": f"{lay}:{t}", "trial": int(k)}
            for s, t, k, lay in not_reached.itertuples(index=False)],
        "empty_trials": [],
        "nan_policy": "NaN positions inside seek trips are set aside (reason non_finite), not "
                      "interpolated; the path joins the valid samples either side",
    }


def select_towns(samples: pd.DataFrame, venues, letters, option: str | None = None
                 ) -> pd.DataFrame:
    """The seek trips of the MAGELLAN towns named by ``letters`` (``"A"`` .. ``"H"``, any case).

    Parameters
    ----------
    samples
        Trajectories with a ``layout`` column (``magellan-A`` ...).
    venues
        The loaded towns (a mapping or collection of their names).
    letters
        Town letters; blanks are ignored.
    option
        The command-line option that named them, for the error message.

    Raises
    ------
    UsageError
        A letter that is not a loaded town.

    Examples
    --------
    >>> import pandas as pd
    >>> from snap_behav.humans.magellan import select_towns
    >>> s = pd.DataFrame({"layout": ["magellan-A", "magellan-B"], "x": [1.0, 2.0]})
    >>> select_towns(s, {"magellan-A", "magellan-B"}, ["b"])["x"].tolist()
    [2.0]
    """
    from snap_behav.errors import UsageError

    names = {f"magellan-{t.strip().upper()}" for t in letters if t.strip()}
    unknown = sorted(names - set(venues))
    if unknown:
        where = f"{option}: " if option else ""
        raise UsageError(f"{where}MAGELLAN towns are A..H; unknown: {unknown}")
    return samples[samples["layout"].isin(names)]


def load_magellan(files: list[str | Path] | None = None, towns: str | Path | None = None, *,
                  block_m: float = 100.0, shortest: bool = False,
                  ) -> tuple[dict[str, Venue], pd.DataFrame]:
    """The MAGELLAN study as venues (one per town) and a trajectories table.

    Parameters
    ----------
    files
        Participant files (JSON as published or the shipped Parquet); default the four shipped.
    towns
        Folder of the town files ``A.json`` .. ``H.json``; default the shipped ones.
    block_m
        Metres per block (a stated scale, see the module docstring).

    Returns
    -------
    venues, samples
        ``{"magellan-A": Venue, ...}``, each with tasks ``D01`` .. ``D15``; the seek trips.
        The trials table (with ``start_x``, ``start_y``, ``shortest_m``) comes from
        :func:`import_magellan`.
    """
    res = import_magellan(files, towns, block_m=block_m, shortest=shortest)
    cfg = MagellanConfig(block_m=block_m)
    paths = [Path(f) for f in files] if files else shipped_participants()
    seeks = [(p, seek_frame(read_participant(p), _town_venues(towns, cfg, {}), p))
             for p in paths]
    venues = _town_venues(towns, cfg, _first_starts(seeks, cfg))
    return venues, res.samples


def path_ratios(samples: pd.DataFrame, trials: pd.DataFrame, venues: dict[str, Venue]
                ) -> pd.DataFrame:
    """Per trial: human path length to first entering the goal radius, over ``shortest_m``.

    Scale-free (the same for any ``block_m``).
    """
    rows = []
    for key, g in samples.groupby(list(KEY), sort=True):
        study, layout, task, *_ = key
        tk = venues[layout].task(task)
        length = _truncated_length(g[["x", "y"]].to_numpy(), np.asarray(tk.goal), tk.goal_radius)
        rows.append((*key, length))
    df = pd.DataFrame(rows, columns=[*KEY, "path_m"])
    df = df.merge(trials[[*KEY, "shortest_m"]], on=list(KEY))
    df["ratio"] = df["path_m"] / df["shortest_m"]
    return df


__all__ = ["MagellanConfig", "import_magellan", "load_magellan", "path_ratios", "town_layout",
           "read_participant", "read_town", "compact_participant", "summary_text"]
