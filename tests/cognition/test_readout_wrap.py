"""The grid-cell read-out's lattice wrap (issue 18: written without broadcasts over the
length-2 axis) gives the straightforward version's numbers bit for bit."""

import numpy as np
import pytest

from snap_behav.cognition.gridcells import GridCells, GridVectorReadout


def _reference_wrap(ro: GridVectorReadout, d: np.ndarray, m: int) -> np.ndarray:
    """The wrap as first written: ``d`` minus the nearest of the four corners of its cell."""
    uv = d @ ro._inv[m].T
    base = np.floor(uv)
    best = None
    for du in (0.0, 1.0):
        for dv in (0.0, 1.0):
            corner = (base + np.array([du, dv])) @ ro._bases[m].T
            res = d - corner
            if best is None:
                best = res
            else:
                better = (res * res).sum(-1) < (best * best).sum(-1)
                best = np.where(better[..., None], res, best)
    return best


@pytest.mark.parametrize("shape", [(1, 2), (7, 2), (100, 2), (1, 25, 2), (33, 25, 2),
                                   (5, 1, 2), (4, 3, 2)])
@pytest.mark.parametrize("scale", [0.5, 30.0, 200.0])
def test_wrap_is_bit_identical_to_the_reference(shape, scale):
    ro = GridVectorReadout(GridCells())
    rng = np.random.default_rng(len(shape) * 100 + shape[0])
    d = rng.uniform(-scale, scale, shape)
    d.reshape(-1)[:: 7] = -0.0  # signed zeros on the way (floor(-0.0) is -0.0)
    d.reshape(-1)[3:: 11] = 0.0
    for m in range(ro.gc.n_modules):
        got = ro._wrap(d, m)
        assert got.shape == d.shape
        assert got.tobytes() == _reference_wrap(ro, d, m).tobytes()
        # the nearest lattice point: no corner is closer than the one chosen
        assert np.all(np.hypot(got[..., 0], got[..., 1]) <= ro.gc.config.scales[m])


def test_wrap_leaves_its_input_alone():
    ro = GridVectorReadout(GridCells())
    d = np.random.default_rng(1).uniform(-40, 40, (20, 25, 2))
    before = d.copy()
    ro._wrap(d, 2)
    assert np.array_equal(d, before)
