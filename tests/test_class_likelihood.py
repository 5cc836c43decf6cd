"""`trace`'s class likelihood ratio (``classes=``): rows of a few kinds, each with its own variance (the gauge
types of a strain reading). Checked against a least-squares fit done here (the statistic is
Σ_c n_c log(RSS0_c / RSS1_c) of the weighted fit, for the rows and for every rearrangement of them), against the
closed form −n log(1 − R²) with one class (so the same ranks and p-values as the partial R²), against the cap it
exists to lift (on rows studentised about the class means a candidate on one class explains at most that class's
share), and for its level against the binomial distribution of false positives on readings with a hidden station
value and gauge types of unequal spread."""

import itertools

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from wlppm.study.tracing_plan import class_weights
from wlppm.validation import trace

SD = {"a": 1.0, "b": 3.0, "c": 8.0}


def _readings(n_stations=16):
    rows = [(p, s, g) for p in ("in", "out") for s in range(n_stations // 2) for g in SD]
    index = pd.MultiIndex.from_tuples(rows, names=["wheel_path", "station", "gauge"])
    return index, index.droplevel("gauge").factorize()[0], index.get_level_values("gauge").to_numpy()


def _class_weights(y, gauge):
    return class_weights(pd.Series(y), gauge).to_numpy()


def _wls_lr(y, x, w, gauge, base=None):
    """Σ_c n_c log(RSS0_c / RSS1_c) of the weighted residuals, by lstsq: the `base` columns (an intercept by
    default), then the base and x."""
    base = np.ones((y.size, 1)) if base is None else base
    s = np.sqrt(w)
    rss = []
    for A in (base, np.column_stack([base, x])):
        beta = np.linalg.lstsq(A * s[:, None], y * s, rcond=None)[0]
        e = s * (y - A @ beta)
        rss.append(pd.Series(e**2).groupby(gauge).sum())
    n = pd.Series(gauge).value_counts()
    return float((n * np.log(rss[0] / rss[1])).sum())


def test_statistic_is_the_sum_over_classes_of_a_least_squares_fit():
    rng = np.random.default_rng(3)
    index, station, gauge = _readings()
    sd = np.array([SD[g] for g in gauge])
    cand = pd.DataFrame({"x": rng.normal(size=station.max() + 1)[station], "z": rng.normal(size=len(index)),
                         "x_on_a": np.where(gauge == "a", rng.normal(size=len(index)), 0.0)}, index=index)
    y = 0.7 * cand["x_on_a"].to_numpy() + sd * rng.normal(size=len(index))
    w = _class_weights(y, gauge)
    t = trace(y, cand, weights=w, classes=gauge, n_permutations=99, alpha=1e-9, influence=False)
    assert t.attrs["statistic"] == "class likelihood ratio" and not t["selected"].any()
    for c in cand:
        assert t.loc[c, "statistic"] == pytest.approx(_wls_lr(y, cand[c].to_numpy(), w, gauge), rel=1e-9)
    assert list(t.index) == list(t.sort_values("statistic", ascending=False).index)  # ranked by it


def test_one_class_gives_the_partial_r2s_ranks_and_p_values():
    rng = np.random.default_rng(5)
    n = 40
    cand = pd.DataFrame(rng.normal(size=(n, 6)), columns=[f"c{k}" for k in range(6)])
    y = 0.5 * cand["c2"] + rng.normal(size=n)
    plain = trace(y, cand, seed=1, n_permutations=499, influence=False)
    one = trace(y, cand, seed=1, n_permutations=499, influence=False, classes=np.zeros(n), weights=np.ones(n))
    assert list(one.index) == list(plain.index)
    np.testing.assert_array_equal(one["p_value"], plain["p_value"])
    np.testing.assert_allclose(one["statistic"], -n * np.log1p(-plain["partial_r2"]), rtol=1e-9)
    np.testing.assert_allclose(plain["statistic"], plain["partial_r2"])


def test_a_class_effect_is_capped_on_studentised_rows_and_not_by_the_likelihood_ratio():
    rng = np.random.default_rng(11)
    index, station, gauge = _readings()
    on_a = gauge == "a"
    x = np.where(on_a, rng.normal(size=len(index)), 0.0)
    y = 10.0 * x + np.array([SD[g] for g in gauge]) * rng.normal(size=len(index))  # x is nearly all of class a
    w = _class_weights(y, gauge)
    # the base model holds the class means, about which the rows are studentised: class a's weighted sum of
    # squares is then exactly its share of the total, the most a candidate on class a alone can explain
    kw = dict(groups=gauge, weights=w, n_permutations=99, alpha=1e-9, influence=False)
    r2 = trace(y, pd.DataFrame({"x": x}, index=index), **kw)
    lr = trace(y, pd.DataFrame({"x": x}, index=index), classes=gauge, **kw)
    share_a = on_a.mean()
    assert 0.9 * share_a < r2.loc["x", "partial_r2"] <= share_a * (1 + 1e-12)
    dummies = pd.get_dummies(gauge).to_numpy(float)
    assert lr.loc["x", "statistic"] == pytest.approx(_wls_lr(y, x, w, gauge, base=dummies), rel=1e-9)
    assert 1 - np.exp(-lr.loc["x", "statistic"] / len(y)) > 2 * share_a  # the share it implies is not capped


def test_the_null_refits_each_rearranged_residual_exactly():
    # every arrangement of 6 rows (6! = 720, so exact p-values); after x1 enters, each rearranged residual
    # is refitted on the model with x1 (Freedman & Lane) and every remaining candidate's statistic recomputed
    # here by lstsq: the step-2 p-value is the share of arrangements whose largest statistic reaches the observed
    rng = np.random.default_rng(2)
    n, gauge = 6, np.array(list("aaabbb"))
    X = rng.normal(size=(n, 3))
    w = np.where(gauge == "a", 1.0, 0.25)
    y = 3 * X[:, 0] + 0.8 * X[:, 1] + rng.normal(size=n) / np.sqrt(w)
    cand = pd.DataFrame(X, columns=["x1", "x2", "x3"])
    t = trace(y, cand, weights=w, classes=gauge, n_permutations=720, alpha=0.5, max_steps=1, influence=False)
    assert t.attrs["exact"] and t.index[0] == "x1" and t.loc["x1", "selected"]
    A0 = np.column_stack([np.ones(n), X[:, 0]])
    s = np.sqrt(w)
    b0 = np.linalg.lstsq(A0 * s[:, None], y * s, rcond=None)[0]
    fit, e0 = A0 @ b0, s * (y - A0 @ b0)
    stat = lambda yy, k: _wls_lr(yy, X[:, k], w, gauge, base=A0)
    observed = {k: stat(y, k) for k in (1, 2)}
    for k in (1, 2):
        assert t.loc[f"x{k + 1}", "statistic"] == pytest.approx(observed[k], rel=1e-9)
    largest = np.array([max(stat(fit + e0[list(perm)] / s, k) for k in (1, 2))
                        for perm in itertools.permutations(range(n))])
    for k in (1, 2):
        exact = np.mean(largest >= observed[k] - 1e-9 * abs(observed[k]))
        assert t.loc[f"x{k + 1}", "p_value"] == pytest.approx(max(exact, t.loc["x1", "p_value"]), abs=1e-12)


def test_classes_are_studentised_or_weighted():
    rng = np.random.default_rng(4)
    index, station, gauge = _readings()
    y = np.array([SD[g] for g in gauge]) * rng.normal(size=len(index))
    cand = pd.DataFrame({"x": rng.normal(size=len(index))}, index=index)
    with pytest.raises(ValueError, match="classes: give weights"):
        trace(y, cand, classes=gauge, influence=False)
    given = trace(y, cand, classes=gauge, weights=_class_weights(y, gauge), n_permutations=99, influence=False)
    own = trace(y, cand, classes=gauge, studentize="classes", n_permutations=99, influence=False)
    assert own.attrs["weighting"] == "studentized by class"
    np.testing.assert_allclose(own[["statistic", "p_value", "coefficient"]], given[["statistic", "p_value",
                                                                                     "coefficient"]], rtol=1e-9)


def _first(runs, shared, effect=0.0, classes=True, n_noise=0):
    """First-ranked candidate and its p on readings with a hidden value per station of sd `shared` (in units of
    each gauge type's spread) and an `effect` on type a; the candidates: a station property x, x on type a alone,
    a hinge of it, and `n_noise` station properties that carry nothing."""
    names, p = [], []
    for i in range(runs):
        rng = np.random.default_rng([17, i])
        index, station, gauge = _readings()
        sd = np.array([SD[g] for g in gauge])
        x = rng.normal(size=station.max() + 1)[station]
        on_a = np.where(gauge == "a", x, 0.0)
        cand = pd.DataFrame({"x": x, "x_on_a": on_a, "hinge_on_a": np.where(gauge == "a", np.maximum(x, 1.0), 0.0),
                             **{f"noise{k}": rng.normal(size=station.max() + 1)[station] for k in range(n_noise)}},
                            index=index)
        y = sd * (rng.normal(size=len(index)) + shared * rng.normal(size=station.max() + 1)[station]) + effect * on_a
        units = pd.Series([f"{p}{s}" for p, s, _ in index], index=index)
        t = trace(y, cand, null="cluster", groups=pd.Series(index.get_level_values(0), index=index), units=units,
                  weights=_class_weights(y, gauge), classes=gauge if classes else None, n_permutations=199, seed=i,
                  influence=False)
        names.append(t.index[0])
        p.append(float(t["p_value"].iloc[0]))
    return np.array(names), np.array(p)


RUNS = 200


def test_class_likelihood_ratio_holds_its_level_on_heteroscedastic_cluster_noise():
    _, p = _first(RUNS, 1.0)
    for alpha in (0.05, 0.01):
        assert (p <= alpha).sum() <= stats.binom.ppf(0.995, RUNS, alpha), alpha


def test_it_finds_an_effect_on_one_class_more_often_than_the_partial_r2():
    # among 30 candidates that carry nothing the partial R²'s cap costs power: paired on the same readings,
    # the likelihood ratio finds the effect (first, p <= 0.05) in significantly more runs than it misses it
    lr, r2 = ((n == "x_on_a") & (p <= 0.05) for n, p in
              (_first(60, 0.3, effect=1.5, classes=c, n_noise=30) for c in (True, False)))
    wins, losses = int((lr & ~r2).sum()), int((r2 & ~lr).sum())
    assert stats.binomtest(wins, wins + losses).pvalue < 0.01 and wins > losses, (lr.sum(), r2.sum())


def test_classes_need_three_rows_each():
    rng = np.random.default_rng(0)
    cls = np.array(["a"] * 18 + ["b"] * 2)
    with pytest.raises(ValueError, match=r"classes: every class needs at least 3 rows used; 'b' has 2"):
        trace(rng.normal(size=20), pd.DataFrame({"x": rng.normal(size=20)}), classes=cls, weights=np.ones(20),
              influence=False)
