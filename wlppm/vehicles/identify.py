"""Identification of suspension parameters from suspension and damper-test records.

* `fit_damper`: bump and rebound rates of a bi-modal damper from a damper-test record (linear least squares).
* `identify`: parameters of a vehicle fitted to a suspension-deflection record of one lap with
  `scipy.optimize.least_squares` (the seed paper tuned them "on an ad hoc basis"), 95 % Student-t intervals
  from the Jacobian J at the optimum: ``covariance="fisher"``, s^2 (J^T J)^-1, assumes independent residuals;
  ``"hac"`` (default), the Newey-West sandwich (J^T J)^-1 J^T Omega J (J^T J)^-1 with a Bartlett kernel
  (Newey & West 1987), stays valid when the residuals are correlated along the lap (a model that lacks an
  effect). Neither covers a bias: a parameter held fixed at a wrong value (e.g. the body's inertia) is
  absorbed by the identified ones with residuals that still look like noise; identify such a parameter too.
  With `fit_mask` only part of the lap is fitted (the vehicle still runs the whole periodic lap) and the
  errors on the rest are out of sample (`holdout_masks`: alternate blocks of the lap).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from .parameters import UNITS, values, with_values


@dataclass(frozen=True)
class Estimate:
    value: float
    std_err: float
    ci_low: float
    ci_high: float
    unit: str = ""

    def covers(self, x: float) -> bool:
        return self.ci_low <= x <= self.ci_high


def newey_west_lags(n_points: int) -> int:
    """Bartlett-kernel bandwidth floor(4 (n/100)^(2/9)) of Newey & West (1994) for `n_points` residuals."""
    return int(4 * (n_points / 100.0) ** (2.0 / 9.0))


def sandwich_covariance(jac, resid, positions=None, lags: int | None = None):
    """Newey-West (HAC) covariance of least-squares parameters: (J^T J)^-1 S (J^T J)^-1 with
    S = sum_l w_l sum_t g_t g_{t-l}^T (both orders), g_t = J_t e_t, w_l = 1 - l / (lags + 1). `positions`:
    the index of each residual along the record (lags count along the record, so pairs across a gap of
    unfitted points are dropped); default 0..n-1. Scaled by n / (n - p) like s^2."""
    jac = np.asarray(jac, dtype=float)
    e = np.asarray(resid, dtype=float)
    n, p = jac.shape
    pos = np.arange(n) if positions is None else np.asarray(positions)
    lags = newey_west_lags(n) if lags is None else int(lags)
    g = np.zeros((int(pos.max()) + 1, p))
    g[pos] = jac * e[:, None]
    s = g.T @ g
    for lag in range(1, lags + 1):
        gamma = g[lag:].T @ g[:-lag]
        s += (1.0 - lag / (lags + 1.0)) * (gamma + gamma.T)
    bread = np.linalg.pinv(jac.T @ jac)
    return n / max(n - p, 1) * bread @ s @ bread


def _interval(value, std, dof, level=0.95):
    t = stats.t.ppf(0.5 + level / 2, max(dof, 1))
    return value - t * std, value + t * std


def fit_damper(time_s, stroke_mm, force_kN, level: float = 0.95) -> dict:
    """Bi-modal damper rates from a damper-test record: F = c_bump v (v > 0, compression) or c_rebound v,
    v = d stroke / dt by central differences. Returns {'damping_bump', 'damping_rebound'} -> `Estimate`
    (N s/m) and 'rmse_kN'."""
    t = np.asarray(time_s, dtype=float)
    s = np.asarray(stroke_mm, dtype=float) / 1e3
    f = np.asarray(force_kN, dtype=float) * 1e3
    if not (t.shape == s.shape == f.shape) or t.ndim != 1 or t.size < 10:
        raise ValueError("time_s, stroke_mm and force_kN must be 1-D arrays of equal length (>= 10 samples)")
    if np.any(np.diff(t) <= 0):
        raise ValueError("time_s must increase strictly")
    v = np.gradient(s, t)
    x = np.column_stack([np.clip(v, 0, None), np.clip(v, None, 0)])
    if np.any(np.all(x == 0, axis=0)):
        raise ValueError("the damper test must move in both bump (stroke rising) and rebound")
    coef, *_ = np.linalg.lstsq(x, f, rcond=None)
    resid = f - x @ coef
    dof = t.size - 2
    cov = resid @ resid / dof * np.linalg.inv(x.T @ x)
    out = {}
    for i, name in enumerate(("damping_bump", "damping_rebound")):
        sd = float(np.sqrt(cov[i, i]))
        lo, hi = _interval(coef[i], sd, dof, level)
        out[name] = Estimate(float(coef[i]), sd, float(lo), float(hi), "N s/m")
    out["rmse_kN"] = float(np.sqrt(np.mean(resid**2)) / 1e3)
    return out


@dataclass
class IdentificationResult:
    """Fitted parameters (`estimates`, SI units), the parameter set with them (`params`, vehicles.json form),
    the modelled laps with the initial estimates (`lap_before`) and with the fitted parameters (`lap_after`),
    the record they were fitted to (`record_mm`) and the boolean `fit_mask` of the fitted points (the others
    are out of sample). `intervals`: the estimates under each covariance ({"fisher": ..., "hac": ...});
    `estimates` is the one asked for; `residual_acf1`: lag-one autocorrelation of the fitted residuals. How
    well each lap matches the record is the study's to score (`wlppm.study.wheel_forces.scored`)."""

    estimates: dict
    params: dict
    lap_before: object = field(repr=False)
    lap_after: object = field(repr=False)
    nfev: int = 0
    fit_mask: np.ndarray | None = field(default=None, repr=False)
    record_mm: np.ndarray | None = field(default=None, repr=False)
    intervals: dict = field(default_factory=dict, repr=False)
    residual_acf1: float = float("nan")


