"""Whole-life runs on LTPP sections: the climate sinusoid's freezing index against numerical integration, the
amplitude inversion, Witczak's relation by hand, the traffic conversion from the CSV files, the Monte Carlo
seeding (any order, any process), a serial run against a 2-worker LocalCluster (exact), the uniform-structure
response against the per-station one, the field stiffening rule, and interval calibration and coverage on
known distributions."""

import numpy as np
import pandas as pd
import pytest

from wlppm.measured import DATA_DIR, load_ltpp
from wlppm.study import inservice
from wlppm.study import cache
from wlppm.study import inservice_runs as wl


@pytest.fixture(scope="module")
def ltpp():
    return load_ltpp(DATA_DIR / "ltpp")


@pytest.fixture(scope="module")
def reference(ltpp):
    return wl.Reference.from_data(ltpp)


@pytest.fixture(scope="module")
def inputs(ltpp, reference):
    return wl.section_inputs(ltpp, reference, inservice.observations(ltpp))


@pytest.mark.parametrize("mean, amplitude", [(5.0, 15.0), (-3.0, 12.0), (14.0, 16.0), (0.0, 10.0), (20.0, 22.0)])
def test_freezing_index_of_the_sinusoid_against_numerical_integration(mean, amplitude):
    t = (np.arange(200_000) + 0.5) / 200_000  # one year, midpoint rule
    air = mean + amplitude * np.cos(2 * np.pi * t)
    numeric = 365.25 * np.mean(np.maximum(0.0, -air))
    assert wl.freezing_index_degC_days(mean, amplitude) == pytest.approx(numeric, rel=1e-6)
    assert wl.amplitude_for_freezing_index(mean, numeric) == pytest.approx(amplitude, rel=1e-6)


def test_no_freezing_index_without_frost():
    assert wl.freezing_index_degC_days(12.0, 11.9) == 0.0
    with pytest.raises(ValueError):
        wl.amplitude_for_freezing_index(12.0, 0.0)


def test_witczak_pavement_temperature_by_hand():
    # 20 degC = 68 degF at 4 in: 68 (1 + 1/8) - 34/8 + 6 = 78.25 degF = 25.694 degC
    assert wl.witczak_pavement_temperature_C(20.0, 101.6) == pytest.approx((78.25 - 32) / 1.8, rel=1e-12)


def test_esal_per_truck_and_section_traffic_from_the_csv(ltpp, reference):
    v = pd.read_csv(DATA_DIR / "ltpp" / "visits.csv")
    both = v[(v.kesal_per_year > 0) & (v.aadtt_ltpp_lane_trucks_per_day > 0)]
    per_truck = both.kesal_per_year * 1000 / (365.25 * both.aadtt_ltpp_lane_trucks_per_day)
    assert reference.esal_per_truck == pytest.approx(np.exp(np.log(per_truck).mean()), rel=1e-12)
    # a construction with trucks only: trucks/day x 365.25 x ESAL per truck
    only = v[v.kesal_per_year.isna() & (v.aadtt_ltpp_lane_trucks_per_day > 0)]
    only = only[~only.section_id.isin(v[v.kesal_per_year > 0].section_id)]
    sid = sorted(only.section_id)[0]
    item = next(i for i in wl.section_inputs(ltpp, reference, inservice.observations(ltpp))
                if i.section_id == sid and i.esal_per_year is not None and i.traffic_source == "trucks")
    trucks = v[(v.section_id == sid) & (v.construction_no == item.construction_no)].aadtt_ltpp_lane_trucks_per_day
    assert item.esal_per_year == pytest.approx(trucks.median() * 365.25 * reference.esal_per_truck, rel=1e-12)


def test_samples_are_seeded_by_section_and_sample_not_by_order(inputs):
    a, b = inputs[3], inputs[7]
    first = [wl.draw(a, 0), wl.draw(b, 1), wl.draw(a, 1)]
    again = [wl.draw(a, 1), wl.draw(b, 1), wl.draw(a, 0)]
    keys = ("base_thickness_mm", "subgrade_modulus_MPa", "esal_per_year", "construction_year")
    for x, y in ((first[0], again[2]), (first[1], again[1]), (first[2], again[0])):
        assert all(x[k] == y[k] for k in keys)
    assert first[0]["base_thickness_mm"] != first[2]["base_thickness_mm"]
    assert wl.stable_key("01-1001", 1) == wl.stable_key("01-1001", 1) != wl.stable_key("01-1001", 2)


def test_priors_have_the_stated_medians(inputs):
    acub = next(i for i in inputs if i.family == "ACUB")
    draws = pd.DataFrame([wl.draw(acub, j) for j in range(400)]).drop(columns="rng")
    for name, (median, sd) in wl.PRIORS["ACUB"].items():
        logs = np.log(draws[name])
        assert abs(np.median(logs) - np.log(median)) < 4 * sd / np.sqrt(400)
        assert logs.std() == pytest.approx(sd, rel=0.15)


