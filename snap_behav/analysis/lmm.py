r"""Exact REML for the random-intercept linear model from per-group sufficient statistics.

The model is

.. math::

    y_i = X_i \beta + \mathbf{1} u_i + \varepsilon_i, \qquad
    u_i \sim N(0, \sigma^2 \gamma), \quad \varepsilon_i \sim N(0, \sigma^2 I_{n_i}),

for groups :math:`i = 1 \dots G` of :math:`n_i` rows (:math:`n = \sum n_i` rows, :math:`p`
fixed effects). It is the model of :func:`snap_behav.analysis.stats.mixed_model` (a random
intercept per ``source/subject``), fitted here without touching the rows again after one pass
that reduces them to, per group, :math:`n_i`, :math:`s_i = X_i^\top \mathbf{1}` and
:math:`t_i = \mathbf{1}^\top y_i`, and in total :math:`A = \sum X_i^\top X_i`,
:math:`b = \sum X_i^\top y_i`, :math:`q = \sum y_i^\top y_i`.

Derivation (compound symmetry). With :math:`H_i = I + \gamma \mathbf{1}\mathbf{1}^\top`
(so :math:`V_i = \sigma^2 H_i`) and :math:`u_i = 1 + n_i \gamma`, Sherman-Morrison gives

.. math::

    H_i^{-1} = I - c_i \mathbf{1}\mathbf{1}^\top, \quad c_i = \gamma / u_i, \qquad
    \log |H_i| = \log u_i. \tag{L1}

Writing :math:`c_i = 1/n_i - w_i` with :math:`w_i = 1 / (n_i u_i)` splits every cross product
into a within-group part, computed once, and a between-group part weighted by :math:`w_i`:

.. math::

    M(\gamma) = X^\top H^{-1} X = W + \sum_i w_i s_i s_i^\top, \quad
    W = A - \sum_i s_i s_i^\top / n_i,

    r(\gamma) = X^\top H^{-1} y = b_W + \sum_i w_i t_i s_i, \quad
    b_W = b - \sum_i t_i s_i / n_i,

    Q(\gamma) = y^\top H^{-1} y = q_W + \sum_i w_i t_i^2, \quad
    q_W = q - \sum_i t_i^2 / n_i. \tag{L2}

(At :math:`\gamma = 0`, :math:`w_i = 1/n_i` and these are the OLS cross products; as
:math:`\gamma` grows the between-group part fades without the cancellation that
:math:`A - \sum c_i s_i s_i^\top` would suffer.) The GLS estimate and its weighted residual
sum of squares are

.. math::

    \hat\beta(\gamma) = M^{-1} r, \qquad R(\gamma) = Q - r^\top \hat\beta, \tag{L3}

and profiling :math:`\sigma^2` out of the REML log-likelihood
(:math:`\hat\sigma^2 = R / (n - p)`) leaves a function of :math:`\gamma` alone,

.. math::

    \ell_R(\gamma) = -\tfrac12 \Big[ (n-p) \log \frac{2 \pi R}{n-p} + (n - p)
    + \sum_i \log u_i + \log |M| \Big], \tag{L4}

the same function (constants included) that statsmodels' ``MixedLM(reml=True)`` maximises.
Each evaluation costs :math:`O(G p^2)`. Its derivative, with :math:`e_i = t_i - s_i^\top
\hat\beta` (a group's residual sum) and :math:`h_i = s_i^\top M^{-1} s_i`, is

.. math::

    \ell_R'(\gamma) = -\tfrac12 \Big[ -(n-p) \frac{\sum_i e_i^2 / u_i^2}{R}
    + \sum_i \frac{n_i}{u_i} - \sum_i \frac{h_i}{u_i^2} \Big] \tag{L5}

(from :math:`\partial c_i / \partial \gamma = 1/u_i^2`, :math:`R' = -\sum e_i^2 / u_i^2` since
:math:`\partial R / \partial \beta = 0` at :math:`\hat\beta`, and
:math:`\partial \log|M| / \partial \gamma = -\sum h_i / u_i^2`).

Optimisation. :math:`\ell_R` is evaluated on :math:`\gamma \in \{0\} \cup
\{10^{-8}, 10^{-7.75}, \dots, 10^{8}\}`; the best grid point brackets the maximum, which is
the root of (L5) found by Brent's method to a relative tolerance of :data:`RTOL` in
:math:`\gamma` (estimates then agree to about that relative precision); when the best point
is :math:`\gamma = 0` and :math:`\ell_R'(0) \le 0` the estimate is the boundary
:math:`\gamma = 0` (no group variance). A maximum beyond :math:`10^8` (no residual variance
left within groups) is refused (:class:`LmmError`), as are a rank-deficient design, fewer rows
than fixed effects plus one, non-finite input, an exact fit, one group, and groups of one row
each (then the two variances cannot be told apart).

Results. :math:`\hat\beta`, :math:`\hat\sigma^2 = R/(n-p)` (residual variance) and
:math:`\hat\sigma^2 \hat\gamma` (group variance). The fixed effects' covariance is the one
statsmodels reports: the inverse of minus the Hessian of the :math:`\sigma^2`-profiled REML
log-likelihood in :math:`(\beta, \gamma)` at the estimate,

.. math::

    \ell_{\beta\beta} = -\frac{(n-p)}{R} M, \quad
    \ell_{\beta\gamma} = -\frac{(n-p)}{R} \sum_i \frac{e_i s_i}{u_i^2},

    \ell_{\gamma\gamma} = -\frac{n-p}{2} \Big[\frac{R''}{R} - \frac{R'^2}{R^2}\Big]
    + \frac12 \sum_i \frac{n_i^2}{u_i^2}
    - \frac12 \Big[ \operatorname{tr}(M^{-1} M'') - \operatorname{tr}(M^{-1} M' M^{-1} M')
    \Big], \tag{L6}

with :math:`R'' = 2 \sum n_i e_i^2 / u_i^3`, :math:`M' = -\sum s_i s_i^\top / u_i^2` and
:math:`M'' = 2 \sum n_i s_i s_i^\top / u_i^3`; the plain GLS covariance
:math:`\hat\sigma^2 M^{-1}` (which drops the cross term :math:`\ell_{\beta\gamma}`) is kept as
:attr:`RemlFit.cov_fe_gls`.

Numerical care: before the pass, ``y`` is replaced by its OLS residual ``y - X beta0`` (which
moves only the estimate, by ``beta0``, added back at the end), so the sums of squares hold
residuals, not raw values; and the rows are put in one canonical order first, so the same rows
in any order give the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, optimize

#: Relative tolerance of the variance ratio found by Brent's method on the REML score (L5).
RTOL = 1e-12

#: The variance-ratio grid that brackets the maximum: 0 and 10^-8 .. 10^8, four points a decade.
GRID = np.concatenate([[0.0], np.logspace(-8.0, 8.0, 65)])


class LmmError(ValueError):
    """The model cannot be fitted; the message says why."""


@dataclass(frozen=True)
class GroupedStats:
    """Sufficient statistics of the random-intercept model (see the module docstring).

    Attributes
    ----------
    n
        Rows per group, shape ``(G,)``.
    s
        Per-group column sums of the design, ``X_i' 1``, shape ``(G, p)``.
    t
        Per-group sums of the response, ``1' y_i``, shape ``(G,)``.
    xtx, xty, yty
        ``X'X`` ``(p, p)``, ``X'y`` ``(p,)`` and ``y'y`` over all rows.
    offset
        Fixed effects already taken out of ``y`` (``y`` here is ``y_raw - X offset``); added to
        the estimate.
    names
        Fixed-effect names, in column order.
    """

    n: np.ndarray
    s: np.ndarray
    t: np.ndarray
    xtx: np.ndarray
    xty: np.ndarray
    yty: float
    offset: np.ndarray
    names: tuple[str, ...]

    @property
    def n_obs(self) -> int:
        """Number of rows (observations) over all groups."""
        return int(self.n.sum())

    @property
    def n_groups(self) -> int:
        """Number of groups (random-intercept levels)."""
        return len(self.n)

    @property
    def p(self) -> int:
        """Number of fixed effects (columns of the design)."""
        return self.xtx.shape[0]


@dataclass(frozen=True)
class RemlFit:
    """A REML fit of the random-intercept model.

    Attributes
    ----------
    names, fe
        Fixed-effect names and estimates.
    cov_fe
        Their covariance, as statsmodels' MixedLM reports it (L6); ``se`` is its diagonal's root.
    cov_fe_gls
        ``sigma^2 M^-1``, the GLS covariance at the estimated variances.
    scale, group_var, ratio
        Residual variance ``sigma^2``, group (random-intercept) variance ``sigma^2 gamma`` and
        the ratio ``gamma``.
    llf
        REML log-likelihood (L4) at the estimate.
    boundary
        The estimate is ``gamma = 0``.
    converged
        The maximum was found (always true for a returned fit: failures raise).
    n_obs, n_groups, evaluations
        Rows, groups and log-likelihood evaluations.
    notes
        What to tell the reader (e.g. the boundary).
    """

    names: tuple[str, ...]
    fe: np.ndarray
    cov_fe: np.ndarray
    cov_fe_gls: np.ndarray
    scale: float
    group_var: float
    ratio: float
    llf: float
    boundary: bool
    converged: bool
    n_obs: int
    n_groups: int
    evaluations: int
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def se(self) -> np.ndarray:
        """Standard errors of the fixed effects, ``sqrt(diag(cov_fe))``."""
        return np.sqrt(np.diag(self.cov_fe))


def _check_rows(y: np.ndarray, groups: np.ndarray, p: int) -> None:
    if y.ndim != 1 or groups.shape != y.shape:
        raise LmmError(f"y and groups must be 1-D of one length (got {y.shape}, "
                       f"{groups.shape})")
    bad = np.flatnonzero(~np.isfinite(y))
    if len(bad):
        raise LmmError(f"y has {len(bad)} non-finite values (first at row {bad[0]})")
    if len(y) < p + 1:
        raise LmmError(f"{len(y)} rows for {p} fixed effects: need at least {p + 1}")


def _group_codes(groups: np.ndarray) -> np.ndarray:
    """Codes 0..G-1 in sorted order of the labels (independent of the row order)."""
    if np.issubdtype(groups.dtype, np.integer) and len(groups):
        lo, hi = int(groups.min()), int(groups.max())
        if hi - lo < 4 * len(groups):  # small integer labels: no sort needed
            present = np.bincount(groups - lo, minlength=hi - lo + 1) > 0
            return (np.cumsum(present) - 1)[groups - lo]
    return np.unique(groups, return_inverse=True)[1].reshape(-1)


def _ols(xtx: np.ndarray, xty: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Solve ``X'X b = X'y``, refusing a rank-deficient design by name."""
    scale = np.sqrt(np.diag(xtx))
    zero = [names[j] for j in np.flatnonzero(scale == 0)]
    if zero:
        raise LmmError(f"design column(s) {', '.join(zero)} are all zero (a level with no rows)")
    corr = xtx / np.outer(scale, scale)
    ev = np.linalg.eigvalsh(corr)
    if ev[0] <= ev[-1] * 1e-12:
        raise LmmError(f"the design is rank deficient (condition number of the scaled X'X "
                       f"{ev[-1] / max(ev[0], 1e-300):.3g}): columns {', '.join(names)}")
    return linalg.solve(xtx, xty, assume_a="pos")


