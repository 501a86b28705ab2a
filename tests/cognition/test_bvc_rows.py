"""A BVC field holds rows for free lattice points only and shares its base's rows (issue 18):
every read gives the numbers of the dense table over the whole lattice, bit for bit."""

import numpy as np
import pytest

from snap_behav.cognition import bvc as bvcmod
from snap_behav.cognition.bvc import BoundaryVectorCells, BVCField, _fill_blocked
from snap_behav.spatial.grid import GridMap


def _dense(bvc: BoundaryVectorCells, grid: GridMap, spacing: float):
    """The dense table as BVCField built it before (issue 18): rows for every lattice point,
    rays cast from the free ones, blocked ones filled from the nearest free point."""
    pts, nx, ny = bvcmod.lattice_points(grid, spacing)
    free = grid.is_free_xy(pts)
    table = np.zeros((len(pts), bvc.n_cells), np.float32)
    rays = np.zeros((len(pts), bvc.config.n_rays), np.float32)
    r = bvc.ray_distances(grid, pts[free])
    rays[free] = np.minimum(r, bvc.config.max_range)
    table[free] = bvc.rates_from_rays(r)
    _fill_blocked(table, rays, free.reshape(ny, nx))
    return table, rays, (nx, ny), int(free.sum())


def _grids():
    """A training plan and a test plan with one door closed and one opened near its west
    end (the east part lies beyond the rays' reach of both)."""
    free = np.ones((20, 64), bool)
    free[[0, -1], :] = free[:, [0, -1]] = False
    free[:, 8] = False  # a wall with a door
    free[4, 8] = True
    free[12, 30:36] = False  # a half wall
    train = GridMap(free.copy(), 1.0, (1.25, -3.0))
    free[4, 8] = False  # the door closed
    free[15, 8] = True  # another opened
    return train, GridMap(free, 1.0, (1.25, -3.0))


def _reads(f: BVCField, rng: np.random.Generator):
    lo = f.origin
    hi = lo + np.array([f.nx, f.ny]) * f.spacing
    xy = rng.uniform(lo - 0.3, hi + 0.3, (3000, 2))  # outside the lattice too (clipped)
    h = rng.uniform(-7, 7, 3000)
    return f.rates(xy), f.rays_at(xy), f.ray_toward(xy, h), f.nearest_boundary(xy)


def _dense_reads(table, rays, shape, f, rng):
    nx, ny = shape
    lo = f.origin
    hi = lo + np.array([nx, ny]) * f.spacing
    xy = rng.uniform(lo - 0.3, hi + 0.3, (3000, 2))
    h = rng.uniform(-7, 7, 3000)
    ix = np.clip(((xy[:, 0] - lo[0]) / f.spacing).astype(int), 0, nx - 1)
    iy = np.clip(((xy[:, 1] - lo[1]) / f.spacing).astype(int), 0, ny - 1)
    i = iy * nx + ix
    n = rays.shape[1]
    k = np.rint((h % (2 * np.pi)) / (2 * np.pi / n)).astype(int) % n
    return table[i], rays[i], rays[i, k], rays[i].min(axis=1)


@pytest.mark.parametrize("with_base", [False, True])
def test_reads_equal_the_dense_tables(with_base, monkeypatch):
    monkeypatch.setattr(bvcmod, "FIELD_CHUNK", 97)
    train, test = _grids()
    bvc = BoundaryVectorCells()
    base = BVCField(bvc, train, spacing=0.5)
    f = BVCField(bvc, test, spacing=0.5, base=base if with_base else None)
    table, rays, shape, n_free = _dense(bvc, test, 0.5)
    assert f.table.tobytes() == table.tobytes()
    assert f.rays.tobytes() == rays.tobytes()
    got = _reads(f, np.random.default_rng(2))
    want = _dense_reads(table, rays, shape, f, np.random.default_rng(2))
    for a, b in zip(got, want, strict=True):
        assert a.tobytes() == b.tobytes()
    if with_base:
        # only the rows near the changed doors are its own; the rest are the base's arrays
        assert 0 < f.n_rows < 0.6 * base.n_rows
        assert all(p is q for p, q in zip(f._parts[:-1], base._parts, strict=True))
    else:
        assert f.n_rows == n_free < len(table)  # free lattice points only


