"""Whole-life runs of the Collop–Cebon loop on in-service LTPP sections (measured), with the unknown structure
sampled (Monte Carlo), serially or through dask.distributed.

Each section × construction of an LTPP folder becomes one `wlppm.model.WholeLifeModel` run per sample, built
only through the loop's public stages (a construction, a vehicle, a response object and an environment given as
callables, on the in-memory `SectionData`). Every assumption is in `ASSUMPTIONS` (the chapter shows it):

* **structure**: three layers; the measured AC thickness; base thickness and base, subgrade and asphalt moduli
  drawn from log-normal priors by pavement family (`PRIORS`), uniform along the section;
* **traffic**: one ESAL = one pass of a 40 kN dual-wheel half axle (the standard 80 kN single axle) in the wheel
  path, modelled as a single-wheel equivalent: one circle carrying 40 kN at 0.7 MPa. ESAL/year from
  ``kesal_per_year`` (the construction's median, else the section's), else trucks/day × 365.25 × an ESAL-per-truck
  factor (`Reference`), else drawn from the reference folder's distribution of ESAL/year;
* **climate**: an annual sinusoid of air temperature about the mean annual temperature whose amplitude
  reproduces the mean freezing index (`freezing_index_degC_days`, `amplitude_for_freezing_index`), the asphalt
  temperature at a third of the AC depth by Witczak's relation (`witczak_pavement_temperature_C`), driving the
  package's environment (`SinusoidalClimate`);
* **initial profile**: a random lap of the LTPP section's 152.4 m at 0.25 m with S_z ∝ n^-2 realised to the
  first visit's IRI (`initial_profile`, periodic, so the section runs as a closed lap);
* **vehicle**: a linear quarter car with stated truck half-axle parameters (`TRUCK`) at 80 km/h;
* **damage**: the Collop–Cebon set; the asphalt-flow stiffening, which the package chose for CAPTIF, re-chosen for
  the field by the same rule on the reference folder's nominal section (`field_stiffening`; no observable used);
  a run whose profile or strains leave the sub-models' range counts as diverged (NaN).

The run starts at construction (age 0; where the construction date is missing the age at the first visit is
drawn from the reference folder's known ages) and reports the IRI and mean rut at every visit. The forecast of a
later visit is the measured first visit plus the model's increment between the two visits (`increments`), so
the history before the first visit enters only through the state it leaves.

Seeding: sample j of a construction uses ``np.random.SeedSequence([key, j])``, key a hash of the section id and
construction number (`stable_key`), so a run gives the same numbers serially or on any cluster, in any order.
"""

from __future__ import annotations

import hashlib
import logging
import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from wlppm import roughness, spectra
from wlppm import vehicles as wv
from wlppm.damage import AsphaltViscousFlow, BottomUpFatigue, SubgradePowerLaw
from wlppm.environment import Environment
from wlppm.model import WholeLifeModel
from wlppm.response import MODELS as RESPONSE_MODELS
from wlppm.study import cache
from wlppm.study.report import number

KEY = ["section_id", "construction_no"]
DAYS_PER_YEAR = 365.25
#: LTPP test sections are 500 ft = 152.4 m long (the monitored length); profiled here at 0.25 m
SECTION_LENGTH_M = 152.4
PROFILE_SPACING_M = 0.25
#: damage stations along the lap (about one per metre); the rut between them is interpolated and smoothed by
#: the loop (0.5 m Gaussian), which removes the shorter wavelengths anyway
N_STATIONS = 152
#: the single-wheel equivalent of a dual-wheel half of the standard 80 kN (18 kip) single axle
WHEEL_LOAD_KN = 40.0
CONTACT_PRESSURE_MPA = 0.7
SPEED_KMH = 80.0
#: assumed truck half axle (no LTPP vehicle data): unsprung mass of half a drive axle with its dual wheels, the
#: rest of the 40 kN static load sprung; steel-leaf suspension rate and damping, dual-tyre rate; this gives a
#: body bounce near 2.3 Hz and a wheel hop near 15 Hz, the usual ranges of heavy-vehicle axles
TRUCK = {"unsprung_mass_kg": 450.0, "suspension_stiffness_N_per_m": 1.0e6, "suspension_damping_N_s_per_m": 1.5e4,
         "tyre_stiffness_N_per_m": 3.5e6, "tyre_damping_N_s_per_m": 2.0e3}
