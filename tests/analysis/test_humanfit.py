"""Moments, distance and held-out check of the human-model fit (issue 19 item 3), on tiny
hand-built per-trial tables with exact values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from snap_behav.analysis.humanfit import (
    MIN_SCALE,
    held_out,
    moment_scales,
    smm_distance,
    trip_moments,
    with_turn_counts,
)
from snap_behav.errors import UsageError


def _trials(ratios, overlaps=None, lengths=None):
    n = len(ratios)
    return pd.DataFrame({"layout": "L", "task": "T", "subject": [f"s{i}" for i in range(n)],
                         "trial": 0, "excess_ratio": ratios,
                         "overlap_pct": overlaps if overlaps is not None else [100.0] * n,
                         "path_length_m": lengths if lengths is not None else [10.0] * n})


def test_moments_are_log_excess_quantiles_overlap_and_turns_per_100m():
    t = _trials([math.exp(v) for v in (0.0, 0.1, 0.2, 0.3, 0.4)] + [np.nan],
                overlaps=[50, 60, 70, 80, 90, 0], lengths=[10, 20, 30, 20, 20, 999])
    turns = pd.DataFrame({"layout": "L", "task": "T", "subject": ["s0", "s2", "s2", "s4", "s5"],
                          "trial": 0, "kind": ["turn", "turn", "turn", "turn", "turn"]})
    pause = pd.DataFrame({"layout": ["L"], "task": ["T"], "subject": ["s1"], "trial": [0],
                          "kind": ["pause"]})
    t = with_turn_counts(t, pd.concat([turns, pause], ignore_index=True))
    assert t["n_turns"].tolist() == [1, 0, 2, 0, 1, 1]
    m = trip_moments(t)  # the NaN-ratio trip (s5) is left out, its turn too
    assert m["log_excess_q25"] == pytest.approx(0.1)
    assert m["log_excess_q50"] == pytest.approx(0.2)
    assert m["log_excess_q75"] == pytest.approx(0.3)
    assert m["log_excess_q90"] == pytest.approx(0.36)
    assert m["overlap_mean"] == pytest.approx(0.7)
    assert m["turns_per_100m"] == pytest.approx(4.0)  # 4 turns over 100 m
    assert "turns_per_100m" not in trip_moments(t.drop(columns="n_turns"))
    with pytest.raises(UsageError, match="finite excess ratio"):
        trip_moments(_trials([np.nan]))


def test_distance_weights_each_moment_by_its_scale():
    obs = pd.Series({"a": 1.0, "b": 2.0})
    sim = pd.Series({"a": 2.0, "b": 4.0, "c": 9.0})
    assert smm_distance(obs, sim, pd.Series({"a": 0.5, "b": 1.0})) == pytest.approx(8.0)
    assert smm_distance(obs, obs, pd.Series({"a": 0.5, "b": 1.0})) == 0.0
    with pytest.raises(UsageError, match=r"\['b'\]"):
        smm_distance(obs, pd.Series({"a": 1.0}), pd.Series({"a": 1.0, "b": 1.0}))


def test_scales_are_bootstrap_standard_errors_floored():
    same = _trials([1.5] * 8, overlaps=[80.0] * 8)
    s = moment_scales(same, n_boot=20, seed=0)
    assert (s == MIN_SCALE).all()
    spread = _trials(list(np.linspace(1.0, 3.0, 30)), overlaps=list(np.linspace(0, 100, 30)))
    s1, s2 = moment_scales(spread, n_boot=50, seed=1), moment_scales(spread, n_boot=50, seed=1)
    assert s1.equals(s2) and (s1 > MIN_SCALE).all()


def test_held_out_ks_and_median_difference():
    a = _trials([1.0, 1.2, 1.4, 1.6])
    assert held_out(a, a) == {"ks": 0.0, "ks_p": 1.0, "median_observed": pytest.approx(1.3),
                              "median_model": pytest.approx(1.3), "median_diff": 0.0,
                              "n_observed": 4, "n_model": 4}
    b = _trials([2.0, 2.2, 2.4])
    r = held_out(a, b)
    assert r["ks"] == 1.0 and r["median_diff"] == pytest.approx(0.9) and r["n_model"] == 3