def test_stored_rows_read_back_the_same_with_and_without_a_base(tmp_path, monkeypatch):
    monkeypatch.setenv("SNAP_BEHAV_CACHE", str(tmp_path))
    train, test = _grids()
    bvc = BoundaryVectorCells()
    base = BVCField(bvc, train, spacing=0.5, cache=True)
    cold = BVCField(bvc, test, spacing=0.5, base=base, cache=True)  # computed and stored

    def refuse(*a, **k):
        raise AssertionError("computed instead of read")

    monkeypatch.setattr(bvcmod._Rows, "_compute", refuse)
    for b in (base, None):
        warm = BVCField(bvc, test, spacing=0.5, base=b, cache=True)
        assert warm.table.tobytes() == cold.table.tobytes()
        assert warm.rays.tobytes() == cold.rays.tobytes()
    assert BVCField(bvc, test, spacing=0.5, base=base, cache=True).n_rows == cold.n_rows


def test_a_plan_without_free_lattice_points_reads_zeros():
    grid = GridMap(np.zeros((4, 4), bool), 1.0, (0.0, 0.0))
    f = BVCField(BoundaryVectorCells(), grid, spacing=0.5)
    assert not f.rates(np.array([[1.0, 1.0]])).any()
    assert not f.rays.any()


@pytest.mark.parametrize("base_lazy", [False, True])
def test_a_lazy_field_computes_rows_on_first_read_with_the_same_numbers(base_lazy):
    train, test = _grids()
    bvc = BoundaryVectorCells()
    eager = BVCField(bvc, test, spacing=0.5, base=BVCField(bvc, train, spacing=0.5))
    base = BVCField(bvc, train, spacing=0.5, lazy=base_lazy)
    lazy = BVCField(bvc, test, spacing=0.5, base=base, lazy=True)
    assert lazy.rows_computed == 0
    one = np.array([[10.3, 2.2], [10.4, 2.1], [40.0, 5.0]])
    small = BVCField(bvc, test, spacing=0.5, base=BVCField(bvc, train, spacing=0.5, lazy=True),
                     lazy=True)
    a = small.rates(one)
    assert 0 < small.rows_computed + sum(
        int(p.done.sum()) for p in small._parts[:-1] if p.done is not None) <= 3
    assert a.tobytes() == eager.rates(one).tobytes()
    for s in (11, 12, 11):  # reads in several steps: some rows new, some computed before
        g = _reads(lazy, np.random.default_rng(s))
        w = _reads(eager, np.random.default_rng(s))
        for x, y in zip(g, w, strict=True):
            assert x.tobytes() == y.tobytes()
    assert lazy.table.tobytes() == eager.table.tobytes()  # every row now
    assert lazy.rays.tobytes() == eager.rays.tobytes()


def test_large_lattices_are_lazy_and_not_stored(tmp_path, monkeypatch):
    monkeypatch.setenv("SNAP_BEHAV_CACHE", str(tmp_path))
    monkeypatch.setattr(bvcmod, "LAZY_POINTS", 100)
    train, _ = _grids()
    bvc = BoundaryVectorCells()
    f = BVCField(bvc, train, spacing=0.5, cache=True)
    assert f.lazy and f.rows_computed == 0
    f.rates(np.array([[5.0, 5.0]]))
    assert f.rows_computed == 1
    assert not list(tmp_path.rglob("*bvc*"))  # a lazy field is not stored
    monkeypatch.setattr(bvcmod, "LAZY_POINTS", 10**9)
    g = BVCField(bvc, train, spacing=0.5, cache=True)  # small: computed and stored
    assert not g.lazy and list(tmp_path.rglob("*"))
    monkeypatch.setattr(bvcmod, "LAZY_POINTS", 100)
    h = BVCField(bvc, train, spacing=0.5, cache=True)  # a stored table is read, not lazy
    assert not h.lazy and h.rows_computed == h.n_rows
    assert h.table.tobytes() == f.table.tobytes() == g.table.tobytes()


def test_points_near_a_change_are_those_within_reach_of_a_changed_cell():
    """_changed_since's dilation in two passes (column, row) marks exactly the lattice points
    whose cell lies within the rays' reach (Chebyshev) of a changed cell."""
    from scipy.ndimage import binary_dilation

    train, test = _grids()
    bvc = BoundaryVectorCells()
    base = BVCField(bvc, train, spacing=0.5, lazy=True)
    f = BVCField(bvc, test, spacing=0.5, base=base, lazy=True)
    xs = f.origin[0] + (np.arange(f.nx) + 0.5) * f.spacing
    ys = f.origin[1] + (np.arange(f.ny) + 0.5) * f.spacing
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], -1)
    reach = int(np.ceil(bvc.config.max_range / test.cell_size)) + 1
    square = binary_dilation(train.free != test.free, np.ones((2 * reach + 1,) * 2, bool))
    rc = np.clip(test.world_to_cell(pts), 0, np.array(test.shape) - 1)
    want = np.flatnonzero(square[rc[:, 0], rc[:, 1]])
    got = f._changed_since(base, pts)
    assert 0 < len(got) < len(pts)
    assert np.array_equal(got, want)
