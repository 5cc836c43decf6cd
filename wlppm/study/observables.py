"""The observables of a data folder against a model run, with the candidate explanations of their residuals.

Each observable (`OBSERVABLES`) compares a series of the folder, measured or reconstructed (rut depth, strains,
suspension deflection, ...), with the same quantity of a model run (`NominalRun`: the published sub-models, or the
tables of any whole-life run, `whole_life_tables`), row by row, beside the candidates that may explain the residual.
The residuals command (`wlppm.study.residuals`), the damage chapter and the closing chapter use them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from wlppm import vehicles
from wlppm.damage import GranularTsengLytton
from wlppm.data import STATION_PROPERTIES
from wlppm.model import WholeLifeModel, reintegrate
from wlppm.response.gauges import gauge_moduli, predict_gauges, station_wheel_force
from wlppm.response.influence import layered_elastic
from wlppm.vehicles.parameters import values, with_values

# --------------------------------------------------------------------------------------------------------------
# candidate tables per observable, from a data folder and a model run
# --------------------------------------------------------------------------------------------------------------

def _positions(keys: pd.DataFrame, by) -> dict:
    """Row positions of `keys` per value of the column(s) `by` (a key tuple when `by` is a list)."""
    cols = [keys[c].to_numpy() for c in ([by] if isinstance(by, str) else by)]
    return pd.Series(np.arange(len(keys))).groupby(cols if len(cols) > 1 else cols[0]).indices


def _path_geometry(d, path: str) -> tuple[float, float]:
    """(path length m, station spacing m) of wheel path `path`, from the metadata."""
    wp = d.metadata["wheel_paths"][path]
    return float(wp["path_length_m"]), float(wp["station_spacing_m"])


def _periodic_profile_measures(distance_m: np.ndarray, elevation_mm: np.ndarray, length_m: float, at_m: np.ndarray):
    """Elevation (mm), slope (mm/m) and curvature (mm/m²) of a whole-lap profile at distances `at_m`, by periodic
    linear interpolation of the central differences (the lap is closed, so no end effects)."""
    order = np.argsort(distance_m)
    x, z = distance_m[order], elevation_mm[order]
    h = np.diff(np.r_[x, x[0] + length_m])
    dz = np.diff(np.r_[z, z[0]]) / h                   # slope on each interval
    slope = 0.5 * (dz + np.roll(dz, 1))                # at the points
    curv = (dz - np.roll(dz, 1)) / (0.5 * (h + np.roll(h, 1)))
    at = np.mod(at_m, length_m)
    interp = lambda v: np.interp(at, np.r_[x, x[0] + length_m], np.r_[v, v[0]])
    return interp(z), interp(slope), interp(curv)


def _first_epoch_profiles(d) -> pd.DataFrame:
    prof = d.profiles
    first = prof.groupby("wheel_path")["cycles"].transform("min")
    return prof[prof["cycles"] == first]


def _profile_candidates(d, keys: pd.DataFrame, distance_m: np.ndarray) -> pd.DataFrame:
    """Initial-profile elevation, slope and curvature at (wheel_path, distance) rows."""
    out = pd.DataFrame(index=keys.index, columns=["initial_elevation_mm", "initial_slope_mm_per_m",
                                                   "initial_curvature_mm_per_m2"], dtype=float)
    first = _first_epoch_profiles(d)
    for path, loc in _positions(keys, "wheel_path").items():
        p = first[first["wheel_path"] == path]
        if p.empty:
            continue
        length, _ = _path_geometry(d, path)
        out.iloc[loc] = np.column_stack(
            _periodic_profile_measures(p["distance_m"].to_numpy(float), p["elevation_mm"].to_numpy(float),
                                       length, distance_m[loc]))
    return out


def path_indicators(wheel_path, index) -> pd.DataFrame:
    """One 0/1 column per wheel path, ``wheel_path=<name>``: an effect on one path has a candidate of its own
    whichever path it is (the names come from the folder)."""
    wp = np.asarray(wheel_path).astype(str)
    return pd.DataFrame({f"wheel_path={p}": (wp == p).astype(float) for p in sorted(set(wp))}, index=index)


def station_candidates(d) -> pd.DataFrame:
    """Per (wheel_path, station): the construction candidates (layer thicknesses and back-calculated moduli),
    the chainage, one indicator per wheel path (``wheel_path=<name>``), the initial profile at the station, and
    the FWD centre deflection per unit load (um/kN, first survey) when ``fwd.csv`` is there."""
    st = d.stations.set_index(["wheel_path", "station"]).sort_index()
    out = st[[c for c in STATION_PROPERTIES if c in st.columns]].astype(float).copy()
    out["chainage_m"] = st["chainage_m"].astype(float)
    out = out.join(path_indicators(st.index.get_level_values("wheel_path"), st.index))
    keys = st.index.to_frame(index=False).set_index(st.index)
    out = out.join(_profile_candidates(d, keys, st["chainage_m"].to_numpy(float)))
    fwd = getattr(d, "fwd", None)
    if fwd is not None and len(fwd):
        f = fwd[fwd["cycles"] == fwd.groupby("wheel_path")["cycles"].transform("min")]
        centre = f[f["offset_mm"] == f["offset_mm"].min()]
        per_kn = (centre["deflection_um"] / centre["load_kN"]).groupby([centre["wheel_path"], centre["station"]]).mean()
        out["fwd_centre_deflection_um_per_kN"] = per_kn.reindex(out.index)
    return out


def _nearest_station(d, keys: pd.DataFrame, distance_m: np.ndarray) -> pd.MultiIndex:
    stations = np.empty(len(keys), dtype=int)
    n_st = d.stations.groupby("wheel_path")["station"].max() + 1
    for path, loc in _positions(keys, "wheel_path").items():
        length, spacing = _path_geometry(d, path)
        stations[loc] = np.mod(np.rint(np.mod(distance_m[loc], length) / spacing), int(n_st[path])).astype(int)
    return pd.MultiIndex.from_arrays([keys["wheel_path"].to_numpy(), stations], names=["wheel_path", "station"])


def run_table(run, name: str) -> pd.DataFrame | None:
    """Table `name` of a model run: a mapping (e.g. `whole_life_tables`) or an object with attributes named
    like the data tables (`NominalRun` computes them when asked)."""
    if run is None:
        return None
    table = run.get(name) if isinstance(run, dict) else getattr(run, name, None)
    return table if isinstance(table, pd.DataFrame) else None


def need_table(table, what: str, observable: str) -> pd.DataFrame:
    if table is None or len(table) == 0:
        raise ValueError(f"observable {observable!r} needs {what}, which is missing")
    return table


def _model_station_candidates(run, index: pd.MultiIndex) -> pd.DataFrame:
    """Numeric per-station quantities of the run's ``station_response`` table (e.g. modelled strains per
    layer, dynamic wheel force at the station), prefixed ``model_``, on (wheel_path, station) rows."""
    st = run_table(run, "station_response")
    if st is None or not {"wheel_path", "station"} <= set(st.columns):
        return pd.DataFrame(index=index)
    st = st.set_index(["wheel_path", "station"])
    num = st.select_dtypes("number").drop(columns=list(STATION_PROPERTIES) + ["chainage_m"], errors="ignore")
    return num.add_prefix("model_").reindex(index)


def _interp_in_cycles(pred: pd.DataFrame, value: str, keys: pd.DataFrame, by: list[str]) -> np.ndarray:
    """`value` of the run at each row of `keys` (same `by` columns, plus ``cycles``), linear in cycles."""
    out = np.full(len(keys), np.nan)
    pred = pred.sort_values(by + ["cycles"], kind="stable")  # once, not per group
    at = _positions(pred, by)
    cycles, values, wanted = (pred["cycles"].to_numpy(float), pred[value].to_numpy(float),
                              keys["cycles"].to_numpy(float))
    for key, loc in _positions(keys, by).items():
        rows = at.get(key)
        if rows is not None:
            out[loc] = np.interp(wanted[loc], cycles[rows], values[rows], left=np.nan, right=np.nan)
    return out


def _interp_on_lap(d, pred: pd.DataFrame, value: str, keys: pd.DataFrame) -> np.ndarray:
    """`value` of a per-distance run table at each (wheel_path, distance_m) row of `keys`, periodic in
    distance over one lap of the path."""
    out = np.full(len(keys), np.nan)
    for path, loc in _positions(keys, "wheel_path").items():
        g = pred[pred["wheel_path"] == path].sort_values("distance_m")
        if g.empty:
            continue
        length, _ = _path_geometry(d, path)
        x, v = g["distance_m"].to_numpy(float), g[value].to_numpy(float)
        out[loc] = np.interp(np.mod(keys["distance_m"].to_numpy(float)[loc], length), np.r_[x, x[0] + length],
                             np.r_[v, v[0]])
    return out


def model_rut_terms(run, keys: pd.DataFrame, exclude=()) -> dict:
    """The whole-life run's rut terms at `keys` (wheel_path, station, cycles), interpolated in cycles: each rut
    column of the run's ``rutting`` table (mm; those zero everywhere left out, and `exclude`) and the granular
    basecourse compression when the run has it, as ``{"model_<column>": values}``."""
    out = {}
    by = ["wheel_path", "station"]
    pred = run_table(run, "rutting")
    if pred is not None:
        for col in [c for c in pred.columns if c.startswith("rut_") and c.endswith("_mm") and c not in exclude]:
            values = _interp_in_cycles(pred, col, keys, by)
            if np.nanmax(np.abs(values)) > 0:
                out[f"model_{col}"] = values
    extra = run_table(run, "granular_candidate")
    if extra is not None:
        out["model_basecourse_compression_mm"] = _interp_in_cycles(extra, "value", keys, by)
    return out


def _obs_rut_depth(d, run):
    meas = need_table(d.rutting, "rutting.csv", "rut_depth")
    last = meas[meas["cycles"] == meas.groupby("wheel_path")["cycles"].transform("max")]
    last = last.set_index(["wheel_path", "station"], drop=False).sort_index()
    pred = need_table(run_table(run, "rutting"), "a model run with a 'rutting' table", "rut_depth")
    predicted = _interp_in_cycles(pred, "rut_depth_mm", last, ["wheel_path", "station"])
    idx = last.index
    cand = station_candidates(d).reindex(idx).join(_model_station_candidates(run, idx))
    cand["model_rut_depth_mm"] = predicted
    for name, values in model_rut_terms(run, last, exclude=("rut_depth_mm",)).items():
        cand[name] = values
    return last["rut_depth_mm"].astype(float), pd.Series(predicted, index=idx), cand


def interval_mean(x: np.ndarray, v: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean of the piecewise-linear v(x) over each interval [a, b] (trapezoid on the union of the points);
    computed once per distinct interval (a panel's rows repeat each epoch's)."""
    pairs, inverse = np.unique(np.column_stack([np.asarray(a, float), np.asarray(b, float)]), axis=0,
                               return_inverse=True)
    out = np.empty(len(pairs))
    for i, (lo, hi) in enumerate(pairs):
        grid = np.unique(np.r_[lo, x[(x > lo) & (x < hi)], hi])
        vals = np.interp(grid, x, v)
        out[i] = np.trapezoid(vals, grid) / (hi - lo)
    return out[inverse.ravel()]


