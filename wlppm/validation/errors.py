"""Error tables: a prediction against a reference series, aligned on the index, NaN-aware."""

from __future__ import annotations

import numpy as np
import pandas as pd

# --------------------------------------------------------------------------------------------------------------

ERROR_COLUMNS = ("rmse", "bias", "mae", "r2", "correlation", "n")


def _as_series(values, name: str, index=None) -> pd.Series:
    if isinstance(values, pd.Series):
        return values
    if isinstance(values, pd.DataFrame):
        raise ValueError(f"{name}: expected a Series or a 1-d array, got a DataFrame with columns {list(values.columns)}")
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-d series of values, got an array of shape {arr.shape}")
    if index is not None and len(arr) != len(index):
        raise ValueError(f"{name}: has {len(arr)} values but the data series has {len(index)}")
    return pd.Series(arr, index=index)


def _numeric(s: pd.Series, name: str) -> pd.Series:
    try:
        return pd.to_numeric(s, errors="raise").astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers, got values such as {s.iloc[:3].tolist()!r}") from None


def _align(reference: pd.Series, s: pd.Series, what: str) -> pd.Series:
    """`s` reindexed on `reference`'s index; a clear error unless both carry the same labels."""
    if s.index.has_duplicates:
        raise ValueError(f"{what}: its index has duplicate labels, e.g. {s.index[s.index.duplicated()][:3].tolist()}")
    if s.index.equals(reference.index):
        return s
    missing = reference.index.difference(s.index)
    extra = s.index.difference(reference.index)
    if len(missing) or len(extra):
        raise ValueError(
            f"{what} is not aligned with the reference index: {len(missing)} label(s) missing from it "
            f"(e.g. {missing[:3].tolist()}) and {len(extra)} label(s) not in the reference "
            f"(e.g. {extra[:3].tolist()}); reindex it on the reference index (NaN where it has no value)"
        )
    return s.reindex(reference.index)


def error_table(data, **predictions) -> pd.DataFrame:
    """Error of each prediction against the series `data` (measured or reconstructed), one row per
    prediction (keyword name).

    Columns: ``rmse`` = sqrt(mean (p − m)²), ``bias`` = mean (p − m) (prediction minus data, so a positive
    bias is an over-prediction), ``mae`` = mean |p − m|, ``r2`` = 1 − Σ(p − m)² / Σ(m − m̄)² (coefficient of
    determination of the prediction itself, not of a refitted line; negative when the prediction is worse than
    the data's mean), ``correlation`` (Pearson), ``n`` = points used. All in the unit of the data.

    Series are aligned on their index (each prediction must carry the same labels as `data`; order does
    not matter); plain arrays are taken position by position. A point is used where both values are finite,
    so failed gauges (NaN) and epochs a prediction lacks are left out of that row only.
    """
    m = _numeric(_as_series(data, "data"), "data")
    if m.index.has_duplicates:
        raise ValueError(f"data: its index has duplicate labels, e.g. {m.index[m.index.duplicated()][:3].tolist()}")
    if len(m) == 0 or not np.isfinite(m.to_numpy()).any():
        raise ValueError("data: no finite value to compare with (the series is empty or all NaN)")
    if not predictions:
        raise ValueError("error_table needs at least one prediction, e.g. error_table(data, model=predicted)")
    rows = {}
    for name, values in predictions.items():
        what = f"prediction {name!r}"
        p = _numeric(_align(m, _as_series(values, what, m.index), what), what)
        mv, pv = m.to_numpy(), p.to_numpy()
        ok = np.isfinite(mv) & np.isfinite(pv)
        if not ok.any():
            raise ValueError(f"prediction {name!r}: no point where both it and the data series are finite")
        mv, pv = mv[ok], pv[ok]
        err = pv - mv
        ss_tot = float(np.sum((mv - mv.mean()) ** 2))
        sp, sm = pv.std(), mv.std()
        rows[name] = {
            "rmse": float(np.sqrt(np.mean(err**2))),
            "bias": float(err.mean()),
            "mae": float(np.abs(err).mean()),
            "r2": 1.0 - float(np.sum(err**2)) / ss_tot if ss_tot > 0 else np.nan,
            "correlation": float(np.mean((pv - pv.mean()) * (mv - mv.mean())) / (sp * sm)) if sp > 0 and sm > 0 else np.nan,
            "n": int(ok.sum()),
        }
    out = pd.DataFrame.from_dict(rows, orient="index", columns=list(ERROR_COLUMNS))
    out["n"] = out["n"].astype(int)
    out.index.name = "prediction"
    return out


# --------------------------------------------------------------------------------------------------------------
