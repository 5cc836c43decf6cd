"""wlppm.validation.trace and its nulls: p-values against exact enumeration of each scheme, coefficients,
partial correlations, leverage and Cook's distance against OLS closed forms and the deletion definition,
aliases, the false-positive rate at alpha = 0.05 and 0.01 on pure noise with the dependence of measured
rows (plain permutations fail there; the scheme that respects the dependence holds alpha), and power on
planted effects of several forms."""

import itertools

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from wlppm.validation import trace
from wlppm.validation.nulls import PhaseDraws, block_length
from wlppm.validation.simulate import FORMS, ar1, null_rates, power, smooth_lap


# -------------------------------------------------------------------------------------- p-values: enumeration
def _exact_permutation_p(y, x):
    """Exact one-candidate permutation p-value: share of all n! orders with r² at least the observed."""
    r2 = lambda v: np.corrcoef(v, x)[0, 1] ** 2
    obs = r2(y)
    perms = list(itertools.permutations(y))
    return np.mean([r2(np.array(q)) >= obs * (1 - 1e-10) for q in perms])


def test_trace_single_candidate_matches_exact_permutation_test():
    y = np.array([0.3, -1.2, 0.8, 2.1, -0.4, 1.7, 0.1])
    x = np.array([0.0, -1.0, 1.5, 1.0, 0.5, 2.0, -0.5])
    exact = _exact_permutation_p(y, x)  # 5040 orders
    t = trace(pd.Series(y), pd.DataFrame({"x": x}), n_permutations=20000, alpha=0.5)
    # Monte Carlo against the exact value within 4 binomial standard errors
    assert abs(t.loc["x", "p_value"] - exact) < 4 * np.sqrt(exact * (1 - exact) / 20000) + 1e-4
    assert t.loc["x", "marginal_share"] == pytest.approx(np.corrcoef(y, x)[0, 1] ** 2)
    assert t.loc["x", "coefficient"] == pytest.approx(np.polyfit(x, y, 1)[0])


def test_trace_finds_planted_effect_and_shares_add_up_to_ols_r2():
    rng = np.random.default_rng(12)
    n = 200
    c = pd.DataFrame(rng.normal(size=(n, 6)), columns=list("abcdef"))
    y = 2.0 * c["d"] - 1.0 * c["b"] + rng.normal(size=n)
    t = trace(y, c, seed=1)
    assert list(t.index[:2]) == ["d", "b"]
    assert t["significant"].sum() == 2 and t.loc["d", "p_value"] < 0.01 and t.loc["b", "p_value"] < 0.01
    assert t.loc["d", "sign"] == 1 and t.loc["b", "sign"] == -1
    A = np.column_stack([np.ones(n), c[["d", "b"]]])
    beta, *_ = np.linalg.lstsq(A, y, rcond=None)
    r2 = 1 - np.sum((y - A @ beta) ** 2) / np.sum((y - y.mean()) ** 2)
    assert t.loc[["d", "b"], "share"].sum() == pytest.approx(r2)
    assert t.loc["d", "coefficient"] == pytest.approx(beta[1]) and t.loc["b", "coefficient"] == pytest.approx(beta[2])
    assert t.loc["d", "std_coefficient"] == pytest.approx(beta[1] * c["d"].std(ddof=0) / y.std(ddof=0))
    assert "2 significant" in t.attrs["summary"]


def test_trace_pure_noise_reports_nothing_significant():
    rng = np.random.default_rng(5)
    c = pd.DataFrame(rng.normal(size=(120, 10)), columns=[f"c{i}" for i in range(10)])
    t = trace(rng.normal(size=120), c, seed=0)
    assert t["significant"].sum() == 0
    assert t.attrs["n_significant"] == 0 and t.attrs["summary"].startswith("nothing significant")
    assert (t["p_value"] > 0.05).all()


def test_trace_near_copies_are_not_both_credited():
    rng = np.random.default_rng(2)
    n = 150
    x = rng.normal(size=n)
    c = pd.DataFrame({"x": x, "x_copy": x + 0.05 * rng.normal(size=n), "exact_copy": 3 * x + 1,
                      "other": rng.normal(size=n)})
    t = trace(pd.Series(x + rng.normal(size=n)), c, seed=0)
    assert t["significant"].sum() == 1
    first = t.index[0]
    assert first in ("x", "x_copy", "exact_copy")
    assert set(t.loc[first, "aliases"].split(", ")) == {"x", "x_copy", "exact_copy"} - {first}
    # the copies get only what is left beyond the first: a fraction of a per cent
    assert (t.loc[[k for k in ("x", "x_copy", "exact_copy") if k != first], "share"] < 0.02).all()