def _obs_rut_increment(d, run):
    """Increase of the mean rut depth of a wheel path over each interval between epochs (mm): the time
    course of the rut, with the same measurement noise on every interval (a rate would weight the short early
    intervals by their noise). Candidates: the interval's length, position in the test and mean temperatures,
    the modelled increment, the modelled asphalt-flow increment and its product with the asphalt temperature
    anomaly (the first-order term of a flow rate more sensitive to temperature than the model's)."""
    meas = need_table(d.rutting, "rutting.csv", "rut_increment").sort_values(["wheel_path", "station", "cycles"])
    pred = need_table(run_table(run, "rutting"), "a model run with a 'rutting' table", "rut_increment")
    cols = ["rut_depth_mm"] + (["rut_asphalt_mm"] if "rut_asphalt_mm" in pred.columns else [])
    keys = meas.reset_index(drop=True)
    model = pd.DataFrame({c: _interp_in_cycles(pred, c, keys, ["wheel_path", "station"]) for c in cols})
    both = pd.concat([keys[["wheel_path", "cycles", "rut_depth_mm"]].rename(columns={"rut_depth_mm": "data"}),
                      model.add_prefix("model_")], axis=1)
    mean = both.groupby(["wheel_path", "cycles"]).mean().reset_index()
    diff = mean.groupby("wheel_path")[[c for c in mean.columns if c not in ("wheel_path", "cycles")]].diff()
    t = pd.concat([mean[["wheel_path"]], mean["cycles"].rename("cycles_to"),
                   mean.groupby("wheel_path")["cycles"].shift(1).rename("cycles_from"), diff], axis=1).dropna()
    t = t.astype({"cycles_from": float, "cycles_to": float}).set_index(["wheel_path", "cycles_from"], drop=False)
    lo, hi = t["cycles_from"].to_numpy(), t["cycles_to"].to_numpy()
    cand = pd.DataFrame(index=t.index)
    cand["interval_Mcycles"] = (hi - lo) / 1e6
    cand["cycles_mid"] = 0.5 * (lo + hi)
    cand["log10_cycles_mid"] = np.log10(cand["cycles_mid"])
    temp = d.temperature
    if temp is not None and len(temp):
        temp = temp.sort_values("cycles")
        for col in ("asphalt_temperature_C", "air_temperature_C"):
            cand[f"mean_{col}"] = interval_mean(temp["cycles"].to_numpy(float), temp[col].to_numpy(float), lo, hi)
    cand["model_rut_increment_mm"] = t["model_rut_depth_mm"].to_numpy()
    if "model_rut_asphalt_mm" in t.columns:
        cand["model_asphalt_flow_increment_mm"] = t["model_rut_asphalt_mm"].to_numpy()
        if "mean_asphalt_temperature_C" in cand.columns:
            anomaly = cand["mean_asphalt_temperature_C"] - cand["mean_asphalt_temperature_C"].mean()
            cand["model_asphalt_flow_increment_x_temperature_anomaly"] = cand["model_asphalt_flow_increment_mm"] * anomaly
    return t["data"], t["model_rut_depth_mm"], cand


