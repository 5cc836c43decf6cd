"""The vehicle files of the synthetic CAPTIF reconstruction: contract, provenance, effect on/off."""

import numpy as np
import pandas as pd
import pytest

import wlppm.vehicles as wv
from wlppm import synthetic
from wlppm.roughness import dynamic_load_coefficient
from wlppm.synthetic import construction, vehicles
from wlppm.study import wheel_forces as study
from wlppm.vehicles import identify as idf


def _parts(effects):
    """Only the parts the vehicle files depend on (construction, then vehicles)."""
    ctx = synthetic.SyntheticContext(seed=synthetic.DEFAULT_SEED, effects=synthetic.resolve_effects(effects))
    construction.generate(ctx)
    vehicles.generate(ctx)
    return ctx


class _Data:
    """The slice of wlppm.data.CaptifData that identify.path_inputs and recorded_deflection read."""

    def __init__(self, ctx):
        self.metadata, self.vehicles = ctx.metadata, ctx.documents["vehicles.json"]
        self.suspension, self._profiles = ctx.tables["suspension.csv"], ctx.tables["profiles.csv"]
        self.wheel_paths = list(ctx.metadata["wheel_paths"])

    def path_info(self, wp):
        return self.metadata["wheel_paths"][wp]

    def profile(self, wp, cycles=0):
        p = self._profiles
        return p[(p.wheel_path == wp) & (p.cycles == cycles)].sort_values("distance_m")


@pytest.fixture(scope="module")
def bundled(captif):
    missing = [f for f in ("vehicles.json", "suspension.csv", "damper_test.csv") if f not in captif.files]
    assert not missing, f"data/captif lacks {missing}: regenerate it with `python -m wlppm synthesize data/captif`"
    return captif


def test_files_in_the_contract(bundled):
    assert bundled.label("suspension.csv") == "reconstructed"
    assert set(bundled.vehicles) == set(bundled.wheel_paths)
    for wp in bundled.wheel_paths:
        s = bundled.suspension[bundled.suspension.wheel_path == wp]
        info = bundled.path_info(wp)
        assert len(s) == info["n_profile_points"]
        assert np.diff(s.distance_m).mean() == pytest.approx(info["profile_spacing_m"])
        for name, entry in bundled.vehicles[wp].items():
            src = entry["source"]
            assert src.startswith("assumed") or "reconstructed estimate" in src or "seed" in src, name
        wv.from_parameters(bundled.vehicles[wp])  # every entry builds a vehicle
    assert set(bundled.damper_test.wheel_path) == {"inner"}


def test_without_the_effect_the_data_are_the_model_plus_white_noise():
    d = _Data(_parts(["none"]))
    sd = vehicles.MEASUREMENT_NOISE["deflection_noise_mm"]
    for wp in d.wheel_paths:
        y, dx, speed = study.path_inputs(d, wp)
        lap = wv.simulate_lap(wv.from_parameters(d.vehicles[wp]), y, dx, speed)
        resid = study.recorded_deflection(d, wp, y.size) - lap.suspension_deflection_mm
        assert resid.std() == pytest.approx(sd, rel=0.2)  # chi distribution of 232 samples: sd/sd ~ 5 %
        assert abs(resid.mean()) < 4 * sd / np.sqrt(resid.size)
        assert abs(np.corrcoef(resid, lap.suspension_deflection_mm)[0, 1]) < 4 / np.sqrt(resid.size)


def test_with_the_effect_the_rig_differs_and_is_noisy():
    on, off = _parts(None), _parts(["none"])
    a, b = on.tables["suspension.csv"], off.tables["suspension.csv"]
    diff = (a.suspension_deflection_mm - b.suspension_deflection_mm).to_numpy()
    assert np.std(diff) > 0.1  # noise (0.1 mm) plus the rig's different parameters and friction law
    pd.testing.assert_frame_equal(on.tables["profiles.csv"], off.tables["profiles.csv"])  # same road
    assert on.documents["vehicles.json"]["outer"] == off.documents["vehicles.json"]["outer"]  # same estimates


def test_damper_test_gives_the_initial_damping_estimates():
    ctx = _parts(None)
    dt = ctx.tables["damper_test.csv"]
    fit = idf.fit_damper(dt.time_s, dt.stroke_mm, dt.force_kN)
    for key in ("damping_bump", "damping_rebound"):
        assert ctx.documents["vehicles.json"]["inner"][key]["value"] == pytest.approx(fit[key].value, rel=1e-3)
        assert fit[key].value == pytest.approx(vehicles.DAMPER_UNIT[key], rel=0.1)
