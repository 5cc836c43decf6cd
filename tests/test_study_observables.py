"""The observables of a data folder against a model run (`wlppm.study.observables`): data, predicted and
candidate tables on folders whose truth is known (a made-up run, a planted effect, analytic laps)."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from damage_standins import write_construction_folder
from wlppm import data
from wlppm.study.observables import candidates, observation, rows_used, station_candidates
from wlppm.study.residuals import residual_report
from wlppm.validation import trace


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return data.load(write_construction_folder(tmp_path_factory.mktemp("observables"), seed=7, temperature=False))


def test_station_candidates_against_the_profile_points(folder):
    d = folder
    c = station_candidates(d)
    assert len(c) == len(d.stations) and c.index.names == ["wheel_path", "station"]
    for wp in d.wheel_paths:
        lap = d.profile(wp, 0)
        z, dx = lap["elevation_mm"].to_numpy(), d.path_info(wp)["profile_spacing_m"]
        # stations fall on every 4th profile point (station spacing = 4 profile spacings along the path)
        k = 4 * 5
        assert c.loc[(wp, 5), "initial_elevation_mm"] == pytest.approx(z[k], abs=1e-9)
        assert c.loc[(wp, 5), "initial_slope_mm_per_m"] == pytest.approx((z[k + 1] - z[k - 1]) / (2 * dx))
        assert c.loc[(wp, 5), "initial_curvature_mm_per_m2"] == pytest.approx((z[k + 1] - 2 * z[k] + z[k - 1]) / dx**2)
        # the lap is closed: station 0 uses the last profile point as its left neighbour
        assert c.loc[(wp, 0), "initial_slope_mm_per_m"] == pytest.approx((z[1] - z[-1]) / (2 * dx))
    st = d.stations.set_index(["wheel_path", "station"])
    pd.testing.assert_series_equal(c["asphalt_thickness_mm"], st["asphalt_thickness_mm"].sort_index())
    for wp in d.wheel_paths:  # one indicator per path, named from the folder
        assert c[f"wheel_path={wp}"].sum() == (d.stations.wheel_path == wp).sum()


def _rut_run(d, planted_mm_per_mm: float, rng):
    """A made-up run (rut depth ∝ cycles) and measurements that add a planted basecourse-thickness effect."""
    st = d.stations
    epochs = np.array([0, 200_000, 800_000, 1_700_000])
    rows, meas = [], []
    for c in epochs:
        model = 5.0 * c / 1.7e6 * np.ones(len(st))
        extra = planted_mm_per_mm * (st.basecourse_thickness_mm - 200.0) * c / 1.7e6
        rows.append(pd.DataFrame({"wheel_path": st.wheel_path, "station": st.station, "cycles": c,
                                  "rut_depth_mm": model}))
        meas.append(rows[-1].assign(rut_depth_mm=model + extra + 0.2 * rng.normal(size=len(st))))
    return {"rutting": pd.concat(rows, ignore_index=True)}, pd.concat(meas, ignore_index=True)


def test_rut_depth_candidates_trace_a_planted_effect(folder):
    run, meas = _rut_run(folder, 0.15, np.random.default_rng(0))
    # rutting.csv made here, with a provenance entry as the loader requires of a file in a folder
    prov = {**folder.metadata["provenance"], "rutting.csv": {"status": "reconstructed"}}
    d = dataclasses.replace(folder, rutting=meas, metadata={**folder.metadata, "provenance": prov})
    obs = observation(d, "rut_depth", run)
    assert len(obs) == len(d.stations)
    st = d.stations.set_index(["wheel_path", "station"]).sort_index()
    np.testing.assert_allclose(obs["predicted"], 5.0)
    cand = candidates(d, "rut_depth", run)
    assert cand.index.equals(obs.index) and "basecourse_thickness_mm" in cand
    t = trace(obs["residual"], cand)
    assert t.index[0] == "basecourse_thickness_mm" and t.iloc[0]["significant"]
    assert t.iloc[0]["coefficient"] == pytest.approx(0.15, rel=0.15)
    rep = residual_report(d, "rut_depth", run, null="wheel_path")
    assert rep["errors"].loc["nominal", "n"] == len(st) and rep["trace"].attrs["grouped"]


def test_rut_increment_interval_means(folder):
    run, meas = _rut_run(folder, 0.0, np.random.default_rng(1))
    # asphalt temperature linear in cycles: its interval mean is the value at mid-interval
    d = dataclasses.replace(folder, rutting=meas, temperature=pd.DataFrame({
        "cycles": [0, 1_700_000], "air_temperature_C": [10.0, 10.0], "asphalt_temperature_C": [10.0, 27.0]}))
    obs = observation(d, "rut_increment", run)
    cand = candidates(d, "rut_increment", run)
    assert len(obs) == 2 * 3
    # the model's rut is 5 mm x cycles / 1.7e6 at every station: increments 5 x interval / 1.7e6
    np.testing.assert_allclose(obs["predicted"], 5.0 * cand["interval_Mcycles"] / 1.7)
    np.testing.assert_allclose(cand["mean_asphalt_temperature_C"], 10 + 17 * cand["cycles_mid"] / 1.7e6)
    assert obs.loc[("inner", 200_000.0), "data"] == pytest.approx(
        meas[(meas.wheel_path == "inner") & (meas.cycles == 800_000)].rut_depth_mm.mean()
        - meas[(meas.wheel_path == "inner") & (meas.cycles == 200_000)].rut_depth_mm.mean())
    assert "constant" in trace(obs["residual"], cand, n_permutations=99).loc["mean_air_temperature_C", "note"]


def test_unknown_observable_and_missing_table(folder):
    with pytest.raises(ValueError, match="unknown observable"):
        candidates(folder, "rutting", {})
    with pytest.raises(ValueError, match="needs strains.csv"):
        candidates(folder, "strains", {})


def _lap_table(d, value_of, column):
    """One lap per wheel path at the profile points, `column` = value_of(distance_m, lap length)."""
    rows = []
    for wp in d.wheel_paths:
        x = d.profile(wp, 0)["distance_m"].to_numpy()
        rows.append(pd.DataFrame({"wheel_path": wp, "distance_m": x,
                                  column: value_of(x, d.path_info(wp)["path_length_m"])}))
    return pd.concat(rows, ignore_index=True)


def test_suspension_candidates_rate_is_the_derivative_times_speed(folder):
    """A sinusoidal modelled deflection: its rate candidate is the analytic derivative times the path speed,
    and a residual planted as 0.1 x that rate is traced to it."""
    wave = lambda x, L: 2.0 * np.sin(2 * np.pi * 3 * x / L)
    run = {"suspension": _lap_table(folder, wave, "suspension_deflection_mm").assign(wheel_force_kN=49.0)}
    rate = {wp: 2.0 * 2 * np.pi * 3 / folder.path_info(wp)["path_length_m"] * folder.path_info(wp)["speed_kmh"] / 3.6
            for wp in folder.wheel_paths}
    meas = run["suspension"].copy()
    for wp in folder.wheel_paths:
        sel = meas.wheel_path == wp
        L = folder.path_info(wp)["path_length_m"]
        meas.loc[sel, "suspension_deflection_mm"] += 0.1 * rate[wp] * np.cos(2 * np.pi * 3 * meas.loc[sel, "distance_m"] / L)
    d = dataclasses.replace(folder, suspension=meas)
    cand = candidates(d, "suspension_deflection", run)
    for wp in folder.wheel_paths:
        c = cand.xs(wp, level="wheel_path")
        L = folder.path_info(wp)["path_length_m"]
        expected = rate[wp] * np.cos(2 * np.pi * 3 * c.index.to_numpy() / L)
        np.testing.assert_allclose(c["model_deflection_rate_mm_per_s"], expected, rtol=2e-3, atol=2e-3 * rate[wp])
    obs = observation(d, "suspension_deflection", run)
    t = trace(obs["residual"], cand.drop(columns=[f"wheel_path={wp}" for wp in folder.wheel_paths]))
    assert t.index[0] == "model_deflection_rate_mm_per_s"
    assert t.iloc[0]["coefficient"] == pytest.approx(0.1, rel=1e-2)


def test_profile_change_residual(folder):
    """The data's change = last − first epoch of profiles.csv; modelled change from the run's profiles; rows at
    the profile points with the nearest station's properties."""
    first = folder.profiles
    sink = lambda x, L: -1.5 - np.cos(2 * np.pi * x / L)
    last = first.copy()
    last["cycles"] = 1_000_000
    last["elevation_mm"] += _lap_table(folder, sink, "dz")["dz"].to_numpy()
    d = dataclasses.replace(folder, profiles=pd.concat([first, last], ignore_index=True))
    run_last = last.copy()
    run_last["elevation_mm"] = first["elevation_mm"].to_numpy() - 1.5
    run = {"profiles": pd.concat([first, run_last], ignore_index=True)}
    obs = observation(d, "profile_change", run)
    assert len(obs) == len(first)
    np.testing.assert_allclose(obs["predicted"], -1.5, atol=1e-9)
    x = obs.index.get_level_values("distance_m").to_numpy()
    L = np.array([folder.path_info(wp)["path_length_m"] for wp in obs.index.get_level_values("wheel_path")])
    np.testing.assert_allclose(obs["residual"], -np.cos(2 * np.pi * x / L), atol=1e-6)
    cand = candidates(d, "profile_change", run)
    st = folder.stations.set_index(["wheel_path", "station"])
    row = cand.loc[("outer", float(last[last.wheel_path == "outer"].distance_m.iloc[8]))]  # 8 points = station 2
    assert row["asphalt_thickness_mm"] == pytest.approx(st.loc[("outer", 2), "asphalt_thickness_mm"])


def test_rows_used_names_the_epochs_of_each_path():
    rut = pd.DataFrame({"wheel_path": ["inner"] * 3 + ["outer"] * 2, "cycles": [0, 5e5, 1e6, 0, 1.2e6]})
    d = SimpleNamespace(rutting=rut, strains=None)
    assert rows_used(d, "rut_depth", 116).startswith("n = 116: ")
    assert "final epoch only (inner 1e+06, outer 1.2e+06 cycles)" in rows_used(d, "rut_depth", 116)
    assert "(0 to inner 1e+06, outer 1.2e+06 cycles)" in rows_used(d, "rut_increment", 3)
    d.rutting = rut[rut.cycles != 1.2e6].assign(cycles=lambda t: t.cycles.where(t.wheel_path == "inner", 1e6))
    assert "(1e+06 cycles)" in rows_used(d, "rut_depth", 2)
    with pytest.raises(ValueError, match="unknown observable"):
        rows_used(d, "rut", 1)
