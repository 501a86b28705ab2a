"""The grouped REML of the random-intercept model against hand results and statsmodels."""

from __future__ import annotations

import logging
import warnings

import numpy as np
import pandas as pd
import patsy
import pytest
import statsmodels.formula.api as smf

from snap_behav.analysis import lmm
from snap_behav.analysis import stats as st

#: Agreement with a tightly converged statsmodels MixedLM (both find the same REML maximum;
#: the grouped fit's ratio is found to 1e-12 relative, statsmodels' with gtol 1e-12).
RTOL = 1e-7


def one_way(groups: list[list[float]]) -> lmm.RemlFit:
    y = np.concatenate([np.asarray(g, float) for g in groups])
    lab = np.repeat(np.arange(len(groups)), [len(g) for g in groups])
    return lmm.fit_reml(lmm.grouped_stats(np.ones((len(y), 1)), y, lab, ("Intercept",)))


def test_balanced_one_way_matches_the_anova_estimates_by_hand():
    # groups (1, 3), (4, 6), (7, 11): grand mean 16/3; MSW = 12/3 = 4; MSB = (444/9)/2 = 74/3;
    # balanced REML = ANOVA: sigma_u^2 = (MSB - MSW)/2 = 31/3, se(mean) = sqrt(MSB/6)
    fit = one_way([[1, 3], [4, 6], [7, 11]])
    assert fit.fe[0] == pytest.approx(16 / 3, rel=1e-12)
    assert fit.scale == pytest.approx(4.0, rel=1e-10)
    assert fit.group_var == pytest.approx(31 / 3, rel=1e-10)
    assert fit.se[0] == pytest.approx(np.sqrt(37) / 3, rel=1e-10)
    assert not fit.boundary and fit.converged


def test_equal_group_means_put_the_group_variance_on_the_boundary_by_hand():
    # groups (1, 5), (2, 4), (3, 3): every mean 3, MSB = 0 < MSW -> sigma_u^2 = 0 exactly;
    # then sigma^2 = SST/(n-1) = 10/5 and se(mean) = sqrt(2/6)
    fit = one_way([[1, 5], [2, 4], [3, 3]])
    assert fit.boundary and fit.group_var == 0.0 and fit.ratio == 0.0
    assert fit.fe[0] == pytest.approx(3.0, rel=1e-14)
    assert fit.scale == pytest.approx(2.0, rel=1e-12)
    assert fit.se[0] == pytest.approx(np.sqrt(1 / 3), rel=1e-12)
    assert any("boundary" in n for n in fit.notes)


