"""Column-mapping files: how a user's log columns, units and axes map onto the trajectories table.

A mapping file is YAML or JSON checked against ``data/schemas/mapping.schema.json`` (documented in
``docs/humans.md``). :func:`load_mapping` accepts a path, a preset name (``unity``, shipped in
``snap_behav/humans/presets/``) or an already parsed mapping.

The transform into the layout frame is, in this order (all lengths in metres after ``unit``)::

    world = offset + scale * R(rotation_deg) * M(mirror) * (ground_x, ground_y)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema

from snap_behav.errors import InputError
from snap_behav.io import checks
from snap_behav.io.tables import load_schema
from snap_behav.io.text import parse_json, parse_yaml, read_text

LENGTH_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
TIME_UNITS = ("s", "ms", "iso", "frames")
ID_FIELDS = ("subject", "task", "trial", "study")


@dataclass(frozen=True)
class TaskByGoal:
    """``ids.task_by_goal``: tasks assigned by a rule, for logs without task ids.

    A trial (subject, trial) gets the task whose goal lies nearest to its last sample with
    finite coordinates, when that goal is within ``within_m`` metres; otherwise its rows are set
    aside (reason ``no_task_goal``). One task per destination: candidate tasks whose goals
    coincide are refused at import (narrow ``tasks``). A trial's start always comes from its
    data. Trials assigned this way are flagged (``task_by_rule`` in the trials table): their
    reached-goal rate is high by construction (they were chosen for ending near a goal).
    """

    within_m: float
    tasks: tuple[str, ...] | None = None


@dataclass(frozen=True)
class ColumnMapping:
    """A parsed, checked column mapping (see the module docstring and ``docs/humans.md``).

    Defaults describe a plain log already in the layout frame: columns ``t, x, y, subject, task,
    trial``, metres, seconds.
    """

    study: str = "imported"
    #: the logs are generated, not recorded: every imported row is flagged ``synthetic``
    synthetic: bool = False
    format: str = "auto"
    delimiter: str | None = None
    names: tuple[str, ...] | None = None
    comment: str | None = None
    columns: dict[str, str] = field(default_factory=lambda: {
        "t": "t", "subject": "subject", "task": "task", "trial": "trial"})
    position: dict[str, str] = field(default_factory=lambda: {"x": "x", "y": "y"})
    ground: tuple[str, str] = ("x", "y")
    up: str | None = None
    length_unit: str = "m"
    time_unit: str = "s"
    frame_rate: float | None = None
    time_zero: str = "trial"
    heading_unit: str = "rad"
    heading_zero: str = "east"
    heading_direction: str = "ccw"
    mirror: str = "none"
    rotation_deg: float = 0.0
    scale: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)
    filename_pattern: str | None = None
    id_defaults: dict[str, Any] = field(default_factory=dict)
    task_map: dict[str, str] = field(default_factory=dict)
    task_by_goal: TaskByGoal | None = None
    max_speed: float | None = None
    wall_tolerance: float | None = None
    source: str = "<mapping>"

    @property
    def length_factor(self) -> float:
        """Metres per file length unit."""
        return LENGTH_UNITS[self.length_unit]

    def column(self, ours: str) -> str | None:
        """The file's column for one of our fields (t, subject, task, trial, event, heading)."""
        return self.columns.get(ours)

    def text_columns(self) -> tuple[str, ...]:
        """The file's columns read as text, exactly as written (ids and events)."""
        return tuple(c for k in ("subject", "task", "event", "study")
                     if (c := self.columns.get(k)) is not None)

    def ground_columns(self) -> tuple[str, str]:
        """The file columns that hold the ground-plane (east, north) coordinates."""
        return (self.position[self.ground[0]], self.position[self.ground[1]])

    def up_column(self) -> str | None:
        """The file column of the vertical axis (``position[up]``), or None without ``up``."""
        return self.position[self.up] if self.up else None

    def filename_regex(self) -> re.Pattern[str] | None:
        """The ``ids.filename`` pattern, compiled in the restricted form that cannot hang
        (:func:`snap_behav.io.checks.regex`); search it in at most ``checks.MAX_SUBJECT``
        characters of a file name."""
        if not self.filename_pattern:
            return None
        return checks.regex(self.filename_pattern, source=self.source, field="ids/filename")


