"""Checks of a venue's tasks against the 1 m grid: reachability, doors the grid closes, and
detour / shortcut tasks whose door change does nothing (stranger check s8, items 3 and 4).

:func:`reachability_errors` explains an unreachable goal: either the test-time free area itself
has no route, or the grid closes it: an open door whose footprint no free-cell path crosses
(:func:`grid_closed_doors`; a door at an angle to the grid closes when it is narrower than about
two cells), or some other passage narrower than a cell.

:func:`task_change_problems` finds detour and shortcut tasks whose doors change nothing: a door
closed at test time that is already closed in training (or opened and already open) is a no-op;
a task all of whose door changes are no-ops is refused (:class:`~snap_behav.errors.LayoutError`),
one with a no-op among real changes, or whose changes leave the A* length from start to goal as
in training, gets a warning (:func:`task_warnings`): it measures no detour / no shortcut.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely

from snap_behav.errors import LayoutError
from snap_behav.layouts.model import Door, Layout
from snap_behav.layouts.tasks import Task
from snap_behav.rasters import raster
from snap_behav.spatial.grid import GridMap

#: Door width (in cells) that no angle or offset closed in a sweep of 180 turned two-room plans
#: (wall 0.3-1.0 m): 1.2 m doors closed in 25 of them, 1.8 m in 2, 2.0 m in none.
SAFE_DOOR_CELLS = 2.0
#: Two A* lengths closer than this (m) count as equal.
LENGTH_TOL = 1e-6


def door_span(door: Door) -> float:
    """The longer side of the door footprint's minimum rotated rectangle: its width (m)."""
    rect = shapely.minimum_rotated_rectangle(door.geometry)
    xy = np.asarray(getattr(getattr(rect, "exterior", None), "coords", [(0, 0)] * 3))[:3]
    if len(xy) < 3:
        return 0.0
    return float(max(np.hypot(*(xy[1] - xy[0])), np.hypot(*(xy[2] - xy[1]))))


#: Sides of a door: the free area within this many cells of its footprint; a door is crossed
#: by a free-cell path within this many cells of it (a grid move across the door joins two
#: cells whose centres lie within sqrt(2) cells of its footprint).
SIDE_CELLS = 1.5


