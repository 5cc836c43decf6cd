"""Adding a traced effect: fit a correction of a stated family to an observable's residual, choose the family
by grouped cross-validation, score it on held-out groups and return the before/after record.

Families g(x) of a candidate x (each with an intercept a, fitted by weighted least squares):
``none`` g = 0 (no correction: the null family, chosen unless another beats it); ``constant`` g = a (a bias);
``linear`` g = a + b x (several candidates: a + Σ b_k x_k); ``power`` g = a + b (x / x_ref)^c, x > 0, x_ref the
geometric mean; ``hinge`` g = a + b max(0, s (x − k)), s = ±1 and the break k fitted; ``step``
g = a + b [x > k]; ``monotone`` g = a + Σ_j c_j ramp_j(x), a piecewise-linear monotone spline on knots at
quantiles, c_j all ≥ 0 or all ≤ 0 (non-negative least squares, Lawson & Hanson 1974, `scipy.optimize.nnls`).
With several candidates the non-linear families are additive, g = a + Σ_k g_k(x_k), fitted by backfitting
(Hastie & Tibshirani 1990, §4.3).

Additive corrections: data ≈ predicted + g(x). Multiplicative corrections on a model term T (say one
layer's rut increment): data ≈ predicted + T g(x), i.e. the term is scaled by 1 + g(x); fitted as
r / T ≈ g(x) with weights T².

Selection: grouped K-fold cross-validation (no group in both the fit and the score) of every family; the
simplest family whose CV mean squared error is within one standard error of the best (the one-standard-error
rule, Hastie, Tibshirani & Friedman 2009, §7.10, with the standard error of the paired fold differences;
families of one complexity tier compete on their error), so "none" is kept when no family beats it beyond
its noise. Scores before/after are nested: in each outer fold
the family is chosen by CV on the other folds alone, fitted there and scored on the held-out fold.
Uncertainty of the parameters: bootstrap over groups (groups resampled with replacement, seeded).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize

from wlppm.validation.records import LoopClosure

FAMILIES = ("none", "constant", "linear", "power", "step", "hinge", "monotone")
#: complexity tier of each family (parameters: 0, 1, 2, 3 with a shape or break, a spline)
COMPLEXITY = {"none": 0, "constant": 1, "linear": 2, "power": 3, "step": 3, "hinge": 3, "monotone": 4}

#: quantile range searched for a break (hinge, step), and intervals of the monotone spline
_BREAK_RANGE = (0.1, 0.9)
_MONOTONE_KNOTS = 6


# --------------------------------------------------------------------------------------------------------------
# families: prepare(x, w) -> fit(y) -> (predict, parameters) for one candidate x. What depends on x and the
# weights only (break grids, sorted orders, spline bases) is made once, so backfitting, which refits each
# candidate's part to a new partial residual on every pass, does not redo it.


def _wls(A: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:
    sw = np.sqrt(w)
    beta = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)[0]
    return beta, float(np.sum(w * (y - A @ beta) ** 2))


def _prep_constant(x, w):
    def fit(y):
        a = float(np.sum(w * y) / np.sum(w))
        return (lambda v: np.full(len(v), a)), {"a": a}
    return fit


def _prep_linear(x, w):
    A = np.column_stack([np.ones(len(x)), x])

    def fit(y):
        beta, _ = _wls(A, y, w)
        return (lambda v: beta[0] + beta[1] * v), {"a": float(beta[0]), "b": float(beta[1])}
    return fit


def _prep_power(x, w):
    if np.any(x <= 0):
        raise ValueError("power: the candidate is not positive")
    x_ref = float(np.exp(np.mean(np.log(x))))
    u = np.log(x / x_ref)
    design = lambda c, uu: np.column_stack([np.ones(len(uu)), np.exp(c * uu)])

    def fit(y):
        res = optimize.minimize_scalar(lambda c: _wls(design(c, u), y, w)[1] if abs(c) > 1e-6 else np.inf,
                                       bounds=(-4.0, 4.0), method="bounded", options={"xatol": 1e-4})
        c = float(res.x)
        beta, _ = _wls(design(c, u), y, w)
        return (lambda v: design(c, np.log(np.asarray(v) / x_ref)) @ beta), {
            "a": float(beta[0]), "b": float(beta[1]), "c": c, "x_ref": x_ref}
    return fit


def _simple_rss_prep(Z: np.ndarray, w: np.ndarray):
    """Weighted RSS of y on (1, z) for every column z of Z at once (closed form of a simple regression), as a
    function of y; the centred columns and their weighted sums of squares are made once."""
    sw = w.sum()
    mz = (w @ Z) / sw
    Zc = Z - mz
    szz = w @ Zc**2

    def rss(y):
        my = (w @ y) / sw
        szy = (w * (y - my)) @ Zc
        syy = float(w @ (y - my) ** 2)
        return syy - np.where(szz > 0, szy**2 / np.where(szz > 0, szz, 1.0), 0.0)
    return rss


def _prep_step(x, w):
    """a + b [x > k] at the best split between sorted distinct values inside the break quantiles: the RSS of
    a two-level weighted mean for every split at once from cumulative sums."""
    o = np.argsort(x, kind="stable")
    xs, ws = x[o], w[o]
    cw = np.cumsum(ws)
    split = np.flatnonzero(xs[1:] > xs[:-1])  # last row of the lower level
    lo, hi = np.quantile(x, _BREAK_RANGE)
    mids = (xs[split] + xs[split + 1]) / 2
    split = split[(mids >= lo) & (mids <= hi) & (cw[split] > 0) & (cw[-1] - cw[split] > 0)]
    if split.size == 0:
        raise ValueError("step: too few distinct values")
    wl = cw[split]

    def fit(y):
        cy = np.cumsum(ws * y[o])
        sl = cy[split]
        gain = sl**2 / wl + (cy[-1] - sl) ** 2 / (cw[-1] - wl)
        i = split[int(np.argmax(gain))]
        k = float((xs[i] + xs[i + 1]) / 2)
        a = float(cy[i] / cw[i])
        b = float((cy[-1] - cy[i]) / (cw[-1] - cw[i])) - a
        return (lambda v: a + b * (np.asarray(v) > k)), {"a": a, "b": b, "break": k}
    return fit


def _prep_hinge(x, w):
    """a + b max(0, s (x − k)): both sides s, the break k on a grid of 161 quantiles between the 10th and
    90th percentiles."""
    grid = np.unique(np.quantile(x, np.linspace(*_BREAK_RANGE, 161)))
    sides = [(side, _simple_rss_prep(np.maximum(0.0, side * (x[:, None] - grid[None, :])), w))
             for side in (1.0, -1.0)]
    ones = np.ones(len(x))

    def fit(y):
        best = None
        for side, rss_of in sides:
            rss = rss_of(y)
            i = int(np.argmin(rss))
            if best is None or rss[i] < best[0]:
                best = (rss[i], side, float(grid[i]))
        _, side, k = best
        basis = lambda v: np.maximum(0.0, side * (np.asarray(v) - k))
        beta, _ = _wls(np.column_stack([ones, basis(x)]), y, w)
        return (lambda v: beta[0] + beta[1] * basis(v)), {"a": float(beta[0]), "b": float(beta[1]), "break": k,
                                                          "side": side}
    return fit


def _ramps(v, knots):
    v = np.asarray(v, float)[:, None]
    return np.clip((v - knots[None, :-1]) / np.diff(knots)[None, :], 0.0, 1.0)


def _prep_monotone(x, w):
    knots = np.unique(np.quantile(x, np.linspace(0, 1, _MONOTONE_KNOTS + 1)))
    if knots.size < 3:
        raise ValueError("monotone: too few distinct values")
    R = _ramps(x, knots)
    sw = np.sqrt(w)
    n = len(x)
    designs = [(sign, np.column_stack([np.ones(n), -np.ones(n), sign * R]) * sw[:, None]) for sign in (1.0, -1.0)]

    def fit(y):
        best = None
        for sign, A in designs:
            coef, rnorm = optimize.nnls(A, y * sw)
            if best is None or rnorm < best[0]:
                best = (rnorm, sign, coef)
        _, sign, coef = best
        a, c = coef[0] - coef[1], sign * coef[2:]
        predict = lambda v: a + _ramps(v, knots) @ c
        at_knots = predict(knots)
        return predict, {"a": float(a), "direction": sign, **{f"knot{j}": float(k) for j, k in enumerate(knots)},
                         **{f"g_knot{j}": float(v) for j, v in enumerate(at_knots)}}
    return fit


_PREPARE = {"constant": _prep_constant, "linear": _prep_linear, "power": _prep_power, "step": _prep_step,
            "hinge": _prep_hinge, "monotone": _prep_monotone}


def _fit(family: str, X: np.ndarray, y: np.ndarray, w: np.ndarray, names: list, passes: int = 20):
    """(predict(X), parameters) of `family` on the candidate matrix X: direct for none, constant and linear;
    for the others with one candidate direct, with several additive by backfitting."""
    n, k = X.shape
    if family == "none":
        return (lambda V: np.zeros(len(V))), {}
    if family == "linear" and k > 1:
        beta, _ = _wls(np.column_stack([np.ones(n), X]), y, w)
        return (lambda V: beta[0] + np.asarray(V) @ beta[1:]), {
            "a": float(beta[0]), **{f"b[{m}]": float(b) for m, b in zip(names, beta[1:])}}
    if family == "constant" or k == 1:
        f, params = _PREPARE[family](X[:, 0], w)(y)
        return (lambda V: f(np.asarray(V)[:, 0])), params
    parts, offset = [None] * k, float(np.sum(w * y) / np.sum(w))
    fitted = np.zeros((n, k))
    prepared = [_PREPARE[family](X[:, j], w) for j in range(k)]
    for _ in range(passes):
        before = fitted.copy()
        for j in range(k):
            partial = y - offset - fitted.sum(axis=1) + fitted[:, j]
            parts[j] = prepared[j](partial)
            fitted[:, j] = parts[j][0](X[:, j])
        offset = float(np.sum(w * (y - fitted.sum(axis=1))) / np.sum(w))
        if np.max(np.abs(fitted - before)) <= 1e-6 * max(1.0, float(np.max(np.abs(y)))):
            break
    params = {"a": offset, **{f"{p}[{m}]": v for m, (_, ps) in zip(names, parts) for p, v in ps.items()}}
    return (lambda V: offset + sum(parts[j][0](np.asarray(V)[:, j]) for j in range(k))), params


# --------------------------------------------------------------------------------------------------------------
# cross-validation


def group_folds(groups: np.ndarray, n_folds: int, seed: int) -> np.ndarray:
    """Fold of each row: whole groups to folds, groups in a seeded random order, each to the fold with the
    fewest rows so far (so every group is in exactly one fold and the folds are of similar size)."""
    labels, codes = np.unique(groups, return_inverse=True)
    k = min(int(n_folds), labels.size)
    if k < 2:
        raise ValueError(f"grouped cross-validation needs at least 2 groups, got {labels.size}")
    sizes = np.bincount(codes)
    order = np.random.default_rng(seed).permutation(labels.size)
    fold_of_group, load = np.empty(labels.size, int), np.zeros(k)
    for g in order[np.argsort(-sizes[order], kind="stable")]:
        f = int(np.argmin(load))
        fold_of_group[g], load[f] = f, load[f] + sizes[g]
    return fold_of_group[codes]


def _cv_errors(family, X, y, w, scale, folds, names) -> np.ndarray:
    """Out-of-fold corrections of `family` (all NaN where it cannot be fitted on some fold); `scale` maps g
    to the residual's unit (1, or the model term)."""
    pred = np.full(len(y), np.nan)
    for f in np.unique(folds):
        test = folds == f
        try:
            g, _ = _fit(family, X[~test], y[~test], w[~test], names)
        except (ValueError, np.linalg.LinAlgError):
            return np.full(len(y), np.nan)
        pred[test] = scale[test] * g(X[test])
    return pred


