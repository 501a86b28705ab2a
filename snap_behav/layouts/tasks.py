"""Wayfinding tasks: start, goal, goal radius, time limit and the doors changed at test time.

The layout as loaded is the *training* layout (the paper's: shortcut door closed, detour door open).
A task's test-time layout closes ``doors_closed`` (detour tasks T3/T4) and opens ``doors_opened``
(shortcut task T5), see :meth:`Task.test_layout`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from shapely.geometry import Point

from snap_behav.errors import LayoutError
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
        try:
            return (float(value[0]), float(value[1]))
        except (TypeError, ValueError):
            pass
    raise LayoutError(
        f"expected a point name or [x, y] in metres, got {value!r}",
        source=source,
        item=item,
        field=fld,
    )


def parse_tasks(data: Any, layout: Layout, source: str = "<tasks>") -> tuple[Task, ...]:
    """Build tasks from the parsed tasks document (see ``data/schemas/tasks.schema.json``)."""
    if not isinstance(data, dict) or not isinstance(data.get("tasks"), list):
        raise LayoutError("expected a mapping with a 'tasks' list", source=source, field="tasks")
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
        for fld, names in (("doors_closed", closed), ("doors_opened", opened)):
            for n in names:
                if n not in door_names:
                    raise LayoutError(
                        f"unknown door '{n}'; the layout's doors are {sorted(door_names)}",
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
            goal_radius=float(merged.get("goal_radius", 1.0)),
            time_limit=float(merged.get("time_limit", 120.0)),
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
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise LayoutError(f"not valid YAML/JSON: {exc}", source=path) from None
    return parse_tasks(data, layout, source=str(path))