def _obs_strains(d, run):
    """Every gauge reading at the earliest epoch (the paper's figures 10-15), per (wheel_path, station, gauge)."""
    meas = need_table(d.strains, "strains.csv", "strains")
    meas = meas[meas["cycles"] == meas["cycles"].min()].reset_index(drop=True)
    keys = ["wheel_path", "station", "gauge"]
    meas = meas.set_index(pd.MultiIndex.from_frame(meas[keys])).sort_index()
    pred = need_table(run_table(run, "strains"), "a model run with a 'strains' table", "strains")
    merged = meas[keys].reset_index(drop=True).merge(pred.drop_duplicates(keys), on=keys, how="left")
    predicted = pd.Series(merged["strain_microstrain"].to_numpy(float), index=meas.index)
    st_idx = pd.MultiIndex.from_arrays([meas["wheel_path"], meas["station"]])
    cand = station_candidates(d).join(_model_station_candidates(run, station_candidates(d).index)).reindex(st_idx)
    cand.index = meas.index
    cand["gauge_depth_mm"] = meas["depth_mm"].astype(float)
    for g in sorted(meas["gauge"].unique()):
        cand[f"gauge={g}"] = (meas["gauge"] == g).astype(float)
    cand["model_strain_microstrain"] = predicted
    if "wheel_force_kN" in merged.columns:
        cand["model_wheel_force_kN"] = merged["wheel_force_kN"].to_numpy(float)
    return meas["strain_microstrain"].astype(float), predicted, cand