def _choose(r: np.ndarray, preds: dict, groups: np.ndarray, families) -> str:
    """The one-standard-error rule over complexity tiers (`COMPLEXITY`): the simplest tier holding a family
    whose CV mean squared error is within one standard error of the best family's, the standard error of the
    paired difference taken over groups (mean squared-error difference per group, whose scatter is estimated
    from as many values as there are groups); within that tier the family of lowest error."""
    codes = np.unique(groups, return_inverse=True)[1]
    count = np.bincount(codes)
    per_group = {f: np.bincount(codes, (r - p) ** 2) / count for f, p in preds.items()
                 if f in families and np.all(np.isfinite(p))}
    means = {f: float(np.mean((r - preds[f]) ** 2)) for f in per_group}
    best = min(means, key=means.get)
    ok = []
    for f in means:
        d = per_group[f] - per_group[best]
        se = float(np.std(d, ddof=1) / np.sqrt(d.size)) if d.size > 1 else 0.0
        if means[f] <= means[best] + se:
            ok.append(f)
    tier = min(COMPLEXITY[f] for f in ok)
    return min((f for f in ok if COMPLEXITY[f] == tier), key=means.get)


@dataclass(frozen=True)
class Correction:
    """A correction fitted to an observable's residual and its before/after record on held-out rows.

    ``rmse_before``/``bias_before``: of the residual as it is; ``rmse_after``/``bias_after``: of the residual
    less the correction fitted without the held-out rows (nested grouped CV; bias = mean(prediction −
    data), as in `error_table`); ``mse_change_se``: standard error of the change in mean squared error
    (groups as clusters). ``family`` and ``parameters``: chosen and fitted on all rows; ``parameter_ci``:
    90 % bootstrap intervals over groups; ``cv_rmse``: grouped-CV RMSE of every family."""

    candidates: tuple
    mode: str
    family: str
    parameters: dict
    parameter_ci: dict
    parameter_se: dict
    cv_rmse: dict
    rmse_before: float
    rmse_after: float
    bias_before: float
    bias_after: float
    mse_change_se: float
    n: int
    n_groups: int
    n_folds: int
    held_out_families: tuple
    seed: int
    n_boot: int
    _predict: object = field(default=None, repr=False, compare=False)

    @property
    def improvement(self) -> float:
        """1 − rmse_after / rmse_before on held-out rows (0.3 = the error cut by 30 %)."""
        return 1.0 - self.rmse_after / self.rmse_before if self.rmse_before > 0 else 0.0

    @property
    def within_noise(self) -> bool:
        """The change in held-out mean squared error is within two standard errors of zero."""
        return abs(self.rmse_after**2 - self.rmse_before**2) <= 2 * self.mse_change_se

    def predict(self, candidates, term=None) -> np.ndarray:
        """The correction to add to the prediction: g(x) (additive) or term · g(x) (multiplicative)."""
        X = np.asarray(pd.DataFrame(candidates)[list(self.candidates)] if isinstance(candidates, pd.DataFrame)
                       else candidates, float).reshape(len(candidates), -1)
        g = self._predict(X)
        return g if self.mode == "additive" else np.asarray(term, float) * g

    def as_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "_predict"}
        return {**d, "improvement": self.improvement, "within_noise": self.within_noise}

    def as_loop_closure(self, chapter: str, observable: str, unit: str, model_before: str = "nominal",
                        model_after: str | None = None) -> LoopClosure:
        return LoopClosure(chapter, observable, "rmse (held-out)", unit, self.rmse_before, self.rmse_after,
                           f"{self.family}({', '.join(self.candidates)})", model_before,
                           model_after or f"{model_before} + {self.mode} {self.family} correction",
                           form=self.form_text(), uncertainty=self.uncertainty_text())

    def form_text(self) -> str:
        """The chosen family and its fitted parameters, e.g. ``linear: a = 0.1, b = -0.02``."""
        if self.family == "none":
            return "none (no family beat 'no correction' in grouped cross-validation)"
        return f"{self.family}: " + ", ".join(f"{k} = {v:.4g}" for k, v in self.parameters.items())

    def uncertainty_text(self) -> str:
        """90 % bootstrap intervals of the parameters (over groups) and the standard error of the change in
        held-out mean squared error."""
        ci = ", ".join(f"{k} in [{lo:.3g}, {hi:.3g}]" for k, (lo, hi) in self.parameter_ci.items())
        return (f"{ci}; " if ci else "") + (f"held-out MSE change {self.rmse_after**2 - self.rmse_before**2:.3g} "
                                            f"± {self.mse_change_se:.2g} (1 s.e., {self.n_groups} groups)")


