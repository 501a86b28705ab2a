"""Boundary vector cells (Barry et al. 2006): tuning to a wall's distance and direction."""

import math

import numpy as np
import pytest

from snap_behav.cognition.bvc import BoundaryVectorCells, BVCField, grid_ray_distances
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import cast_rays


def _box(width=40, height=40):
    free = np.zeros((height, width), dtype=bool)
    free[1:-1, 1:-1] = True
    return GridMap(free)


@pytest.mark.parametrize("cell", [0, 3, 14, 27, 40, 55])
def test_bvc_fires_most_with_a_wall_at_its_preferred_distance_and_direction(cell):
    bvc = BoundaryVectorCells()
    d, phi = bvc.pref_distance[cell], bvc.pref_direction[cell]
    grid = _box()
    centre = np.array([20.0, 20.0])
    # the wall faced along phi: put the agent so that this wall is at distance d0
    dists = np.linspace(0.3, 8.0, 78)
    u = np.array([math.cos(phi), math.sin(phi)])
    # distance from the centre to the box wall along u (inner wall surface at 1 m and 39 m)
    rays = grid_ray_distances(grid, centre[None], np.array([phi]), 50.0)[0, 0]
    pts = centre + (rays - dists)[:, None] * u
    r = bvc.rates(grid, pts)[:, cell]
    best = dists[np.argmax(r)]
    assert abs(best - d) <= 0.25 * d + 0.15
    # and most for the wall in its preferred direction: rotate the heading away
    near = centre + (rays - d) * u
    rate_here = bvc.rates(grid, near[None])[0, cell]
    for other in (phi + math.pi / 2, phi + math.pi):
        v = np.array([math.cos(other), math.sin(other)])
        ro = grid_ray_distances(grid, centre[None], np.array([other]), 50.0)[0, 0]
        p = centre + (ro - d) * v
        assert bvc.rates(grid, p[None])[0, cell] < 0.5 * rate_here


def test_rates_near_one_at_the_preferred_wall_and_zero_in_the_open():
    bvc = BoundaryVectorCells()
    grid = _box(60, 60)
    cell = bvc.config.distances.index(3.0) * bvc.config.n_directions  # 3 m, east
    r = bvc.rates(grid, np.array([[59.0 - 3.0, 30.0], [30.0, 30.0]]))[:, cell]
    assert r[0] == pytest.approx(1.0, abs=0.1)
    assert r[1] < 1e-3


def test_grid_rays_match_marching():
    free = np.ones((20, 20), dtype=bool)
    free[[0, -1], :] = free[:, [0, -1]] = False
    free[5:15, 10] = False
    grid = GridMap(free)
    rng = np.random.default_rng(0)
    xy = grid.xy_of_state(rng.integers(0, grid.n_free, 100)) + rng.uniform(-0.4, 0.4, (100, 2))
    ang = np.linspace(0, 2 * math.pi, 36, endpoint=False)
    exact = grid_ray_distances(grid, xy, ang, 9.0)
    marched = cast_rays(grid, xy, ang, 9.0, step=0.01)
    assert np.median(np.abs(exact - marched)) < 0.02
    assert np.quantile(np.abs(exact - marched), 0.99) < 0.05


def test_boundary_signal_and_field_lookup():
    bvc = BoundaryVectorCells()
    grid = _box(30, 30)
    p = np.array([[27.0, 15.0]])  # wall 2 m to the east, open to the west
    r = bvc.rates(grid, p)
    assert bvc.boundary_near(r, np.array([0.0]))[0]
    assert not bvc.boundary_near(r, np.array([math.pi]))[0]
    field = BVCField(bvc, grid, spacing=0.5)
    q = p + 0.1  # the lattice point whose square holds p + 0.1 is p + 0.25
    np.testing.assert_allclose(field.rates(q), bvc.rates(grid, p + 0.25), atol=1e-5)
    assert field.nearest_boundary(p)[0] == pytest.approx(2.0, abs=0.3)


def test_rates_equal_the_barry_sum_over_rays():
    """The separable sum (radial term per preferred distance, a weighted sum over kept rays)
    equals the direct Barry et al. sum per cell over its rays."""
    bvc = BoundaryVectorCells()
    c = bvc.config
    rng = np.random.default_rng(3)
    rays = rng.uniform(0.1, 8.0, (50, c.n_rays))
    rays[rng.random(rays.shape) < 0.3] = np.inf
    got = bvc.rates_from_rays(rays)
    dtheta = bvc.ray_angles[None, :] - bvc.pref_direction[:, None]
    dtheta = (dtheta + math.pi) % (2 * math.pi) - math.pi
    ang = np.exp(-0.5 * (dtheta / c.sigma_ang) ** 2) * (2 * math.pi / c.n_rays)
    step = 2 * math.pi / c.n_rays
    half = math.ceil(3.5 * c.sigma_ang / step)  # rays kept each side (beyond: < 0.3 % weight)
    ang[np.abs(dtheta) > (half + 0.5) * step] = 0.0
    sig = bvc.sigma_rad[:, None]
    rad = np.exp(-0.5 * ((rays[:, None, :] - bvc.pref_distance[:, None]) / sig) ** 2) / (
        math.sqrt(2 * math.pi) * sig)
    want = (rad * ang).sum(axis=-1) / bvc._norm
    np.testing.assert_allclose(got, want, atol=2e-5)