def _obs_suspension(d, run):
    meas = need_table(d.suspension, "suspension.csv", "suspension_deflection")
    meas = meas.set_index(["wheel_path", "distance_m"], drop=False).sort_index()
    pred = need_table(run_table(run, "suspension"), "a model run with a 'suspension' table", "suspension_deflection")
    predicted = _interp_on_lap(d, pred, "suspension_deflection_mm", meas)
    cand = _profile_candidates(d, meas, meas["distance_m"].to_numpy(float))
    cand = cand.join(path_indicators(meas["wheel_path"], meas.index))
    cand["model_suspension_deflection_mm"] = predicted
    cand["model_wheel_force_kN"] = _interp_on_lap(d, pred, "wheel_force_kN", meas)
    for col in [c for c in pred.columns if c.startswith("sensitivity_")]:
        cand[f"model_{col}"] = _interp_on_lap(d, pred, col, meas)
    # deflection rate (mm/s) = d(deflection)/d(distance) x path speed: the sign a friction force follows
    rate = np.full(len(meas), np.nan)
    for path, loc in _positions(meas, "wheel_path").items():
        speed = float(d.metadata["wheel_paths"][path]["speed_kmh"]) / 3.6
        length, _ = _path_geometry(d, path)
        x = meas["distance_m"].to_numpy(float)[loc]
        h = 0.01
        shifted = meas.iloc[loc][["wheel_path"]].assign(distance_m=np.mod(x + h, length))
        back = meas.iloc[loc][["wheel_path"]].assign(distance_m=np.mod(x - h, length))
        rate[loc] = (_interp_on_lap(d, pred, "suspension_deflection_mm", shifted)
                     - _interp_on_lap(d, pred, "suspension_deflection_mm", back)) / (2 * h) * speed
    cand["model_deflection_rate_mm_per_s"] = rate
    return meas["suspension_deflection_mm"].astype(float), pd.Series(predicted, index=meas.index), cand


def _obs_profile_change(d, run):
    prof = need_table(d.profiles, "profiles.csv", "profile_change")
    if prof.groupby("wheel_path")["cycles"].nunique().min() < 2:
        raise ValueError("observable 'profile_change' needs profiles.csv at two epochs or more, it has one")
    first_c = prof.groupby("wheel_path")["cycles"].transform("min")
    last_c = prof.groupby("wheel_path")["cycles"].transform("max")
    first = prof[prof["cycles"] == first_c].set_index(["wheel_path", "distance_m"])["elevation_mm"]
    last = prof[prof["cycles"] == last_c].set_index(["wheel_path", "distance_m"], drop=False).sort_index()
    change = last["elevation_mm"] - first.reindex(last.index)
    pred = need_table(run_table(run, "profiles"), "a model run with a 'profiles' table", "profile_change")
    predicted = np.full(len(last), np.nan)
    for path, loc in _positions(last, "wheel_path").items():
        p = pred[pred["wheel_path"] == path]
        if p.empty:
            continue
        c_end = float(last["cycles"].iloc[loc[0]])
        p0 = p[p["cycles"] == p["cycles"].min()]
        p1 = p.iloc[(p["cycles"] - c_end).abs().argsort()[:1]]
        p1 = p[p["cycles"] == p1["cycles"].iloc[0]]
        keys = last.iloc[loc][["wheel_path", "distance_m"]]
        predicted[loc] = _interp_on_lap(d, p1, "elevation_mm", keys) - _interp_on_lap(d, p0, "elevation_mm", keys)
    cand = _profile_candidates(d, last, last["distance_m"].to_numpy(float))
    st = station_candidates(d).drop(columns=[c for c in cand.columns], errors="ignore")
    st = st.join(_model_station_candidates(run, st.index))
    near = st.reindex(_nearest_station(d, last, last["distance_m"].to_numpy(float)))
    near.index = last.index
    cand = cand.join(near)
    cand["model_profile_change_mm"] = predicted
    susp = run_table(run, "suspension")
    if susp is not None and "wheel_force_kN" in susp.columns:
        cand["model_wheel_force_kN"] = _interp_on_lap(d, susp, "wheel_force_kN", last)
    return change.astype(float), pd.Series(predicted, index=last.index), cand


