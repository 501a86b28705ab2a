"""Properties of the vectorised segment operations."""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from snap_behav.analysis.segments import (
    distance_to_references,
    pad_polylines,
    per_trial_sum,
    resample_along_arc,
    segment_lengths,
)
from snap_behav.io.trials import index_trials


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 30), min_size=1, max_size=8), st.integers(0, 2**31 - 1),
       st.floats(0.05, 3.0))
def test_resampled_weights_add_up_to_each_trial_length(sizes, seed, step):
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    x, y = rng.normal(0, 5, n), rng.normal(0, 5, n)
    t = np.arange(n, dtype=float)
    starts = np.concatenate([[0], np.cumsum(sizes)])
    length = per_trial_sum(segment_lengths(x, y, starts), starts)
    rs = resample_along_arc(x, y, t, starts, step)
    np.testing.assert_allclose(per_trial_sum(rs.weight, rs.starts), length, atol=1e-9)
    assert (np.diff(rs.trial) >= 0).all()
    assert (rs.weight <= step + 1e-9).all()
    # every resampled point lies on its own trial's polyline
    for i in range(len(sizes)):
        lo, hi = starts[i], starts[i + 1]
        line = np.column_stack([x[lo:hi], y[lo:hi]])
        a, b, v = pad_polylines([line])
        pts = rs.xy[rs.starts[i]:rs.starts[i + 1]]
        d = distance_to_references(pts, np.zeros(len(pts), dtype=np.int64), a, b, v)
        assert np.all(d < 1e-7)


def test_index_trials_groups_interleaved_rows_in_time_order():
    df = pd.DataFrame({"study": "s", "layout": "l", "task": "T1", "source": "human",
                       "subject": ["a", "b", "a", "b", "a"], "trial": 0,
                       "t": [2.0, 0.0, 0.0, 1.0, 1.0], "x": [2.0, 10.0, 0.0, 11.0, 1.0],
                       "y": 0.0})
    idx = index_trials(df)
    assert idx.n_trials == 2 and idx.sizes.tolist() == [3, 2]
    assert idx.take(df["x"].to_numpy()).tolist() == [0.0, 1.0, 2.0, 10.0, 11.0]
    assert idx.keys["subject"].tolist() == ["a", "b"]