def identify(
    params: dict,
    elevation_m,
    spacing_m: float,
    speed_kmh: float,
    deflection_mm,
    names,
    *,
    ties: dict | None = None,
    model: str = "captif_slave",
    suspension=None,
    level: float = 0.95,
    fit_mask=None,
    covariance: str = "hac",
) -> IdentificationResult:
    """Fit the parameters `names` of vehicle `model` built from `params` (vehicles.json form; the start
    values) so that its steady lap's suspension deflection matches the record `deflection_mm` at the profile
    points. `ties` {dependent: (independent, factor)} keeps dependent = factor x independent (e.g. a
    symmetric friction band). `suspension`: a kind name passed to the factory ('air', 'steel', 'linear').
    `fit_mask`: boolean per profile point, True where the residual is fitted (default all); the others are
    out of sample. `covariance`: "hac" (Newey-West, default) or "fisher" gives `estimates` (both are in
    `intervals`)."""
    from . import from_parameters, simulate_lap

    if covariance not in ("hac", "fisher"):
        raise ValueError(f"covariance must be 'hac' or 'fisher', got {covariance!r}")

    names, ties = list(names), dict(ties or {})
    v0 = _check_names(params, names, ties)
    record, mask = _check_record(deflection_mm, elevation_m, fit_mask, len(names))
    scale = np.array([v0[n] for n in names])

    def build(theta):
        upd = dict(zip(names, theta * scale))
        upd.update({dep: factor * upd[ind] for dep, (ind, factor) in ties.items()})
        return with_values(params, upd)

    last = []

    def run(p):
        # a tight steady-state tolerance keeps the objective smooth for the finite-difference Jacobian;
        # each run starts from the previous one's steady state (fewer laps, same answer)
        lap = simulate_lap(from_parameters(p, model, suspension), elevation_m, spacing_m, speed_kmh,
                           tol_deflection_m=1e-7, tol_force_N=1e-2, start=last[-1] if last else None)
        last[:] = [lap]
        return lap

    def resid(theta):
        return (run(build(theta)).suspension_deflection_mm - record)[mask]

    sol = optimize.least_squares(resid, np.ones(len(names)), bounds=(0.05, 20.0), x_scale=1.0, diff_step=1e-2,
                                 ftol=1e-6, xtol=1e-6)
    dof = int(mask.sum()) - len(names)
    covs = {"fisher": 2 * sol.cost / dof * np.linalg.pinv(sol.jac.T @ sol.jac),
            "hac": sandwich_covariance(sol.jac, sol.fun, np.flatnonzero(mask))}
    intervals = {}
    for kind, cov in covs.items():
        intervals[kind] = {}
        for i, n in enumerate(names):
            value = float(sol.x[i] * scale[i])
            sd = float(np.sqrt(max(cov[i, i], 0.0)) * abs(scale[i]))
            lo, hi = _interval(value, sd, dof, level)
            intervals[kind][n] = Estimate(value, sd, float(lo), float(hi), UNITS[n][0])
    e = sol.fun - sol.fun.mean()
    acf1 = float(e[1:] @ e[:-1] / (e @ e)) if e @ e > 0 else float("nan")
    fitted = build(sol.x)
    last.clear()
    lap_before = run(params)
    last.clear()
    lap_after = run(fitted)
    return IdentificationResult(estimates=intervals[covariance], params=fitted, lap_before=lap_before,
                                lap_after=lap_after, nfev=int(sol.nfev), fit_mask=mask, record_mm=record,
                                intervals=intervals, residual_acf1=acf1)