#: reference temperature of the sampled asphalt modulus
REFERENCE_TEMPERATURE_C = 20.0
#: loop settings, chosen for the time budget: response nodes a factor 3 apart in asphalt modulus (on 33 sections
#: against nodes a factor 2 apart: rut increments within 0.2 mm, median 0.001 mm; IRI increments within
#: 0.03 m/km), the vehicle re-run when the profile shape changed by 0.5 mm, blocks of about a year
LOOP = {"modulus_tolerance": 2.0, "profile_tolerance_mm": 0.5, "block_years": 1.0}

#: log-normal priors by pavement family: (median, log standard deviation). ASSUMED values chosen to span the
#: ranges reported for LTPP back-calculated moduli (FHWA-RD-01-113, FHWA-HRT-15-036: unbound bases of a few
#: hundred MPa, subgrades of 50–250 MPa, stabilised bases of GPa); no table of those reports could be read here,
#: so every number below is an assumption, not a quotation.
PRIORS = {
    "ACUB": {"base_thickness_mm": (250.0, 0.35), "base_modulus_MPa": (250.0, 0.4),
             "subgrade_modulus_MPa": (100.0, 0.5), "asphalt_modulus_MPa": (4000.0, 0.3)},
    "ACATB": {"base_thickness_mm": (150.0, 0.35), "base_modulus_MPa": (2500.0, 0.5),
              "subgrade_modulus_MPa": (100.0, 0.5), "asphalt_modulus_MPa": (4000.0, 0.3)},
    "ACTB": {"base_thickness_mm": (200.0, 0.35), "base_modulus_MPa": (7000.0, 0.5),
             "subgrade_modulus_MPa": (100.0, 0.5), "asphalt_modulus_MPa": (4000.0, 0.3)},
}
#: a family code outside PRIORS (the loader accepts any AC… code) uses the unbound-base prior
DEFAULT_FAMILY = "ACUB"


# ---------------------------------------------------------------------------------------------- climate
def freezing_index_degC_days(mean_C, amplitude_C):
    """Freezing index (°C-days a year) of the air temperature T(t) = M + A cos(2π t / 1 y): with
    θ = arccos(−M/A), FI = (365.25/π) [A sin θ − M (π − θ)] for A > M, else 0 (∫ max(0, −T) dt over a year)."""
    m, a = np.broadcast_arrays(np.asarray(mean_C, float), np.asarray(amplitude_C, float))
    out = np.zeros(m.shape)
    cold = a > m
    with np.errstate(divide="ignore"):  # A = 0 with M < 0: always frozen, θ = 0 and FI = −365.25 M
        theta = np.arccos(np.clip(-m[cold] / a[cold], -1.0, 1.0))
    out[cold] = DAYS_PER_YEAR / np.pi * (a[cold] * np.sin(theta) - m[cold] * (np.pi - theta))
    return out if out.ndim else float(out)


def amplitude_for_freezing_index(mean_C: float, fi_degC_days: float) -> float:
    """The amplitude (°C) whose sinusoid about `mean_C` has freezing index `fi_degC_days` (> 0). FI grows
    monotonically with A from 0 at A = max(M, 0), so the root is unique."""
    if not fi_degC_days > 0:
        raise ValueError("the amplitude is fixed by the freezing index only where FI > 0")
    lo = max(mean_C, 0.0)
    hi = lo + 10.0
    while freezing_index_degC_days(mean_C, hi) < fi_degC_days:
        hi *= 2.0
    return float(brentq(lambda a: freezing_index_degC_days(mean_C, a) - fi_degC_days, lo, hi, xtol=1e-10))


def witczak_pavement_temperature_C(air_C, depth_mm):
    """Mean pavement temperature at `depth_mm` from the mean air temperature, Witczak (1972) as used by the
    Asphalt Institute and PerRoad: M_p = M_a (1 + 1/(z + 4)) − 34/(z + 4) + 6 in °F and inches. [the equation's
    form is from memory; the retrieved PerRoad page names the variables and the source, not the constants]"""
    z = np.asarray(depth_mm, float) / 25.4
    ma = np.asarray(air_C, float) * 1.8 + 32.0
    mp = ma * (1.0 + 1.0 / (z + 4.0)) - 34.0 / (z + 4.0) + 6.0
    return (mp - 32.0) / 1.8


