"""The rut loop closed on a reconstructed folder: the residual is traced to basecourse compression and the
granular sub-model lowers the error on epochs it was not fitted to; on a folder without the effect it does not."""

import numpy as np
import pandas as pd
import pytest
from damage_standins import captif_damage, construction_data, plain_damage  # noqa: F401

from wlppm import data
from wlppm.model import WholeLifeModel
from wlppm.study import damage as cmp
from wlppm.study.damage import BOOK_SETTINGS, close_loop, rut_loop
from wlppm.validation import LoopClosure

#: stated factor: the granular sub-model lowers the test-epoch RMSE of the published model at least this much
IMPROVEMENT = 1.5


@pytest.fixture(scope="module")
def loop(captif_damage):
    return rut_loop(captif_damage)


def test_loop_closure_improves_on_unseen_epochs(loop):
    c = loop.closure
    assert isinstance(c, LoopClosure) and c.observable == "rut depth" and c.unit == "mm"
    assert c.improvement_factor > IMPROVEMENT
    e = loop.errors
    # the new mechanism, not the extra fitted constants: it beats the refitted Collop-Cebon layers too
    assert e.loc[("test", cmp.GRANULAR), "rmse"] < e.loc[("test", cmp.REFITTED), "rmse"]
    assert loop.fit["granular"]["beta_s1"] > 0
    # the basecourse carries most of the rut in the run with the added sub-model
    final = loop.with_granular.at(1.7e6)
    assert final.rut_basecourse_mm.mean() > max(final.rut_asphalt_mm.mean(), final.rut_subgrade_mm.mean())


def test_residual_traced_to_basecourse(loop, captif_damage):
    rep = cmp.rut_trace(captif_damage, loop.nominal, n_permutations=199)
    t = rep["trace"]
    assert t.index[0] == "model_basecourse_compression_mm" and t.significant.iloc[0] and t.coefficient.iloc[0] > 0
    # the residual traced is the final rut of the run: data - modelled at the last epoch
    rc = cmp.rut_comparison(captif_damage, loop.nominal)
    final = rc.xs(1_700_000, level="cycles")
    np.testing.assert_allclose(rep["frame"]["residual"].sort_index(), final.residual.sort_index())


def test_mismatch_table_and_wear_ratio(loop, captif_damage):
    m = cmp.mismatch_table(captif_damage, loop.nominal)
    wear = m[m.observable.str.startswith("wear ratio")].iloc[0]
    assert wear.data == pytest.approx(cmp.wear_ratio(captif_damage.rutting, captif_damage, "rut_depth_mm"))
    np.testing.assert_allclose(m.error_model_minus_data, m.model - m.data)
    bottom = m[m.observable == "cracked length, bottom-up (m)"]
    assert (bottom.data == 0).all()  # the reconstruction has no bottom-up cracks
    lives = cmp.fatigue_lives(loop.nominal)
    assert set(lives.index) == {"inner", "outer"}
    assert (lives.life_first_point <= lives.life_p10).all() and (lives.life_p10 <= lives.life_median).all()


def test_no_effect_no_improvement(plain_damage):
    # the folder's truth is the nominal model on the Odemark response under the static load (damage_folder)
    nominal = WholeLifeModel(plain_damage, vehicle="static", response="odemark", progress=False,
                             **BOOK_SETTINGS).run(epochs=np.unique(plain_damage.rutting.cycles))
    fit = cmp.fit_rut_models(plain_damage, nominal, 800_000)
    # the published layers already explain the data: refitting them changes them little, and the basecourse
    # law adds next to nothing to the fit
    assert fit["collop_cebon"]["asphalt_factor"] == pytest.approx(1, abs=0.15)
    assert fit["collop_cebon"]["subgrade_factor"] == pytest.approx(1, abs=0.15)
    assert fit["granular"]["rmse_train_mm"] > 0.95 * fit["collop_cebon"]["rmse_train_mm"]
    # the calibration recovers the truth, which here is the package's defaults; nothing was planted
    cal = cmp.calibration_table(plain_damage, nominal, fit, 800_000, n_boot=100)
    r = cal.loc["asphalt-flow stiffening R"]
    assert r.lo_5pct <= r.default <= r.hi_95pct and r.fitted == pytest.approx(r.default, rel=0.15)
    assert cal.covered.isna().all() and cal.planted.isna().all()


def test_close_loop_needs_rutting(construction_data):
    with pytest.raises(ValueError, match="rutting.csv"):
        close_loop(construction_data, vehicle="static")