def _obs_basecourse_thickness(d, run):
    """Basecourse thickness per station: the Collop–Cebon construction model has none of its variation."""
    st = d.stations.set_index(["wheel_path", "station"]).sort_index()
    pred = need_table(run_table(run, "stations"), "a model run with a 'stations' table", "basecourse_thickness")
    if "basecourse_thickness_mm" not in pred.columns:
        raise ValueError("observable 'basecourse_thickness' needs the run's stations table to have basecourse_thickness_mm")
    predicted = pred.set_index(["wheel_path", "station"])["basecourse_thickness_mm"].reindex(st.index).astype(float)
    cand = station_candidates(d).drop(columns="basecourse_thickness_mm")
    return st["basecourse_thickness_mm"].astype(float), predicted, cand


def _epoch_covariates(d, cycles: np.ndarray) -> pd.DataFrame:
    """Per epoch (load cycles): log10 of the cycles, the asphalt and air temperatures at the epoch and their
    means from the start of the test to it (the temperature history a rut has integrated)."""
    out = pd.DataFrame({"log10_cycles": np.log10(np.maximum(cycles, 1.0))})
    temp = d.temperature
    if temp is not None and len(temp):
        temp = temp.sort_values("cycles")
        x = temp["cycles"].to_numpy(float)
        for col in ("asphalt_temperature_C", "air_temperature_C"):
            v = temp[col].to_numpy(float)
            out[f"epoch_{col}"] = np.interp(cycles, x, v)
            out[f"epoch_mean_{col}"] = interval_mean(x, v, np.full(len(cycles), x[0]), np.maximum(cycles, x[0] + 1.0))
    return out


def _panel_candidates(d, run, keys: pd.DataFrame) -> pd.DataFrame:
    """Candidates of (wheel_path, station, cycles) rows: the station's properties, the run's per-station
    quantities, each layer's modelled rut and the basecourse-compression law at the row's epoch, and the
    epoch's covariates (`_epoch_covariates`)."""
    pairs = pd.MultiIndex.from_arrays([keys["wheel_path"], keys["station"]], names=["wheel_path", "station"])
    st = station_candidates(d)
    cand = st.join(_model_station_candidates(run, st.index)).reindex(pairs)
    cand.index = keys.index
    for name, values in model_rut_terms(run, keys).items():
        cand[name] = values
    cov = _epoch_covariates(d, keys["cycles"].to_numpy(float))
    cov.index = keys.index
    return cand.join(cov)


def _obs_rut_depth_panel(d, run):
    """Rut depth at every station and every epoch after the first (mm): one row per station x epoch, so an
    effect that depends on where and when at once (a station property x the season) is seen whole."""
    meas = need_table(d.rutting, "rutting.csv", "rut_depth_panel")
    meas = meas[meas["cycles"] > meas.groupby("wheel_path")["cycles"].transform("min")]
    meas = meas.set_index(["wheel_path", "station", "cycles"], drop=False).sort_index()
    pred = need_table(run_table(run, "rutting"), "a model run with a 'rutting' table", "rut_depth_panel")
    predicted = pd.Series(_interp_in_cycles(pred, "rut_depth_mm", meas, ["wheel_path", "station"]), index=meas.index)
    cand = _panel_candidates(d, run, meas)
    return meas["rut_depth_mm"].astype(float), predicted, cand