def random_table(seed: int, *, groups: int = 30, sd_u: float = 2.0) -> pd.DataFrame:
    """SYNTHETIC unbalanced table: 1-11 rows per group (several groups of one row), a
    group-constant source, a three-level task and a continuous covariate."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(groups):
        src = "agent" if i % 2 else "human"
        u = rng.normal(0, sd_u)
        k = 1 if i % 7 == 0 else int(rng.integers(1, 12))
        for _ in range(k):
            task = "ABC"[rng.integers(0, 3)]
            rows.append({"source": src, "task": task, "subject": f"s{i}",
                         "g": f"{src}/s{i}", "x": rng.normal(),
                         "y": 10 + 2 * (src == "agent") + "ABC".index(task) + u
                         + rng.normal(0, 1.5)})
    return pd.DataFrame(rows)


def statsmodels_fit(formula: str, df: pd.DataFrame, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = smf.mixedlm(formula, df, groups=df["g"]).fit(reml=True, **kw)
    return m


FORMULA = "y ~ C(source, Treatment('human')) * C(task) + x"


@pytest.mark.parametrize("seed,sd_u", [(1, 2.0), (3, 0.0), (2, 5.0), (7, 2.0)])
def test_equal_to_statsmodels_on_unbalanced_random_tables(seed, sd_u):
    df = random_table(seed, sd_u=sd_u)
    assert (df.groupby("g").size() == 1).sum() >= 3  # one-row groups are in
    m = statsmodels_fit(FORMULA, df, method="bfgs", gtol=1e-12, maxiter=2000)
    assert m.converged
    X = patsy.dmatrix(FORMULA.split("~")[1], df, return_type="dataframe")
    fit = lmm.fit_reml(lmm.grouped_stats(X.to_numpy(), df["y"].to_numpy(), df["g"].to_numpy(),
                                         tuple(X.columns)))
    assert fit.names == tuple(m.fe_params.index)
    np.testing.assert_allclose(fit.fe, m.fe_params.to_numpy(), rtol=RTOL)
    np.testing.assert_allclose(fit.se, m.bse_fe.to_numpy(), rtol=RTOL)
    assert fit.group_var == pytest.approx(float(m.cov_re.iloc[0, 0]), rel=RTOL)
    assert fit.scale == pytest.approx(float(m.scale), rel=RTOL)
    assert fit.llf == pytest.approx(float(m.llf), rel=1e-12)
    # the plain GLS covariance leaves out the beta-gamma cross term of the Hessian, so its
    # variances are never larger (a Schur complement)
    assert (np.diag(fit.cov_fe_gls) <= np.diag(fit.cov_fe) * (1 + 1e-12)).all()


def test_zero_group_variance_boundary_equals_statsmodels():
    """Group means equal to their source's mean: the REML maximum is at no group variance;
    statsmodels creeps to ~1e-10 there, the grouped fit lands on 0 and says so."""
    rng = np.random.default_rng(0)
    rows = []
    for i in range(12):
        k = (1, 2, 3, 5)[i % 4]
        v = rng.normal(0, 2, k)
        v = v - v.mean()
        src = "agent" if i % 2 else "human"
        rows += [{"g": f"{src}/{i}", "source": src, "y": 10 + 3 * (src == "agent") + e}
                 for e in v]
    df = pd.DataFrame(rows)
    m = statsmodels_fit("y ~ C(source, Treatment('human'))", df,
                        method=list(st.MIXEDLM_METHODS))
    assert m.converged and float(m.cov_re.iloc[0, 0]) < 1e-8
    X = patsy.dmatrix("C(source, Treatment('human'))", df, return_type="dataframe")
    fit = lmm.fit_reml(lmm.grouped_stats(X.to_numpy(), df["y"].to_numpy(), df["g"].to_numpy()))
    assert fit.boundary and fit.group_var == 0.0
    np.testing.assert_allclose(fit.fe, m.fe_params.to_numpy(), rtol=1e-9)
    np.testing.assert_allclose(fit.se, m.bse_fe.to_numpy(), rtol=1e-6)
    assert fit.scale == pytest.approx(float(m.scale), rel=1e-9)
    assert fit.llf >= float(m.llf) - 1e-9


def test_the_score_is_the_derivative_of_the_profiled_likelihood():
    df = random_table(5)
    X = patsy.dmatrix(FORMULA.split("~")[1], df, return_type="dataframe")
    prof = lmm._Profile(lmm.grouped_stats(X.to_numpy(), df["y"].to_numpy(), df["g"].to_numpy()))
    for g in (0.0, 0.05, 0.7, 12.0):
        h = 1e-6 * max(g, 1.0)
        lo = prof.loglike(g - h) if g > h else prof.loglike(g)
        fd = (prof.loglike(g + h) - lo) / (h if g <= h else 2 * h)
        assert prof.score(g) == pytest.approx(fd, rel=1e-4, abs=1e-5)


def test_cells_and_dense_designs_agree_and_row_order_does_not_matter():
    df = random_table(6, groups=40)
    rhs = "C(source, Treatment('human')) * C(task)"
    X = patsy.dmatrix(rhs, df, return_type="dataframe")
    dense = lmm.fit_reml(lmm.grouped_stats(X.to_numpy(), df["y"].to_numpy(), df["g"].to_numpy(),
                                           tuple(X.columns)))
    cells = df[["source", "task"]].drop_duplicates().sort_values(["source", "task"])
    D = patsy.dmatrix(rhs, cells, return_type="dataframe")
    key = pd.MultiIndex.from_frame(cells)
    code = key.get_indexer(pd.MultiIndex.from_frame(df[["source", "task"]]))
    by_cell = lmm.fit_reml(lmm.grouped_stats_cells(D.to_numpy(), code, df["y"].to_numpy(),
                                                   df["g"].to_numpy(), tuple(D.columns)))
    np.testing.assert_allclose(by_cell.fe, dense.fe, rtol=1e-11)
    np.testing.assert_allclose(by_cell.se, dense.se, rtol=1e-9)
    assert by_cell.group_var == pytest.approx(dense.group_var, rel=1e-9)
    # shuffled rows: the same bytes, both ways of building the statistics
    perm = np.random.default_rng(1).permutation(len(df))
    sh = df.iloc[perm]
    dense2 = lmm.fit_reml(lmm.grouped_stats(X.to_numpy()[perm], sh["y"].to_numpy(),
                                            sh["g"].to_numpy(), tuple(X.columns)))
    cells2 = lmm.fit_reml(lmm.grouped_stats_cells(D.to_numpy(), code[perm], sh["y"].to_numpy(),
                                                  sh["g"].to_numpy(), tuple(D.columns)))
    for a, b in ((dense, dense2), (by_cell, cells2)):
        assert a.fe.tobytes() == b.fe.tobytes() and a.cov_fe.tobytes() == b.cov_fe.tobytes()
        assert (a.group_var, a.scale, a.llf) == (b.group_var, b.scale, b.llf)


def test_mixed_model_grouped_equals_a_tight_statsmodels_fit_and_auto_switches(monkeypatch):
    from tests.analysis.test_stats import generated

    df = generated(-6.0, seed=1)
    df.loc[df.index[::7], "path_length_m"] = np.nan  # unbalanced
    g = st.mixed_model(df, fitter="reml-grouped")
    assert (g.method, g.fitter, g.converged, g.n_groups) == ("reml-grouped", "reml-grouped",
                                                             True, 40)
    d = df.dropna(subset=["path_length_m"]).rename(columns={"path_length_m": "y"})
    d["g"] = d["source"] + "/" + d["subject"]
    m = statsmodels_fit("y ~ C(source, Treatment('human')) * C(task)", d, method="bfgs",
                        gtol=1e-12, maxiter=2000)
    assert m.converged
    t = g.terms.set_index("term")
    np.testing.assert_allclose(t["estimate"].iloc[:-1], m.fe_params.to_numpy(), rtol=RTOL)
    np.testing.assert_allclose(t["se"].iloc[:-1], m.bse_fe.to_numpy(), rtol=RTOL)
    assert t.loc["subject variance", "estimate"] == pytest.approx(float(m.cov_re.iloc[0, 0]),
                                                                  rel=RTOL)
    # the default statsmodels path names the same terms in the same order
    s = st.mixed_model(df, fitter="mixedlm")
    assert s.method == "mixedlm" and list(s.terms["term"]) == list(g.terms["term"])
    np.testing.assert_allclose(s.terms["estimate"], g.terms["estimate"], rtol=1e-3)
    # auto: statsmodels up to MIXEDLM_MAX_ROWS trials (0 by default: never), grouped above
    assert st.mixed_model(df).method == "reml-grouped"
    monkeypatch.setattr(st, "MIXEDLM_MAX_ROWS", 10_000)
    assert st.mixed_model(df).method == "mixedlm"
    monkeypatch.setattr(st, "MIXEDLM_MAX_ROWS", 50)
    auto = st.mixed_model(df)
    assert auto.method == "reml-grouped"
    pd.testing.assert_frame_equal(auto.terms, g.terms)
    # and the rows' order does not change a byte
    shuffled = st.mixed_model(df.sample(frac=1.0, random_state=3))
    pd.testing.assert_frame_equal(shuffled.terms, g.terms, check_exact=True)
    with pytest.raises(ValueError, match="fitter must be one of"):
        st.mixed_model(df, fitter="lme4")


def test_what_cannot_be_fitted_is_refused_with_the_reason():
    with pytest.raises(lmm.LmmError, match="one row"):
        one_way([[1.0], [2.0], [4.0]])
    with pytest.raises(lmm.LmmError, match="one group"):
        one_way([[1.0, 2.0, 4.0]])
    with pytest.raises(lmm.LmmError, match="fits the data exactly"):
        one_way([[2.0, 2.0], [2.0, 2.0], [2.0, 2.0]])
    with pytest.raises(lmm.LmmError, match="do not vary about their group"):
        one_way([[1.0, 1.0], [2.0, 2.0], [5.0, 5.0]])
    X = np.column_stack([np.ones(6), np.arange(6.0), 2 * np.arange(6.0)])
    with pytest.raises(lmm.LmmError, match="rank deficient"):
        lmm.grouped_stats(X, np.arange(6.0) ** 2, np.repeat([0, 1, 2], 2))
    with pytest.raises(lmm.LmmError, match="non-finite values .*row 2"):
        lmm.grouped_stats(np.ones((4, 1)), np.array([1.0, 2.0, np.nan, 3.0]), np.zeros(4))
    with pytest.raises(lmm.LmmError, match="all zero"):
        lmm.grouped_stats_cells(np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([0, 1, 0, 1]),
                                np.arange(4.0), np.array([0, 0, 1, 1]), ("Intercept", "b"))


def test_a_failed_grouped_fit_falls_back_to_clustered_ols_and_the_caption_says_so(caplog):
    from snap_behav.analysis.pipeline import _fit_text

    df = pd.DataFrame({"layout": "L", "source": np.repeat(["human", "agent"], 6),
                       "task": np.tile(["A", "B"], 6), "subject": [f"p{i}" for i in range(12)],
                       "path_length_m": np.arange(12.0) ** 1.5})
    with caplog.at_level(logging.WARNING):
        res = st.mixed_model(df, fitter="reml-grouped")
    assert res.method == "ols-cluster" and res.fitter == "reml-grouped"
    assert any("one row" in w for w in res.warnings)
    assert "reml-grouped" in caplog.text and "one row" in caplog.text
    assert _fit_text(res).startswith("grouped REML failed")
    ok = st.mixed_model(pd.concat([df, df.assign(path_length_m=df["path_length_m"] + 1.0
                                                 + np.sin(np.arange(12.0)))]),
                        fitter="reml-grouped")
    assert ok.method == "reml-grouped" and "reml-grouped" in _fit_text(ok)
