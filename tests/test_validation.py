"""wlppm.validation: error tables against hand computation and loop-closure records. The generic trace tests
are in test_tracing.py; the residuals study's candidate tables in test_study_observables.py."""

import numpy as np
import pandas as pd
import pytest

from wlppm.validation import LoopClosure, error_table


# ----------------------------------------------------------------------------------------------- error_table
def test_error_table_hand_computed():
    m = pd.Series([1.0, 2.0, 3.0, 4.0], index=list("abcd"))
    p = pd.Series([2.0, 2.0, 2.0, 6.0], index=list("abcd"))
    t = error_table(m, model=p)
    # errors p - m = (1, 0, -1, 2): mean 0.5, mean |.| 1, mean square 6/4; SS_tot = 5
    assert t.loc["model", "bias"] == pytest.approx(0.5)
    assert t.loc["model", "mae"] == pytest.approx(1.0)
    assert t.loc["model", "rmse"] == pytest.approx(np.sqrt(1.5))
    assert t.loc["model", "r2"] == pytest.approx(1 - 6 / 5)
    # centred p = (-1, -1, -1, 3), centred m = (-1.5, -.5, .5, 1.5): Σpm = 6, Σp² = 12, Σm² = 5
    assert t.loc["model", "correlation"] == pytest.approx(6 / np.sqrt(12 * 5))
    assert t.loc["model", "n"] == 4


def test_error_table_aligns_on_index_and_skips_nan():
    m = pd.Series([1.0, np.nan, 3.0, 5.0], index=[10, 20, 30, 40])
    shuffled = pd.Series([5.5, 2.0, np.nan, 1.5], index=[40, 20, 30, 10])  # different order, one gap
    t = error_table(m, a=shuffled, perfect=m.copy())
    # used points: 10 (err .5) and 40 (err .5)
    assert t.loc["a", "n"] == 2
    assert t.loc["a", "bias"] == pytest.approx(0.5)
    assert t.loc["a", "rmse"] == pytest.approx(0.5)
    assert t.loc["perfect", "rmse"] == 0 and t.loc["perfect", "r2"] == 1 and t.loc["perfect", "n"] == 3
    assert list(t.index) == ["a", "perfect"]


def test_error_table_arrays_positional_and_against_numpy():
    rng = np.random.default_rng(3)
    m = rng.normal(size=50)
    p = m + rng.normal(0.2, 0.5, size=50)
    t = error_table(m, p=p)
    assert t.loc["p", "correlation"] == pytest.approx(np.corrcoef(m, p)[0, 1])
    assert t.loc["p", "rmse"] == pytest.approx(np.linalg.norm(p - m) / np.sqrt(50))


@pytest.mark.parametrize(
    "data, pred, match",
    [
        (pd.Series([1.0, 2.0], index=["a", "b"]), pd.Series([1.0, 2.0], index=["a", "c"]), "not aligned"),
        (pd.Series([], dtype=float), pd.Series([], dtype=float), "empty or all NaN"),
        (pd.Series([np.nan, np.nan]), pd.Series([1.0, 2.0]), "empty or all NaN"),
        (pd.Series([1.0, 2.0]), np.array([1.0, 2.0, 3.0]), "has 3 values"),
        (pd.Series([1.0, 2.0]), pd.Series([np.nan, np.nan]), "no point where both"),
        (pd.Series([1.0, 2.0], index=["a", "a"]), pd.Series([1.0, 2.0], index=["a", "a"]), "duplicate"),
        (pd.Series([1.0, 2.0]), pd.Series(["x", "y"]), "expected numbers"),
    ],
)
def test_error_table_bad_input(data, pred, match):
    with pytest.raises(ValueError, match=match):
        error_table(data, model=pred)


def test_error_table_needs_a_prediction():
    with pytest.raises(ValueError, match="at least one prediction"):
        error_table(pd.Series([1.0, 2.0]))


def test_loop_closure_factor():
    rec = LoopClosure("c", "rut", "rmse", "mm", 2.0, 0.5, "basecourse", "a", "b")
    assert rec.improvement_factor == 4.0 and rec.as_dict()["improvement_factor"] == 4.0