def _obs_profile_change_panel(d, run):
    """Profile change since the first epoch (mm), averaged over the profile points nearest each station, at
    every station and every later epoch: one row per station x epoch."""
    prof = need_table(d.profiles, "profiles.csv", "profile_change_panel")
    if prof.groupby("wheel_path")["cycles"].nunique().min() < 2:
        raise ValueError("observable 'profile_change_panel' needs profiles.csv at two epochs or more, it has one")
    pred = need_table(run_table(run, "profiles"), "a model run with a 'profiles' table", "profile_change_panel")
    rows = []
    for path in prof["wheel_path"].unique():
        pp, pr = prof[prof["wheel_path"] == path], pred[pred["wheel_path"] == path]
        if pr.empty:
            continue
        epochs = np.sort(pp["cycles"].unique())
        first = pp[pp["cycles"] == epochs[0]].set_index("distance_m")["elevation_mm"]
        r0 = pr[pr["cycles"] == pr["cycles"].min()]
        for c in epochs[1:]:
            m = pp[pp["cycles"] == c]
            keys = m[["wheel_path", "distance_m"]].reset_index(drop=True)
            r1 = pr[pr["cycles"] == pr["cycles"].iloc[(pr["cycles"] - c).abs().argmin()]]
            x = keys["distance_m"].to_numpy(float)
            rows.append(pd.DataFrame({
                "wheel_path": path, "station": _nearest_station(d, keys, x).get_level_values("station"), "cycles": c,
                "data": m["elevation_mm"].to_numpy(float) - first.reindex(x).to_numpy(float),
                "predicted": _interp_on_lap(d, r1, "elevation_mm", keys) - _interp_on_lap(d, r0, "elevation_mm", keys)}))
    if not rows:
        raise ValueError("observable 'profile_change_panel' needs the run's profiles of the folder's wheel paths")
    t = pd.concat(rows).groupby(["wheel_path", "station", "cycles"])[["data", "predicted"]].mean()
    keys = t.index.to_frame(index=False).set_index(t.index)
    cand = _panel_candidates(d, run, keys)
    return t["data"], t["predicted"], cand


#: observable -> builder(d, run) -> (data Series, predicted Series, candidates DataFrame), same index
OBSERVABLES = {
    "basecourse_thickness": _obs_basecourse_thickness,
    "rut_depth": _obs_rut_depth,
    "rut_increment": _obs_rut_increment,
    "strains": _obs_strains,
    "suspension_deflection": _obs_suspension,
    "profile_change": _obs_profile_change,
    "rut_depth_panel": _obs_rut_depth_panel,
    "profile_change_panel": _obs_profile_change_panel,
}

OBSERVABLE_UNITS = {
    "basecourse_thickness": "mm",
    "rut_depth": "mm", "rut_increment": "mm", "strains": "microstrain",
    "suspension_deflection": "mm", "profile_change": "mm", "rut_depth_panel": "mm", "profile_change_panel": "mm",
}


#: the null model of `trace` for each observable's rows: "lap" = random rotations round each wheel path's lap
#: (rows along the track are autocorrelated), "wheel_path" = permutations within a wheel path,
#: "exchangeable" = permutations of all rows
OBSERVABLE_NULL = {
    "basecourse_thickness": "lap", "rut_depth": "lap", "rut_increment": "wheel_path", "strains": "exchangeable",
    "suspension_deflection": "lap", "profile_change": "lap", "rut_depth_panel": "lap", "profile_change_panel": "lap",
}
NULLS = ("lap", "wheel_path", "exchangeable")
#: the data file each observable's rows come from (for its provenance label)
OBSERVABLE_FILES = {
    "basecourse_thickness": "stations.csv", "rut_depth": "rutting.csv", "rut_increment": "rutting.csv",
    "strains": "strains.csv", "suspension_deflection": "suspension.csv", "profile_change": "profiles.csv",
    "rut_depth_panel": "rutting.csv", "profile_change_panel": "profiles.csv",
}
#: which rows of the data each observable compares ({first}/{last}: the epochs used, in load cycles)
OBSERVABLE_ROWS = {
    "basecourse_thickness": "every station of each wheel path",
    "rut_depth": "every station of each wheel path at the final epoch only ({last} cycles); the earlier epochs "
                 "are not used here (rut_increment uses them)",
    "rut_increment": "each wheel path's mean rut depth, its increase over each interval between epochs "
                     "({first} to {last} cycles)",
    "strains": "every gauge reading at the earliest epoch only ({first} cycles)",
    "suspension_deflection": "every point of one lap of each wheel path",
    "profile_change": "every profile point of each wheel path: the final epoch ({last} cycles) minus the first "
                      "({first} cycles)",
    "rut_depth_panel": "every station of each wheel path at every epoch after the first ({first} to {last} cycles)",
    "profile_change_panel": "every station of each wheel path at every epoch after the first ({first} to {last} "
                            "cycles): the profile change since the first epoch, mean of the points nearest the station",
}


def _epochs(values) -> str:
    """'1.7e+06' when every wheel path has the same epoch, else 'inner 1e+06, outer 1.2e+06'."""
    if values.nunique() == 1:
        return f"{float(values.iloc[0]):.4g}"
    return ", ".join(f"{wp} {float(c):.4g}" for wp, c in values.items())