def test_a_row_of_rates_does_not_depend_on_the_rows_computed_with_it():
    """Same rays, same rates bit for bit, alone, in a small batch or in a large one (what lets
    a partly rebuilt field equal a fresh one on any CPU)."""
    bvc = BoundaryVectorCells()
    rng = np.random.default_rng(4)
    rays = rng.uniform(0.1, 8.0, (3000, bvc.config.n_rays))
    rays[rng.random(rays.shape) < 0.3] = np.inf
    whole = bvc.rates_from_rays(rays)
    for rows in (slice(1234, 1235), slice(7, 20), slice(2990, 3000), slice(100, 2100)):
        np.testing.assert_array_equal(bvc.rates_from_rays(rays[rows]), whole[rows])


def test_field_reused_from_a_base_grid_equals_a_fresh_one():
    """A door change only alters rays within max_range: the field built from the training
    layout's is identical, array for array, to one built from scratch."""
    free = np.ones((30, 40), bool)
    free[:, 20] = False  # a wall with two doors
    free[5, 20] = True
    base_grid = GridMap(free.copy(), 1.0, (0.0, 0.0))
    free[5, 20] = False  # door closed
    free[25, 20] = True  # another opened
    test_grid = GridMap(free, 1.0, (0.0, 0.0))
    bvc = BoundaryVectorCells()
    base = BVCField(bvc, base_grid, spacing=0.5)
    reused = BVCField(bvc, test_grid, spacing=0.5, base=base)
    fresh = BVCField(bvc, test_grid, spacing=0.5)
    np.testing.assert_array_equal(reused.rays, fresh.rays)
    np.testing.assert_array_equal(reused.table, fresh.table)
    assert not np.array_equal(reused.table, base.table)
    # an incompatible base (other spacing) is ignored, not misused
    other = BVCField(bvc, test_grid, spacing=0.5, base=BVCField(bvc, base_grid, spacing=1.0))
    np.testing.assert_array_equal(other.table, fresh.table)


def test_rays_of_a_plan_turned_by_90_degrees_are_the_turned_rays():
    """Rays through cell corners (45 degrees from lattice points) follow one rule whichever
    axis comes first, so turning the plan turns every ray exactly (the portable controller's
    allocentric BVC input is then turned with the plan, not changed)."""
    from snap_behav.cognition.bvc import grid_ray_distances
    from snap_behav.spatial.grid import GridMap

    rng = np.random.default_rng(4)
    ny, nx = 23, 31
    free = rng.random((ny, nx)) > 0.25
    grid = GridMap(free, 1.0, (0.0, 0.0))
    r_idx, c_idx = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    turned = GridMap(free[ny - 1 - c_idx, r_idx], 1.0, (-float(ny), 0.0))
    xy = (rng.integers(0, 8 * min(nx, ny), (400, 2)) + 0.5) / 8.0  # lattice points, 1/8 m
    k = 72
    angles = 2 * np.pi * np.arange(k) / k
    d0 = grid_ray_distances(grid, xy, angles, 9.0)
    d1 = grid_ray_distances(turned, np.stack([-xy[:, 1], xy[:, 0]], axis=1), angles, 9.0)
    np.testing.assert_allclose(d1, np.roll(d0, k // 4, axis=1), atol=1e-9)


def test_a_point_in_a_blocked_cell_senses_what_the_nearest_free_point_senses():
    """An agent's body can reach into a 1 m cell the grid marks blocked (beside a door slab):
    it must still sense the boundary (it used to read all-zero rates: open space everywhere)."""
    free = np.ones((20, 20), bool)
    free[:, 10] = False  # a wall along x = 10..11
    grid = GridMap(free, 1.0, (0.0, 0.0))
    bvc = BoundaryVectorCells()
    field = BVCField(bvc, grid, spacing=0.25)
    inside = np.array([[10.1, 5.0]])  # 0.1 m into the blocked column, from the west
    west = np.array([[9.875, 5.125]])  # the nearest lattice point in a free cell
    assert field.rates(inside).max() > 0.0
    np.testing.assert_array_equal(field.rates(inside), field.rates(west))
    assert bvc.boundary_near(field.rates(inside), np.array([0.0]))[0]
    np.testing.assert_array_equal(field.rays_at(inside), field.rays_at(west))