class SinusoidalClimate(Environment):
    """Asphalt temperature of a section over its life: the air sinusoid M − A cos(2π (t − t_cold)) (coldest in
    mid January), t the calendar year, mapped to load cycles by a constant traffic rate, and Witczak's relation
    at a third of the AC depth. Beyond the validity range of the package's bitumen stiffness (20–60 °C below
    the softening point) the stiffness factor is held at the range's end (assumed); the bitumen viscosity that
    drives the asphalt flow uses the temperature as it is."""

    name = "sinusoidal_climate"

    def __init__(self, mean_C, amplitude_C, start_year, cycles_per_year, asphalt_thickness_mm):
        super().__init__(REFERENCE_TEMPERATURE_C)
        self.mean_C, self.amplitude_C = float(mean_C), float(amplitude_C)
        self.start_year, self.cycles_per_year = float(start_year), float(cycles_per_year)
        self.depth_mm = float(asphalt_thickness_mm) / 3.0
        sp = self.asphalt["softening_point_C"]
        self.valid_C = (sp - 60.0, sp - 20.0)

    def air_temperature(self, year):
        return self.mean_C - self.amplitude_C * np.cos(2 * np.pi * (np.asarray(year, float) - 15.0 / 365.25))

    def temperature(self, cycles):
        year = self.start_year + np.asarray(cycles, float) / self.cycles_per_year
        return witczak_pavement_temperature_C(self.air_temperature(year), self.depth_mm)

    def stiffness_factor(self, temperature_C, loading_time_s=None):
        return super().stiffness_factor(np.clip(temperature_C, *self.valid_C), loading_time_s)


# ---------------------------------------------------------------------------------------------- inputs
@dataclass
class Reference:
    """What the reference folder says (covariates only, never an observable): ESAL per truck (geometric mean
    of kesal·1000 / (365.25 · trucks/day) over visits with both), the log-normal of ESAL/year over its
    sections, the known ages at the first visit, the median amplitude of the climate sinusoid where FI > 0 (the
    amplitude where FI = 0), its median section (`nominal`) and the asphalt-flow stiffening for the field
    (`field_stiffening`)."""

    esal_per_truck: float
    log_esal_mean: float
    log_esal_sd: float
    first_visit_ages: np.ndarray
    default_amplitude_C: float
    nominal: dict = field(default_factory=dict)
    asphalt_stiffening: float = AsphaltViscousFlow().stiffening

    @classmethod
    def from_data(cls, d) -> "Reference":
        problem = reference_problem(d)
        if problem:
            raise ValueError(f"the reference folder {d.path}: {problem}")
        v = d.visits
        both = v[(v.kesal_per_year > 0) & (v.aadtt_ltpp_lane_trucks_per_day > 0)]
        ratio = both.kesal_per_year * 1000.0 / (DAYS_PER_YEAR * both.aadtt_ltpp_lane_trucks_per_day)
        per_section = _section_esal(v, float(np.exp(np.mean(np.log(ratio))))).dropna()
        first = v.sort_values("visit_date").groupby(KEY).age_years_since_construction.first().dropna()
        climate = v.groupby("section_id")[["mean_annual_air_temp_C", "freeze_index_degC_days"]].mean()
        cold = climate[climate.freeze_index_degC_days > 0]
        amps = [amplitude_for_freezing_index(m, f) for m, f in cold.itertuples(index=False)]
        logs = np.log(per_section.to_numpy())
        nominal = {"asphalt_thickness_mm": float(d.sections.ac_thickness_mm.median()),
                   "mean_air_C": float(climate.mean_annual_air_temp_C.median()),
                   "amplitude_C": float(np.median(amps))}
        ref = cls(float(np.exp(np.mean(np.log(ratio)))), float(logs.mean()), float(logs.std(ddof=1)),
                  np.sort(first.clip(lower=0.0).to_numpy()), float(np.median(amps)), nominal)
        ref.asphalt_stiffening = field_stiffening(ref)
        return ref


def reference_problem(d) -> str | None:
    """What LTPP data `d` lacks to serve as the runs' reference folder (`Reference.from_data`), in words; None
    when it has it all: visits with both KESAL and trucks (the ESAL-per-truck factor), ESAL/year on two
    sections (the traffic prior), a known construction date (the age prior), the climate on every visit and a
    section with FI > 0 (the climate sinusoid)."""
    v = d.visits
    climate = ["mean_annual_air_temp_C", "freeze_index_degC_days"]
    both = v[(v.kesal_per_year > 0) & (v.aadtt_ltpp_lane_trucks_per_day > 0)]
    lacks = []
    if both.empty:
        lacks.append("visits with both `kesal_per_year` and `aadtt_ltpp_lane_trucks_per_day`")
    elif _section_esal(v, 1.0).dropna().size < 2:
        lacks.append("ESALs or trucks on at least two sections")
    if v.age_years_since_construction.notna().sum() == 0:
        lacks.append("a known `construction_date`")
    if v[climate].isna().any().any():
        lacks.append("the climate (`mean_annual_air_temp_C`, `freeze_index_degC_days`) on every visit")
    elif not (v.groupby("section_id").freeze_index_degC_days.mean() > 0).any():
        lacks.append("a section with a freezing index above zero")
    return "; ".join(lacks) or None