def rows_used(d, observable: str, n: int) -> str:
    """One sentence: how many rows `observable` compares and which (epochs included)."""
    observable_builder(observable)
    table = getattr(d, OBSERVABLE_FILES[observable].removesuffix(".csv"), None)
    by_path = table.groupby("wheel_path")["cycles"] if table is not None and "cycles" in table.columns else None
    first, last = (("?", "?") if by_path is None else (_epochs(by_path.min()), _epochs(by_path.max())))
    return f"n = {n}: " + OBSERVABLE_ROWS[observable].format(first=first, last=last)


def observable_builder(observable: str):
    if observable not in OBSERVABLES:
        raise ValueError(f"unknown observable {observable!r}; known: {', '.join(OBSERVABLES)}")
    return OBSERVABLES[observable]


def observation(d, observable: str, run=None) -> pd.DataFrame:
    """The data's and the model's values of `observable` and the residual (data − model), one row per
    measurement (the index the candidates share). ``run``: a model run (``nominal_run(d)`` when None)."""
    values, predicted, _ = observable_builder(observable)(d, nominal_run(d) if run is None else run)
    return pd.DataFrame({"data": values, "predicted": predicted, "residual": values - predicted})


def candidates(d, observable: str, run=None) -> pd.DataFrame:
    """The candidate explanations of `observable`'s residual, one row per measurement (same index as
    `observation`), one column per candidate, with units in the names: the construction (thickness, moduli,
    FWD), the geometry (chainage, wheel path), the initial profile, the environment (temperature, cycles) and
    the model run's own quantities (``model_*``). ``run``: a model run (``nominal_run(d)`` when None)."""
    return observable_builder(observable)(d, nominal_run(d) if run is None else run)[2]


# --------------------------------------------------------------------------------------------------------------
# the nominal model
# --------------------------------------------------------------------------------------------------------------

class NominalRun:
    """The nominal model (the Collop–Cebon sub-models as published) on data `d`, as tables shaped like the
    data files they predict. Each table is computed when first asked for, so an observable costs only the
    sub-models it needs: ``stations`` (construction: per station, the Collop–Cebon basecourse at its nominal
    thickness), ``suspension`` (vehicles), ``strains`` (response), ``rutting`` and ``profiles`` (the
    whole-life loop, `wlppm.model`). A table whose sub-model is not available raises a ValueError saying so."""

    def __init__(self, d):
        self.d = d
        self._tables: dict[str, pd.DataFrame] = {}

    def __getattr__(self, name):
        if name.startswith("_") or name not in self._builders():
            raise AttributeError(name)
        if name not in self._tables:
            try:
                self._tables[name] = self._builders()[name]()
            except ImportError as err:  # a sub-model not in this installation: say which, as a ValueError
                raise ValueError(f"the nominal model's {name!r} needs a sub-model that is not available: {err}") from None
            except AttributeError as err:  # would read as "no such table" to getattr(run, name, None)
                raise RuntimeError(f"building the nominal model's {name!r} failed: {err}") from err
        return self._tables[name]

    def _builders(self):
        return {"stations": self._stations, "station_response": lambda: station_response(self.whole_life),
                "suspension": self._suspension, "strains": self._strains, "gauge_stations": self._gauge_stations,
                "rutting": lambda: rutting_table(self.whole_life), "profiles": lambda: self.whole_life.profiles,
                "granular_candidate": lambda: granular_candidate(self.whole_life), "whole_life": self._whole_life}

    def _stations(self) -> pd.DataFrame:
        """Collop–Cebon construction: the basecourse at its nominal thickness."""
        st = self.d.stations[["wheel_path", "station"]].copy()
        st["basecourse_thickness_mm"] = float(self.d.metadata["nominal_thickness_mm"]["basecourse"])
        return st

    #: parameter groups of a SLAVE whose scaling the suspension residual may follow, per suspension kind
    SENSITIVITY_GROUPS = {
        "spring": {"air": ("suspension_stiffness",), "steel": ("leaf_upper_stiffness", "leaf_lower_stiffness")},
        "damping": {"air": ("damping_bump", "damping_rebound"), "steel": ("leaf_upper_offset", "leaf_lower_offset")},
        "tyre": {"air": ("tyre_stiffness",), "steel": ("tyre_stiffness",)},
        "inertia": {"air": ("sprung_inertia",), "steel": ("sprung_inertia",)},
    }

    def _suspension(self) -> pd.DataFrame:
        """Each path's nominal SLAVE (vehicles.json as published/assumed) over the initial profile, with the
        sensitivity of the deflection to each parameter group (``sensitivity_<group>_mm``: change of
        deflection per unit relative change of the group, by a 2 % forward difference): a residual left by
        parameters that differ from their estimates is, to first order, a combination of these (Gauss–Newton),
        so they are the candidates that carry a rig mismatch. Damping of the steel spring is its friction band."""
        if self.d.vehicles is None:
            raise ValueError("the nominal vehicle model needs vehicles.json, which is missing")
        h = 0.02
        rows = []
        for wp in self.d.wheel_paths:
            info, params = self.d.path_info(wp), self.d.vehicles[wp]
            args = (self.d.profile(wp, 0)["elevation_mm"].to_numpy(float) / 1000.0,
                    float(info["profile_spacing_m"]), float(info["speed_kmh"]))
            lap = vehicles.simulate_lap(vehicles.from_parameters(params), *args)
            frame = pd.DataFrame({"wheel_path": wp, "distance_m": lap.distance_m,
                                  "suspension_deflection_mm": lap.suspension_deflection_mm,
                                  "wheel_force_kN": lap.wheel_force_kN})
            v = values(params)
            for group, by_kind in self.SENSITIVITY_GROUPS.items():
                names = [n for n in by_kind.get(info.get("suspension"), ()) if n in v]
                if names:
                    scaled = with_values(params, {n: v[n] * (1 + h) for n in names})
                    pert = vehicles.simulate_lap(vehicles.from_parameters(scaled), *args)
                    frame[f"sensitivity_{group}_mm"] = (pert.suspension_deflection_mm - lap.suspension_deflection_mm) / h
            rows.append(frame)
        return pd.concat(rows, ignore_index=True)

    def _strains(self) -> pd.DataFrame:
        """Linear elastic strains at the gauges (`wlppm.response.gauges`) under the dynamic wheel force at
        each gauge station, with the FWD back-calculated moduli, at the earliest epoch."""
        return gauge_strains(self.d, layered_elastic(), self.gauge_stations)

    def _gauge_stations(self) -> pd.DataFrame:
        """The gauge stations with their moduli back-calculated from the FWD bowls with the same layered
        elastic theory that predicts the strains (Odemark moduli in a layered model leave a gauge-type bias of
        their own, which `trace` finds); the moduli of stations.csv when there is no fwd.csv."""
        return gauge_moduli(self.d, "layered" if self.d.fwd is not None else "stations")

    def _whole_life(self):
        """The whole-life loop with its default (Collop–Cebon) stages at the data's epochs."""
        return WholeLifeModel(self.d, progress=False).run()


