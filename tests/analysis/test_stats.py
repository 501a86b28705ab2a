"""Agent-vs-human tests per task and the mixed model."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from snap_behav.analysis.stats import bootstrap_diff_ci, cohens_d, compare_sources, mixed_model


def generated(effect: float, *, seed: int = 0, n_h: int = 24, n_a: int = 16,
              shared_ids: bool = False) -> pd.DataFrame:
    """SYNTHETIC table: path length = 30 + 3 * task index + effect * agent + subject + noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for src, n in (("human", n_h), ("agent", n_a)):
        for s in range(n):
            u = rng.normal(0, 3.0)
            sid = f"{s:02d}" if shared_ids else f"{src[0]}{s:02d}"
            for k, task in enumerate(("T1", "T2", "T3", "T4", "T5")):
                for trial in range(2):
                    y = 30 + 3 * k + (effect if src == "agent" else 0) + u + rng.normal(0, 2.0)
                    rows.append({"layout": "L", "task": task, "source": src, "subject": sid,
                                 "trial": trial, "path_length_m": y, "synthetic": True})
    return pd.DataFrame(rows)


def test_mixed_model_recovers_a_built_in_source_effect():
    res = mixed_model(generated(-6.0, seed=1))
    row = res.terms.set_index("term").loc["source[agent]"]
    assert row.ci_low < -6.0 < row.ci_high
    assert row.estimate == pytest.approx(-6.0, abs=2.5)
    assert row.p < 0.01
    assert res.method == "reml-grouped" and res.n_groups == 40  # the default fitter
    # the subject variance (3^2) is found too, roughly
    assert 2.0 < res.terms.set_index("term").loc["subject variance", "estimate"] < 25.0
    null = mixed_model(generated(0.0, seed=2)).terms.set_index("term").loc["source[agent]"]
    assert null.ci_low < 0.0 < null.ci_high


def test_an_unconverged_mixed_model_falls_back_to_clustered_ols_and_says_so(monkeypatch):
    """No p-value comes from an unconverged fit: if no optimiser converges, the model is OLS
    with subject-clustered standard errors, named as such, with the reason kept."""
    from statsmodels.regression.mixed_linear_model import MixedLM

    real_fit = MixedLM.fit

    def unconverged(self, *args, **kwargs):
        res = real_fit(self, *args, **kwargs)
        res.converged = False
        return res

    monkeypatch.setattr(MixedLM, "fit", unconverged)
    res = mixed_model(generated(-6.0, seed=1), fitter="mixedlm")
    assert res.method == "ols-cluster" and res.converged
    assert any("did not converge" in w for w in res.warnings)
    row = res.terms.set_index("term").loc["source[agent]"]
    assert row.ci_low < -6.0 < row.ci_high


def test_shared_subject_ids_across_sources_are_not_merged():
    res = mixed_model(generated(-6.0, seed=1, shared_ids=True))
    assert res.n_groups == 40  # 24 humans + 16 agents even though ids 00..15 repeat


def test_compare_sources_matches_scipy_and_holm_is_monotone():
    df = generated(-4.0, seed=3)
    out = compare_sources(df, n_boot=2000, seed=5)
    assert len(out) == 5
    t1 = df[df.task == "T1"]
    a = t1.loc[t1.source == "agent", "path_length_m"].to_numpy()
    h = t1.loc[t1.source == "human", "path_length_m"].to_numpy()
    r = out.set_index("task").loc["T1"]
    assert r.welch_p == pytest.approx(sps.ttest_ind(a, h, equal_var=False).pvalue)
    assert r.mwu_p == pytest.approx(sps.mannwhitneyu(a, h).pvalue)
    assert r["diff"] == pytest.approx(a.mean() - h.mean())
    assert r.ci_low < r["diff"] < r.ci_high
    assert (out.welch_p_holm >= out.welch_p - 1e-12).all()
    assert (out.welch_p_holm <= 1.0).all()
    again = compare_sources(df, n_boot=2000, seed=5)
    pd.testing.assert_frame_equal(out, again)


def test_cohens_d_and_bootstrap_by_hand():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([3.0, 4.0, 5.0])
    assert cohens_d(a, b) == pytest.approx(-2.0)
    lo, hi = bootstrap_diff_ci(a, b, n_boot=5000, seed=1)
    assert lo <= -2.0 <= hi and hi < 0
    assert bootstrap_diff_ci(a, b, n_boot=500, seed=2) == bootstrap_diff_ci(a, b, n_boot=500,
                                                                               seed=2)


def test_too_few_trials_give_nan_not_errors():
    df = generated(1.0, n_h=1, n_a=1)
    df = df[df.trial == 0]
    out = compare_sources(df)
    assert out["welch_p"].isna().all() and out["welch_p_holm"].isna().all()


def test_mixed_model_names_its_baselines_and_the_caption_says_them():
    from snap_behav.analysis.pipeline import _baselines_text

    df = generated(-6.0, seed=1)
    df["task"] = df["task"].map({f"T{k}": f"A-{k + 9:02d}" for k in range(1, 6)})  # A-10..A-14
    res = mixed_model(df)
    assert (res.reference_source, res.reference_task) == ("human", "A-10")
    assert _baselines_text(res) == "source human and task A-10 are the baselines"
    one = mixed_model(df[df["task"] == "A-12"])
    assert (one.reference_source, one.reference_task) == ("human", "")
    assert _baselines_text(one) == "source human is the baseline"


def test_mixed_model_with_as_many_trials_as_terms_does_not_crash():
    # 2 sources x 2 tasks, one trial each: 4 trials for 4 fixed effects (no residual left);
    # the clustered-SE fallback divided by zero before
    df = pd.DataFrame({"layout": "L", "task": ["A", "B", "A", "B"],
                       "source": ["human", "human", "agent", "agent"],
                       "subject": ["p", "p", "a", "a"],
                       "path_length_m": [10.0, 20.0, 9.0, 18.0]})
    res = mixed_model(df, "path_length_m", layout="L")
    est = res.terms.set_index("term")["estimate"]
    assert est["Intercept"] == pytest.approx(10.0)
    assert est["source[agent]"] == pytest.approx(-1.0)
    assert res.method in ("mixedlm", "ols-cluster", "ols") and res.n_obs == 4


@pytest.mark.parametrize("block", [1, 30, 77, 771, 1 << 20])
def test_bootstrap_blocks_draw_the_numbers_of_one_call(monkeypatch, block):
    """Blocks of any size, odd ones included, give the bytes of drawing every resample of
    ``a`` at once, then every resample of ``b``."""
    import snap_behav.analysis.stats as st

    rng = np.random.default_rng(4)
    a, b = rng.normal(size=11), rng.normal(10.0, 3.0, size=257)
    ref = np.random.default_rng(9)
    ma = a[ref.integers(0, len(a), (37, len(a)))].mean(axis=1)
    mb = b[ref.integers(0, len(b), (37, len(b)))].mean(axis=1)
    lo, hi = np.quantile(ma - mb, [0.025, 0.975])
    monkeypatch.setattr(st, "BOOT_BLOCK", block)
    assert bootstrap_diff_ci(a, b, n_boot=37, seed=9) == (float(lo), float(hi))


def test_bootstrap_memory_is_bounded_by_the_block_not_n_boot_x_n():
    import tracemalloc

    x = np.random.default_rng(0).normal(size=100_000)
    tracemalloc.start()
    try:
        bootstrap_diff_ci(x, x + 1.0, n_boot=200, seed=0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 40e6  # the 200 x 100,000 index matrix alone would be 160 MB