def test_trace_constant_nan_and_label_candidates():
    rng = np.random.default_rng(4)
    n = 80
    path = np.where(np.arange(n) % 2, "outer", "inner")
    partly = rng.normal(size=n)
    partly[:5] = np.nan
    c = pd.DataFrame({"const": 2.0, "allnan": np.nan, "path": path, "partly": partly,
                      "mostly_missing": np.where(np.arange(n) < 60, np.nan, 1.0 * np.arange(n)),
                      "three_levels": np.array(["a", "b", "c"] * 27)[:n]})
    y = 1.5 * (path == "outer") + rng.normal(size=n)
    t = trace(y, c, seed=0)
    assert "constant" in t.loc["const", "note"] and "no finite value" in t.loc["allnan", "note"]
    assert "missing in 60 of 80" in t.loc["mostly_missing", "note"] and "not numeric" in t.loc["three_levels", "note"]
    assert not t.loc[["const", "allnan", "mostly_missing", "three_levels"], "significant"].any()
    assert t.index[0] == "path=outer" and t.iloc[0]["significant"]
    assert t.attrs["n"] == 75  # the 5 rows where `partly` is missing are left out
    assert len(t.attrs["messages"]) == 4


def test_trace_groups_permute_within_groups():
    """With groups the group means are the base model: a pure group offset is reported as the between-group
    share (the R² of the group means), a group indicator is excluded as untestable, and a candidate's share is
    of the variance within groups; across all rows the indicator is highly significant."""
    rng = np.random.default_rng(10)
    g = np.repeat(["inner", "outer"], 40)
    y = pd.Series(np.where(g == "outer", 2.0, 0.0) + rng.normal(size=80))
    x = rng.normal(size=80)
    c = pd.DataFrame({"outer": (g == "outer").astype(float), "x": x})
    assert trace(y, c, seed=0).loc["outer", "significant"]
    within = trace(y, c, seed=0, groups=pd.Series(g))
    assert "constant within each group" in within.loc["outer", "note"] and within["significant"].sum() == 0
    means = y.groupby(g).transform("mean")
    assert within.attrs["between_group_share"] == pytest.approx(1 - np.sum((y - means) ** 2) / np.sum((y - y.mean()) ** 2))
    xw = x - pd.Series(x).groupby(g).transform("mean")
    assert within.loc["x", "share"] == pytest.approx(np.corrcoef(y - means, xw)[0, 1] ** 2)


def test_trace_is_deterministic_for_a_seed():
    rng = np.random.default_rng(9)
    c = pd.DataFrame(rng.normal(size=(60, 3)), columns=list("xyz"))
    y = 0.3 * c["x"] + rng.normal(size=60)
    pd.testing.assert_frame_equal(trace(y, c, seed=3), trace(y, c, seed=3))


@pytest.mark.parametrize(
    "residual, candidates, kwargs, match",
    [
        (pd.Series([1.0, 2.0, 3.0, 4.0, 5.0]), pd.DataFrame({"x": range(5)}, index=[1, 2, 3, 4, 9]), {}, "not aligned"),
        (pd.Series([1.0, np.nan, np.nan, np.nan, 2.0]), pd.DataFrame({"x": range(5)}), {}, "only 2 finite"),
        (pd.Series([1.0] * 6), pd.DataFrame({"x": range(6)}), {}, "constant"),
        (pd.Series(range(6), dtype=float), np.arange(6), {}, "DataFrame"),
        (pd.Series(range(6), dtype=float), pd.DataFrame({"x": range(6)}), {"alpha": 1.5}, "alpha"),
        (pd.Series(range(6), dtype=float), pd.DataFrame({"x": range(6)}), {"groups": "g"}, "not a column"),
    ],
)
def test_trace_bad_input(residual, candidates, kwargs, match):
    with pytest.raises(ValueError, match=match):
        trace(residual, candidates, **kwargs)


