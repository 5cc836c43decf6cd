"""The spectral null (`wlppm.validation.nulls`, ``null="spectral"`` and the panel's ``time_scheme="spectral"``):
random sign flips of the DCT-II coefficients along each ordered line. Checked against a hand enumeration of
every sign pattern with the cosine basis written out from its formula (not scipy's transform), against the
closed-form properties of an orthogonal transform (sum of squares and line means kept), and for its level
against the binomial distribution of false positives on smooth, autocorrelated and random-walk noise."""

import itertools

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from wlppm.validation import trace
from wlppm.validation.nulls import make_null
from wlppm.validation.simulate import ar1, smooth_series


def cosine_basis(n: int) -> np.ndarray:
    """Orthonormal DCT-II basis, rows = frequencies: c_k(t) = s_k cos(π k (2t + 1) / 2n), s_0 = √(1/n),
    s_k = √(2/n)."""
    t, k = np.meshgrid(np.arange(n), np.arange(n))
    return np.where(k == 0, np.sqrt(1 / n), np.sqrt(2 / n)) * np.cos(np.pi * k * (2 * t + 1) / (2 * n))


def hand_p(y_lines: np.ndarray, x_lines: np.ndarray) -> float:
    """p-value of one candidate by every sign pattern of the coefficients 1..n-1 (the same for every line),
    each line centred (the base model: one mean per line), the statistic the squared correlation."""
    n = y_lines.shape[1]
    B = cosine_basis(n)
    e = y_lines - y_lines.mean(axis=1, keepdims=True)
    x = (x_lines - x_lines.mean(axis=1, keepdims=True)).ravel()
    r2 = lambda v: (v.ravel() @ x) ** 2 / ((v.ravel() @ v.ravel()) * (x @ x))
    coef = e @ B.T
    t_obs = r2(e)
    count = 0
    patterns = list(itertools.product((1.0, -1.0), repeat=n - 1))
    for s in patterns:
        signs = np.r_[1.0, s]
        count += r2((coef * signs) @ B) >= t_obs * (1 - 1e-10)
    return count / len(patterns)


def test_spectral_null_matches_a_hand_enumeration_of_sign_patterns():
    rng = np.random.default_rng(3)
    y, x = np.cumsum(rng.normal(size=9)), np.linspace(0.0, 1.0, 9) ** 2
    t = trace(y, pd.DataFrame({"x": x}), null="spectral", n_permutations=1000, influence=False)
    assert t.attrs["exact"] and t.attrs["min_p_value"] == pytest.approx(2.0**-8)
    assert t.at["x", "p_value"] == pytest.approx(hand_p(y[None], x[None]), abs=1e-12)


def test_panel_spectral_flips_every_unit_alike():
    """Two units (each its own group, so neither moves) x 7 epochs: one sign pattern for both units' series."""
    rng = np.random.default_rng(4)
    common = np.cumsum(rng.normal(size=7))
    y = np.stack([common + 0.3 * rng.normal(size=7), common + 0.3 * rng.normal(size=7)])
    x = np.stack([np.arange(7.0) ** 1.5] * 2) + 0.1 * rng.normal(size=(2, 7))
    units, time = np.repeat([0, 1], 7), np.tile(np.arange(7), 2)
    t = trace(y.ravel(), pd.DataFrame({"x": x.ravel()}), null="panel", units=units, time=time, groups=units,
              time_scheme="spectral", n_permutations=1000, influence=False)
    assert t.attrs["exact"]
    assert t.at["x", "p_value"] == pytest.approx(hand_p(y, x), abs=1e-12)


def test_spectral_draws_are_orthogonal_and_keep_each_line_mean():
    rng = np.random.default_rng(5)
    codes = np.repeat([0, 1], [11, 17])
    e = rng.normal(size=28) + codes
    draws = make_null("spectral", codes, e).draws(rng, 50)
    E = draws.apply(e)
    assert np.allclose(np.sum(E**2, axis=1), e @ e)
    for g in (0, 1):
        assert np.allclose(E[:, codes == g].mean(axis=1), e[codes == g].mean())


@pytest.mark.slow
@pytest.mark.parametrize("noise", ["smooth", "ar1", "random_walk"])
def test_spectral_panel_null_holds_its_level_on_dependent_noise(noise):
    """Two paths x 25 epochs sharing a hidden series in time (plus each path's white noise), candidates smooth
    in time (a trend, its log, a bump, a hidden smooth series of their own): the first step's p-value is at
    most alpha in no more runs than the binomial bound at 0.995 allows, at alpha = 0.05 and 0.01."""
    runs, n_t = 200, 25
    units, time = np.repeat([0, 1], n_t), np.tile(np.arange(n_t), 2)
    series = {"smooth": lambda r: smooth_series(r, n_t, 4.0), "ar1": lambda r: ar1(r, n_t, 0.9),
              "random_walk": lambda r: np.cumsum(r.normal(size=n_t))}[noise]
    p = np.empty(runs)
    for i in range(runs):
        rng = np.random.default_rng([7, i])
        y = series(rng)[time] + 0.3 * rng.normal(size=2 * n_t)
        cand = pd.DataFrame({"trend": time.astype(float), "log": np.log1p(time),
                             "bump": np.exp(-(time - 12.0) ** 2 / 18), "hidden": smooth_series(rng, n_t, 4.0)[time]})
        t = trace(y, cand, null="panel", units=units, time=time, groups=units, time_scheme="spectral",
                  n_permutations=199, seed=i, influence=False)
        p[i] = t["p_value"].iloc[0]
    for a in (0.05, 0.01):
        assert int(np.sum(p <= a + 1e-12)) <= stats.binom.ppf(0.995, runs, a), (noise, a, np.mean(p <= a))


def test_spectral_null_reaches_small_p_values_on_a_short_line():
    """25 rows: white noise plus a planted effect of a candidate that varies from row to row: p < 0.01, which
    a rotation of 25 rows (smallest p = 1/25) cannot give."""
    rng = np.random.default_rng(8)
    x = rng.normal(size=25)
    y = x + 0.5 * rng.normal(size=25)
    t = trace(y, pd.DataFrame({"x": x}), null="spectral", n_permutations=1999, influence=False)
    assert t.at["x", "p_value"] < 0.01
    rot = trace(y, pd.DataFrame({"x": x}), null="rotation", n_permutations=1999, influence=False)
    assert rot.at["x", "p_value"] >= 1 / 25 - 1e-12

