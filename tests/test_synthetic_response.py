"""The response part of the synthesis: fwd.csv and strains.csv, their noise, the effect and the dynamic load."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from wlppm import data, synthetic
from wlppm.response import backcalc
from wlppm.study import strains as study
from wlppm.synthetic import construction
from wlppm.synthetic import response as part

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def plain(synthetic_folder):
    """A folder with no undeclared effect (linear elastic truth); tests/test_study_thickness.py reads it too."""
    return data.load(synthetic_folder(seed=11, effects=["none"]))


@pytest.fixture(scope="module")
def captif():
    """The CAPTIF reconstruction (default seed and effects): the bundled folder, which
    tests/test_synthetic.py checks is byte for byte what the generator writes (so it is not written again)."""
    return data.load(REPO / "data" / "captif")


def test_files_follow_the_contract(captif):
    n_st = len(captif.stations)
    assert len(captif.fwd) == n_st * len(part.OFFSETS_MM)
    assert captif.label("fwd.csv") == "reconstructed" and captif.label("strains.csv") == "reconstructed"
    s = captif.strains
    assert len(s) == 2 * len(part.GAUGE_STATIONS) * 3
    asphalt = s[s.gauge == "asphalt_longitudinal"]
    for wp, n_failed in part.FAILED_ASPHALT_GAUGES.items():
        assert asphalt[asphalt.wheel_path == wp].strain_microstrain.isna().sum() == n_failed
    assert asphalt.strain_microstrain.median() > 0  # tension at the bottom of the asphalt (mostly: a thin
    # asphalt over a stiffened base can be in compression)
    vertical = s[s.gauge != "asphalt_longitudinal"]
    assert vertical.strain_microstrain.notna().all() and (vertical.strain_microstrain < 0).all()
    mean_bowl = captif.fwd.groupby("offset_mm").deflection_um.mean()
    assert np.all(np.diff(mean_bowl.to_numpy()) < 0)


def test_generator_does_not_hand_the_model_its_truth(plain):
    # the bowls were made from moduli that differ from stations.csv by a factor nobody sees (CoV 0.10):
    # the back-calculated subgrade moduli scatter around the stations' ones by about that, not by zero
    st = plain.stations[plain.stations.station.isin(part.GAUGE_STATIONS)]
    fwd = plain.fwd.merge(st[["wheel_path", "station"]])
    bc = backcalc.backcalculate_fwd(fwd, st, method="layered").merge(st, on=["wheel_path", "station"],
                                                                       suffixes=("", "_stations"))
    log_ratio = np.log(bc.subgrade_modulus_MPa / bc.subgrade_modulus_MPa_stations)
    assert 0.03 < log_ratio.std() < 0.25 and abs(log_ratio.mean()) < 0.1


def test_no_effect_linear_model_is_unbiased(plain):
    table = study.strain_comparison(plain, {"linear": (study.layered_elastic(), study.gauge_moduli(plain))})
    err = study.error_by_gauge(table, ["linear_dynamic"])["ratio_reading_predicted"].droplevel("prediction")
    assert abs(err["subgrade_vertical"] - 1) < 0.1 and abs(err["basecourse_vertical"] - 1) < 0.1
    assert abs(err["asphalt_longitudinal"] - 1) < 0.25  # a thin asphalt's modulus is poorly determined


@pytest.mark.slow
def test_captif_mismatch_direction_and_closing_the_loop(captif):
    # seed paper section 4.4: measured asphalt strains lower, subgrade strains higher than linear elastic theory
    table = study.strain_comparison(captif)
    ratio = study.error_by_gauge(table, ["layered_elastic_dynamic"])["ratio_reading_predicted"].droplevel(1)
    assert ratio["asphalt_longitudinal"] < 0.95 and ratio["subgrade_vertical"] > 1.05
    loop = study.close_loop(captif, table)
    assert loop.improvement_factor > 1.8
    rmse = study.error_by_gauge(table, ["layered_elastic_dynamic", "stress_dependent_dynamic"])["rmse"].unstack()
    assert (rmse["layered_elastic_dynamic"] > 1.2 * rmse["stress_dependent_dynamic"]).all()  # every gauge type


@pytest.mark.slow
def test_no_effect_nothing_to_gain_from_the_stress_dependent_model(plain):
    # the loop must not "close" where there is nothing to close: on a linear elastic truth the stress-dependent
    # model (literature exponents, back-calculated from the same bowls) is no better than the linear one
    assert study.close_loop(plain).improvement_factor < 1.1


def test_dynamic_wheel_force_of_suspension_csv_is_used():
    ctx = synthetic.SyntheticContext(seed=3, effects={})
    construction.generate(ctx)
    part.generate(ctx)
    static = ctx.tables["strains.csv"].copy()
    lap = {wp: info["path_length_m"] for wp, info in ctx.metadata["wheel_paths"].items()}
    ctx.tables["suspension.csv"] = pd.concat([
        pd.DataFrame({"wheel_path": wp, "distance_m": np.arange(0, L, 0.25), "suspension_deflection_mm": 0.0,
                      "wheel_force_kN": 2 * ctx.metadata["static_wheel_load_kN"]}) for wp, L in lap.items()])
    part.generate(ctx)
    ratio = ctx.tables["strains.csv"].strain_microstrain / static.strain_microstrain
    assert 1.9 < ratio.median() < 2.1  # linear truth, same noise draws: twice the force, twice the strain
    assert "dynamic wheel force" in ctx.provenance["strains.csv"]["synthesised"]


def test_close_loop_pools_the_relative_rmse_of_every_gauge_type():
    # hand-made table: the pooled metric is the mean over gauge types of RMSE / rms reading
    table = pd.DataFrame({
        "gauge": ["asphalt_longitudinal"] * 2 + ["subgrade_vertical"] * 2,
        "reading": [100.0, 300.0, -1000.0, -1000.0],
        "layered_elastic_dynamic": [200.0, 300.0, -1200.0, -800.0],
        "stress_dependent_dynamic": [100.0, 250.0, -1100.0, -1000.0]})
    loop = study.close_loop(None, table)
    rms_a, rms_s = np.sqrt((100**2 + 300**2) / 2), 1000.0
    before = (np.sqrt(100**2 / 2) / rms_a + 200.0 / rms_s) / 2 * 100
    after = (np.sqrt(50**2 / 2) / rms_a + np.sqrt(100**2 / 2) / rms_s) / 2 * 100
    assert loop.before == pytest.approx(before) and loop.after == pytest.approx(after)
    assert loop.unit == "%" and "all gauges" in loop.observable


def test_effect_note_names_the_generator_effect(captif, plain):
    note = study.effect_note(captif)
    assert "stress_dependent_granular" in note and "basecourse_k2 = 0.7" in note and "not evidence" in note
    assert "no stress-dependent effect" in study.effect_note(plain)