def test_serial_and_two_worker_cluster_give_identical_tables(inputs):
    from distributed import LocalCluster

    few = [inputs[0], inputs[40], inputs[90]]
    serial = wl.monte_carlo(few, 2, scheduler="serial")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        by_address = wl.monte_carlo(few, 2, scheduler=cluster.scheduler_address)  # --scheduler ADDRESS
    pd.testing.assert_frame_equal(serial, by_address, check_exact=True)
    shuffled = wl.monte_carlo(few[::-1], 2, scheduler="serial")
    pd.testing.assert_frame_equal(serial, shuffled, check_exact=True)


def test_uniform_response_equals_the_per_station_response():
    from wlppm.response import MODELS

    model = MODELS["layered_elastic"]()
    st = pd.DataFrame({"asphalt_thickness_mm": [150.0] * 4, "basecourse_thickness_mm": 250.0,
                       "asphalt_modulus_MPa": [4000.0, 4000.0, 2000.0, 4000.0], "basecourse_modulus_MPa": 250.0,
                       "subgrade_modulus_MPa": 80.0})
    x = np.array([0.0, 0.3, 0.8])
    fast = wl.UniformResponse(model).station_influence(st, 40.0, 0.7, x)
    slow = model.station_influence(st, 40.0, 0.7, x)
    for key in slow:  # the batched solver shares one Hankel grid between structures: agreement ~1e-6
        assert np.allclose(fast[key], slow[key], rtol=1e-5, atol=1e-6 * np.abs(slow[key]).max())


def test_field_stiffening_makes_asphalt_flow_equal_to_subgrade_on_the_nominal_section(reference):
    n = reference.nominal
    rate = float(np.exp(reference.log_esal_mean))
    climate = wl.SinusoidalClimate(n["mean_air_C"], n["amplitude_C"], 2000.0, rate, n["asphalt_thickness_mm"])
    elevation = wl.initial_profile(1.0, wl.SECTION_LENGTH_M, wl.PROFILE_SPACING_M,
                                          np.random.default_rng(0), periodic=True)
    structure = {k: m for k, (m, _) in wl.PRIORS["ACUB"].items()}
    st = wl.whole_life_model(structure, n["asphalt_thickness_mm"], elevation, climate, 10.0,
                             reference.asphalt_stiffening).run(10.0 * rate).stations
    end = st[st.cycles == st.cycles.max()]
    assert end.rut_asphalt_mm.mean() == pytest.approx(end.rut_subgrade_mm.mean(), rel=0.02)


def test_interval_calibration_recovers_a_known_error_model_and_covers_90_percent():
    rng = np.random.default_rng(5)
    h = rng.uniform(0, 10, 20_000)
    a, b = 0.01, 0.004
    resid = rng.normal(0, np.sqrt(a + b * h))
    cal = inservice.IntervalCalibration.fit(resid, np.zeros_like(h), h)
    assert cal.a == pytest.approx(a, rel=0.1) and cal.b == pytest.approx(b, rel=0.05)
    assert cal.q == pytest.approx(1.6449, rel=0.03)  # the normal's 95 % point: a two-sided 90 % interval
    h2 = rng.uniform(0, 10, 20_000)
    fresh = rng.normal(0, np.sqrt(a + b * h2))
    lo, hi = cal.interval(np.zeros_like(h2), np.zeros_like(h2), h2)
    assert abs(inservice.coverage(fresh, lo, hi) - 0.9) < 3 * np.sqrt(0.09 / h2.size)


def test_coverage_of_known_quantiles():
    u = np.linspace(0, 1, 1001)
    assert inservice.coverage(u, np.full_like(u, 0.05), np.full_like(u, 0.95)) == pytest.approx(0.9, abs=2e-3)
    assert inservice.coverage([1.0, np.nan, 3.0], [0.0, 0.0, 0.0], [2.0, 2.0, 2.0]) == 0.5


def test_cache_returns_the_stored_table_for_the_same_inputs_only(tmp_path, inputs):
    calls = []

    def compute():
        calls.append(1)
        return pd.DataFrame({"x": [len(calls)]})

    first = wl.cached("t", (inputs[:2], 3), compute, tmp_path)
    again = wl.cached("t", (inputs[:2], 3), compute, tmp_path)
    other = wl.cached("t", (inputs[:2], 4), compute, tmp_path)  # another sample count: recomputed
    assert len(calls) == 2 and again.equals(first) and other.x.iloc[0] == 2
    assert wl.cached("t", (inputs[:2], 3), compute, False).x.iloc[0] == 3  # False: no cache
    assert cache.canonical(inputs[0]) != cache.canonical(inputs[1])