def test_effects_note_and_facts_follow_the_metadata():
    from types import SimpleNamespace

    rut = pd.DataFrame({"wheel_path": ["inner", "outer"] * 2, "station": 0, "cycles": [0, 0, 10, 10],
                        "rut_depth_mm": [0.0, 0.0, 2.0, 3.0]})
    info = {"inner": {"suspension": "air"}, "outer": {"suspension": "steel"}}
    base = dict(rutting=rut, wheel_paths=["inner", "outer"], path_info=info.get, label=lambda f: "measured")
    measured = SimpleNamespace(metadata={}, **base)
    assert data.synthetic_effects(measured) == {}
    assert "no generated effects" in cmp.effects_note(measured)
    facts = cmp.data_facts(measured)
    assert facts["wear_data"] == pytest.approx(1.5) and facts["rut_b"] == pytest.approx(3.0)
    assert facts["n_epochs"] == 2 and isinstance(facts["total_cycles_M"], float)
    gen = SimpleNamespace(metadata={"synthetic": {"effects": {"basecourse_compression": {"steel_factor": 1.7}}}},
                          **base)
    note = cmp.effects_note(gen)
    assert "steel_factor = 1.7" in note and "not evidence about CAPTIF" in note


def test_data_iri_of_each_profile_epoch_against_the_golden_car_response():
    # a 2 km sinusoid of 2 mm (epoch 0) and 4 mm (epoch 1e6), in the mm of profiles.csv: the IRI of each epoch
    # is the golden car's analytic response to the sinusoid (`iri_sinusoid`), and doubles with the amplitude
    from types import SimpleNamespace

    from wlppm.roughness import iri_sinusoid

    dx, lam = 0.05, 5.0
    x = np.arange(0, 2000, dx)
    rows = [pd.DataFrame({"wheel_path": "inner", "cycles": c, "distance_m": x[::-1],
                          "elevation_mm": amp * np.sin(2 * np.pi * x[::-1] / lam)})
            for c, amp in ((0, 2.0), (10**6, 4.0))]
    d = SimpleNamespace(profiles=pd.concat(rows, ignore_index=True), path_info=lambda wp: {"profile_spacing_m": dx})
    t = cmp.data_iri(d)
    assert list(t.cycles) == [0, 10**6] and set(t.wheel_path) == {"inner"}
    assert t.iri_m_km.iloc[0] == pytest.approx(iri_sinusoid(0.002, lam), rel=5e-3)
    assert t.iri_m_km.iloc[1] == pytest.approx(2 * t.iri_m_km.iloc[0], rel=1e-9)


class _Result:
    """The tables of a whole-life result that the study functions read."""

    def __init__(self, points, paths=None):
        self.points, self.paths = points, paths


def test_fatigue_lives_against_a_known_damage_history():
    # Miner sums growing linearly, D_j(c) = c / N_j, with N_j = 1e5 .. 4e6: the life of point j is N_j, read by
    # interpolation where D reached 1 before the last epoch (1.7e6) and by extrapolation at the last rate beyond
    lives = np.array([1e5, 3e5, 8e5, 1.2e6, 2e6, 4e6])
    cycles = np.array([0, 1e5, 5e5, 1e6, 1.7e6])
    rows = [{"wheel_path": "inner", "point": j, "cycles": c, "fatigue_damage": c / n} for c in cycles
            for j, n in enumerate(lives)]
    out = cmp.fatigue_lives(_Result(pd.DataFrame(rows))).loc["inner"]
    assert out.life_first_point == pytest.approx(1e5)
    assert out.life_median == pytest.approx(np.median(lives), rel=1e-12)
    assert out.life_p10 == pytest.approx(np.quantile(lives, 0.1), rel=1e-12)
    assert out.extrapolated_share == pytest.approx(2 / 6)


