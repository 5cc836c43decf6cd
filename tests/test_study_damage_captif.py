"""Numbers the damage chapter states about the bundled CAPTIF reconstruction, asserted against the same package
functions the chapter calls (the chapter itself asserts only what holds on any data folder)."""

import numpy as np
import pytest

from wlppm.study import damage as cmp
from wlppm.study.damage import rut_loop


@pytest.fixture(scope="module")
def loop(captif):
    if captif.rutting is None:
        pytest.skip("the bundled data set has not been regenerated with the damage part yet")
    return rut_loop(captif)


def test_bundled_published_properties(captif, loop):
    assert cmp.wear_ratio(captif.rutting, captif, "rut_depth_mm") >= cmp.DIVINE_WEAR_RATIO
    assert not (captif.cracking.initiation == "bottom-up").any()
    assert (captif.cracking.initiation == "top-down").any()


def test_bundled_loop_and_mismatch(captif, loop):
    assert loop.closure.improvement_factor > 1.5
    assert loop.errors.loc[("test", cmp.GRANULAR), "rmse"] < loop.errors.loc[("test", cmp.REFITTED), "rmse"]
    # the model does not reproduce the DIVINE wear ratio, and its fatigue law fails stations that did not fail
    assert cmp.wear_ratio(loop.nominal.stations, captif, "rut_depth_mm") < cmp.DIVINE_WEAR_RATIO
    assert (cmp.fatigue_lives(loop.nominal).life_first_point < cmp.DESIGN_LIFE_CYCLES).all()


def test_bundled_trace_points_at_basecourse(captif, loop):
    t = cmp.rut_trace(captif, loop.nominal, n_permutations=499)["trace"]
    assert t.index[0] == "model_basecourse_compression_mm" and t.significant.iloc[0]


def test_bundled_wear_mechanism(captif, loop):
    # the model's steel path wears slower: a point of the faster path is loaded for a shorter time (speed ratio
    # of the two paths on one rotating frame, 43.2/46.8 km/h) and its asphalt flows less
    assert cmp.wear_ratio(loop.nominal.stations, captif, "rut_depth_mm") < 1.0
    m = cmp.wear_mechanism(captif, loop.nominal)
    speed = captif.path_info("inner")["speed_kmh"] / captif.path_info("outer")["speed_kmh"]
    assert m.loc["steel/air", "loading_time_ms"] == pytest.approx(speed, rel=1e-9)
    assert m.loc["steel/air", "rut_asphalt_mm"] < 1.0 and m.loc["steel/air", "rut_subgrade_mm"] < 1.0
    assert m.loc["outer", "dlc"] < 0.1 and m.loc["inner", "dlc"] < 0.1
    assert "steel_factor = 1.3" in cmp.effects_note(captif)


def test_bundled_per_path_errors_and_fatigue(captif, loop):
    bp = loop.errors_by_path
    # one basecourse law for both paths: it overshoots the air (inner) path and falls short on the steel one
    outer = bp.xs("outer", level="wheel_path")
    assert outer.loc[cmp.GRANULAR, "final_rut_data_mm"] - outer.loc[cmp.GRANULAR, "final_rut_model_mm"] > 1.0
    inner = bp.xs("inner", level="wheel_path")
    assert inner.loc[cmp.GRANULAR, "final_rut_model_mm"] > inner.loc[cmp.GRANULAR, "final_rut_data_mm"]
    assert inner.loc[cmp.GRANULAR, "rmse"] < 0.6 * inner.loc[cmp.PUBLISHED, "rmse"]
    assert "pooled" in loop.closure.metric
    # the early fatigue failure: the model's strain at the gauges exceeds the gauges' own on both paths, and
    # the gauges' strain moves the Shell life past the design life
    f = cmp.fatigue_check(captif, loop.nominal)
    assert (f.model_strain_at_gauges_microstrain > 1.3 * f.gauge_strain_microstrain).all()
    assert (f.life_first_point < cmp.DESIGN_LIFE_CYCLES / 10).all()
    assert (f.life_p10 < cmp.DESIGN_LIFE_CYCLES).all()
    assert (f.Nf_at_gauge_strain > cmp.DESIGN_LIFE_CYCLES).all()


@pytest.fixture(scope="module")
def suspensions(captif, loop):
    return cmp.suspension_runs(captif, loop.nominal)


def test_bundled_suspensions_on_the_same_path(captif, loop, suspensions):
    # what the chapter says of the wear comparison: the mean rut barely moves between suspensions on one path,
    # fatigue a few per cent, the IRI grows less under steel, and the air SLAVE concentrates the dynamic loads
    # at about half (a third to a half) of the steel's, as DIVINE found
    ratios = cmp.wear_ratios(cmp.wear_table(captif, suspensions))
    for wp in captif.wheel_paths:
        r = ratios.loc[(wp, "steel/air")]
        assert abs(r.mean_rut_mm - 1) < 0.015 and 1.0 < r.fatigue_mean < 1.1
        assert r.iri_growth_m_km < 1.0 and ratios.loc[(wp, "steel/static"), "iri_growth_m_km"] < 1.0
        assert 0.3 < r.concentration_air_over_steel < 0.5 and 0.3 < r.dlc_air_over_steel < 0.5
    rough = cmp.roughening_table(captif, suspensions)
    assert (rough.corr_force_profile > 0.2).all() and (rough.corr_dynamic_rut_profile > 0.2).all()
    assert (rough.iri_initial_less_dynamic_rut_m_km < rough.iri_initial_m_km).all()
    need = cmp.divine_requirements(cmp.wear_table(captif, suspensions))
    assert (need.exponent_needed > 10).all() and (need.dlc_steel_for_fourth_power > 2.5 * need.dlc_steel).all()


def test_bundled_fatigue_verdict_and_calibration(captif, loop):
    from wlppm.damage import BottomUpFatigue
    from wlppm.model import WholeLifeModel

    kw = {"progress": False, **cmp.BOOK_SETTINGS}
    epochs = np.unique(captif.rutting.cycles)
    odemark = WholeLifeModel(captif, response="odemark", **kw).run(epochs=epochs)
    shifted = WholeLifeModel(captif, damage=(BottomUpFatigue(shift_factor=5.0), "asphalt_flow", "subgrade_power"),
                             **kw).run(epochs=epochs)
    v = cmp.fatigue_verdict({"le": loop.nominal, "od": odemark, "sf": shifted})
    ratio = v.xs("le").life_p10 / v.xs("od").life_p10
    assert (1.5 < ratio).all() and (ratio < 2.5).all()  # Odemark: nearly a factor of two shorter
    sf = v.xs("sf")
    assert (sf.life_first_point < cmp.DESIGN_LIFE_CYCLES).all()
    assert ((sf.life_p10 > cmp.DESIGN_LIFE_CYCLES) & (sf.life_p10 < 1.7e6)).all()
    cal = cmp.calibration_table(captif, loop.nominal, loop.fit, loop.train_max_cycles)
    assert cal.loc["asphalt-flow stiffening R", "covered"] is False
    assert cal.loc["subgrade strength σ_s", "covered"] is False
    final = loop.with_granular.at(1.7e6)
    assert (final.rut_basecourse_mm.mean() > final.rut_asphalt_mm.mean() + final.rut_subgrade_mm.mean())
    for wp in captif.wheel_paths:
        t = cmp.deviator_impulse_by_depth(captif, wp)
        assert 0.3 < (t.mid_depth_MPa_m > 0).mean() < 0.5