def station_response(result) -> pd.DataFrame:
    """A whole-life run's per-station quantities at the first epoch: dynamic wheel force, strains."""
    first = result.stations[result.stations["cycles"] == result.stations["cycles"].min()]
    keep = ["wheel_path", "station", "wheel_force_kN"] + [c for c in first.columns if c.endswith("_microstrain")]
    return first[keep].reset_index(drop=True)


def rutting_table(result) -> pd.DataFrame:
    """A whole-life run's rut depth and the deformation of each layer, per station and epoch."""
    st = result.stations
    return st[["wheel_path", "station", "cycles"] + [c for c in st.columns if c.startswith("rut_")]]


def granular_candidate(result) -> pd.DataFrame:
    """What a basecourse-compression law (Tseng–Lytton, MEPDG form, unit calibration) gives on the loads of a
    whole-life run (`wlppm.model.reintegrate`): wheel_path, station, cycles, value (mm)."""
    return reintegrate(GranularTsengLytton(), result.blocks)


def whole_life_tables(result) -> dict:
    """The tables of a whole-life run (`wlppm.model.WholeLifeResult`) that the observables read, as a run for
    `observation` and `candidates`: rutting, profiles, station_response, granular_candidate, whole_life."""
    return {"whole_life": result, "rutting": rutting_table(result), "profiles": result.profiles,
            "station_response": station_response(result), "granular_candidate": granular_candidate(result)}


def gauge_strains(d, model, stations: pd.DataFrame) -> pd.DataFrame:
    """Strains (microstrain) of response `model` at every gauge of the earliest epoch of strains.csv, under the
    dynamic wheel force at each gauge station (`wlppm.response.gauges`); `stations` with their moduli."""
    strains = need_table(d.strains, "strains.csv", "strains")
    strains = strains[strains["cycles"] == strains["cycles"].min()].reset_index(drop=True)
    force = station_wheel_force(d, stations)
    pred = predict_gauges(strains, stations, model, force, float(d.metadata["static_wheel_load_kN"]))
    f_of = dict(zip(zip(stations["wheel_path"], stations["station"]), force))
    return strains[["wheel_path", "station", "gauge"]].assign(
        strain_microstrain=pred, wheel_force_kN=[f_of.get(k, np.nan) for k in zip(strains.wheel_path, strains.station)])


def nominal_run(d) -> NominalRun:
    """The nominal model run on `d` (see `NominalRun`)."""
    return NominalRun(d)
