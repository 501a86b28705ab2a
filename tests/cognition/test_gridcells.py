"""Grid cells (paper 3.2, Eq. 6-7): periodicity on the hexagonal lattice, the direction code."""

import math

import numpy as np
import pytest

from snap_behav.cognition.gridcells import GridCellConfig, GridCells, direction_readout_error


@pytest.mark.parametrize("scale", [10.0, 15.0, 23.0, 34.0])
def test_maps_are_periodic_on_the_hex_lattice(scale):
    gc = GridCells(GridCellConfig(scales=(scale,)))
    a1, a2 = gc.lattice_basis(scale)
    rng = np.random.default_rng(0)
    p = rng.uniform(-50, 50, (200, 2))
    for shift in (a1, a2, a1 - a2, 3 * a1 + 2 * a2):
        np.testing.assert_allclose(gc.rates(p + shift), gc.rates(p), atol=1e-9)
    # ...and not periodic at half a lattice vector (the pattern is not trivially flat)
    assert np.abs(gc.rates(p + a1 / 2) - gc.rates(p)).max() > 1.0
    # peaks spaced `scale` apart, at 60 degrees to each other
    assert np.linalg.norm(a1) == pytest.approx(scale)
    assert math.degrees(math.acos(a1 @ a2 / scale**2)) == pytest.approx(60.0)


def test_eq6_peak_and_floor():
    gc = GridCells(GridCellConfig(phases_per_axis=1))  # the paper's single offset (0, 0)
    assert gc.n_cells == 4
    np.testing.assert_allclose(gc.rates(np.zeros((1, 2))), 7.8)  # prod = 8, minus 0.2
    r = gc.rates(np.random.default_rng(1).uniform(0, 100, (500, 2)))
    assert r.min() >= 0.0 and r.max() <= 7.8 + 1e-12


def test_population_tiles_phases():
    gc = GridCells()
    assert gc.n_cells == 4 * 9
    # cells of one module are shifted copies: cell j at p equals cell 0 at p - o_j
    p = np.random.default_rng(2).uniform(0, 30, (50, 2))
    for j in range(9):
        np.testing.assert_allclose(gc.rates(p)[:, j],
                                   gc.rates(p - gc.offsets[j])[:, 0], atol=1e-9)


def test_direction_code_is_zero_at_the_target_and_antisymmetric():
    gc = GridCells()
    a = np.array([[3.0, 4.0], [10.0, -2.0]])
    t = np.array([[8.0, 1.0], [12.0, 5.0]])
    assert np.allclose(gc.direction_code(a, a), 0.0)
    np.testing.assert_allclose(gc.direction_code(a, t), -gc.direction_code(t, a))
    assert np.abs(gc.direction_code(a, t)).max() <= 1.0


def test_nested_linear_readout_beats_chance_and_single_module():
    gc = GridCells()
    d = np.array([2.0, 4.0])
    nested = direction_readout_error(gc, (0, 0, 30, 30), d, n_train=2000, n_test=500, seed=0)
    single = direction_readout_error(gc, (0, 0, 30, 30), d, modules=(0,), n_train=2000,
                                     n_test=500, seed=0)
    assert np.all(nested < math.radians(60))  # chance is 90 degrees
    assert np.all(nested < single)