def _section_esal(v: pd.DataFrame, esal_per_truck: float) -> pd.Series:
    """ESAL/year per section: the median of its KESAL × 1000, else of its trucks/day × 365.25 × ESAL/truck."""
    g = v.groupby("section_id")
    kesal = g.kesal_per_year.median() * 1000.0
    trucks = g.aadtt_ltpp_lane_trucks_per_day.median() * DAYS_PER_YEAR * esal_per_truck
    return kesal.where(kesal > 0, trucks.where(trucks > 0))


@dataclass
class SectionInputs:
    """Everything a run of one section × construction needs (plain values: cheap to send to a worker)."""

    section_id: str
    construction_no: int
    family: str
    asphalt_thickness_mm: float
    esal_per_year: float | None  #: None: drawn from the traffic prior
    traffic_source: str
    construction_year: float | None  #: decimal year; None: drawn from the first-visit ages
    first_visit_year: float
    visit_years: np.ndarray  #: decimal years of the visits (sorted, the first one first)
    visit_dates: np.ndarray  #: the visits' dates (datetime64), for joining with the forecast pairs
    origin_iri_m_per_km: float
    mean_air_C: float
    amplitude_C: float
    prior: Reference = field(repr=False)


def _decimal_year(dates) -> np.ndarray:
    t = pd.to_datetime(pd.Series(dates))
    return (t.dt.year + (t.dt.day_of_year - 1) / DAYS_PER_YEAR).to_numpy(float)


def section_inputs(d, prior: Reference, obs: pd.DataFrame) -> list[SectionInputs]:
    """One `SectionInputs` per construction of LTPP data `d` with at least two visits. `obs` is
    `inservice.observations(d)` (one row per visit); the climate is the construction's mean over its visits."""
    v = d.visits
    section_esal = _section_esal(v, prior.esal_per_truck)
    own = v.groupby(KEY).kesal_per_year.median() * 1000.0
    own_trucks = v.groupby(KEY).aadtt_ltpp_lane_trucks_per_day.median() * DAYS_PER_YEAR * prior.esal_per_truck
    s = d.sections.set_index(KEY)
    out = []
    for (sid, cno), g in obs.sort_values("visit_date").groupby(KEY, sort=True):
        if len(g) < 2:
            continue
        esal, source = _traffic(own.get((sid, cno)), own_trucks.get((sid, cno)), section_esal.get(sid))
        mean_c, fi = float(g.mean_annual_air_temp_C.mean()), float(g.freeze_index_degC_days.mean())
        amp = amplitude_for_freezing_index(mean_c, fi) if fi > 0 else min(prior.default_amplitude_C, max(mean_c, 0))
        built = s.loc[(sid, cno), "construction_date"]
        years = _decimal_year(g.visit_date)
        out.append(SectionInputs(
            sid, int(cno), str(s.loc[(sid, cno), "pavement_family"]), float(s.loc[(sid, cno), "ac_thickness_mm"]),
            esal, source, float(_decimal_year([built])[0]) if isinstance(built, str) else None, float(years[0]),
            years, g.visit_date.to_numpy(), float(g.iri_m_per_km.iloc[0]), mean_c, float(amp), prior))
    return out


def _traffic(kesal, trucks, section):
    for value, source in ((kesal, "kesal"), (trucks, "trucks"), (section, "section")):
        if value is not None and np.isfinite(value) and value > 0:
            return float(value), source
    return None, "prior"


# ---------------------------------------------------------------------------------------------- profile
def initial_profile(target_iri_m_per_km: float, length_m: float, spacing_m: float, rng: np.random.Generator,
                    w: float = 2.0, periodic: bool = False) -> np.ndarray:
    """A random profile (m) of `length_m` at `spacing_m` with S_z ∝ n^−w (`wlppm.spectra.generate`), scaled so
    that its IRI (`wlppm.roughness.iri`, open or periodic) is exactly `target_iri_m_per_km`. The IRI is
    positively homogeneous of degree 1 in the profile (a linear quarter car, a rectified output, an initial
    slope linear in the profile), so one scaling hits the target exactly."""
    n = int(round(length_m / spacing_m))
    if not target_iri_m_per_km > 0:
        raise ValueError(f"target_iri_m_per_km must be > 0, got {target_iri_m_per_km!r}")
    y = spectra.generate(lambda k: spectra.power_law_psd(k, 1e-6, w), n, spacing_m, rng)
    return y * (target_iri_m_per_km / roughness.iri(y, spacing_m, periodic=periodic))