def grouped_stats(X: np.ndarray, y: np.ndarray, groups: np.ndarray,
                  names: tuple[str, ...] | None = None) -> GroupedStats:
    """Sufficient statistics from a dense design ``X`` ``(n, p)``, response ``y`` ``(n,)`` and
    group labels ``groups`` ``(n,)`` (any sortable labels).

    Two passes: OLS ``beta0`` from ``X'X``, ``X'y``, then the group sums of the residual
    ``y - X beta0``. Rows are sorted first by group, then the design columns, then ``y``.
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    if X.ndim != 2 or X.shape[0] != y.shape[0]:
        raise LmmError(f"X must be (n, p) with n = len(y) = {y.shape[0]} (got {X.shape})")
    p = X.shape[1]
    names = tuple(names) if names is not None else tuple(f"x{j}" for j in range(p))
    if len(names) != p:
        raise LmmError(f"{len(names)} names for {p} columns")
    _check_rows(y, np.asarray(groups), p)
    if not np.isfinite(X).all():
        raise LmmError(f"X has non-finite values (first at row "
                       f"{np.flatnonzero(~np.isfinite(X).all(axis=1))[0]})")
    g = _group_codes(np.asarray(groups))
    order = np.lexsort((y, *X.T[::-1], g))
    X, y, g = X[order], y[order], g[order]
    xtx = X.T @ X
    beta0 = _ols(xtx, X.T @ y, names)
    res = y - X @ beta0
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    n = np.diff(np.r_[starts, len(g)]).astype(float)
    s = np.add.reduceat(X, starts, axis=0)
    t = np.add.reduceat(res, starts)
    return GroupedStats(n, s, t, xtx, X.T @ res, float(res @ res), beta0, names)


def grouped_stats_cells(design: np.ndarray, cell: np.ndarray, y: np.ndarray,
                        groups: np.ndarray, names: tuple[str, ...]) -> GroupedStats:
    """Sufficient statistics when every row's design is one of ``C`` rows of ``design``
    ``(C, p)`` (categorical predictors: row ``k`` is ``design[cell[k]]``).

    One pass of integer counts and sums, no ``(n, p)`` matrix: ``X'X = D' diag(count) D``,
    ``s_i = D' count_i``. ``y`` is first replaced by its residual from the OLS fit (cell means
    when the design is saturated). Rows are sorted by group, cell and ``y`` first.
    """
    D = np.asarray(design, dtype=float)
    cell = np.asarray(cell)
    y = np.asarray(y, dtype=float)
    if D.ndim != 2 or len(names) != D.shape[1]:
        raise LmmError(f"design must be (cells, p) with p = {len(names)} names (got {D.shape})")
    if cell.shape != y.shape or not np.issubdtype(cell.dtype, np.integer):
        raise LmmError("cell must be integer codes, one per row of y")
    if len(cell) and (cell.min() < 0 or cell.max() >= D.shape[0]):
        raise LmmError(f"cell codes must lie in 0..{D.shape[0] - 1}")
    p, C = D.shape[1], D.shape[0]
    _check_rows(y, np.asarray(groups), p)
    g = _group_codes(np.asarray(groups))
    G = int(g.max()) + 1
    key = g.astype(np.int64) * C + cell
    # rows in (group, cell, y) order: every sum below then adds the same numbers in the same
    # order whatever the input order (rows tied on the key and y hold the same values)
    order = np.lexsort((y, key))
    key, y = key[order], y[order]
    del order
    cell = key % C
    g = key // C
    count = np.bincount(cell, minlength=C).astype(float)
    xtx = D.T @ (count[:, None] * D)
    beta0 = _ols(xtx, D.T @ np.bincount(cell, y, minlength=C), names)
    res = y - (D @ beta0)[cell]
    gc = np.bincount(key, minlength=G * C).reshape(G, C).astype(float)
    n = gc.sum(axis=1)
    return GroupedStats(n, gc @ D, np.bincount(g, res, minlength=G), xtx,
                        D.T @ np.bincount(cell, res, minlength=C), float(res @ res), beta0,
                        tuple(names))


class _Profile:
    """The profiled REML log-likelihood (L4) and its derivative (L5) in ``gamma``."""

    def __init__(self, st: GroupedStats):
        self.st = st
        n, s, t = st.n, st.s, st.t
        self.W = st.xtx - s.T @ (s / n[:, None])
        self.bW = st.xty - s.T @ (t / n)
        self.qW = st.yty - float(t @ (t / n))
        self.df = st.n_obs - st.p
        self.evaluations = 0

    def parts(self, gamma: float):
        """The profiled pieces at variance ratio ``gamma``: ``(u, M, cf, beta, R)``.

        ``u = 1 + n gamma`` per group, ``M = X'V^-1X`` (scaled), ``cf`` its Cholesky factor,
        ``beta`` the GLS fixed effects and ``R`` the weighted residual sum of squares. Raises
        :class:`LmmError` when ``M`` is not positive definite or no residual variance is left.
        """
        st = self.st
        u = 1.0 + st.n * gamma
        w = 1.0 / (st.n * u)
        M = self.W + st.s.T @ (st.s * w[:, None])
        M = (M + M.T) / 2
        r = self.bW + st.s.T @ (w * st.t)
        Q = self.qW + float(w @ (st.t * st.t))
        try:
            cf = linalg.cho_factor(M, lower=True)
        except linalg.LinAlgError as exc:
            raise LmmError(f"X'V^-1X is not positive definite at variance ratio {gamma:.6g} "
                           f"({exc})") from None
        beta = linalg.cho_solve(cf, r)
        R = Q - float(r @ beta)
        if not R > 0:
            raise LmmError(f"no residual variance left (weighted residual sum of squares {R:.3g}"
                           f" at variance ratio {gamma:.6g}): the model fits the data exactly")
        self.evaluations += 1
        return u, M, cf, beta, R

    def loglike(self, gamma: float) -> float:
        """Profiled REML log-likelihood at variance ratio ``gamma``."""
        u, _, cf, _, R = self.parts(gamma)
        logdet = 2.0 * float(np.log(np.diag(cf[0])).sum())
        return -0.5 * (self.df * np.log(2 * np.pi * R / self.df) + self.df
                       + float(np.log(u).sum()) + logdet)

    def score(self, gamma: float) -> float:
        """Derivative of :meth:`loglike` with respect to the variance ratio ``gamma``."""
        st = self.st
        u, _, cf, beta, R = self.parts(gamma)
        e = st.t - st.s @ beta
        h = np.einsum("ij,ji->i", st.s, linalg.cho_solve(cf, st.s.T))
        d = 1.0 / (u * u)
        return -0.5 * (-self.df * float(d @ (e * e)) / R + float((st.n / u).sum())
                       - float(d @ h))


def fit_reml(st: GroupedStats) -> RemlFit:
    """REML fit of ``y = X b + u_group + e`` from :class:`GroupedStats` (module docstring).

    Raises
    ------
    LmmError
        When the model cannot be fitted, saying why (rank-deficient design, too few rows, an
        exact fit, no residual variance within groups, non-finite values).
    """
    if st.n_groups < 1:
        raise LmmError("no groups")
    if st.n_obs < st.p + 1:
        raise LmmError(f"{st.n_obs} rows for {st.p} fixed effects: need at least {st.p + 1}")
    if st.n_groups < 2:
        raise LmmError("one group: its variance is not identifiable apart from the intercept")
    if st.n.max() < 2:
        raise LmmError(f"every one of the {st.n_groups} groups has one row: the group and "
                       "the residual variance are not identifiable apart")
    prof = _Profile(st)
    ll = np.array([prof.loglike(g) for g in GRID])
    if not np.isfinite(ll).all():
        raise LmmError("the REML log-likelihood is not finite on the variance-ratio grid")
    k = int(np.argmax(ll))
    notes: list[str] = []
    if k == len(GRID) - 1:
        raise LmmError(f"the REML maximum lies beyond a group/residual variance ratio of "
                       f"{GRID[-1]:.0e}: the rows of a group (almost) do not vary about their "
                       "group's fitted values")
    boundary = False
    if k == 0 and prof.score(0.0) <= 0:
        gamma, boundary = 0.0, True
        notes.append("group variance at the boundary (0): the REML maximum is at no "
                     "random-intercept variance")
    else:
        lo, hi = GRID[max(k - 1, 0)], GRID[k + 1]
        slo, shi = prof.score(lo), prof.score(hi)
        if slo > 0 > shi:
            gamma = optimize.brentq(prof.score, lo, hi, xtol=hi * RTOL * 1e-2, rtol=RTOL)
        else:  # a flat or kinked bracket: maximise the function itself
            opt = optimize.minimize_scalar(lambda x: -prof.loglike(x), bounds=(lo, hi),
                                           method="bounded", options={"xatol": hi * 1e-10})
            gamma = float(opt.x)
            notes.append(f"REML score did not change sign on [{lo:.3g}, {hi:.3g}]; the "
                         "maximum was found by bounded Brent search (relative precision "
                         "about 1e-8)")
            if lo == 0 and prof.loglike(0.0) >= prof.loglike(gamma):
                gamma, boundary = 0.0, True
    return _finish(prof, float(gamma), boundary, tuple(notes))


def _finish(prof: _Profile, gamma: float, boundary: bool, notes: tuple[str, ...]) -> RemlFit:
    """Estimates, variances and the covariance (L6) at the variance ratio ``gamma``."""
    st = prof.st
    u, M, cf, beta, R = prof.parts(gamma)
    df = prof.df
    scale = R / df
    e = st.t - st.s @ beta
    d = 1.0 / (u * u)
    d3 = 1.0 / (u * u * u)
    Mp = -st.s.T @ (st.s * d[:, None])
    Mpp = 2.0 * st.s.T @ (st.s * (st.n * d3)[:, None])
    Rp = -float(d @ (e * e))
    Rpp = 2.0 * float((st.n * d3) @ (e * e))
    P = linalg.cho_solve(cf, Mp)
    l_bb = -df / R * M
    l_bg = -df / R * (st.s.T @ (d * e))
    l_gg = (-0.5 * df * (Rpp / R - Rp * Rp / (R * R)) + 0.5 * float((st.n * st.n) @ d)
            - 0.5 * (float(np.trace(linalg.cho_solve(cf, Mpp))) - float(np.sum(P * P.T))))
    p = st.p
    hess = np.empty((p + 1, p + 1))
    hess[:p, :p], hess[:p, p], hess[p, :p], hess[p, p] = l_bb, l_bg, l_bg, l_gg
    try:
        cov = np.linalg.inv(-hess)[:p, :p]
    except np.linalg.LinAlgError as exc:
        raise LmmError(f"the REML Hessian at the estimate is singular ({exc})") from None
    cov = (cov + cov.T) / 2
    if not (np.diag(cov) > 0).all():
        raise LmmError("the REML Hessian at the estimate is not negative definite in the fixed "
                       "effects (no standard errors)")
    gls = scale * linalg.cho_solve(cf, np.eye(p))
    return RemlFit(names=st.names, fe=beta + st.offset, cov_fe=cov, cov_fe_gls=(gls + gls.T) / 2,
                   scale=float(scale), group_var=float(scale * gamma), ratio=float(gamma),
                   llf=prof.loglike(gamma), boundary=boundary, converged=True,
                   n_obs=st.n_obs, n_groups=st.n_groups, evaluations=prof.evaluations,
                   notes=notes)