# --------------------------------------------------------------------------------------------------------------
# the step


def _inputs(residual, candidates, groups, data, predicted, term):
    """Residual, candidate matrix (and names), group labels and scale (1 or the model term) on the rows where
    all are finite, aligned on the residual's index when they are Series."""
    if residual is None:
        if data is None or predicted is None:
            raise ValueError("fit_correction needs residual=, or data= and predicted=")
        m = data if isinstance(data, pd.Series) else pd.Series(np.asarray(data, float))
        p = predicted if isinstance(predicted, pd.Series) else pd.Series(np.asarray(predicted, float), index=m.index)
        residual = m.astype(float) - p.reindex(m.index).astype(float)
    r = residual if isinstance(residual, pd.Series) else pd.Series(np.asarray(residual, float))
    if candidates is None:
        raise ValueError("fit_correction needs candidates= (the traced candidate or candidates)")
    for what, v in (("candidates", candidates), ("groups", groups), ("term", term)):
        if v is not None and not isinstance(v, (pd.Series, pd.DataFrame)) and len(v) != len(r):
            raise ValueError(f"{what}: {len(v)} values for {len(r)} residual rows")
    if isinstance(candidates, pd.Series):
        candidates = candidates.to_frame()
    if not isinstance(candidates, pd.DataFrame):
        candidates = pd.DataFrame(np.asarray(candidates, float).reshape(len(r), -1), index=r.index).rename(columns=str)
    cand = candidates.reindex(r.index) if not candidates.index.equals(r.index) else candidates
    if len(cand.index) != len(r) or cand.isna().all(axis=None):
        raise ValueError("candidates: not on the residual's rows (reindex them on the residual's index)")
    per_row = lambda v: None if v is None else (
        v.reindex(r.index) if isinstance(v, pd.Series) else pd.Series(np.asarray(v), index=r.index))
    g, t = per_row(groups), per_row(term)
    X = cand.to_numpy(dtype=float)
    ok = np.isfinite(r.to_numpy(float)) & np.isfinite(X).all(axis=1)
    if g is not None:
        ok &= g.notna().to_numpy()
    if t is not None:
        ok &= np.isfinite(t.to_numpy(float))
    if ok.sum() < 10:
        raise ValueError(f"fit_correction: only {int(ok.sum())} row(s) with a finite residual and candidates; needs 10")
    groups_v = g.to_numpy()[ok] if g is not None else np.arange(int(ok.sum()))
    scale = t.to_numpy(float)[ok] if t is not None else np.ones(int(ok.sum()))
    return r.to_numpy(float)[ok], X[ok], [str(c) for c in cand.columns], groups_v, scale