# ---------------------------------------------------------------------------------------------- one run
@dataclass
class SectionData:
    """The in-memory data object a `WholeLifeModel` reads for one in-service section: metadata (static wheel
    load), one wheel path with its spacings and speed, and no tables (the epochs are passed to ``run``)."""

    metadata: dict
    info: dict
    wheel_paths: list = field(default_factory=lambda: ["wheel_path"])
    vehicles: None = None
    rutting: None = None
    temperature: None = None

    def path_info(self, wheel_path):
        return self.info


class UniformResponse:
    """A linear response model on a section whose stations share one structure: one solve per distinct
    structure (remembered across calls, since the loop asks for the same structure in batches of points and
    again at every modulus node), broadcast to every station with it."""

    linear = True
    batch_size = 100_000  # every point of a section in one call: the distinct structures are solved once
    COLUMNS = ["asphalt_thickness_mm", "basecourse_thickness_mm", "asphalt_modulus_MPa", "basecourse_modulus_MPa",
               "subgrade_modulus_MPa"]

    def __init__(self, model):
        self.model, self.name = model, model.name
        self._solved: dict = {}

    def station_influence(self, stations, wheel_force_kN, contact_pressure_MPa, x_m):
        # rounded: the loop interpolates the stations' properties to its points, which leaves last-bit noise
        values = np.round(stations[self.COLUMNS].to_numpy(float), 6)
        force = np.broadcast_to(np.asarray(wheel_force_kN, float), (len(stations),))
        # the distinct rows in sorted order, the first station of each, and each station's row: the structures
        # not solved yet go to the model in that order, as one batch
        distinct, first, of_station = np.unique(np.column_stack([values, force]), axis=0, return_index=True,
                                                return_inverse=True)
        tail = (float(contact_pressure_MPa), np.asarray(x_m, float).tobytes())
        keys = [(tuple(row[:-1]), float(row[-1])) + tail for row in distinct]
        new = [i for i, key in enumerate(keys) if key not in self._solved]
        if new:
            out = self.model.station_influence(stations.iloc[first[new]], force[first[new]], contact_pressure_MPa,
                                               x_m)
            for j, i in enumerate(new):
                self._solved[keys[i]] = {k: np.asarray(v)[j] for k, v in out.items()}
        of_station = of_station.ravel()
        return {k: np.stack([self._solved[key][k] for key in keys])[of_station] for k in self._solved[keys[0]]}


def truck_quarter_car(static_kN=WHEEL_LOAD_KN, p=TRUCK) -> wv.QuarterCar:
    mu = p["unsprung_mass_kg"]
    ms = static_kN * 1e3 / 9.81 - mu
    return wv.QuarterCar(wv.Tyre(p["tyre_stiffness_N_per_m"], p["tyre_damping_N_s_per_m"]),
                         wv.LinearSuspension(p["suspension_stiffness_N_per_m"], p["suspension_damping_N_s_per_m"]),
                         ms, mu, static_kN * 1e3)


