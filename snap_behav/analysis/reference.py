"""A* reference paths per (layout, task, start cell), computed once and cached.

The reference of a trial is the shortest path on its task's **test-time** layout (blocked doors
closed, opened doors open; :meth:`snap_behav.layouts.tasks.Task.test_layout`) from the trial's own
first sample to the task's goal: A* on the 8-connected grid, then any-angle smoothing
(:func:`snap_behav.spatial.paths.shortest_path`). One A* is run per distinct start cell; the
trial's exact start point then replaces the path's first vertex (the path is "re-attached" to the
start, which lies in the same cell).

A first sample lying in a wall cell (a human log that grazes a wall) is moved to the nearest free
cell when that cell is within ``max_snap`` metres; otherwise the trial has no reference.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from snap_behav.catalog import Venue
from snap_behav.errors import UsageError
from snap_behav.layouts.tasks import Task
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import shortest_path


@dataclass(frozen=True)
class ReferencePath:
    """The smoothed A* path from one start cell to a task's goal.

    Attributes
    ----------
    points
        ``(k, 2)`` polyline from the cell's representative start to the goal (metres).
    length
        Its length (m).
    """

    layout: str
    task: str
    start_cell: tuple[int, int]
    points: np.ndarray
    length: float


@dataclass
class ReferenceCache:
    """Test-time grids, snapping tables and A* paths, cached per venue, task and start cell.

    Parameters
    ----------
    venues
        ``layout id -> Venue`` (shipped, user files or MAGELLAN towns alike).
    cell_size
        Grid cell (m); 1 m in the paper (section 3.1).
    max_snap
        Largest move (m) of a first sample in a wall cell onto the nearest free cell.
    """

    venues: Mapping[str, Venue]
    cell_size: float = 1.0
    max_snap: float = 1.5
    _grids: dict = field(default_factory=dict, repr=False)
    _snap: dict = field(default_factory=dict, repr=False)
    _paths: dict = field(default_factory=dict, repr=False)
    _areas: dict = field(default_factory=dict, repr=False)

    def venue(self, layout: str) -> Venue:
        """The venue of layout id ``layout``; :class:`UsageError` (listing the ids) if missing."""
        if layout not in self.venues:
            raise UsageError(
                f"the trajectories name layout '{layout}', but no venue of that id was given; "
                f"venues: {sorted(self.venues)} (pass it with --layout)")
        return self.venues[layout]

    def task(self, layout: str, task_id: str) -> Task:
        """Task ``task_id`` of the venue of layout id ``layout`` (see :meth:`venue`)."""
        return self.venue(layout).task(task_id)

    def grid(self, layout: str, task_id: str) -> GridMap:
        """Occupancy grid of the task's test-time layout."""
        key = (layout, task_id)
        if key not in self._grids:
            venue = self.venue(layout)
            self._grids[key] = venue.grid(venue.task(task_id), self.cell_size)
        return self._grids[key]

    def free_area(self, layout: str, task_id: str):
        """The free area (shapely, prepared) of the task's test-time layout, without the
        floating-point cracks beside closed doors
        (:attr:`~snap_behav.layouts.model.Layout.sealed_free_area`)."""
        key = (layout, task_id)
        if key not in self._areas:
            import shapely

            venue = self.venue(layout)
            area = venue.task(task_id).test_layout(venue.layout).sealed_free_area
            shapely.prepare(area)
            self._areas[key] = area
        return self._areas[key]

    def geodesic(self, layout: str, task_id: str, xy: np.ndarray) -> np.ndarray:
        """Exact geodesic (m) from each point to the task's goal disc in its test-time free area.

        :func:`snap_behav.spatial.visibility.geodesic_to_disc` (a visibility graph over the
        area's vertices, cached per area). A point outside the area is first moved to the
        nearest point of the area when that is within ``max_snap`` m (else ``nan``).
        """
        import shapely

        from snap_behav.spatial.visibility import disc_geodesic

        task = self.task(layout, task_id)
        area = self.free_area(layout, task_id)
        pts = np.array(xy, dtype=float).reshape(-1, 2)
        out_side = ~shapely.intersects_xy(area, pts[:, 0], pts[:, 1])
        if out_side.any():
            p = shapely.points(pts[out_side])
            near = shapely.get_coordinates(shapely.shortest_line(area.boundary, p))
            near = near.reshape(-1, 2, 2)[:, 0]
            far = np.hypot(*(near - pts[out_side]).T) > self.max_snap
            near[far] = np.nan
            pts[out_side] = near
        out = np.full(len(pts), np.nan)
        ok = np.isfinite(pts).all(axis=1)
        if ok.any():
            out[ok] = disc_geodesic(area, task.goal, task.goal_radius).lengths(pts[ok])
        return out

    def start_cells(self, layout: str, task_id: str, xy: np.ndarray) -> np.ndarray:
        """``(n, 2)`` free start cells (row, col) of the points, ``(-1, -1)`` where none is near."""
        grid = self.grid(layout, task_id)
        key = (layout, task_id)
        if key not in self._snap:
            dist, inds = ndimage.distance_transform_edt(~grid.free, return_indices=True)
            self._snap[key] = (dist * grid.cell_size, inds)
        dist, inds = self._snap[key]
        rc = grid.world_to_cell(np.asarray(xy, dtype=float).reshape(-1, 2))
        ok = grid.in_bounds(rc)
        out = np.full(rc.shape, -1, dtype=np.int64)
        r, c = rc[ok, 0], rc[ok, 1]
        near = dist[r, c] <= self.max_snap
        rr = np.where(near, inds[0][r, c], -1)
        cc = np.where(near, inds[1][r, c], -1)
        out[ok, 0], out[ok, 1] = rr, cc
        return out

    def path(self, layout: str, task_id: str, cell: tuple[int, int]) -> ReferencePath | None:
        """The reference path from ``cell`` (None when the goal cannot be reached from it)."""
        key = (layout, task_id, int(cell[0]), int(cell[1]))
        if key not in self._paths:
            task = self.task(layout, task_id)
            grid = self.grid(layout, task_id)
            start = grid.cell_to_world(np.array(cell))
            if tuple(grid.world_to_cell(np.asarray(task.start))) == (key[2], key[3]):
                start = np.asarray(task.start, dtype=float)  # exact A* from the task's start
            res = shortest_path(grid, start, task.goal)
            self._paths[key] = None if res is None else ReferencePath(
                layout, task_id, (key[2], key[3]), res[0], float(res[1]))
        return self._paths[key]


def reattach(points: np.ndarray, start_xy: np.ndarray) -> np.ndarray:
    """The reference polyline with its first vertex replaced by the trial's own start."""
    pts = np.array(points, dtype=float)
    pts[0] = start_xy
    return pts
