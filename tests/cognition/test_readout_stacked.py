"""The stacked grid-cell read-out (every module and both populations in one pass, issue 18)
gives the per-module read-out's numbers bit for bit."""

import numpy as np
import pytest

from snap_behav.cognition.gridcells import GridCellConfig, GridCells, GridVectorReadout


def _pairs(gc: GridCells, n: int, seed: int, noise: float):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-20, 60, (n, 2))
    t = xy + rng.normal(0, 12, (n, 2))
    ra, rt = gc.rates(xy), gc.rates(t)
    if noise:
        ra = np.maximum(0.0, ra + noise * rng.standard_normal(ra.shape))
        rt = np.maximum(0.0, rt + noise * rng.standard_normal(rt.shape))
    return ra, rt


@pytest.mark.parametrize("n", [1, 3, 64, 257])
@pytest.mark.parametrize("noise", [0.0, 0.1, 1.0])
def test_stacked_decode_is_bit_identical_to_the_per_module_read_out(n, noise):
    gc = GridCells()
    ro = GridVectorReadout(gc)
    assert ro._stack  # the default population: 9 cells in every module
    ra, rt = _pairs(gc, n, seed=n, noise=noise)
    new = ro.decode(ra, rt)
    pt, pa = ro._phases([rt, ra])
    ro._stack = False
    old = ro.decode(ra, rt)
    assert new.tobytes() == old.tobytes()
    for m in range(gc.n_modules):
        assert pt[m].tobytes() == ro._phase(rt, m).tobytes()
        assert pa[m].tobytes() == ro._phase(ra, m).tobytes()


def test_unequal_modules_use_the_per_module_read_out():
    gc = GridCells()
    ro = GridVectorReadout(gc)
    # a population whose modules differ in size cannot be stacked: the loop reads it
    gc.module = gc.module.copy()
    gc.module[0] = 1
    ro2 = GridVectorReadout(gc)
    assert not ro2._stack and ro._stack
    ra, rt = _pairs(gc, 20, seed=3, noise=0.1)
    assert np.isfinite(ro2.decode(ra, rt)).all()


def test_stacked_decode_recovers_noise_free_goal_vectors():
    gc = GridCells(GridCellConfig())
    ro = GridVectorReadout(gc)
    rng = np.random.default_rng(5)
    a = rng.uniform(0, 50, (40, 2))
    b = a + rng.uniform(-25, 25, (40, 2))
    v = ro.decode(gc.rates(a), gc.rates(b))
    assert np.abs(v - (b - a)).max() < 1e-6