def stable_key(section_id: str, construction_no: int) -> int:
    """A 64-bit integer of the section and construction that is the same in every process (unlike hash())."""
    digest = hashlib.sha256(f"{section_id}/{int(construction_no)}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def draw(inputs: SectionInputs, sample: int) -> dict:
    """The unknown inputs of sample `sample`: the structure from the family's priors, the traffic and the age
    where the data have none, and the random generator of the initial profile."""
    rng = np.random.default_rng(np.random.SeedSequence([stable_key(inputs.section_id, inputs.construction_no),
                                                        int(sample)]))
    prior = PRIORS.get(inputs.family, PRIORS[DEFAULT_FAMILY])
    z = rng.standard_normal(len(prior) + 2)
    out = {name: float(median * np.exp(sd * zi)) for (name, (median, sd)), zi in zip(prior.items(), z)}
    p = inputs.prior
    out["esal_per_year"] = (inputs.esal_per_year if inputs.esal_per_year is not None
                            else float(np.exp(p.log_esal_mean + p.log_esal_sd * z[-2])))
    age = float(np.quantile(p.first_visit_ages, rng.uniform())) if inputs.construction_year is None else None
    out["construction_year"] = inputs.construction_year if age is None else inputs.first_visit_year - age
    out["rng"] = rng
    return out


def whole_life_model(structure: dict, asphalt_thickness_mm: float, elevation_m, climate: SinusoidalClimate,
                     years: float, stiffening: float) -> WholeLifeModel:
    """The loop on one uniform section: `structure` (base_thickness_mm, asphalt/base/subgrade_modulus_MPa),
    the initial lap `elevation_m`, the climate, about a block a year over `years`, the Collop–Cebon damage set
    with the asphalt-flow stiffening `stiffening`."""
    lap_m = len(elevation_m) * PROFILE_SPACING_M
    stations = pd.DataFrame({
        "station": np.arange(N_STATIONS), "chainage_m": np.arange(N_STATIONS) * lap_m / N_STATIONS,
        "asphalt_thickness_mm": asphalt_thickness_mm, "basecourse_thickness_mm": structure["base_thickness_mm"],
        "asphalt_modulus_MPa": structure["asphalt_modulus_MPa"], "basecourse_modulus_MPa": structure["base_modulus_MPa"],
        "subgrade_modulus_MPa": structure["subgrade_modulus_MPa"]})
    d = SectionData({"static_wheel_load_kN": WHEEL_LOAD_KN},
                    {"profile_spacing_m": PROFILE_SPACING_M, "speed_kmh": SPEED_KMH,
                     "station_spacing_m": lap_m / N_STATIONS, "suspension": "linear"})
    vehicle = truck_quarter_car()
    return WholeLifeModel(
        d, construction=lambda d, wp, seed: (stations, elevation_m),
        vehicle=lambda d, wp: partial(wv.simulate_lap, vehicle),
        response=UniformResponse(RESPONSE_MODELS["layered_elastic"]()), environment=lambda d: climate,
        damage=[BottomUpFatigue(), AsphaltViscousFlow(stiffening=stiffening), SubgradePowerLaw()],
        contact_pressure_MPa=CONTACT_PRESSURE_MPA, n_iterations=max(1, math.ceil(years / LOOP["block_years"])),
        modulus_tolerance=LOOP["modulus_tolerance"], profile_tolerance_mm=LOOP["profile_tolerance_mm"],
        progress=False, roughness=partial(roughness.iri, periodic=True))


def _ran_away(err: ValueError) -> bool:
    """Whether a loop's error says the rut ran away: the profile or the strains left the sub-models' range."""
    return "elevation_m" in str(err) or "small strain" in str(err)


def field_stiffening(ref: Reference, years: float = 10.0, iri_m_per_km: float = 1.0, iterations: int = 3,
                     max_raises: int = 4) -> float:
    """The asphalt-flow stiffening R for in-service roads, chosen by the rule the package used for CAPTIF
    (`wlppm.damage.asphalt_flow`: asphalt flow and subgrade deformation contribute about equally on the
    nominal pavement), applied to the reference folder's nominal section: the family-ACUB prior medians, the
    median AC thickness and climate, the median traffic, `years` of service. Given the loads the flow is linear
    in 1/R, so R ← R × (asphalt rut / subgrade rut), started at the package's R_0 and repeated (`iterations`)
    because the rut feeds back on the loads through the profile. Where a run leaves the sub-models' range (on
    heavier traffic or a warmer climate than the bundled folder's nominal section, R_0 lets the asphalt flow run
    away) R is raised tenfold and the run repeated, at most `max_raises` times: the flow falls as 1/R, so the
    rule then starts from a run it can read. No observable enters."""
    r0 = AsphaltViscousFlow().stiffening
    n = ref.nominal
    structure = {k: median for k, (median, _) in PRIORS[DEFAULT_FAMILY].items()}
    rate = float(np.exp(ref.log_esal_mean))
    climate = SinusoidalClimate(n["mean_air_C"], n["amplitude_C"], 2000.0, rate, n["asphalt_thickness_mm"])
    elevation = initial_profile(iri_m_per_km, SECTION_LENGTH_M, PROFILE_SPACING_M, np.random.default_rng(0),
                                periodic=True)
    stiffening, done, raises = r0, 0, 0
    while done < iterations:
        model = whole_life_model(structure, n["asphalt_thickness_mm"], elevation, climate, years, stiffening)
        try:
            end = model.run(years * rate).stations
        except ValueError as err:
            if not _ran_away(err) or raises >= max_raises:
                raise
            stiffening, raises = stiffening * 10.0, raises + 1
            continue
        done += 1
        end = end[end.cycles == end.cycles.max()]
        asphalt, subgrade = float(end.rut_asphalt_mm.mean()), float(end.rut_subgrade_mm.mean())
        if not (asphalt > 0 and subgrade > 0):
            raise ValueError(f"nominal section: asphalt flow {asphalt:g} mm and subgrade {subgrade:g} mm must be > 0")
        stiffening *= asphalt / subgrade
    return stiffening


def run_sample(inputs: SectionInputs, sample: int) -> pd.DataFrame:
    """One whole-life run: rows (section_id, construction_no, sample, visit_date, model_iri_m_per_km,
    model_rut_mm, diverged, esal_per_year) at every visit: the loop's IRI (periodic lap) and mean rut of the
    wheel path, and the traffic the run used."""
    x = draw(inputs, sample)
    rate = x["esal_per_year"]
    start = min(x["construction_year"], inputs.first_visit_year)
    # a visit on the construction day is at zero cycles; the loop wants the later ones strictly positive
    epochs = np.maximum(np.round((inputs.visit_years - start) * rate), 1.0)
    elevation = initial_profile(inputs.origin_iri_m_per_km, SECTION_LENGTH_M, PROFILE_SPACING_M, x["rng"],
                                periodic=True)
    climate = SinusoidalClimate(inputs.mean_air_C, inputs.amplitude_C, start, rate, inputs.asphalt_thickness_mm)
    model = whole_life_model(x, inputs.asphalt_thickness_mm, elevation, climate, float(epochs.max() / rate),
                             inputs.prior.asphalt_stiffening)
    try:
        paths = model.run(float(epochs.max()), epochs).paths.set_index("cycles")
        at = paths.loc[epochs.astype(int)]
        iri, rut, diverged = at.iri_m_km.to_numpy(float), at.mean_rut_mm.to_numpy(float), False
    except ValueError as err:
        if not _ran_away(err):
            raise
        # the rut ran away: the profile or the strains left the range the sub-models accept
        iri = rut = np.full(len(epochs), np.nan)
        diverged = True
    return pd.DataFrame({"section_id": inputs.section_id, "construction_no": inputs.construction_no,
                         "sample": int(sample), "visit_date": inputs.visit_dates,
                         "model_iri_m_per_km": iri, "model_rut_mm": rut, "diverged": diverged,
                         "esal_per_year": rate})


# ---------------------------------------------------------------------------------------------- Monte Carlo
def monte_carlo(inputs: list[SectionInputs], n_samples: int, scheduler=None, progress: bool = False) -> pd.DataFrame:
    """All runs of `inputs` × `n_samples` samples: ``scheduler`` None or ``"serial"`` runs here one after the
    other; ``"local"`` starts a LocalCluster of two single-threaded worker processes on this machine (offline:
    no dashboard); any other string is the address of a running dask.distributed scheduler. The rows are
    sorted by section, construction, sample and visit, so every way gives the same table."""
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples}")
    tasks = [(i, j) for i in inputs for j in range(n_samples)]
    if scheduler in (None, "serial"):
        bar = _bar(len(tasks), progress)
        rows = []
        for i, j in tasks:
            rows.append(run_sample(i, j))
            bar.update(1)
        bar.close()
    else:
        rows = _distributed(tasks, scheduler, progress)
    out = pd.concat(rows, ignore_index=True)
    return out.sort_values(KEY + ["sample", "visit_date"], ignore_index=True)