def _preset_path(name: str) -> Path | None:
    folder = Path(str(resources.files("snap_behav.humans") / "presets"))
    for ext in (".yaml", ".yml", ".json"):
        cand = folder / f"{name}{ext}"
        if cand.is_file():
            return cand
    return None


def preset_names() -> list[str]:
    """Names of the shipped mapping presets."""
    folder = Path(str(resources.files("snap_behav.humans") / "presets"))
    return sorted(p.stem for p in folder.iterdir() if p.suffix in {".yaml", ".yml", ".json"})


def parse_mapping(data: Any, source: str = "<mapping>") -> ColumnMapping:
    """Check a parsed mapping document against the schema and build a :class:`ColumnMapping`.

    Raises
    ------
    InputError
        Naming the file, the offending key path and what the schema expects.
    """
    if data is None:
        data = {}
    schema = load_schema("mapping")
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        err = errors[0]
        where = "/".join(str(p) for p in err.absolute_path) or "(top level)"
        raise InputError(f"does not match the mapping schema: {err.message}", source=source,
                         field=where)
    delimiter = data.get("delimiter")
    if delimiter is not None and delimiter != "whitespace" and (
            len(delimiter) != 1 or delimiter in "\r\n\"" or not delimiter.isprintable()
            and delimiter != "\t"):
        raise InputError(f"expected one character (not a quote or line break) or 'whitespace', "
                         f"got {delimiter!r}", source=source, field="delimiter")
    header = data.get("header", "first")
    names = data.get("names")
    if header == "none" and names is None:
        raise InputError("header: none needs 'names' (the file's column names, in order)",
                         source=source, field="names")
    if header != "none" and names is not None:
        raise InputError("'names' is for a file without a header line; add header: none",
                         source=source, field="names")
    comment = data.get("comment")
    if comment is not None and (comment.strip() != comment or "\n" in comment):
        raise InputError(f"expected a prefix without blanks or line breaks, got {comment!r}",
                         source=source, field="comment")
    pos = data.get("position", {})
    pcols = dict(pos.get("columns", {"x": "x", "y": "y"}))
    ground = tuple(pos.get("ground", ["x", "y"]))
    for axis in ground + ((pos["up"],) if pos.get("up") else ()):
        if axis not in pcols:
            raise InputError(f"axis '{axis}' is not among position.columns {sorted(pcols)}",
                             source=source, field="position/ground")
    if ground[0] == ground[1]:
        raise InputError("the two ground axes must differ", source=source, field="position/ground")
    time = data.get("time", {})
    tunit = time.get("unit", "s")
    if tunit == "frames" and "rate" not in time:
        raise InputError("time.unit 'frames' needs time.rate (frames per second)", source=source,
                         field="time/rate")
    ids = data.get("ids", {})
    pattern = ids.get("filename")
    if pattern is not None:
        rx = checks.regex(pattern, source=source, field="ids/filename")
        unknown = set(rx.groupindex) - set(ID_FIELDS)
        if unknown:
            raise InputError(f"named groups {sorted(unknown)} are not among {list(ID_FIELDS)}",
                             source=source, field="ids/filename")
    cols = {"t": "t", "subject": "subject", "task": "task", "trial": "trial"}
    if "columns" in data:
        cols = dict(data["columns"])
    rule = ids.get("task_by_goal")
    task_by_goal = None
    if rule is not None:
        if "task" in data.get("columns", {}):
            raise InputError("ids.task_by_goal assigns the tasks; remove the task column "
                             "mapping", source=source, field="columns/task")
        for where, present in (("ids/defaults/task", "task" in ids.get("defaults", {})),
                               ("ids/task_map", bool(ids.get("task_map"))),
                               ("ids/filename", pattern is not None
                                and "task" in checks.regex(pattern, source=source,
                                                           field="ids/filename").groupindex)):
            if present:
                raise InputError("ids.task_by_goal assigns the tasks; it cannot be combined "
                                 f"with {where.replace('/', '.')}", source=source, field=where)
        cols.pop("task", None)
        within = checks.number(rule["within_m"], source=source,
                               field="ids/task_by_goal/within_m", positive=True, maximum=1e6)
        task_by_goal = TaskByGoal(within, tuple(rule["tasks"]) if "tasks" in rule else None)
    head = data.get("heading", {})
    tr = data.get("transform", {})
    val = data.get("validation", {})
    # the schema says "number"; these say finite and in range (YAML .inf / .nan, 1e308)
    big = 1e9
    rotation = checks.number(tr.get("rotation_deg", 0.0), source=source,
                             field="transform/rotation_deg", minimum=-360.0 * 1e3,
                             maximum=360.0 * 1e3)
    scale = checks.number(tr.get("scale", 1.0), source=source, field="transform/scale",
                          positive=True, maximum=big)
    offset = tuple(checks.number(v, source=source, field=f"transform/offset/{i}", minimum=-big,
                                 maximum=big) for i, v in enumerate(tr.get("offset", (0.0, 0.0))))
    rate = time.get("rate")
    if rate is not None:
        rate = checks.number(rate, source=source, field="time/rate", positive=True,
                             maximum=1e6)
    max_speed = val.get("max_speed")
    if max_speed is not None:
        max_speed = checks.number(max_speed, source=source, field="validation/max_speed",
                                  positive=True, maximum=1e6)
    wall_tol = val.get("wall_tolerance")
    if wall_tol is not None:
        wall_tol = checks.number(wall_tol, source=source, field="validation/wall_tolerance",
                                 minimum=0.0, maximum=1e3)
    return ColumnMapping(
        study=data.get("study", "imported"),
        synthetic=bool(data.get("synthetic", False)),
        format=data.get("format", "auto"),
        delimiter=delimiter,
        names=tuple(names) if names is not None else None,
        comment=comment,
        columns=cols,
        position=pcols,
        ground=ground,  # type: ignore[arg-type]
        up=pos.get("up"),
        length_unit=pos.get("unit", "m"),
        time_unit=tunit,
        frame_rate=rate,
        time_zero=time.get("zero", "trial"),
        heading_unit=head.get("unit", "rad"),
        heading_zero=head.get("zero", "east"),
        heading_direction=head.get("direction", "ccw"),
        mirror=tr.get("mirror", "none"),
        rotation_deg=rotation,
        scale=scale,
        offset=offset,  # type: ignore[arg-type]
        filename_pattern=pattern,
        id_defaults=dict(ids.get("defaults", {})),
        task_map={str(k): str(v) for k, v in ids.get("task_map", {}).items()},
        task_by_goal=task_by_goal,
        max_speed=max_speed,
        wall_tolerance=wall_tol,
        source=source,
    )


def load_mapping(spec: str | Path | dict | ColumnMapping | None) -> ColumnMapping:
    """Load a mapping: YAML/JSON file, preset name (``unity``), dict, or None (defaults)."""
    if isinstance(spec, ColumnMapping):
        return spec
    if spec is None:
        return parse_mapping({}, "<default mapping>")
    if isinstance(spec, dict):
        return parse_mapping(spec, "<mapping>")
    path = Path(spec)
    if not path.exists():
        preset = _preset_path(str(spec))
        if preset is None:
            raise InputError(f"no such mapping file, and not a preset ({preset_names()})",
                             source=spec)
        path = preset
    text = read_text(path, "a column-mapping file (YAML or JSON)", max_bytes=1 << 20)
    data = parse_json(text, path) if path.suffix.lower() == ".json" else parse_yaml(text, path)
    return parse_mapping(data, str(path))