def _check_names(params, names, ties) -> dict:
    """The start values of `params`; ValueError for an unknown name, a zero start value or a tie to a name
    that is not identified."""
    v0 = values(params)
    unknown = [n for n in [*names, *ties] if n not in UNITS]
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(UNITS)}")
    missing = [n for n in names if n not in v0 or v0[n] == 0]
    if missing:
        raise ValueError(f"parameters to identify need a non-zero start value in params: {missing}")
    for dep, (ind, _) in ties.items():
        if ind not in names:
            raise ValueError(f"tie {dep!r} -> {ind!r}: {ind!r} must be one of the identified names")
    return v0


def _check_record(deflection_mm, elevation_m, fit_mask, n_names):
    """(the deflection record as floats, boolean mask of the fitted points); ValueError for a record of another
    length than the profile or a mask that leaves too few points to fit or to score."""
    record = np.asarray(deflection_mm, dtype=float)
    if record.shape != np.shape(elevation_m):
        raise ValueError(f"the deflection record has {record.size} points, the profile {np.size(elevation_m)}")
    if fit_mask is None:
        return record, np.ones(record.size, bool)
    mask = np.asarray(fit_mask)
    if mask.shape != record.shape or mask.dtype != bool:
        raise ValueError(f"fit_mask must be a boolean array of {record.size} points, got {mask.dtype} "
                         f"{mask.shape}")
    if mask.sum() <= n_names + 2 or (~mask).sum() < 3:
        raise ValueError(f"fit_mask must leave more than {n_names + 2} points to fit and at least 3 to "
                         f"score, got {mask.sum()} and {(~mask).sum()}")
    return record, mask


def holdout_masks(n_points: int, n_blocks: int = 2):
    """Cross-validation split of a lap of `n_points` into `n_blocks` (even, >= 2) contiguous blocks of
    (nearly) equal length: True (fitted) on the even-numbered blocks, False (scored) on the odd ones. With
    2 blocks, fit on the first half of the lap and score on the second."""
    if not isinstance(n_blocks, (int, np.integer)) or n_blocks < 2 or n_blocks % 2:
        raise ValueError(f"n_blocks must be an even integer >= 2, got {n_blocks!r}")
    if n_points < 2 * n_blocks:
        raise ValueError(f"a lap of {n_points} points cannot be cut into {n_blocks} blocks of >= 2 points")
    block = np.arange(n_points) * n_blocks // n_points
    return block % 2 == 0


