"""Discrete Frechet, DTW and Hausdorff against a direct O(nm) reference."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import directed_hausdorff

from snap_behav.analysis.similarity import (
    discrete_frechet,
    dtw,
    hausdorff,
    resample_curve,
    similarity,
    similarity_to_astar,
)


def reference(p, q):
    n, m = len(p), len(q)
    d = np.hypot(*(p[:, None] - q[None]).transpose(2, 0, 1))
    f = np.full((n, m), np.inf)
    w = np.full((n, m), np.inf)
    for i in range(n):
        for j in range(m):
            prev = [(i - 1, j), (i - 1, j - 1), (i, j - 1)]
            pf = min([f[a, b] for a, b in prev if a >= 0 and b >= 0], default=0.0)
            pw = min([w[a, b] for a, b in prev if a >= 0 and b >= 0], default=0.0)
            f[i, j] = max(d[i, j], pf)
            w[i, j] = d[i, j] + pw
    h = max(directed_hausdorff(p, q)[0], directed_hausdorff(q, p)[0])
    return f[-1, -1], w[-1, -1], h


def test_batched_measures_equal_the_direct_recurrences():
    rng = np.random.default_rng(0)
    a = [rng.normal(size=(int(rng.integers(1, 14)), 2)) for _ in range(40)]
    b = [rng.normal(size=(int(rng.integers(1, 10)), 2)) for _ in range(40)]
    got = similarity(a, b, batch_cells=200)
    want = np.array([reference(p, q) for p, q in zip(a, b, strict=True)])
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_known_values_and_symmetry():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    q = p + [0.0, 1.0]
    assert discrete_frechet(p, q) == pytest.approx(1.0)
    assert dtw(p, q) == pytest.approx(3.0)
    assert hausdorff(p, q) == pytest.approx(1.0)
    r = np.array([[0.0, 0.0], [5.0, 3.0]])
    assert discrete_frechet(p, r) == pytest.approx(discrete_frechet(r, p))
    assert hausdorff(p, r) == pytest.approx(hausdorff(r, p))
    assert discrete_frechet(p, p[::-1]) == pytest.approx(2.0)  # direction matters
    assert hausdorff(p, p[::-1]) == pytest.approx(0.0)         # a set measure does not


def test_resample_curve_keeps_ends_and_spacing():
    c = resample_curve(np.array([[0.0, 0.0], [10.0, 0.0]]), 1.0)
    assert len(c) == 11 and np.allclose(np.diff(c[:, 0]), 1.0)


def test_similarity_to_astar_is_zero_for_the_astar_walk(room):
    from tests.analysis.conftest import trial_frame, walk

    xy, t = walk([(2.5, 5.5), (17.5, 5.5)])
    off_xy, off_t = walk([(2.5, 5.5), (10.0, 8.5), (17.5, 5.5)])
    import pandas as pd

    s = pd.concat([trial_frame(xy, t), trial_frame(off_xy, off_t, trial=1)])
    out = similarity_to_astar(s, {"room": room}, step=0.5)
    assert out.loc[0, "frechet_m"] == pytest.approx(0.0, abs=1e-9)
    assert out.loc[0, "hausdorff_m"] == pytest.approx(0.0, abs=1e-9)
    assert out.loc[1, "hausdorff_m"] == pytest.approx(3.0, abs=0.25)  # within step / 2
    assert out.loc[1, "frechet_m"] >= out.loc[1, "hausdorff_m"] - 1e-9