# ---------------------------------------------------------------------------------------------- cache
def cached(name: str, parts, compute, directory=None):
    """`wlppm.study.cache.cached` with the in-service folder (``.cache/inservice``) when `directory` is None."""
    return cache.cached(name, parts, compute, cache.cache_dir("inservice") if directory is None else directory)


def _bar(total, progress):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="whole-life runs", unit="run", disable=not progress)


def _distributed(tasks, scheduler, progress):
    from contextlib import ExitStack

    from distributed import Client, LocalCluster, as_completed

    with ExitStack() as stack:
        if scheduler == "local":
            # CRITICAL: a worker's heartbeat racing the scheduler's shutdown logs a harmless ERROR traceback;
            # a failing task still raises here, through the futures
            scheduler = stack.enter_context(LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                                         dashboard_address=None, silence_logs=logging.CRITICAL))
        client = stack.enter_context(Client(scheduler))
        futures = client.map(run_sample, [i for i, _ in tasks], [j for _, j in tasks], pure=False)
        bar = _bar(len(futures), progress)
        for _ in as_completed(futures):
            bar.update(1)
        bar.close()
        return client.gather(futures)


def forecast_samples(runs: pd.DataFrame, pairs: pd.DataFrame, observable: str) -> np.ndarray:
    """Forecast samples (n_pairs × n_samples) of `observable` for forecast `pairs`: the measured origin plus
    each sample's model increment from the origin's visit to the target's (NaN where a run diverged)."""
    column = {"iri_m_per_km": "model_iri_m_per_km", "rut_depth_mm": "model_rut_mm"}[observable]
    wide = runs.set_index(KEY + ["visit_date", "sample"])[column].unstack("sample")
    idx = lambda date: pd.MultiIndex.from_arrays([pairs.section_id, pairs.construction_no, pairs[date]])
    target = wide.reindex(idx("target_visit_date")).to_numpy(float)
    origin = wide.reindex(idx("origin_visit_date")).to_numpy(float)
    return pairs.origin_value.to_numpy(float)[:, None] + target - origin


