"""Agent-versus-human statistics per task and a linear mixed model across tasks.

- :func:`compare_sources`: per (layout, task), Welch's t-test, the Mann-Whitney U test, Cohen's d
  and a seeded percentile-bootstrap 95 % CI of the difference of means, with Holm's correction
  across the tasks of each layout (scipy, statsmodels).
- :func:`mixed_model`: ``metric ~ source * task`` with a random intercept per subject, REML:
  statsmodels MixedLM up to :data:`MIXEDLM_MAX_ROWS` trials, above that the exact grouped
  estimator of :mod:`snap_behav.analysis.lmm` (``reml-grouped``: the same maximum from
  per-subject sums, seconds at 10 M trials). Agents and humans normally have disjoint subject
  ids; the grouping variable is ``source/subject``, so an agent instance and a participant that
  happen to share an id are never merged.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats as sps
from statsmodels.stats.multitest import multipletests

log = logging.getLogger(__name__)


def cohens_d(a: np.ndarray, b: np.ndarray) -> float:
    """Cohen's d: ``(mean(a) - mean(b)) / s_pooled``, ``s_pooled`` from ddof-1 variances."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = len(a), len(b)
    if na < 2 or nb < 2:
        return np.nan
    sp = np.sqrt(((na - 1) * a.var(ddof=1) + (nb - 1) * b.var(ddof=1)) / (na + nb - 2))
    return float((a.mean() - b.mean()) / sp) if sp > 0 else np.nan


