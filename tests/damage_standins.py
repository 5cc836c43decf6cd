"""Stand-ins for the vehicle, response and roughness sub-models (the loop is tested against these, so its tests
do not depend on the other sub-models), and a small data folder with only the construction files.
Fixtures: `construction_data`, `standins` (import them into a test module)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from wlppm import data as wdata


class GaussianResponse:
    """A linear stand-in response: every influence line is a fixed shape in the wheel offset x with an
    amplitude proportional to the wheel force and a power of the station's moduli and thicknesses."""

    name = "gaussian_standin"
    linear = True

    def __init__(self, stiffness_exponent=0.6):
        self.stiffness_exponent = stiffness_exponent

    def station_influence(self, stations, wheel_force_kN, contact_pressure_MPa, x_m):
        p = np.atleast_1d(np.asarray(wheel_force_kN, float))[:, None] / 49.0
        x = np.asarray(x_m, float)[None, :]
        ea = stations["asphalt_modulus_MPa"].to_numpy(float)[:, None]
        ha = stations["asphalt_thickness_mm"].to_numpy(float)[:, None]
        eb = stations["basecourse_modulus_MPa"].to_numpy(float)[:, None]
        es = stations["subgrade_modulus_MPa"].to_numpy(float)[:, None]
        g = np.exp(-(x / 0.4) ** 2)
        soft = (1000.0 / ea) ** self.stiffness_exponent * (85.0 / ha) ** 1.2
        return {
            "asphalt_bottom_strain_x": 300e-6 * p * soft * (1 - 2 * (x / 0.4) ** 2) * g,
            "asphalt_surface_strain_x": 120e-6 * p * soft * ((x / 0.4) ** 2 - 0.5) * g,
            "asphalt_mid_deviator_stress_MPa": -0.5 * p * g * (1000.0 / ea) ** 0.1,
            "basecourse_top_strain_z": -900e-6 * p * (200.0 / eb) ** 0.7 * g,
            "basecourse_mid_strain_z": -700e-6 * p * (200.0 / eb) ** 0.7 * g * soft ** 0.3,
            "basecourse_mid_stress_z_MPa": -0.2 * p * g,
            "subgrade_top_strain_z": -500e-6 * p * (80.0 / es) ** 0.8 * g,
            "subgrade_top_stress_z_MPa": -0.06 * p * g * soft ** 0.3,
            "surface_deflection_m": 1e-3 * p * g,
        }


def rms_slope_iri(elevation_m, spacing_m):
    """Stand-in roughness (m/km): the RMS of the slope, scaled; only monotone behaviour matters in the tests."""
    slope = np.diff(np.asarray(elevation_m, float), append=elevation_m[0]) / spacing_m
    return float(np.sqrt(np.mean(slope ** 2)) * 1000.0)


def bumpy_vehicle(amplitude=0.15, wavelength_m=7.0):
    """A stand-in vehicle: static load times (1 + amplitude sin(2πx/λ)) + a term in the profile slope, so that
    the profile feeds back on the force."""

    def factory(d, wheel_path):
        load = float(d.metadata["static_wheel_load_kN"])

        def lap(elevation_m, spacing_m, speed_kmh):
            x = np.arange(len(elevation_m)) * spacing_m
            curvature = np.gradient(np.gradient(elevation_m, spacing_m), spacing_m)
            force = load * (1 + amplitude * np.sin(2 * np.pi * x / wavelength_m)) - 2e3 * curvature
            return SimpleNamespace(distance_m=x, wheel_force_kN=np.maximum(force, 0.0))

        return lap

    return factory


def write_construction_folder(path, seed=1996, effects=(), temperature=True):
    """A data folder with only the construction part's files (metadata, stations, initial profiles: the
    synthesis protocol of `wlppm.synthetic` run for that part alone, with `effects`) and, with `temperature`, a
    temperature table, enough for the whole-life loop."""
    from wlppm.synthetic import SyntheticContext, construction, resolve_effects

    ctx = SyntheticContext(seed=seed, effects=resolve_effects(list(effects)))
    construction.generate(ctx)
    path.mkdir(parents=True, exist_ok=True)
    for name, df in ctx.tables.items():
        df.to_csv(path / name, index=False)
    if temperature:
        cycles = np.arange(0, 1_700_001, 100_000)
        temp = 15 + 5 * np.sin(2 * np.pi * cycles / 1.7e6)
        pd.DataFrame({"cycles": cycles, "air_temperature_C": temp - 2, "asphalt_temperature_C": temp}).to_csv(
            path / "temperature.csv", index=False)
        ctx.declare("temperature.csv", published=[], synthesised="test stand-in")
    meta = dict(ctx.metadata)
    meta["provenance"] = {**ctx.provenance, "metadata.json": {"status": "reconstructed"}}
    (path / "metadata.json").write_text(json.dumps(meta))
    return path


@pytest.fixture(scope="session")
def construction_data(tmp_path_factory):
    return wdata.load(write_construction_folder(tmp_path_factory.mktemp("construction")))


@pytest.fixture
def standins():
    return dict(vehicle=bumpy_vehicle(), response=GaussianResponse(), roughness=rms_slope_iri, progress=False)


def damage_folder(tmp_path_factory, effects, seed=1996):
    """A folder with the construction and damage parts only; the damage part's truth runs on the Odemark
    response and the static wheel load (no vehicles.json without the vehicles part), so the tests that use it
    depend on no other part of the reconstruction."""
    from conftest import shared_folder

    from wlppm import synthetic
    from wlppm.synthetic import damage as sd

    def write(path):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(synthetic, "PARTS", ("construction", "damage"))
            mp.setattr(sd, "TRUE_RESPONSE", "odemark")
            synthetic.write_dataset(path, seed=seed, effects=effects)

    return wdata.load(shared_folder(tmp_path_factory, "damage", (seed, effects), write))  # once per session


@pytest.fixture(scope="session")
def captif_damage(tmp_path_factory):
    return damage_folder(tmp_path_factory, ["correlated_thickness", "basecourse_compression", "top_down_cracking"])


@pytest.fixture(scope="session")
def plain_damage(tmp_path_factory):
    return damage_folder(tmp_path_factory, ["none"])