# ---------------------------------------------------------------------------------------------- tables
def priors_table() -> pd.DataFrame:
    """The structure priors (`PRIORS`) as a table: family, quantity, median, log-sd and the 5–95 % range."""
    rows = []
    for family, prior in PRIORS.items():
        for name, (median, sd) in prior.items():
            rows.append({"family": family, "quantity": name, "median": median, "log_sd": sd,
                         "p05": median * np.exp(-1.645 * sd), "p95": median * np.exp(1.645 * sd)})
    return pd.DataFrame(rows)


def assumptions_table(ref: Reference) -> pd.DataFrame:
    """Every assumption of the in-service runs with its value and where it comes from."""
    qc = truck_quarter_car()
    f_body, f_hop = qc.natural_frequencies_hz()
    rows = [
        ("structure", "three layers, uniform along the section; AC thickness measured (sections.csv)", "", "data"),
        ("structure", "base thickness and moduli by family", "see the priors table", "assumed (LTPP ranges)"),
        ("load", "one ESAL = one pass of a 40 kN dual-wheel half axle, as one circle", f"{WHEEL_LOAD_KN:g} kN",
         "AASHTO 80 kN standard axle"),
        ("load", "contact pressure", f"{CONTACT_PRESSURE_MPA:g} MPa", "assumed (package default)"),
        ("traffic", "ESAL/year from KESAL; else trucks/day x 365.25 x ESAL per truck",
         f"{ref.esal_per_truck:.3f} ESAL/truck", "fitted: visits with both (reference folder)"),
        ("traffic", "ESAL/year where a section has none: log-normal of the sections' ESAL/year",
         f"median {number(np.exp(ref.log_esal_mean))}, log-sd {ref.log_esal_sd:.2f}", "reference folder"),
        ("age", "age at the first visit where the construction date is missing",
         f"drawn from {ref.first_visit_ages.size} known ages", "reference folder"),
        ("climate", "air: annual sinusoid about the MAAT with the FI's amplitude; FI = 0: median amplitude",
         f"{ref.default_amplitude_C:.1f} °C", "derived (freezing_index_degC_days)"),
        ("climate", "asphalt temperature at a third of the AC depth", "Witczak (1972)", "equation from memory"),
        ("climate", "stiffness held at the ends of the bitumen model's range", "-10 to 30 °C", "assumed"),
        ("profile", "initial lap realised to the first visit's IRI, S_z ∝ n⁻², periodic",
         f"{SECTION_LENGTH_M:g} m at {PROFILE_SPACING_M:g} m", "LTPP section length"),
        ("vehicle", "linear quarter car, truck half axle", f"body {f_body:.1f} Hz, wheel hop {f_hop:.1f} Hz",
         "assumed (TRUCK)"),
        ("vehicle", "speed", f"{SPEED_KMH:g} km/h", "assumed (highway)"),
        ("damage", "Collop–Cebon set; asphalt-flow stiffening R by the equal-contribution rule",
         f"R = {number(ref.asphalt_stiffening)} (CAPTIF: {number(AsphaltViscousFlow().stiffening)})",
         "package rule, nominal section (field_stiffening)"),
        ("loop", "stations / blocks / modulus nodes", f"{N_STATIONS}, ~{LOOP['block_years']:g} y, factor "
         f"{1 + LOOP['modulus_tolerance']:g}", "time budget"),
    ]
    return pd.DataFrame(rows, columns=["stage", "assumption", "value", "source"])


def rut_growth_at(inputs: list[SectionInputs], stiffening: float, sample: int = 0) -> pd.DataFrame:
    """The loop's rut growth from the first to the last visit of each section in `inputs` (one sample) with
    the asphalt-flow stiffening `stiffening` instead of the field value: how the package's CAPTIF constant
    fares on these roads. Columns section_id, construction_no, rut_growth_mm (NaN where the run diverged)."""
    from dataclasses import replace

    rows = []
    for i in inputs:
        run = run_sample(replace(i, prior=replace(i.prior, asphalt_stiffening=stiffening)), sample)
        rows.append({"section_id": i.section_id, "construction_no": i.construction_no,
                     "rut_growth_mm": float(run.model_rut_mm.iloc[-1] - run.model_rut_mm.iloc[0])})
    return pd.DataFrame(rows)