def bootstrap_diff_ci(a: np.ndarray, b: np.ndarray, *, n_boot: int = 10_000, level: float = 0.95,
                      seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap CI of ``mean(a) - mean(b)``, resampling each group with replacement.

    One seeded ``numpy.random.Generator`` draws every resample of ``a``, then every resample of
    ``b``, in blocks of about :data:`BOOT_BLOCK` indices, so memory stays
    bounded by the block, not ``n_boot x n`` (a 100,000-trial group at 10,000 resamples would
    need 8 GB of indices), and the numbers are those of drawing all resamples at once.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not len(a) or not len(b):
        return (np.nan, np.nan)
    rng = np.random.default_rng(seed)
    ma = _boot_means(a, n_boot, rng)
    mb = _boot_means(b, n_boot, rng)
    q = (1 - level) / 2
    lo, hi = np.quantile(ma - mb, [q, 1 - q])
    return float(lo), float(hi)


#: Indices drawn at once by the bootstrap (8 MB of int64).
BOOT_BLOCK = 1 << 20


def _boot_means(x: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Means of ``n_boot`` resamples of ``x``, drawn ``max(1, BOOT_BLOCK // len(x))`` resamples
    at a time: peak memory is one block of ``max(BOOT_BLOCK, len(x))`` indices and values
    (16 bytes each: 16 MB up to 1 M trials), whatever ``n_boot``. The draws are those of one
    ``rng.integers(0, n, (n_boot, n))`` call, for any block size: the bounded integers come
    from 32-bit halves of 64-bit words, and the half a block leaves unused stays in the bit
    generator's state for the next block (``has_uint32``), so the stream is the same (tested
    with blocks of one and odd sizes)."""
    n = len(x)
    rows = max(1, BOOT_BLOCK // n)
    out = np.empty(n_boot)
    for lo in range(0, n_boot, rows):
        hi = min(n_boot, lo + rows)
        out[lo:hi] = x[rng.integers(0, n, (hi - lo, n))].mean(axis=1)
    return out


def compare_sources(trials: pd.DataFrame, metric: str = "path_length_m", *, a: str = "agent",
                    b: str = "human", n_boot: int = 10_000, seed: int = 0) -> pd.DataFrame:
    """Per (layout, task): ``a`` versus ``b`` on ``metric``; one tidy row each.

    Columns: layout, task, metric, n_a, n_b, mean_a, mean_b, diff (a - b), ci_low, ci_high
    (bootstrap 95 %), cohen_d, welch_t, welch_p, welch_p_holm, mwu_u, mwu_p, mwu_p_holm,
    synthetic. Holm's step-down correction runs over the tasks of each layout. Tasks lacking
    two values in either group get NaN statistics (and are left out of the correction).
    """
    rows = []
    for (layout, task), g in trials.groupby(["layout", "task"], sort=True):
        x = g.loc[g.source == a, metric].dropna().to_numpy(float)
        y = g.loc[g.source == b, metric].dropna().to_numpy(float)
        row = {"layout": layout, "task": task, "metric": metric, "n_a": len(x), "n_b": len(y),
               "mean_a": x.mean() if len(x) else np.nan, "mean_b": y.mean() if len(y) else np.nan}
        row["diff"] = row["mean_a"] - row["mean_b"]
        ok = len(x) >= 2 and len(y) >= 2
        if ok:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # constant groups -> NaN
                t = sps.ttest_ind(x, y, equal_var=False)
                u = sps.mannwhitneyu(x, y, alternative="two-sided")
            ci = bootstrap_diff_ci(x, y, n_boot=n_boot, seed=seed)
            row.update(ci_low=ci[0], ci_high=ci[1], cohen_d=cohens_d(x, y),
                       welch_t=float(t.statistic), welch_p=float(t.pvalue),
                       mwu_u=float(u.statistic), mwu_p=float(u.pvalue))
        else:
            row.update(ci_low=np.nan, ci_high=np.nan, cohen_d=np.nan, welch_t=np.nan,
                       welch_p=np.nan, mwu_u=np.nan, mwu_p=np.nan)
        row["synthetic"] = bool(g["synthetic"].any()) if "synthetic" in g else False
        rows.append(row)
    out = pd.DataFrame(rows)
    if not len(out):
        return out
    for col in ("welch_p", "mwu_p"):
        out[f"{col}_holm"] = np.nan
        for _, idx in out.groupby("layout").groups.items():
            p = out.loc[idx, col]
            ok = p.notna()
            if ok.any():
                out.loc[p[ok].index, f"{col}_holm"] = multipletests(p[ok], method="holm")[1]
    cols = ["layout", "task", "metric", "n_a", "n_b", "mean_a", "mean_b", "diff", "ci_low",
            "ci_high", "cohen_d", "welch_t", "welch_p", "welch_p_holm", "mwu_u", "mwu_p",
            "mwu_p_holm", "synthetic"]
    return out[cols]


@dataclass(frozen=True)
class MixedModelResult:
    """A fitted mixed model in tidy form.

    Attributes
    ----------
    terms
        One row per fixed effect: term, estimate, se, z, p, ci_low, ci_high (95 %), and the
        random-intercept variance as term ``subject variance`` (se and test left empty).
    reference_source, reference_task
        The baseline levels of the treatment coding (the intercept is ``reference_source`` on
        ``reference_task``, the first task in sorted order); empty when the factor has one level.
    formula, method, converged, n_obs, n_groups, warnings
        What was fitted and how it went (``method`` is ``mixedlm`` -- statsmodels MixedLM --,
        ``reml-grouped`` -- :func:`snap_behav.analysis.lmm.fit_reml` -- or, when the REML fit
        fails or no optimiser in :data:`MIXEDLM_METHODS` converges, ``ols-cluster`` -- OLS with
        subject-clustered standard errors).
    fitter
        The REML fitter tried (``mixedlm`` or ``reml-grouped``), also when it failed.
    """

    terms: pd.DataFrame
    formula: str
    method: str
    converged: bool
    n_obs: int
    n_groups: int
    warnings: tuple[str, ...] = field(default_factory=tuple)
    reference_source: str = ""
    reference_task: str = ""
    fitter: str = "mixedlm"

    def effect(self, term: str) -> float:
        """Estimate of one fixed-effect term."""
        row = self.terms[self.terms["term"] == term]
        if not len(row):
            raise KeyError(f"no term {term!r}; terms are {list(self.terms['term'])}")
        return float(row["estimate"].iloc[0])


#: Optimisers MixedLM tries in turn until one converges (statsmodels' default is the first
#: three; on the demo's fep table they stopped unconverged, Powell reached a higher REML
#: likelihood). If none converges the model falls back to OLS with subject-clustered SEs, so
#: no p-value in a table comes from an unconverged fit.
MIXEDLM_METHODS = ("bfgs", "lbfgs", "cg", "powell", "nm")

#: Trials (rows with a value) up to which :func:`mixed_model` fits with statsmodels' MixedLM;
#: above it, with the grouped REML of :mod:`snap_behav.analysis.lmm`, the same maximum from
#: per-subject sums (MixedLM loops over the subjects in Python at every step: 24 CPU-s at 20,000
#: trials, no convergence in 20 CPU-min at 1 M). 0: the grouped REML always (``fitter="auto"``),
#: since on the shipped MAGELLAN town F table MixedLM reported "converged" at a subject variance
#: of 0.173, 0.15 below the REML maximum the grouped fit finds (0.0178); MixedLM stays the
#: reference in the tests and ``fitter="mixedlm"``.
MIXEDLM_MAX_ROWS = 0

#: ``fitter`` values of :func:`mixed_model`.
FITTERS = ("auto", "mixedlm", "reml-grouped")


def mixed_model(trials: pd.DataFrame, metric: str = "path_length_m", *,
                reference_source: str = "human", layout: str | None = None,
                fitter: str = "auto") -> MixedModelResult:
    """Linear mixed model ``metric ~ source * task`` with a random intercept per subject.

    Parameters
    ----------
    trials
        Per-trial metrics (:func:`snap_behav.analysis.metrics.trial_metrics`).
    metric
        Response column.
    reference_source
        Baseline level of ``source`` (treatment coding), so ``source[T.agent]`` is agent minus
        human on the first task.
    layout
        Fit one layout only (None: all trials; then ``layout`` is not in the model -- fit one
        layout at a time when tasks differ between layouts).
    fitter
        ``auto``: statsmodels MixedLM up to :data:`MIXEDLM_MAX_ROWS` trials, the grouped REML
        above; ``mixedlm`` or ``reml-grouped``: that one. Either way a fit that fails (or
        does not converge) falls back to OLS with subject-clustered SEs, with the reason in
        ``warnings``.
    """
    import statsmodels.formula.api as smf

    if fitter not in FITTERS:
        raise ValueError(f"fitter must be one of {', '.join(FITTERS)}, got {fitter!r}")
    df = trials if layout is None else trials[trials["layout"] == layout]
    df = df[["source", "task", "subject", metric]].dropna().copy()
    df = df.rename(columns={metric: "y"})
    grouped = fitter == "reml-grouped" or (fitter == "auto" and len(df) > MIXEDLM_MAX_ROWS)
    if grouped:  # codes of the (source, subject) pairs in sorted order, no string per row
        gcodes = df.groupby(["source", "subject"], sort=True).ngroup().to_numpy()
        n_groups = int(gcodes.max()) + 1 if len(gcodes) else 0
    else:
        df["group"] = df["source"].astype(str) + "/" + df["subject"].astype(str)
        n_groups = int(df["group"].nunique())
    levels = sorted(df["source"].unique())
    ref = reference_source if reference_source in levels else (levels[0] if levels else "")
    tasks = sorted(df["task"].unique())
    src_term = f"C(source, Treatment('{ref}'))"
    rhs = src_term if len(levels) > 1 else "1"
    if len(tasks) > 1:
        rhs = f"{rhs} * C(task)" if len(levels) > 1 else "C(task)"
    formula = f"y ~ {rhs}"
    caught: list[str] = []
    method, converged = ("reml-grouped" if grouped else "mixedlm"), False
    try:
        if grouped:
            params, bse, group_var, caught = _fit_grouped(df, rhs, gcodes)
            converged = True
            z = params / bse
            p = 2 * sps.norm.sf(np.abs(z))
        else:
            params, bse, group_var, caught, converged, z, p = _fit_mixedlm(formula, df)
    except Exception as exc:  # any REML failure (or no convergence) falls back to OLS
        log.warning("mixed model (%s) failed (%s); falling back to OLS with subject-clustered "
                    "SEs", method, exc)
        method = "ols-cluster"
        codes = gcodes if grouped else pd.factorize(df["group"])[0]
        caught = [str(exc)]
        try:
            fit = smf.ols(formula, df).fit(cov_type="cluster", cov_kwds={"groups": codes})
        except (ZeroDivisionError, ValueError, np.linalg.LinAlgError) as why:
            # as many trials as terms, or one cluster: no clustered SE can be had; the plain
            # OLS fit keeps the estimates (its SEs are NaN where no residual is left)
            method = "ols"
            fit = smf.ols(formula, df).fit()
            caught.append(f"clustered SEs not estimable ({type(why).__name__}: {why}); "
                          f"{len(df)} trials, {n_groups} subjects")
        params, bse, z, p = fit.params, fit.bse, fit.tvalues, fit.pvalues
        converged, group_var = True, np.nan
    terms = pd.DataFrame({
        "term": [_tidy_term(t, ref) for t in params.index], "estimate": params.to_numpy(),
        "se": bse.to_numpy(), "z": np.asarray(z), "p": np.asarray(p),
        "ci_low": params.to_numpy() - 1.959963984540054 * bse.to_numpy(),
        "ci_high": params.to_numpy() + 1.959963984540054 * bse.to_numpy(),
    })
    terms = pd.concat([terms, pd.DataFrame([{"term": "subject variance",
                                             "estimate": group_var}])], ignore_index=True)
    return MixedModelResult(terms, f"{metric} ~ source * task + (1 | source/subject)", method,
                            converged, int(len(df)), n_groups, tuple(caught),
                            reference_source=ref if len(levels) > 1 else "",
                            reference_task=str(tasks[0]) if len(tasks) > 1 else "",
                            fitter="reml-grouped" if grouped else "mixedlm")


def _fit_mixedlm(formula: str, df: pd.DataFrame):
    """statsmodels MixedLM (REML) with the optimisers of :data:`MIXEDLM_METHODS`; raises if
    none converges."""
    import statsmodels.formula.api as smf

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        fit = smf.mixedlm(formula, df, groups=df["group"]).fit(reml=True,
                                                               method=list(MIXEDLM_METHODS))
    caught = sorted({str(x.message).splitlines()[0] for x in w})
    converged = bool(fit.converged)
    if not converged:
        raise RuntimeError(f"MixedLM did not converge (optimisers tried: "
                           f"{', '.join(MIXEDLM_METHODS)})")
    params, bse = fit.fe_params, fit.bse_fe
    z = params / bse
    p = 2 * sps.norm.sf(np.abs(z))
    group_var = float(fit.cov_re.iloc[0, 0])
    return params, bse, group_var, caught, converged, z, p


def _fit_grouped(df: pd.DataFrame, rhs: str, groups: np.ndarray):
    """The grouped REML (:mod:`snap_behav.analysis.lmm`): every trial's design row is that of
    its (source, task) cell, built by patsy from one row per cell (the names and columns of
    the statsmodels fit), so no trials x terms matrix is made."""
    import patsy

    from snap_behav.analysis import lmm

    sc, su = pd.factorize(df["source"], sort=True)
    tc, tu = pd.factorize(df["task"], sort=True)
    code = sc.astype(np.int64) * len(tu) + tc
    del sc, tc
    uc = np.flatnonzero(np.bincount(code, minlength=len(su) * len(tu)))  # the cells seen
    cell = lmm._group_codes(code)  # 0..C-1 in the order of uc
    del code
    cells = pd.DataFrame({"source": su[uc // len(tu)], "task": tu[uc % len(tu)]})
    design = patsy.dmatrix(rhs, cells, return_type="dataframe")
    stats = lmm.grouped_stats_cells(design.to_numpy(), cell, df["y"].to_numpy(float), groups,
                                    tuple(design.columns))
    del cell
    fit = lmm.fit_reml(stats)
    return (pd.Series(fit.fe, index=design.columns), pd.Series(fit.se, index=design.columns),
            fit.group_var, list(fit.notes))


def _tidy_term(term: str, ref: str) -> str:
    """``C(source, Treatment('human'))[T.agent]:C(task)[T.T2]`` -> ``source[agent]:task[T2]``."""
    t = term.replace(f"C(source, Treatment('{ref}'))[T.", "source[").replace("C(task)[T.", "task[")
    return t
