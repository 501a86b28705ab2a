"""The read-out's first Gauss-Newton step from its per-template table (issue 18) gives the
computed step's numbers bit for bit, whatever the batch and however full the table is."""

import numpy as np
import pytest

from snap_behav.cognition.gridcells import GridCells, GridVectorReadout


def _rates(gc: GridCells, n: int, rng: np.random.Generator, noise: float):
    xy = rng.uniform(-30, 80, (n, 2))
    t = xy + rng.normal(0, 15, (n, 2))
    ra, rt = gc.rates(xy), gc.rates(t)
    if noise:
        ra = np.maximum(0.0, ra + noise * rng.standard_normal(ra.shape))
        rt = np.maximum(0.0, rt + noise * rng.standard_normal(rt.shape))
    return ra, rt


def _reference(ro: GridVectorReadout, ra, rt):
    ro.step0_table = False
    try:
        return ro.decode(ra, rt), ro._phases([rt, ra])
    finally:
        ro.step0_table = True


@pytest.mark.parametrize("noise", [0.0, 0.1, 1.0])
def test_table_step_is_bit_identical_to_the_computed_step(noise):
    gc = GridCells()
    ro = GridVectorReadout(gc)
    rng = np.random.default_rng(int(10 * noise) + 1)
    filled = []
    # batches of many sizes on one read-out: the table fills from misses, then hits
    for n in [1, 2, 5, 17, 64, 100, 257, 3, 100, 100, 1, 64]:
        ra, rt = _rates(gc, n, rng, noise)
        new, phases = ro.decode(ra, rt), ro._phases([rt, ra])
        ref, ref_phases = _reference(ro, ra, rt)
        assert new.tobytes() == ref.tobytes()
        for got, want in zip(phases, ref_phases, strict=True):
            for g, w in zip(got, want, strict=True):
                assert g.tobytes() == w.tobytes()
        filled.append(int(ro._s0_used.sum()))
    assert filled[-1] > filled[0] > 0  # the table was used and grew
    assert filled == sorted(filled)


def test_a_stale_table_entry_is_never_read_for_other_bits():
    """An entry is read only for the exact bits it was made from: a start that differs in
    the last bit (as a row of another batch size can) is computed, not looked up."""
    gc = GridCells()
    ro = GridVectorReadout(gc)
    rng = np.random.default_rng(7)
    ra, rt = _rates(gc, 40, rng, 0.1)
    ro.decode(ra, rt)
    assert ro._s0_used.any()
    # corrupt every stored entry's numbers but keep the keys: results must change ...
    keep = ro._s0_vec.copy()
    ro._s0_vec[ro._s0_used] += 1.0
    bad = ro.decode(ra, rt)
    ref, _ = _reference(ro, ra, rt)
    assert bad.tobytes() != ref.tobytes()
    # ... and with the keys moved by one ulp, nothing is read from the table any more
    ro._s0_key[ro._s0_used] += 1
    assert ro.decode(ra, rt).tobytes() == ref.tobytes()
    ro._s0_vec[:] = keep


def test_full_table_computes_the_rest():
    """When every variant slot of a template is taken, new starts are computed (same bits)."""
    gc = GridCells()
    ro = GridVectorReadout(gc)
    ro._s0_used[:] = True
    ro._s0_key[:] = -1  # no start has these bits
    rng = np.random.default_rng(3)
    ra, rt = _rates(gc, 50, rng, 0.1)
    got = ro.decode(ra, rt)
    ref, _ = _reference(ro, ra, rt)
    assert got.tobytes() == ref.tobytes()
    assert (ro._s0_key == -1).all()  # nothing was overwritten
