"""Wayfinding tasks: start, goal, goal radius, time limit and the doors changed at test time.

The layout as loaded is the *training* layout (the paper's: shortcut door closed, detour door open).
A task's test-time layout closes ``doors_closed`` (detour tasks T3/T4) and opens ``doors_opened``
(shortcut task T5), see :meth:`Task.test_layout`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shapely.geometry import Point

from snap_behav.errors import LayoutError
from snap_behav.io import checks
from snap_behav.io.text import load_document
from snap_behav.layouts.model import Layout

TASK_KINDS = ("shortest", "detour", "shortcut", "distance")


@dataclass(frozen=True)
class Task:
    """One wayfinding task on a layout.

    Parameters
    ----------
    id
        Task id (``T1`` .. ``T5``, ``D20`` ...).
    start, goal
        Positions in metres.
    goal_radius
        A trial reaches the goal when it comes within this distance (m).
    time_limit
        Seconds allowed to reach the goal.
    kind
        ``shortest``, ``detour`` (a door into the goal room is blocked), ``shortcut`` (a normally
        closed door is opened) or ``distance`` (Ant Maze goal-distance tasks).
    doors_closed, doors_opened
        Door names closed / opened at test time.
    description
        One line for tables and figures.
    """

    id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    goal_radius: float = 1.0
    time_limit: float = 120.0
    kind: str = "shortest"
    doors_closed: tuple[str, ...] = ()
    doors_opened: tuple[str, ...] = ()
    description: str = ""

    def test_layout(self, layout: Layout) -> Layout:
        """The layout as it is when this task is run (blocked / opened doors applied)."""
        states = {n: False for n in self.doors_closed}
        states.update({n: True for n in self.doors_opened})
        return layout.with_doors(**states) if states else layout


def _xy(value: Any, layout: Layout, source: str, item: str, fld: str) -> tuple[float, float]:
    if isinstance(value, str):
        if value not in layout.points:
            raise LayoutError(
                f"names point '{value}', but the layout's points are {sorted(layout.points)}",
                source=source,
                item=item,
                field=fld,
            )
        return layout.points[value]
    if isinstance(value, list | tuple) and len(value) == 2:
        return tuple(_num(v, source, item, fld, minimum=-1e7, maximum=1e7)  # type: ignore
                     for v in value)
    raise LayoutError(
        f"expected a point name or [x, y] in metres, got {value!r}",
        source=source,
        item=item,
        field=fld,
    )


def _num(value: Any, source: str, item: str, fld: str, **bounds: Any) -> float:
    try:
        return checks.number(value, source=source, item=item, field=fld, **bounds)
    except LayoutError:
        raise
    except Exception as exc:  # checks raise InputError; a tasks file's problems are LayoutErrors
        raise LayoutError(exc.detail, source=source, item=item, field=fld) from None


def parse_tasks(data: Any, layout: Layout, source: str = "<tasks>") -> tuple[Task, ...]:
    """Build tasks from the parsed tasks document (see ``data/schemas/tasks.schema.json``).

    The schema is closed: an unknown key anywhere is refused; numbers must be finite (a goal
    radius and a time limit above zero); a door may not be both closed and opened.
    """
    if not isinstance(data, dict) or not isinstance(data.get("tasks"), list):
        raise LayoutError("expected a mapping with a 'tasks' list", source=source, field="tasks")

    def item_of(path: list) -> tuple[str | None, str]:
        if len(path) >= 2 and path[0] == "tasks" and isinstance(path[1], int):
            raw = data["tasks"][path[1]]
            tid = raw.get("id") if isinstance(raw, dict) else None
            name = tid if isinstance(tid, str) and tid else path[1]
            return f"task {name}", "/".join(map(str, path[2:])) or "(task)"
        return None, "/".join(map(str, path)) or "(top level)"

    checks.against_schema(data, "tasks", source=source, error=LayoutError, item_of=item_of)
    defaults = data.get("defaults", {}) or {}
    tasks: list[Task] = []
    door_names = {d.name for d in layout.doors}
    for i, raw in enumerate(data["tasks"]):
        if not isinstance(raw, dict):
            raise LayoutError("expected a mapping", source=source, item=f"task {i}")
        merged = {**defaults, **raw}
        tid = str(merged.get("id", ""))
        item = f"task {tid or i}"
        if not tid:
            raise LayoutError("every task needs an 'id'", source=source, item=item, field="id")
        for key in merged:
            if key not in {
                "id", "start", "goal", "goal_radius", "time_limit", "kind",
                "doors_closed", "doors_opened", "description",
            }:
                raise LayoutError(f"unknown key '{key}'", source=source, item=item, field=key)
        kind = str(merged.get("kind", "shortest"))
        if kind not in TASK_KINDS:
            raise LayoutError(
                f"expected one of {TASK_KINDS}, got {kind!r}", source=source, item=item,
                field="kind")
        closed = tuple(merged.get("doors_closed", ()) or ())
        opened = tuple(merged.get("doors_opened", ()) or ())
        both = sorted(set(closed) & set(opened))
        if both:
            raise LayoutError(f"door '{both[0]}' is both closed and opened at test time",
                              source=source, item=item, field="doors_opened")
        for fld, names in (("doors_closed", closed), ("doors_opened", opened)):
            for n in names:
                if n not in door_names:
                    raise LayoutError(
                        f"unknown door '{n}'; the layout's doors are "
                        f"{sorted(door_names, key=_natural)}",
                        source=source,
                        item=item,
                        field=fld,
                    )
        for fld in ("start", "goal"):
            if fld not in merged:
                raise LayoutError("missing", source=source, item=item, field=fld)
        task = Task(
            id=tid,
            start=_xy(merged["start"], layout, source, item, "start"),
            goal=_xy(merged["goal"], layout, source, item, "goal"),
            goal_radius=_num(merged.get("goal_radius", 1.0), source, item, "goal_radius",
                             positive=True, maximum=1e6),
            time_limit=_num(merged.get("time_limit", 120.0), source, item, "time_limit",
                            positive=True, maximum=1e7),
            kind=kind,
            doors_closed=closed,
            doors_opened=opened,
            description=str(merged.get("description", "")),
        )
        test = task.test_layout(layout).free_area
        for fld, xy in (("start", task.start), ("goal", task.goal)):
            if not test.covers(Point(xy)):
                raise LayoutError(
                    f"{fld} {xy} lies inside a wall or outside the walkable area",
                    source=source,
                    item=item,
                    field=fld,
                )
        tasks.append(task)
    ids = [t.id for t in tasks]
    if len(set(ids)) != len(ids):
        raise LayoutError(f"task ids must be unique, got {ids}", source=source, field="id")
    return tuple(tasks)


def load_tasks(path: str | Path, layout: Layout) -> tuple[Task, ...]:
    """Load a tasks file (YAML or JSON) for ``layout``."""
    path = Path(path)
    data = load_document(path, "a tasks file (YAML or JSON)", max_bytes=4 << 20,
                         error=LayoutError)
    return parse_tasks(data, layout, source=str(path))


def _natural(name: str) -> tuple:
    """Sort key that orders names by their numbers as numbers (door2 before door10).

    >>> sorted(["door10", "door2", "hall"], key=_natural)
    ['door2', 'door10', 'hall']
    """
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p)
                 for p in re.split(r"(\d+)", name) if p)