def _local_groups(grid: GridMap, local: np.ndarray, r0: int, c0: int) -> np.ndarray:
    """Group labels (-1 off ``local``) of the cells of the window ``local`` (top-left cell
    ``(r0, c0)`` of ``grid``) joined by the grid's moves between window cells: orthogonal, and
    diagonal where both orthogonal cells are free in the whole grid (no corner cutting)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    h, w = local.shape
    idx = np.full(local.shape, -1, dtype=np.int64)
    idx[local] = np.arange(int(local.sum()))
    rows, cols = grid.shape
    src, dst = [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ra, rb = max(0, -dr), h - max(0, dr)  # rows / columns of the moves' first ends
        ca, cb = max(0, -dc), w - max(0, dc)
        if rb <= ra or cb <= ca:
            continue
        both = local[ra:rb, ca:cb] & local[ra + dr:rb + dr, ca + dc:cb + dc]
        rr, cc = np.nonzero(both)
        rr, cc = rr + ra, cc + ca
        if dr and dc:  # a diagonal needs both orthogonal cells free (in the whole grid)
            gr, gc = rr + r0, cc + c0
            ok = ((gr + dr >= 0) & (gr + dr < rows) & (gc + dc >= 0) & (gc + dc < cols))
            ok &= grid.free[np.clip(gr + dr, 0, rows - 1), gc]
            ok &= grid.free[gr, np.clip(gc + dc, 0, cols - 1)]
            rr, cc = rr[ok], cc[ok]
        src.append(idx[rr, cc])
        dst.append(idx[rr + dr, cc + dc])
    n = int(local.sum())
    src_a = np.concatenate(src) if src else np.zeros(0, dtype=np.int64)
    dst_a = np.concatenate(dst) if dst else np.zeros(0, dtype=np.int64)
    graph = coo_matrix((np.ones(len(src_a)), (src_a, dst_a)), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
    out = np.full(local.shape, -1, dtype=np.int64)
    out[local] = lab
    return out


def grid_closed_doors(layout: Layout, grid: GridMap) -> list[Door]:
    """The open doors of ``layout`` that ``grid`` closes: no free-cell path crosses them.

    A door's sides are the parts of the free area within :data:`SIDE_CELLS` cells of its
    footprint (the footprint itself left out) that touch it; pieces under 1 % of a cell's area
    (floating-point slivers at a turned door's jambs) are not sides. The door is closed by the
    grid when
    no group of free cells within :data:`SIDE_CELLS` cells of the door, joined by the grid's
    moves (8-connected, no corner cutting), has a cell centre on every side: no grid path
    crosses the door there, whatever routes exist elsewhere (two doors closer together than
    about 1.5 cells count as one). A door with fewer than two sides (an entrance on the plan's
    outline) is not judged.

    Parameters
    ----------
    layout
        The layout the grid was made from (door states as in the grid).
    grid
        Its occupancy grid (:func:`snap_behav.spatial.grid.rasterize`).
    """
    cs = grid.cell_size
    free = layout.free_area
    rows, cols = grid.shape
    closed = []
    for door in layout.doors:
        if not door.is_open:
            continue
        foot = door.geometry
        near = free.intersection(foot.buffer(SIDE_CELLS * cs)).difference(foot)
        sides = [p for p in shapely.get_parts(near)
                 if p.area > 0.01 * cs * cs and p.distance(foot) < 1e-6]  # no slivers
        if len(sides) < 2:
            continue
        region = foot.buffer(SIDE_CELLS * cs)
        x0, y0, x1, y1 = region.bounds
        (r0, c0), (r1, c1) = grid.world_to_cell(np.array([[x0, y0], [x1, y1]]))
        r0, c0, r1, c1 = max(r0, 0), max(c0, 0), min(r1, rows - 1), min(c1, cols - 1)
        if r1 < r0 or c1 < c0:
            closed.append(door)
            continue
        rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        xy = grid.cell_to_world(np.stack([rr, cc], axis=-1))
        local = grid.free[r0:r1 + 1, c0:c1 + 1] & shapely.contains_xy(region, xy[..., 0],
                                                                       xy[..., 1])
        labels = _local_groups(grid, local, r0, c0)
        common: set[int] | None = None
        for side in sides:
            on = local & shapely.contains_xy(side, xy[..., 0], xy[..., 1])
            found = set(labels[on].tolist())
            common = found if common is None else common & found
        if not common:
            closed.append(door)
    return closed


def _doors_text(doors: Sequence[Door]) -> str:
    return ", ".join(f"'{d.name}' ({door_span(d):.2f} m wide)" for d in doors)


def unreachable_reason(layout: Layout, grid: GridMap, task: Task) -> str:
    """Why ``task``'s goal cannot be reached on ``grid`` (its test-time layout's grid)."""
    free = layout.free_area
    start, goal = shapely.points([task.start, task.goal])
    joined = any(p.covers(start) and p.covers(goal) for p in shapely.get_parts(free))
    if not joined:
        return ("the test-time free area itself has no route between them; expected the doors "
                "closed at test time to leave one")
    cs = f"{grid.cell_size:g} m"
    shut = grid_closed_doors(layout, grid)
    if shut:
        return (f"the {cs} grid closes the open door(s) {_doors_text(shut)}: no free-cell path "
                f"crosses them; expected doors about {SAFE_DOOR_CELLS:g} cells wide "
                f"({SAFE_DOOR_CELLS * grid.cell_size:g} m): widen their footprints (narrower "
                f"doors close at some angles to the grid; the grid is {cs} for every layout "
                "format, the SNAP agent's states)")
    return (f"the free area joins them, but the {cs} grid closes a passage narrower than about "
            "a cell (not one of the doors); expected passages the grid can pass: widen it")


def reachability_errors(layout: Layout, tasks: Sequence[Task], source: str) -> list[LayoutError]:
    """One :class:`LayoutError` per task whose start or goal is off the free 1 m grid, or whose
    goal cannot be reached from its start on the task's test-time layout (with the reason,
    :func:`unreachable_reason`)."""
    from snap_behav.spatial.paths import shortest_path

    out: list[LayoutError] = []
    for t in tasks:
        lay = t.test_layout(layout)
        grid = raster(lay)
        bad = next((fld for fld, xy in (("start", t.start), ("goal", t.goal))
                    if not grid.is_free_xy([xy])[0]), None)
        if bad is not None:
            xy = t.start if bad == "start" else t.goal
            out.append(LayoutError(f"{bad} {xy} is not on a free grid cell", source=source,
                                   item=f"task {t.id}", field=bad))
            continue
        if shortest_path(grid, t.start, t.goal, smooth=False) is None:
            out.append(LayoutError(
                f"goal {t.goal} is unreachable from start {t.start} on the test-time layout "
                f"(doors closed: {list(t.doors_closed)}, opened: {list(t.doors_opened)}): "
                + unreachable_reason(lay, grid, t),
                source=source, item=f"task {t.id}", field="goal"))
    return out


def _no_ops(layout: Layout, task: Task) -> list[tuple[str, str, str]]:
    """``(field, door, why)`` of the task's door changes that change nothing."""
    state = {d.name: d.is_open for d in layout.doors}
    out = [("doors_closed", n, "already closed in the training layout")
           for n in task.doors_closed if not state.get(n, True)]
    out += [("doors_opened", n, "already open in the training layout")
            for n in task.doors_opened if state.get(n, False)]
    return out