def test_wear_table_of_a_sinusoidal_force_and_the_divine_requirements():
    # F = Fs (1 + a sin kx) at 200 points: DLC = a / sqrt 2 and mean (F/Fs)^4 = 1 + 3a^2 + 3a^4/8
    from types import SimpleNamespace

    n, fs = 200, 49.0
    x = np.arange(n) / n
    runs = {}
    for label, a in (("steel", 0.2), ("air", 0.1), ("static", 0.0)):
        f = fs * (1 + a * np.sin(2 * np.pi * 7 * x))
        pts = pd.DataFrame({"wheel_path": "inner", "cycles": np.repeat([0, 10], n), "point": np.tile(np.arange(n), 2),
                            "wheel_force_kN": np.tile(f, 2), "rut_depth_mm": np.tile(f / fs, 2),
                            "fatigue_damage": np.tile((f / fs) ** 5, 2)})
        paths = pd.DataFrame({"wheel_path": "inner", "cycles": [0, 10], "iri_m_km": [1.0, 1.0 + a]})
        runs[("inner", label)] = _Result(pts, paths)
    d = SimpleNamespace(metadata={"static_wheel_load_kN": fs})
    t = cmp.wear_table(d, runs)
    for label, a in (("steel", 0.2), ("air", 0.1)):
        row = t.loc[("inner", label)]
        assert row.dlc == pytest.approx(a / np.sqrt(2), rel=1e-9)
        assert row.force4_mean == pytest.approx(1 + 3 * a ** 2 + 3 * a ** 4 / 8, rel=1e-9)
        assert row.iri_growth_m_km == pytest.approx(a)
    ratios = cmp.wear_ratios(t)
    assert ratios.loc[("inner", "steel/air"), "iri_growth_m_km"] == pytest.approx(2.0)
    assert ratios.loc[("inner", "steel/air"), "divine_wear_ratio_at_least"] == cmp.DIVINE_WEAR_RATIO
    # the steel DLC a fourth-power law needs for DIVINE's ratio, checked by Monte Carlo of Gaussian forces
    need = cmp.divine_requirements(t).loc["inner"]
    z = np.random.default_rng(1).standard_normal(2_000_000)
    mc = np.mean((1 + need.dlc_steel_for_fourth_power * z) ** 4) / np.mean((1 + need.dlc_air * z) ** 4)
    assert mc == pytest.approx(cmp.DIVINE_WEAR_RATIO, abs=0.01)
    q = need.exponent_needed * (need.exponent_needed - 1) / 2
    assert (1 + q * need.dlc_steel ** 2) / (1 + q * need.dlc_air ** 2) == pytest.approx(cmp.DIVINE_WEAR_RATIO)


def test_wheel_hop_alias_is_where_the_stations_see_it(captif):
    # a cosine at the wheel-hop wavenumber sampled at the stations over many laps peaks at the alias
    hop = cmp.wheel_hop_wavenumbers(captif)
    for (wp, vehicle), row in hop.iterrows():
        ds = captif.path_info(wp)["station_spacing_m"]
        xs = np.arange(20_000) * ds
        spec = np.abs(np.fft.rfft(np.cos(2 * np.pi * row.wavenumber_c_per_m * xs)))
        k = np.fft.rfftfreq(len(xs), ds)
        assert k[np.argmax(spec)] == pytest.approx(row.alias_c_per_m, abs=2 / (len(xs) * ds))


def test_rut_spectrum_and_band_share_of_a_sinusoid():
    from types import SimpleNamespace

    n, length = 232, 55.68
    x = np.arange(n) * length / n
    rut = 5.0 + 0.3 * np.cos(2 * np.pi * 56 * x / length)
    result = SimpleNamespace(points=pd.DataFrame({"wheel_path": "inner", "cycles": 1, "rut_depth_mm": rut}))
    d = SimpleNamespace(path_info=lambda wp: {"path_length_m": length})
    s = cmp.rut_spectrum(d, result, "inner")
    assert s.amplitude_mm.iloc[56] == pytest.approx(0.3) and s.wavenumber_c_per_m.iloc[56] == pytest.approx(56 / length)
    assert cmp.band_share(s, 56 / length) == pytest.approx(1.0)


def test_stiffness_table_is_anchored_at_the_fwd_modulus(captif):
    from wlppm import environment

    t = cmp.stiffness_table(captif, temperatures_C=(captif.temperature.asphalt_temperature_C.iloc[0], 15.0, 20.0))
    a = t.attrs
    assert t.anchored_fwd_MPa.iloc[0] == pytest.approx(a["anchor_MPa"], rel=1e-12)
    # the anchored curve has the chain's shape: the same ratio between temperatures
    np.testing.assert_allclose(t.anchored_fwd_MPa / t.anchored_fwd_MPa.iloc[0], t.chain_MPa / t.chain_MPa.iloc[0],
                               rtol=1e-12)
    # a shorter loading time (the faster path) is stiffer, by the chain's loading-time dependence
    ratio = environment.mix_stiffness_MPa(20.0, a["loading_time_ms"]["outer"] / 1e3) / environment.mix_stiffness_MPa(
        20.0, a["fwd_loading_time_ms"] / 1e3)
    assert t.loc[20.0, "anchored_outer_MPa"] / t.loc[20.0, "anchored_fwd_MPa"] == pytest.approx(ratio, rel=1e-12)


def test_deviator_impulse_one_point_depth_rule_is_the_mid_depth(captif):
    t1 = cmp.deviator_impulse_by_depth(captif, "inner", n_depths=1)
    np.testing.assert_allclose(t1.depth_average_MPa_m, t1.mid_depth_MPa_m, rtol=1e-6)