def _bootstrap(family, X, y, w, groups, names, n_boot: int, seed: int):
    """90 % percentile intervals and standard errors of the parameters of `family`, groups resampled with
    replacement (a cluster bootstrap), seeded."""
    if family == "none" or n_boot < 2:
        return {}, {}
    labels, codes = np.unique(groups, return_inverse=True)
    members = [np.flatnonzero(codes == k) for k in range(labels.size)]
    rng = np.random.default_rng([seed, 1])
    draws = []
    for _ in range(n_boot):
        rows = np.concatenate([members[k] for k in rng.integers(0, labels.size, labels.size)])
        try:
            draws.append(_fit(family, X[rows], y[rows], w[rows], names)[1])
        except (ValueError, np.linalg.LinAlgError):
            continue
    table = pd.DataFrame(draws)
    ci = {k: (float(table[k].quantile(0.05)), float(table[k].quantile(0.95))) for k in table.columns}
    return ci, {k: float(table[k].std(ddof=1)) for k in table.columns}


def _held_out(X, y, w, scale, groups, folds, families, names, seed):
    """Nested grouped CV: per outer fold, the family chosen by grouped CV on the other folds alone, fitted
    there and applied to the held-out fold. Returns the held-out corrections and the family of each fold."""
    out, chosen = np.zeros(len(y)), []
    for f in np.unique(folds):
        test, train = folds == f, folds != f
        inner = group_folds(groups[train], folds.max() + 1, seed + 1 + int(f)) if np.unique(groups[train]).size > 1 else None
        if inner is None:
            fam = "none"
        else:
            inner_pred = {fam: _cv_errors(fam, X[train], y[train], w[train], scale[train], inner, names) for fam in families}
            fam = _choose(y[train] * scale[train], inner_pred, groups[train], families)
        g, _ = _fit(fam, X[train], y[train], w[train], names)
        out[test] = scale[test] * g(X[test])
        chosen.append(fam)
    return out, tuple(chosen)