@pytest.mark.slow
@pytest.mark.parametrize("grouped", [False, True])
def test_trace_false_positive_rate_is_alpha(grouped):
    """Under pure noise the family-wise error rate of trace is alpha: over 400 seeds the share of runs that
    report anything significant lies within 3 binomial standard errors of alpha = 0.1."""
    alpha, runs = 0.1, 400
    hits = 0
    for seed in range(runs):
        rng = np.random.default_rng(1000 + seed)
        n = 60
        base = rng.normal(size=(n, 8))
        c = pd.DataFrame(base, columns=[f"c{i}" for i in range(8)])
        c["c0_copy"] = c["c0"] + 0.3 * rng.normal(size=n)  # dependence between candidates
        groups = np.repeat([0, 1, 2], n // 3) if grouped else None
        y = rng.normal(size=n) + (np.repeat([0.0, 3.0, -1.0], n // 3) if grouped else 0.0)
        t = trace(y, c, seed=seed, n_permutations=199, alpha=alpha, groups=groups)
        hits += t.attrs["n_significant"] > 0
    se = np.sqrt(alpha * (1 - alpha) / runs)
    assert abs(hits / runs - alpha) < 3 * se



def test_trace_cyclic_matches_the_exact_rotation_test():
    rng = np.random.default_rng(21)
    n = 40
    x, y = smooth_lap(rng, n), smooth_lap(rng, n) + 0.05 * rng.normal(size=n)
    r2 = lambda v: np.corrcoef(v, x)[0, 1] ** 2
    exact = np.mean([r2(np.roll(y, k)) >= r2(y) * (1 - 1e-10) for k in range(n)])  # all n rotations
    t = trace(pd.Series(y), pd.DataFrame({"x": x}), cyclic=True, n_permutations=20000, alpha=0.5)
    assert abs(t.loc["x", "p_value"] - exact) < 4 * np.sqrt(exact * (1 - exact) / 20000) + 1e-4
    assert t.attrs["cyclic"]


def test_a_candidate_on_one_lap_is_weighed_against_that_laps_rotations_alone():
    """Two wheel paths of 40 rows, each rotated independently; a candidate that is zero on the first path and
    carries a strong effect on the second (F-test p < 1e-20). Its statistic depends on the second lap's rotation
    only (the group means and the residual's total sum of squares do not move), so it takes 40 values and the
    observed one is the largest: p = 1/40 however many draws, the floor of the rotation test for such a
    candidate (the suspension deflection's one-path effects sit on 1/232)."""
    rng = np.random.default_rng(4)
    n = 40
    g = np.repeat([0, 1], n)
    x = np.r_[np.zeros(n), smooth_lap(rng, n)]
    y = 5 * x / x.std() + rng.normal(size=2 * n)
    t = trace(pd.Series(y), pd.DataFrame({"x_on_path_1": x}), groups=g, cyclic=True, n_permutations=20000,
              alpha=0.5)
    p = t.loc["x_on_path_1", "p_value"]
    assert abs(p - 1 / n) < 4 * np.sqrt((1 / n) * (1 - 1 / n) / 20000) + 1e-4
    # random Fourier phases keep each lap's spectrum as a rotation does, but are a continuum: no floor
    phase = trace(pd.Series(y), pd.DataFrame({"x_on_path_1": x}), groups=g, null="phase", n_permutations=20000,
                  alpha=0.5)
    assert phase.loc["x_on_path_1", "p_value"] == pytest.approx(1 / 20001)


def test_phase_draws_keep_each_laps_periodogram_and_hold_rotations():
    """A phase draw keeps each lap's mean, sum of squares and periodogram |FFT| (Parseval); the phases
    u_k = −k s / m (mod 1) of a lap of m rows are the rotation by s rows (the shift theorem), Nyquist sign
    (−1)^s included."""
    rng = np.random.default_rng(2)
    sizes = [40, 37]
    codes = np.repeat([0, 1], sizes)
    starts = np.array([0, 40])
    e = rng.normal(size=codes.size)
    E = PhaseDraws(rng.random((6, codes.size)), starts, np.array(sizes)).apply(e)
    for s0, m in zip(starts, sizes):
        lap, new = e[s0:s0 + m], E[:, s0:s0 + m]
        assert np.allclose(new.mean(axis=1), lap.mean()) and np.allclose((new**2).sum(axis=1), lap @ lap)
        assert np.allclose(np.abs(np.fft.rfft(new, axis=1)), np.abs(np.fft.rfft(lap)))
    shift = np.array([3, 5])
    u = np.zeros(codes.size)
    for s0, m, k in zip(starts, sizes, shift):
        u[s0:s0 + m // 2 + 1] = (-np.arange(m // 2 + 1) * k / m) % 1.0
        if m % 2 == 0:  # the Nyquist coefficient's factor is (-1)^k: u < 1/2 gives -1
            u[s0 + m // 2] = 0.25 if k % 2 else 0.75
    R = PhaseDraws(u[None, :], starts, np.array(sizes)).apply(e)[0]
    assert np.allclose(R, np.r_[np.roll(e[:40], 3), np.roll(e[40:], 5)])


def test_phase_null_holds_its_level_on_smooth_laps():
    """Pure noise round two laps of 58 rows (smooth Gaussian fields plus white noise, half the candidates as
    smooth): random phases, exact for a stationary Gaussian field, report something in about alpha of 1000
    runs (within the binomial 99.9 % band) at 0.05 and 0.01."""
    rates = null_rates("smooth_lap", runs=1000, seed=7, schemes=("respecting",), null="phase")
    for a, hits in zip(rates.alpha, rates.hits):
        assert stats.binom.ppf(0.0005, 1000, a) <= hits <= stats.binom.ppf(0.9995, 1000, a), (a, hits)


def test_small_schemes_are_enumerated_exactly():
    """With at most n_permutations arrangements every one is used: the p-value equals the share of all
    arrangements whose largest partial R² reaches the observed one, computed here by itertools and lstsq."""
    rng = np.random.default_rng(8)
    g = np.array([0, 0, 0, 0, 1, 1, 1])
    X = rng.normal(size=(7, 2))
    y = 0.8 * X[:, 0] + rng.normal(size=7)
    D = np.column_stack([g == 0, g == 1]).astype(float)

    def stat(v):  # largest partial R² over the candidates, after the group means
        rss0 = np.sum((v - D @ np.linalg.lstsq(D, v, rcond=None)[0]) ** 2)
        return max(1 - np.sum((v - A @ np.linalg.lstsq(A, v, rcond=None)[0]) ** 2) / rss0
                   for A in (np.column_stack([D, X[:, j]]) for j in range(2)))

    obs = stat(y)
    arrangements = [np.r_[np.array(p), 4 + np.array(q)] for p in itertools.permutations(range(4))
                    for q in itertools.permutations(range(3))]
    exact = np.mean([stat(y[a]) >= obs * (1 - 1e-10) for a in arrangements])  # 4! 3! = 144
    t = trace(y, pd.DataFrame(X, columns=["a", "b"]), groups=g, n_permutations=999, alpha=0.5, max_steps=0)
    assert t.attrs["exact"] and t["p_value"].min() == pytest.approx(exact, abs=1e-12)
    assert t.attrs["min_p_value"] == pytest.approx(1 / 144)


def test_block_null_matches_enumeration_of_offsets_and_block_orders():
    """Circular block permutation of 12 ordered rows in blocks of 3: every (offset, order of the 4 blocks)
    pair is equally likely, so the Monte Carlo p-value estimates the share over all 12 x 4! of them."""
    rng = np.random.default_rng(3)
    n, L = 12, 3
    x, y = ar1(rng, n, 0.7), ar1(rng, n, 0.7)
    r2 = lambda v: np.corrcoef(v, x)[0, 1] ** 2
    arrangements = []
    for u in range(n):
        circle = np.roll(np.arange(n), -u)
        blocks = [circle[i:i + L] for i in range(0, n, L)]
        arrangements += [np.concatenate([blocks[k] for k in order]) for order in itertools.permutations(range(4))]
    exact = np.mean([r2(y[a]) >= r2(y) * (1 - 1e-10) for a in arrangements])
    t = trace(y, pd.DataFrame({"x": x}), null="block", block_length=L, n_permutations=20000, alpha=0.5)
    assert not t.attrs["exact"] and "block length 3 rows (given)" in t.attrs["null_description"]
    assert abs(t.loc["x", "p_value"] - exact) < 4 * np.sqrt(exact * (1 - exact) / 20000) + 1e-4


def test_panel_null_matches_enumeration_of_units_and_epoch_rotations():
    """Panel of 4 exchangeable units x 5 epochs rotated together: 4! x 5 equally likely arrangements."""
    rng = np.random.default_rng(4)
    units, times = np.repeat(np.arange(4), 5), np.tile(np.arange(5), 4)
    x = rng.normal(size=4)[units] + rng.normal(size=5)[times] + 0.3 * rng.normal(size=20)
    y = 0.5 * x + rng.normal(size=20)
    grid = np.arange(20).reshape(4, 5)
    arrangements = [grid[list(p)][:, np.roll(np.arange(5), -k)].ravel()
                    for p in itertools.permutations(range(4)) for k in range(5)]
    r2 = lambda v: np.corrcoef(v, x)[0, 1] ** 2
    exact = np.mean([r2(y[a]) >= r2(y) * (1 - 1e-10) for a in arrangements])
    shuffled = rng.permutation(20)  # row order does not matter: the layout comes from units and time
    t = trace(y[shuffled], pd.DataFrame({"x": x[shuffled]}), null="panel", units=units[shuffled],
              time=times[shuffled], n_permutations=20000, alpha=0.5)
    assert "5 of 5" in t.attrs["null_description"]  # one block of all epochs: a rotation
    assert abs(t.loc["x", "p_value"] - exact) < 4 * np.sqrt(exact * (1 - exact) / 20000) + 1e-4


def test_block_length_rule_on_ar1_and_white_noise():
    """The rule b = ⌈Ĝ / (0.05 ĝ)⌉: for AR(1) with φ the ratio G/g is 2φ / (1 − φ²) (Σ|k|φ^|k| / Σφ^|k|),
    1.33 rows for φ = 0.5, so the blocks are ≈ 27 rows (within the estimate's scatter on 4000 rows); white
    noise gets blocks of one row (exchangeable), and a short series a rotation."""
    rng = np.random.default_rng(0)
    length, why = block_length(ar1(rng, 4000, 0.5))
    assert 2 * 0.5 / (1 - 0.25) / 0.05 * 0.75 < length < 2 * 0.5 / (1 - 0.25) / 0.05 * 1.15, why
    assert block_length(rng.normal(size=4000))[0] <= 3
    assert block_length(ar1(rng, 30, 0.5)) == (30, block_length(ar1(rng, 30, 0.5))[1])


# ---------------------------------------------------------------------------- OLS: partial r, aliases, influence
def _resid(v, A):
    return v - A @ np.linalg.lstsq(A, v, rcond=None)[0]


def test_partial_r_and_aliases_against_ols():
    """Asphalt and basecourse thickness correlated at r ≈ −0.8, the residual carried by one: the cause is
    reported with its alias as not separable, with each one's partial correlation given the other."""
    rng = np.random.default_rng(11)
    n = 150
    a = rng.normal(size=n)
    b = -0.8 * a + 0.6 * rng.normal(size=n)
    other = rng.normal(size=n)
    y = 0.6 * b + rng.normal(size=n)
    t = trace(y, pd.DataFrame({"asphalt": a, "basecourse": b, "other": other}), seed=0)
    first = t.index[0]
    alias = ({"asphalt", "basecourse"} - {first}).pop()
    assert t.loc[first, "significant"] and not t.loc[first, "separable"] and t.loc[alias, "alias_of"] == first
    assert "not separable in this data" in t.attrs["summary"] and t.loc["other", "separable"]
    one = np.ones((n, 1))
    pr = lambda u, w: np.corrcoef(_resid(y, np.column_stack([one, w])), _resid(u, np.column_stack([one, w])))[0, 1]
    s = t.attrs["alias_sets"][0]
    assert s["members"] == [first, alias] and s["r"][alias] == pytest.approx(np.corrcoef(a, b)[0, 1])
    v = {"asphalt": a, "basecourse": b}
    assert s["partial_r"][first] == pytest.approx(pr(v[first], v[alias]))
    assert s["partial_r"][alias] == pytest.approx(pr(v[alias], v[first]))
    # unselected candidates: partial r given the selected one (FWL)
    assert t.loc["other", "partial_r"] == pytest.approx(pr(other, v[first]))


def test_leverage_and_cooks_distance_against_textbook_and_deletion():
    """h = diag(A (AᵀA)⁻¹ Aᵀ) and D_i = e_i² h_i / (k s² (1 − h_i)²) (Cook 1977), checked by the definition:
    D_i = (β̂ − β̂₍ᵢ₎)ᵀ AᵀA (β̂ − β̂₍ᵢ₎) / (k s²) with β̂₍ᵢ₎ refitted without row i."""
    rng = np.random.default_rng(6)
    n = 30
    x = rng.normal(size=n)
    x[0] = 4.0  # a high-leverage row
    y = 1.5 * x + rng.normal(size=n)
    y[0] += 3.0
    cand = pd.DataFrame({"x": x, "z": rng.normal(size=n)})
    t = trace(y, cand, seed=0, influence=False)
    assert list(t.index[t.selected]) == ["x"]
    infl = t.attrs["influence"]
    A = np.column_stack([np.ones(n), x])
    H = A @ np.linalg.inv(A.T @ A) @ A.T
    beta = np.linalg.lstsq(A, y, rcond=None)[0]
    e = y - A @ beta
    s2 = e @ e / (n - 2)
    np.testing.assert_allclose(infl["leverage"], np.diag(H), rtol=1e-10)
    deletion = []
    for i in range(n):
        keep = np.arange(n) != i
        d = beta - np.linalg.lstsq(A[keep], y[keep], rcond=None)[0]
        deletion.append(d @ A.T @ A @ d / (2 * s2))
    np.testing.assert_allclose(infl["cooks_distance"], deletion, rtol=1e-8)
    assert infl["influential"].iloc[0] and infl.attrs["threshold"] == pytest.approx(4 / n)
    # deleting pairs of rows together: the same definition with both rows refitted away
    pairs = np.arange(n) // 2
    grouped = trace(y, cand, seed=0, influence=False, influence_by=pairs).attrs["influence"]
    for g in (0, 7):
        keep = pairs != g
        d = beta - np.linalg.lstsq(A[keep], y[keep], rcond=None)[0]
        assert grouped.loc[g, "cooks_distance"] == pytest.approx(d @ A.T @ A @ d / (2 * s2), rel=1e-8)
        assert grouped.loc[g, "leverage"] == pytest.approx(np.trace(H[np.ix_(~keep, ~keep)]))
    assert grouped.attrs["threshold"] == pytest.approx(4 / 15)


def test_a_bedding_in_interval_is_reported_with_and_without_influential_rows():
    """Rut increments of 2 paths x 12 intervals: the first interval carries bedding-in the model lacks, and
    the interval's mean temperature happens to be extreme there. With the first interval the temperature is
    "significant"; Cook's distance of whole intervals (both paths deleted together: one path's row would mask
    the other's) flags the first, and without it nothing is. A genuine effect on every interval stays
    significant without its influential intervals."""
    rng = np.random.default_rng(0)
    interval = np.tile(np.arange(12), 2)
    temperature = np.r_[8.0, 15 + 2 * rng.normal(size=11)][interval]
    other = rng.normal(size=24)
    cand = pd.DataFrame({"temperature_C": temperature, "other": other})
    y = np.where(interval == 0, 5.0, 0.0) + rng.normal(size=24)
    t = trace(y, cand, seed=0, alpha=0.01, influence_by=interval)
    assert t.index[0] == "temperature_C" and t.iloc[0]["significant"]
    w = t.attrs["without_influential"]
    assert w["dropped"] == [0] and w["n_dropped"] == 2
    assert w["n_significant"] == 0 and w["p_value"] > 0.05 and "influential group(s)" in t.attrs["summary"]
    genuine = trace(1.5 * other + rng.normal(size=24), cand, seed=0, alpha=0.01, influence_by=interval)
    assert genuine.index[0] == "other" and genuine.iloc[0]["significant"]
    assert genuine.attrs["without_influential"]["first"] in (None, "other")
    assert genuine.attrs["without_influential"]["p_value"] <= 0.01 or not genuine.attrs["without_influential"]["n_dropped"]


def test_weights_give_the_weighted_least_squares_coefficient():
    rng = np.random.default_rng(7)
    n = 80
    x = rng.normal(size=n)
    sd = np.where(np.arange(n) < 40, 0.5, 3.0)
    y = 1.0 * x + sd * rng.normal(size=n)
    t = trace(y, pd.DataFrame({"x": x}), weights=1 / sd**2, seed=0, influence=False)
    W = np.sqrt(1 / sd**2)
    beta = np.linalg.lstsq(np.column_stack([np.ones(n), x]) * W[:, None], y * W, rcond=None)[0]
    assert t.loc["x", "coefficient"] == pytest.approx(beta[1]) and t.attrs["weighting"] == "weights given"
    st = trace(y, pd.DataFrame({"x": x}), groups=np.arange(n) < 40, studentize="groups", seed=0, influence=False)
    assert st.attrs["weighting"] == "studentized by group" and st.iloc[0]["significant"]


@pytest.mark.parametrize("kwargs, match", [
    ({"null": "panel"}, "needs units"),
    ({"null": "within"}, "needs groups"),
    ({"null": "lap"}, "expected one of"),
    ({"null": "block", "cyclic": True}, "cyclic=True"),
    ({"weights": -np.ones(20)}, "positive"),
    ({"studentize": "groups"}, "with groups given"),
])
def test_trace_null_bad_input(kwargs, match):
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=match):
        trace(rng.normal(size=20), pd.DataFrame({"x": rng.normal(size=20)}), **kwargs)


def test_panel_with_a_missing_cell_is_balanced_by_dropping_the_smaller_part():
    rng = np.random.default_rng(1)
    units, times = np.repeat(np.arange(6), 8), np.tile(np.arange(8), 6)
    y = rng.normal(size=48)
    y[5] = np.nan  # unit 0 misses epoch 5: dropping unit 0 keeps 40 rows, dropping epoch 5 keeps 42
    t = trace(y, pd.DataFrame({"x": rng.normal(size=48)}), null="panel", units=units, time=times, n_permutations=99)
    assert t.attrs["n"] == 42 and any("epoch(s)" in m for m in t.attrs["messages"])


# ---------------------------------------------------------------------------------------- false-positive rates
@pytest.mark.slow
@pytest.mark.parametrize("dependence, runs", [("white", 300), ("heteroscedastic", 300), ("smooth_time", 300), ("ar1", 250),
                                              ("smooth_lap", 300), ("panel", 200)])
def test_false_positive_rate_under_dependence(dependence, runs):
    """Pure noise with the rows' dependence (`wlppm.validation.simulate.noise_case`): the null that respects
    it (weights for heteroscedastic rows, circular blocks or rotations for ordered rows, rotations round laps,
    the panel null) reports anything at alpha = 0.05 and 0.01 within 3 binomial standard errors of alpha;
    plain permutations (exchangeable, within paths) do so far more often wherever there is dependence
    (binomial p < 0.001)."""
    table = null_rates(dependence, runs=runs, seed=1).set_index(["null", "alpha"])
    rates = table["rate"]
    for a in (0.05, 0.01):
        assert rates[("respecting", a)] < a + 3 * np.sqrt(a * (1 - a) / runs), rates
        if dependence != "white":  # plain permutations: far above alpha (binomial test)
            assert rates[("plain", a)] > a and table.loc[("plain", a), "p_binomial"] < 1e-3, rates
    if dependence != "white":  # not merely conservative: the rate at 0.05 is not far below alpha either
        assert rates[("respecting", 0.05)] > 0.05 - 3 * np.sqrt(0.05 * 0.95 / runs), rates


# ------------------------------------------------------------------------------------------------------- power
@pytest.mark.slow
@pytest.mark.parametrize("form", FORMS)
def test_power_on_planted_effects_of_several_forms(form):
    """An effect at a signal-to-noise ratio of 1 (standard deviations) among the ~34 candidates of
    `build_candidates` (or round laps and in a panel, under their nulls): a carrier ranked first with
    p < 0.01 in at least 85 % of 40 cases, and a cause unrelated to the planted columns significant at 0.01 in
    at most 10 %. (The issue's target is 90 % hits; the rates over 200 cases are printed by
    benchmarks/bench_trace.py: 0.9-1.0, the panel's the lowest.)"""
    r = power(form, runs=40, alpha=0.01, seed=2)
    assert r["hit_rate"] >= 0.85 and r["wrong_rate"] <= 0.1, r


def test_holm_adjusted_p_values_by_hand():
    """p = (0.01, 0.04, 0.03, 0.20, NaN), m = 4: sorted 0.01, 0.03, 0.04, 0.20 times 4, 3, 2, 1 = 0.04, 0.09,
    0.08, 0.20; running maximum 0.04, 0.09, 0.09, 0.20."""
    from wlppm.validation import holm

    adj = holm({"rut": 0.01, "strain": 0.04, "profile": 0.03, "iri": 0.20, "skipped": np.nan})
    assert adj.to_dict() == pytest.approx({"rut": 0.04, "strain": 0.09, "profile": 0.09, "iri": 0.20,
                                           "skipped": np.nan}, nan_ok=True)