def check_task_changes(layout: Layout, tasks: Sequence[Task], source: str) -> None:
    """Refuse a detour or shortcut task that changes no door at test time: it lists no door to
    close (detour) or open (shortcut), or every door it lists is a no-op (closed at test time
    but already closed in training, or opened and already open).

    Raises
    ------
    LayoutError
        Naming the file, the task, the field and the door.
    """
    state = {d.name: d.is_open for d in layout.doors}
    for t in tasks:
        changes = len(t.doors_closed) + len(t.doors_opened)
        noop = _no_ops(layout, t)
        if t.kind in ("detour", "shortcut") and not changes:
            fld, want = (("doors_closed", True) if t.kind == "detour"
                         else ("doors_opened", False))
            cands = sorted(n for n, is_open in state.items() if is_open == want)
            raise LayoutError(
                f"a {t.kind} task {'closes' if want else 'opens'} a door at test time, but task "
                f"{t.id} lists none; expected {fld} to name a door that is "
                f"{'open' if want else 'closed'} in training (those doors: {cands})",
                source=source, item=f"task {t.id}", field=fld)
        if changes and len(noop) == changes:
            fld, name, why = noop[0]
            want_open = fld == "doors_closed"
            cands = sorted(n for n, is_open in state.items() if is_open == want_open)
            want = "open" if want_open else "closed"
            raise LayoutError(
                f"door '{name}' is {why}, so task {t.id} ({t.kind}) changes no door at test "
                f"time; expected a door that is {want} in training (the {want} doors: {cands})",
                source=source, item=f"task {t.id}", field=fld)


def task_warnings(layout: Layout, tasks: Sequence[Task]) -> list[tuple[str, str]]:
    """``(task id, warning)`` for door changes that change nothing: a no-op door among real
    changes, and a task with door changes whose A* grid length from start to goal is the
    training one (the doors lie off the shortest route). Each warning names the layout and the
    task and says why, in one line."""
    from snap_behav.spatial.paths import shortest_path

    out: list[tuple[str, str]] = []
    base: GridMap | None = None
    for t in tasks:
        if not (t.doors_closed or t.doors_opened):
            continue
        head = f"{layout.name} task {t.id} ({t.kind})"
        for fld, name, why in _no_ops(layout, t):
            out.append((t.id, f"{head}: {fld} door '{name}' is {why}; that change does "
                              "nothing"))
        base = base or raster(layout)
        train = shortest_path(base, t.start, t.goal, smooth=False)
        test = shortest_path(raster(t.test_layout(layout)), t.start, t.goal, smooth=False)
        if train is None or test is None:
            continue
        if abs(train[1] - test[1]) <= LENGTH_TOL:
            what = {"detour": "no detour", "shortcut": "no shortcut"}.get(t.kind, "no change")
            doors = [*(f"closing '{n}'" for n in t.doors_closed),
                     *(f"opening '{n}'" for n in t.doors_opened)]
            out.append((t.id, f"{head}: {' and '.join(doors)} leaves the A* length from start "
                              f"to goal at its training value ({train[1]:.1f} m): the door(s) "
                              f"lie off the shortest route, so the task measures {what}"))
    return out