def fit_correction(residual=None, candidates=None, groups=None, *, data=None, predicted=None, term=None,
                   families=FAMILIES, n_folds: int = 5, n_boot: int = 200, seed: int = 0,
                   nested: bool = True) -> Correction:
    """Fit a correction for a traced effect and score it on held-out groups (module docstring: families,
    selection, nesting, uncertainty).

    Parameters
    ----------
    residual : data − predicted per row (Series or array); or pass `data` and `predicted`.
    candidates : the traced candidate(s): a Series, a DataFrame (one column each) or an array on the rows.
    groups : labels per row (station, path, section, epoch): cross-validation folds are whole groups, and the
        bootstrap resamples groups. None: every row its own group.
    term : a model term per row for a multiplicative correction (the term scaled by 1 + g(x)); None: additive.
    families : the families to compare, simplest first ("none" should stay in: it is the null family).
    nested : score before/after by nested grouped CV (the costliest part); False for a fit that is scored
        elsewhere (e.g. inside an outer cross-validation): ``rmse_after``, ``bias_after`` and
        ``mse_change_se`` are then NaN. The family and the parameters do not depend on it.

    Returns
    -------
    `Correction` (before/after on held-out rows, chosen family, parameters with bootstrap intervals, CV RMSE of
    every family).
    """
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise ValueError(f"families: unknown {unknown}; expected some of {', '.join(FAMILIES)}")
    r, X, names, groups, scale = _inputs(residual, candidates, groups, data, predicted, term)
    nz = scale != 0
    y, w = np.where(nz, r / np.where(nz, scale, 1.0), 0.0), scale**2
    folds = group_folds(groups, n_folds, seed)
    cv = {f: _cv_errors(f, X, y, w, scale, folds, names) for f in families}
    family = _choose(r, cv, groups, families)
    if nested:
        correction, held = _held_out(X, y, w, scale, groups, folds, families, names, seed)
    else:
        correction, held = np.full(len(r), np.nan), ()
    after = r - correction
    predict, params = _fit(family, X, y, w, names)
    ci, se = _bootstrap(family, X, y, w, groups, names, n_boot, seed)
    d = after**2 - r**2
    labels, codes = np.unique(groups, return_inverse=True)
    dg = np.bincount(codes, d) - np.bincount(codes) * d.mean()
    mse_se = float(np.sqrt(np.sum(dg**2) * labels.size / max(labels.size - 1, 1)) / len(r))
    return Correction(
        candidates=tuple(names), mode="additive" if term is None else "multiplicative", family=family,
        parameters=params, parameter_ci=ci, parameter_se=se,
        cv_rmse={f: float(np.sqrt(np.mean((r - p) ** 2))) if np.isfinite(p).all() else np.nan for f, p in cv.items()},
        rmse_before=float(np.sqrt(np.mean(r**2))), rmse_after=float(np.sqrt(np.mean(after**2))),
        bias_before=float(-np.mean(r)), bias_after=float(-np.mean(after)), mse_change_se=mse_se, n=len(r),
        n_groups=int(labels.size), n_folds=int(folds.max() + 1), held_out_families=held, seed=seed,
        n_boot=int(n_boot), _predict=predict)
