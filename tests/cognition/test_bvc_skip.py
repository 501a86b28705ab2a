"""The skipping ray caster (:class:`snap_behav.cognition.bvc.RayGrid`, issue 18) returns the
plain Amanatides-Woo traversal's distances bit for bit, on the agent's 1 m and 0.25 m rasters."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from snap_behav.cognition.bvc import (
    BoundaryVectorCells,
    BVCField,
    RayGrid,
    grid_ray_distances,
    lattice_points,
)
from snap_behav.spatial.grid import GridMap, rasterize

ANGLES = BoundaryVectorCells().ray_angles  # the BVC's 72 rays, every 5 degrees
MAX_POINTS = 3000  # lattice points per plan (a fixed stride through the lattice beyond it)


@cache
def _layout(name: str):
    if name == "office-r-52":
        from snap_behav.layouts.generate import generate_venue
        from snap_behav.layouts.transform import moved

        return moved(generate_venue("office", 3)[0], rotation_deg=-52)[0]
    if name == "magellan:A:10":
        from snap_behav.humans.magellan import town_venue

        return town_venue("magellan:A", 10.0).layout
    from snap_behav.catalog import load_layout

    return load_layout(name)


def _lattice(grid: GridMap, spacing: float = 0.25) -> np.ndarray:
    """The free points of the BVC lattice over ``grid`` (as :class:`BVCField` builds it)."""
    pts, _, _ = lattice_points(grid, spacing)
    pts = pts[grid.is_free_xy(pts)]
    return pts[:: max(1, math.ceil(len(pts) / MAX_POINTS))]


def _both(grid: GridMap, xy: np.ndarray, angles: np.ndarray, max_range: float,
          chunk: int = 4096, reach: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    if reach is None:
        reach = int(math.ceil(max_range / grid.cell_size)) + 4
    prepared = RayGrid(grid, reach)
    plain, skip = [], []
    for i in range(0, len(xy), chunk):
        plain.append(grid_ray_distances(grid, xy[i:i + chunk], angles, max_range,
                                        method="plain"))
        skip.append(grid_ray_distances(grid, xy[i:i + chunk], angles, max_range,
                                       prepared=prepared))
    return np.concatenate(plain), np.concatenate(skip)


@pytest.mark.parametrize("resolution", [1.0, 0.25])
@pytest.mark.parametrize("plan", ["deepmind", "fep", "fourroom", "office-r-52",
                                  "magellan:A:10"])
def test_skip_equals_plain_traversal_on_the_plans(plan, resolution):
    grid = rasterize(_layout(plan), resolution)
    xy = _lattice(grid)
    plain, skip = _both(grid, xy, ANGLES, 9.0)
    assert plain.shape == (len(xy), len(ANGLES))
    assert np.array_equal(skip, plain)
    # the rays see walls (not all capped) and open space (some capped): both paths tested
    assert (plain < 9.0).mean() > 0.1
    if plan in ("fep", "magellan:A:10"):
        assert (plain == 9.0).any()


def test_skip_equals_plain_on_random_grids_and_awkward_rays():
    """Random walls, points on cell lines and corners, outside the grid and in walls, rays along
    the axes and the diagonals, arbitrary angles, ranges short and long."""
    rng = np.random.default_rng(18)
    for trial in range(12):
        rows, cols = rng.integers(3, 40, 2)
        free = rng.random((rows, cols)) < rng.uniform(0.5, 0.97)
        cell = float(rng.choice([1.0, 0.25, 0.3]))
        grid = GridMap(free, cell, (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50))))
        n = 300
        xy = np.asarray(grid.origin) + rng.uniform(-1, [cols + 1, rows + 1], (n, 2)) * cell
        snap = rng.random(n) < 0.3  # on a vertical cell line, a horizontal one, or a corner
        xy[snap] = (np.asarray(grid.origin) + np.round(xy[snap] / cell - np.asarray(
            grid.origin) / cell) * cell)
        angles = np.concatenate([np.arange(8) * math.pi / 4, rng.uniform(0, 2 * math.pi, 24)])
        max_range = float(rng.choice([0.7, 3.0, 9.0, 40.0])) * cell * (1 + trial % 3)
        reach = [None, 1, 2, 5][trial % 4]  # short jumps: many jump + step rounds per ray
        plain, skip = _both(grid, xy, angles, max_range, chunk=97, reach=reach)
        assert np.array_equal(skip, plain), (trial, np.abs(skip - plain).max())


def test_skip_handles_points_in_walls_outside_and_no_points():
    free = np.zeros((6, 6), dtype=bool)
    free[1:-1, 1:-1] = True
    grid = GridMap(free)
    xy = np.array([[0.5, 0.5], [-3.0, 2.0], [3.0, 3.0]])  # in a wall, outside, inside
    r = grid_ray_distances(grid, xy, ANGLES, 9.0)
    assert np.array_equal(r[:2], np.zeros((2, len(ANGLES))))
    assert r[2, 0] == pytest.approx(2.0) and r[2, 18] == pytest.approx(2.0)
    assert grid_ray_distances(grid, np.zeros((0, 2)), ANGLES, 9.0).shape == (0, len(ANGLES))
    with pytest.raises(ValueError, match="method"):
        grid_ray_distances(grid, xy, ANGLES, 9.0, method="fast")
    with pytest.raises(ValueError, match="another grid"):
        grid_ray_distances(grid, xy, ANGLES, 9.0, prepared=RayGrid(GridMap(free.copy())))


def test_field_rays_equal_the_plain_traversal():
    """What the agent reads: a BVCField on the 0.25 m raster holds the plain caster's rays."""
    grid = rasterize(_layout("fourroom"), 0.25)
    bvc = BoundaryVectorCells()
    field = BVCField(bvc, grid)
    xs = grid.origin[0] + (np.arange(field.nx) + 0.5) * field.spacing
    ys = grid.origin[1] + (np.arange(field.ny) + 0.5) * field.spacing
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], -1)
    inside = np.flatnonzero(grid.is_free_xy(pts))
    plain = grid_ray_distances(grid, pts[inside], bvc.ray_angles, bvc.config.max_range,
                               method="plain")
    assert np.array_equal(field.rays[inside], plain.astype(np.float32))
