"""The whole-life loop: a chain of named, replaceable sub-models run over the load cycles of a test.

In the spirit of pvlib's ``ModelChain``: `WholeLifeModel` holds one attribute per stage of the Collop–Cebon
framework (seed paper, figure 1) and runs them in a fixed order. Every stage spec is resolved once, at
construction, by one resolver (`resolve_stage`): None (the stage's default), a built-in name
(`stage_registries`), a ``"module:attribute"`` string (imported), a class (instantiated without arguments) or an
object/callable of the stage's form, so swapping one sub-model touches nothing else.

Stages, their forms and defaults:

* ``construction`` — ``f(d, wheel_path, seed) -> (stations_df, elevation_m)``: the stations (thicknesses,
  back-calculated moduli) and the initial lap profile of a wheel path; built in `CONSTRUCTIONS` (default
  ``"measured"``).
* ``vehicle`` — ``f(d, wheel_path) -> lap`` with ``lap(elevation_m, spacing_m, speed_kmh)`` returning an
  object with ``distance_m`` and ``wheel_force_kN``; built in: ``"static"`` (the static wheel load everywhere)
  and every name of ``wlppm.vehicles.VEHICLES`` (`named_vehicle`: built from vehicles.json, run with
  ``wlppm.vehicles.simulate_lap``; ``named_vehicle(name, parameters_of=path)`` runs another path's vehicle).
  Default: ``"captif_slave"`` when the folder has vehicles.json, else ``"static"`` (`default_vehicle`).
* ``response`` — an object with ``.linear`` and ``.station_influence(stations_df, wheel_force_kN,
  contact_pressure_MPa, x_m) -> dict`` (`wlppm.state.INFLUENCE_KEYS`, arrays n_stations × n_x, tension
  positive; x_m the distance of the wheel from the station) or a factory of one; built in
  ``wlppm.response.MODELS`` (default ``"layered_elastic"``).
* ``damage`` — one spec or a sequence of them, each a `wlppm.damage.DamageModel` (an object with ``.step``) or
  a factory of one; built in `wlppm.damage.MODELS` (default the Collop–Cebon set `wlppm.damage.COLLOP_CEBON`).
* ``environment`` — an environment (``.state(cycles, loading_time_s)`` and ``.temperature``) or
  ``f(d) -> environment``; built in `wlppm.environment.ENVIRONMENTS` (default ``"measured"``, constant 20 °C
  without temperature.csv). Its stiffness factor is the one asphalt stiffness curve of the loop
  (`wlppm.environment.MixStiffness`), read at the block's temperature and at the loading time of the path's
  wheel (contact length / speed).
* ``update`` — ``f(state) -> None`` that updates ``state.elevation_m`` and ``state.asphalt_factor`` in place
  from the damage; built in ``"collop_cebon"`` (`collop_cebon_update`, the default).

**Resolution.** Loads and damage are computed at the points of a `DamageGrid`: by default the profile's points
(``resolution="profile"``: 0.24 / 0.26 m at CAPTIF, finer than the 0.9–1.0 m wavelength of the SLAVEs' wheel
hop), or the measurement stations (``"station"``: 0.96 / 1.04 m, which aliases the wheel hop to 7–12 m), or a
uniform spacing in m. The structure reaches the points by periodic linear interpolation of the layer
thicknesses and moduli between the stations (``carry="properties"``, the default), and the linear response is
solved at every point (per unit force, on the modulus nodes below): each point's response is then that of a
pavement, the structure is continuous (no steps between stations that would excite the vehicle at the station
spacing, which is close to the wheel-hop wavelength), exact at the stations, and nothing wider than the
station spacing is smoothed. The cheaper ``carry="response"`` solves at the stations only and interpolates the
influence lines; at CAPTIF's station-to-station variability (moduli changing by a factor 2 from one station to
the next) that differs from the response of the interpolated structure by a median 2.5 % and up to 36 % in
the peak asphalt strain midway between stations (`tests/test_model_resolution.py`), so it is offered only for
speed. The wheel force reaches the wheel positions round each point by band-limited (trigonometric)
interpolation of the lap's force record, as the vehicle simulation treats the road. The rut of the points
drops the profile directly (profile resolution) or through periodic linear interpolation (a coarser grid);
nothing is smoothed. A non-linear response is solved at the points themselves (the point's own force).

The output tables: ``points`` at the damage points; ``stations`` one row per measurement station and epoch with
the values of the point nearest the station (exactly the station at CAPTIF, whose stations are every fourth
profile point), so the tables that the residuals and in-service studies read keep their form.

The iteration is over *fixed* blocks of load cycles: the union of ``n_iterations`` equal blocks and the
measurement epochs of the data (so every epoch is an output). Inside a block the loads are constant and each
permanent-deformation law is integrated exactly (strain hardening), so the block size only limits how often the
feedback (profile → dynamic forces, damage and temperature → moduli → strains) is refreshed.

Reuse (the computational budget): a linear response is evaluated per unit wheel force and scaled by the dynamic
force; it is evaluated only at asphalt-modulus factors on a geometric grid (step ``modulus_tolerance``) and
interpolated in log-modulus between them, so temperature and damage change the strains without a new solve per
iteration. The vehicle is re-simulated only when the profile changed by more than ``profile_tolerance_mm``
(warm-started from its previous lap). A non-linear response (``.linear`` False) is evaluated at each point's
own dynamic force and reused until a point's force or asphalt modulus moves by more than `NONLINEAR_TOLERANCE`;
with the seasonal temperature that is most blocks, so such a run is much slower (minutes with
``"stress_dependent"``).
"""

from __future__ import annotations

import importlib
import sys
import warnings
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pandas as pd
from scipy import signal

from wlppm import damage as damage_models
from wlppm import environment as environment_models
from wlppm import response as response_models
from wlppm import vehicles
from wlppm.damage.base import DamageModel, PassLoads
from wlppm.damage.fatigue import crack_fraction, stiffness_ratio
from wlppm.data import STATION_PROPERTIES
from wlppm.defaults import DEFAULT_CONTACT_PRESSURE_MPA, contact_radius_m, wheel_loading_time_s
from wlppm.roughness import iri
from wlppm.state import INFLUENCE_KEYS


#: CAPTIF measurement epochs (seed §3): every 10 000 cycles to 100 000, then every 100 000
def captif_epochs(total_cycles=1_700_000):
    early = np.arange(0, min(100_000, total_cycles) + 1, 10_000)
    late = np.arange(200_000, total_cycles + 1, 100_000)
    return np.unique(np.concatenate([early, late, [total_cycles]])).astype(int)


# --------------------------------------------------------------------------------------- construction
def measured_construction(d, wheel_path, seed=0):
    """The stations and the initial (cycles = 0) profile of the data folder, as they are."""
    stations = d.stations_of(wheel_path)
    lap = d.profile(wheel_path, 0)
    return stations, lap["elevation_mm"].to_numpy(float) / 1000.0


def nominal_construction(d, wheel_path, seed=0):
    """A uniform pavement: the nominal layer thicknesses and the median back-calculated moduli at every station
    (the design assumption of no construction variability), with the measured initial profile."""
    stations, elevation = measured_construction(d, wheel_path, seed)
    stations = stations.copy()
    nominal = d.metadata["nominal_thickness_mm"]
    stations["asphalt_thickness_mm"] = float(nominal["asphalt"])
    stations["basecourse_thickness_mm"] = float(nominal["basecourse"])
    for col in ("asphalt_modulus_MPa", "basecourse_modulus_MPa", "subgrade_modulus_MPa"):
        stations[col] = float(np.median(stations[col]))
    return stations, elevation


CONSTRUCTIONS = {"measured": measured_construction, "nominal": nominal_construction}


# --------------------------------------------------------------------------------------------- vehicles
@dataclass
class StaticLap:
    """The lap of a vehicle stage without dynamics: the distance of each profile point and its wheel force."""

    distance_m: np.ndarray
    wheel_force_kN: np.ndarray


def static_vehicle(d, wheel_path):
    """No dynamics: the static wheel load at every point of the lap."""
    load = float(d.metadata["static_wheel_load_kN"])

    def lap(elevation_m, spacing_m, speed_kmh):
        n = len(elevation_m)
        return StaticLap(np.arange(n) * spacing_m, np.full(n, load))

    return lap


def named_vehicle(name, parameters_of=None):
    """The vehicle stage of model `name` of `wlppm.vehicles.VEHICLES`: factory(d, wheel_path) building the
    vehicle from vehicles.json and running it with `wlppm.vehicles.simulate_lap`, each lap warm-started from the
    path's previous one (same answer within the simulation's tolerances, fewer laps to the steady state).

    ``parameters_of``: the wheel path whose vehicles.json entry (its SLAVE) is used, default the path being run;
    e.g. ``named_vehicle("captif_slave", parameters_of="outer")`` runs the outer path's (steel) SLAVE on whichever
    path it is given, on that path's structure and at its speed."""
    def factory(d, wheel_path):
        source = wheel_path if parameters_of is None else parameters_of
        if d.vehicles is None or source not in d.vehicles:
            raise ValueError(f"vehicle model {name!r} needs vehicles.json with wheel path {source!r}; "
                             "use vehicle='static' for a folder without it")
        vehicle = vehicles.from_parameters(d.vehicles[source], model=name)
        last = []

        def lap(elevation_m, spacing_m, speed_kmh):
            out = vehicles.simulate_lap(vehicle, elevation_m, spacing_m, speed_kmh, start=last[-1] if last else None)
            last[:] = [out]
            return out
        return lap
    return factory


def default_vehicle(d) -> str:
    """The vehicle stage when none is given: the CAPTIF SLAVE when the folder has vehicles.json, else the static
    wheel load."""
    return "captif_slave" if getattr(d, "vehicles", None) else "static"


# ------------------------------------------------------------------------------------ stage resolution
#: what each stage's spec must resolve to (for the error message of a spec that does not)
STAGE_FORMS = {
    "construction": "f(d, wheel_path, seed) -> (stations, elevation_m)",
    "vehicle": "f(d, wheel_path) -> lap(elevation_m, spacing_m, speed_kmh)",
    "response": "response model (an object with .station_influence) or a factory of one",
    "damage": "damage sub-model (an object with .step, e.g. a wlppm.damage.DamageModel) or a factory of one",
    "environment": "environment (an object with .state(cycles, loading_time_s) and .temperature) "
                   "or f(d) -> environment",
    "update": "f(state) -> None",
}


def import_spec(text: str):
    """The object a ``"module:attribute"`` string names (ValueError saying why it cannot be imported)."""
    module, _, attr = text.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"cannot import {text!r}: {err}") from None
    return obj


def _accept(stage, obj, d):
    """`obj` as the stage's object, or None if it has not the stage's form."""
    if stage == "response":
        obj = obj if hasattr(obj, "station_influence") or not callable(obj) else obj()
        return obj if hasattr(obj, "station_influence") else None
    if stage == "damage":
        obj = obj if hasattr(obj, "step") or not callable(obj) else obj()
        return obj if hasattr(obj, "step") else None
    if stage == "environment":
        obj = obj if hasattr(obj, "state") or not callable(obj) else obj(d)
        return obj if hasattr(obj, "state") and hasattr(obj, "temperature") else None
    return obj if callable(obj) else None


def resolve_stage(stage: str, spec, registry: dict, d=None):
    """One stage of the loop from its spec, the same way for every stage (as pvlib's ``ModelChain`` does): a
    name of `registry`, a ``"module:attribute"`` string (imported), a class (instantiated without arguments),
    or an object/callable of the stage's form (`STAGE_FORMS`; a factory is called: without arguments for the
    response and damage stages, with the data `d` for the environment). None is resolved by the caller (the
    stage's default). ValueError naming the stage for an unknown name or a spec of the wrong form."""
    if isinstance(spec, str):
        if ":" in spec:
            spec = import_spec(spec)
        elif spec in registry:
            spec = registry[spec]
        else:
            raise ValueError(f"unknown {stage} {spec!r}; known: {', '.join(registry)}, or module:attribute")
    if isinstance(spec, type):
        spec = spec()
    out = _accept(stage, spec, d)
    if out is None:
        raise ValueError(f"{stage}: {spec!r} is not a {STAGE_FORMS[stage]}")
    return out


def stage_registries(stiffness_loss="exponential") -> dict:
    """The built-in names of every stage: {stage: {name: spec}}."""
    return {
        "construction": dict(CONSTRUCTIONS),
        "vehicle": {"static": static_vehicle, **{name: named_vehicle(name) for name in vehicles.VEHICLES}},
        "response": dict(response_models.MODELS),
        "damage": dict(damage_models.MODELS),
        "environment": {name: partial(environment_models.from_data, name=name)
                        for name in environment_models.ENVIRONMENTS},
        "update": {"collop_cebon": partial(collop_cebon_update, stiffness_loss=stiffness_loss)},
    }


def _spec_name(spec) -> str:
    """How a stage spec is reported in `WholeLifeResult.models`: the name or module:attribute given, else the
    object's name."""
    return spec if isinstance(spec, str) else getattr(spec, "__name__", type(spec).__name__)


def resolve_damage(spec, registry) -> list:
    """The damage stage: one spec or a sequence of them (each as `resolve_stage`), with distinct names."""
    items = (spec,) if isinstance(spec, str) or not isinstance(spec, (list, tuple)) else spec
    out = [resolve_stage("damage", item, registry) for item in items]
    names = [m.name for m in out]
    if len(set(names)) != len(names):
        raise ValueError(f"damage sub-models must have distinct names, got {names}")
    return out


# ------------------------------------------------------------------------------------------- damage grid
#: the named resolutions of the damage grid (besides a spacing in m)
RESOLUTIONS = ("profile", "station")
#: how the structure reaches the damage points: the properties interpolated and the response solved at every
#: point, or the response solved at the stations and interpolated
CARRY = ("properties", "response")


@dataclass(frozen=True)
class DamageGrid:
    """The points at which a wheel path's loads and damage are computed, and how the stations reach them.

    ``positions_m`` distances round the lap (ascending); ``spacing_m`` the length each point stands for (lap
    length / points); ``label`` the resolution as recorded in the output tables ("profile", "station" or the
    spacing, e.g. "0.1 m"); ``lo``, ``hi``, ``weight`` the stations either side of each point and the weight of
    ``hi`` in the periodic linear interpolation (0 at a station); ``station_point`` the point nearest each
    station, where the station table takes its values."""

    positions_m: np.ndarray
    spacing_m: float
    label: str
    lo: np.ndarray
    hi: np.ndarray
    weight: np.ndarray
    station_point: np.ndarray

    @property
    def n_points(self) -> int:
        return len(self.positions_m)

    @property
    def at_stations(self) -> bool:
        """True when every point is a station (no interpolation)."""
        return bool(np.all(self.weight == 0) and np.array_equal(self.lo, self.hi))

    def carry(self, values) -> np.ndarray:
        """Per-station `values` (first axis) at the points, by the periodic linear interpolation."""
        v = np.asarray(values, float)
        w = self.weight.reshape((-1,) + (1,) * (v.ndim - 1))
        return (1.0 - w) * v[self.lo] + w * v[self.hi]


def damage_grid(resolution, chainage_m, profile_spacing_m, n_profile) -> DamageGrid:
    """The `DamageGrid` of a wheel path whose stations are at `chainage_m` and whose lap has `n_profile` profile
    points at `profile_spacing_m`: `resolution` "profile" (the profile's points), "station" (the stations) or a
    spacing in m (the nearest spacing that divides the lap)."""
    chain = np.asarray(chainage_m, float)
    length = n_profile * float(profile_spacing_m)
    if isinstance(resolution, str):
        if resolution not in RESOLUTIONS:
            raise ValueError(f"resolution must be one of {RESOLUTIONS} or a spacing in m, got {resolution!r}")
        x = chain.copy() if resolution == "station" else np.arange(n_profile) * float(profile_spacing_m)
        label = resolution
    else:
        step = float(resolution)
        if not np.isfinite(step) or step <= 0 or step > length:
            raise ValueError(f"resolution as a spacing must be in (0, {length:g}] m, got {resolution!r}")
        n = max(int(round(length / step)), 1)
        x, label = np.arange(n) * (length / n), f"{length / n:.4g} m"
    lo, hi, weight = _bracketing(chain, x, length)
    gap = np.abs(((chain[:, None] - x[None, :]) + length / 2) % length - length / 2)
    return DamageGrid(x, length / len(x), label, lo, hi, weight, np.argmin(gap, axis=1))


def _bracketing(chain, x, length):
    """(lo, hi, weight of hi): the stations either side of each position round a lap of `length`."""
    order = np.argsort(chain, kind="stable")
    c = chain[order]
    n = len(c)
    i = (np.searchsorted(c, x % length, side="right") - 1) % n
    j = (i + 1) % n
    gap = (c[j] - c[i]) % length
    gap = np.where(gap > 0, gap, length)
    weight = np.where(np.isclose(x, c[i]), 0.0, ((x - c[i]) % length) / gap)
    hi = np.where(weight == 0, i, j)
    return order[i], order[hi], weight


# ----------------------------------------------------------------------------------------------- state
@dataclass
class PathState:
    """Everything the loop carries between blocks for one wheel path. Per-point arrays are on the damage grid
    (`grid`); ``points`` holds the structure carried to those points (the columns of stations.csv)."""

    wheel_path: str
    stations: pd.DataFrame  #: as built (base moduli)
    elevation0_m: np.ndarray  #: initial lap profile
    elevation_m: np.ndarray  #: current lap profile
    spacing_m: float
    speed_kmh: float
    grid: DamageGrid | None = None
    points: pd.DataFrame | None = None  #: the structure at the damage points
    cycles: float = 0.0
    asphalt_factor: np.ndarray | None = None  #: current asphalt modulus / as-built modulus (per point)
    damage_states: dict = field(default_factory=dict)
    model_deformation_mm: dict = field(default_factory=dict)  #: deformation sub-model → cumulative, per point
    layer_of: dict = field(default_factory=dict)  #: deformation sub-model → its layer
    damage_index: dict = field(default_factory=dict)  #: fatigue sub-model name → per-point Miner sum
    bottom_up: list = field(default_factory=list)  #: the fatigue sub-models that crack from the bottom
    environment_factor: float = 1.0  #: asphalt stiffness factor of the environment for the current block

    @property
    def n_points(self) -> int:
        return len(self.asphalt_factor)

    @property
    def deformation_mm(self) -> dict:
        """Layer → cumulative permanent deformation (mm, per point), summed over the layer's sub-models."""
        out: dict = {}
        for name, value in self.model_deformation_mm.items():
            out[self.layer_of[name]] = out.get(self.layer_of[name], 0) + value
        return out

    @property
    def rut_mm(self) -> np.ndarray:
        """Surface rut = the sum of the permanent deformation of every layer (mm, positive downwards)."""
        if not self.model_deformation_mm:
            return np.zeros(self.n_points)
        return np.sum(list(self.model_deformation_mm.values()), axis=0)


def collop_cebon_update(state: PathState, stiffness_loss="exponential"):
    """The Collop–Cebon update: the surface profile drops by the local permanent deformation and the asphalt
    modulus follows the temperature and the fatigue damage (`wlppm.damage.fatigue.stiffness_ratio`).

    The rut of the damage points is the drop of the profile at the same points (profile resolution) or is
    interpolated periodically and linearly to the profile's points (a coarser grid); it is not smoothed: the
    influence lines already spread each pass's load over the layers, so the rut has no sharper features than
    the loads that made it."""
    n = len(state.elevation0_m)
    x = np.arange(n) * state.spacing_m
    grid_x = state.grid.positions_m
    rut = state.rut_mm
    if len(grid_x) == n and np.allclose(grid_x, x):
        drop_m = rut / 1000.0
    else:
        drop_m = np.interp(x, grid_x, rut, period=n * state.spacing_m) / 1000.0
    state.elevation_m = state.elevation0_m - drop_m
    # the stiffness follows the bottom-up fatigue of the layer; top-down cracks stay at the surface
    d_bottom = [state.damage_index[name] for name in state.bottom_up]
    d = np.max(d_bottom, axis=0) if d_bottom else np.zeros(state.n_points)
    state.asphalt_factor = state.environment_factor * stiffness_ratio(d, form=stiffness_loss)


# -------------------------------------------------------------------------------------- response cache
class ResponseCache:
    """Influence arrays of a *linear* response model per unit wheel force, evaluated at asphalt-modulus factors
    f_k = (1 + tol)^k and interpolated per station linearly in log f between the two nodes that bracket it.

    A node is evaluated only at the offsets x ≥ 0: the response to a
    static circular load is symmetric in the offset, so the x < 0 half is mirrored. With the default tol = 0.5
    the interpolation error midway between nodes is below 0.5 % for the asphalt-bottom strain and 2 % for the
    surface strain (measured on the Odemark model)."""

    #: stations per call of the response model (a model may set its own ``batch_size``, e.g. one that solves
    #: each distinct structure once and gains nothing from small batches)
    BATCH = 20

    def __init__(self, model, stations, x_m, contact_pressure_MPa, reference_force_kN, tolerance=0.5):
        self.model, self.stations, self.x_m = model, stations, np.asarray(x_m, float)
        self.pressure, self.force = float(contact_pressure_MPa), float(reference_force_kN)
        if not tolerance > 0:
            raise ValueError("modulus_tolerance must be > 0")
        self.step = np.log1p(tolerance)
        self.half, self.mirror = np.unique(np.round(np.abs(self.x_m), 9), return_inverse=True)
        self.nodes: dict[int, dict] = {}
        self.done: dict[int, np.ndarray] = {}
        self.evaluations = 0

    def _node(self, k, rows):
        """Node k (n_stations, n_keys, n_half) for (at least) the stations `rows`: a node first needed by any
        station is evaluated for every station of the path, in batches of at most `BATCH` (fewer, larger calls
        of the response model; the layered solver is slower per station in much larger batches)."""
        n = len(self.stations)
        if k not in self.nodes:
            self.nodes[k] = np.full((n, len(INFLUENCE_KEYS), len(self.half)), np.nan)
            self.done[k] = np.zeros(n, bool)
        if (rows & ~self.done[k]).any():
            todo = np.flatnonzero(~self.done[k])
            batch = int(getattr(self.model, "batch_size", None) or self.BATCH)
            for part in np.array_split(todo, -(-len(todo) // batch)):
                st = self.stations.iloc[part].copy()
                st["asphalt_modulus_MPa"] = st["asphalt_modulus_MPa"] * np.exp(k * self.step)
                out = self.model.station_influence(st, self.force, self.pressure, self.half)
                self.nodes[k][part] = np.stack([np.broadcast_to(np.asarray(out[key], float), (len(part), len(
                    self.half))) for key in INFLUENCE_KEYS], axis=1) / self.force
                self.evaluations += 1
            self.done[k][todo] = True
        return self.nodes[k]

    def __call__(self, asphalt_factor, rows=None, weight=None):
        """Influence arrays (per unit force) of station ``rows[i]`` at asphalt-modulus factor
        ``asphalt_factor[i]``, for every i (default: station i at factor i). With ``rows`` of shape (2, n) and
        ``weight`` (n,): (1 − weight) × the first row's arrays + weight × the second's (the interpolation of the
        damage points between their stations)."""
        f = np.asarray(asphalt_factor, float)
        identity = rows is None and len(f) == len(self.stations)  # station i at factor i: no row gather
        rows = np.arange(len(f)) if rows is None else np.asarray(rows, int)
        rows = rows.reshape(-1, len(f))
        u = np.log(f) / self.step
        k0 = np.floor(u).astype(int)
        w = (u - k0)[:, None, None]
        out = np.zeros((len(f), len(INFLUENCE_KEYS), len(self.half)))
        mix = None if rows.shape[0] == 1 else [1.0 - np.asarray(weight, float), np.asarray(weight, float)]
        for k in np.unique(k0):
            sel = k0 == k
            every = bool(sel.all())
            need = np.zeros(len(self.stations), bool)
            need[rows[:, sel].ravel()] = True
            lo, hi = self._node(int(k), need), self._node(int(k) + 1, need)
            ws = w if every else w[sel]
            # the sum over the rows in order, added to zeros: bit for bit the same as accumulating into `out`
            total = None
            for i, r in enumerate(rows if every else rows[:, sel]):
                a, b = (lo, hi) if identity and every else (lo[r], hi[r])
                term = (1 - ws) * a + ws * b
                if mix is not None:
                    term = (mix[i] if every else mix[i][sel])[:, None, None] * term
                total = term if total is None else total + term
            if every:
                out = np.add(total, 0.0, out=total)  # 0 + x (a signed zero comes out +0, as in `out += x`)
            else:
                out[sel] += total
        out = np.take(out, self.mirror, axis=2)
        return {key: out[:, i] for i, key in enumerate(INFLUENCE_KEYS)}


def wheel_offsets(contact_radius_m, half_length_m, nodes_per_panel=5):
    """Wheel offsets x (m, symmetric about 0) at which the influence lines are evaluated, and the quadrature
    weights (m) of ∫ g(x) dx over [−half_length, half_length]: composite Gauss–Lobatto panels with breaks at
    0, a, 2a, 4a (a the contact radius) and the half length.

    Why: the deviator under the tyre changes sign within a few centimetres of the contact edge r = a, and the
    net deviator impulse that drives the asphalt's viscous flow is a small difference of its compressive and
    tensile lobes (a few per cent of either), so a uniform 0.08–0.1 m grid misses it by a factor of about 3;
    panels that break at the edge integrate it to about 0.05 % with as many points (17), and include x = 0,
    where the vertical responses peak."""
    a, half = float(contact_radius_m), float(half_length_m)
    if not (a > 0 and half > 0):
        raise ValueError("contact radius and influence half length must be > 0")
    breaks = np.array([0.0] + [b for b in (a, 2 * a, 4 * a) if b < half] + [half])
    n = int(nodes_per_panel)
    coef = np.zeros(n)
    coef[-1] = 1.0
    t = np.concatenate([[-1.0], np.sort(np.polynomial.legendre.legroots(np.polynomial.legendre.legder(coef))), [1.0]])
    w = 2.0 / (n * (n - 1) * np.polynomial.legendre.legval(t, coef) ** 2)
    lo, hi = breaks[:-1, None], breaks[1:, None]
    x = (lo + (t + 1) / 2 * (hi - lo)).ravel()
    wx = (w * (hi - lo) / 2).ravel()
    half_x, inverse = np.unique(np.round(x, 12), return_inverse=True)
    half_w = np.bincount(inverse, weights=wx)
    return (np.concatenate([-half_x[:0:-1], half_x]),
            np.concatenate([half_w[:0:-1], [2 * half_w[0]], half_w[1:]]))


def pass_loads(influence, force_kN, x_m, speed_kmh, structure, asphalt_modulus_MPa, scale_by_force=True,
               weights=None):
    """Loads of one pass at each row (station or damage point) from the influence arrays (per unit force if
    `scale_by_force`) and the wheel force at each (row, wheel offset) `force_kN` (n_rows × n_x); `structure`
    holds each row's thicknesses and basecourse modulus (the columns of stations.csv). The deviator impulse is
    Σ weights · σ_d(x) / v (`weights` from `wheel_offsets`; default the trapezoid rule on `x_m`)."""
    f = force_kN if scale_by_force else 1.0
    hist = {k: influence[k] * f for k in INFLUENCE_KEYS}
    v = speed_kmh / 3.6
    mid = np.argmin(np.abs(x_m))
    n = len(structure)
    if weights is None:
        weights = np.trapezoid(np.eye(len(x_m)), x_m, axis=1)
    return PassLoads(
        asphalt_bottom_strain=np.maximum(hist["asphalt_bottom_strain_x"].max(axis=1), 0.0),
        asphalt_surface_strain=np.maximum(hist["asphalt_surface_strain_x"].max(axis=1), 0.0),
        deviator_impulse_MPa_s=hist["asphalt_mid_deviator_stress_MPa"] @ np.asarray(weights, float) / v,
        basecourse_strain_z=np.maximum(-hist["basecourse_mid_strain_z"].min(axis=1), 0.0),
        subgrade_strain_z=np.maximum(-hist["subgrade_top_strain_z"].min(axis=1), 0.0),
        subgrade_stress_z_MPa=np.maximum(-hist["subgrade_top_stress_z_MPa"].min(axis=1), 0.0),
        wheel_force_kN=np.asarray(force_kN, float)[:, mid] * np.ones(n),
        asphalt_thickness_mm=structure["asphalt_thickness_mm"].to_numpy(float),
        basecourse_thickness_mm=structure["basecourse_thickness_mm"].to_numpy(float),
        asphalt_modulus_MPa=np.asarray(asphalt_modulus_MPa, float),
        basecourse_modulus_MPa=structure["basecourse_modulus_MPa"].to_numpy(float),
    )


def lap_force_at(lap, positions_m, lap_length_m, node_spacing_m=0.01):
    """Wheel force (kN) of a lap at any `positions_m` round it. A force record at equally spaced points is
    interpolated band-limited (the trigonometric interpolation of the periodic record, as the vehicle
    simulation treats the road) onto nodes at most `node_spacing_m` apart, then linearly between those nodes
    (an amplitude error below 0.05 % at 1 cycle/m); any other record linearly. Never negative."""
    dist = np.asarray(lap.distance_m, float)
    force = np.asarray(lap.wheel_force_kN, float) * np.ones(len(dist))
    n = len(dist)
    if n > 2 and np.allclose(np.diff(dist), lap_length_m / n):
        m = n * max(1, int(np.ceil(lap_length_m / n / node_spacing_m)))
        force = signal.resample(force, m)
        dist = dist[0] + np.arange(m) * (lap_length_m / m)
    return np.maximum(np.interp(positions_m, dist, force, period=lap_length_m), 0.0)


# ---------------------------------------------------------------------------------------------- result
@dataclass
class WholeLifeResult:
    """Tidy result tables of a whole-life run.

    ``points``: at the damage points (`DamageGrid`), wheel_path, point, distance_m, cycles, rut_depth_mm,
    rut_<layer>_mm, <fatigue>_damage, crack_length_m (+ per initiation; each point stands for its spacing),
    asphalt_modulus_MPa, wheel_force_kN (the force when the wheel is over the point), the peak strains
    (microstrain) and resolution. ``stations``: the same columns, with station and chainage_m instead of point
    and distance_m, one row per measurement station and epoch, taken from the point nearest the station (its
    crack length is the cracked fraction there times the station spacing). ``paths``: wheel_path, suspension,
    cycles, iri_m_km, mean/max rut and cracked length over the points, mean fatigue damage, dlc (σ/mean of the
    lap's wheel force), unconverged_laps (running count of vehicle laps without a periodic steady state),
    asphalt_temperature_C, resolution and damage_spacing_m. ``profiles``: wheel_path, cycles, distance_m,
    elevation_mm (and resolution) at every output epoch. ``blocks`` (at the stations) and ``point_blocks`` (at
    the points): per wheel path the list of (cycles_before, n_cycles, PassLoads, EnvironmentState) that drove
    the damage laws, so a damage law can be re-integrated on the same loads (`reintegrate`); the damage laws act
    point by point, so re-integrating on ``blocks`` gives the station values of re-integrating on
    ``point_blocks``."""

    stations: pd.DataFrame
    paths: pd.DataFrame
    profiles: pd.DataFrame
    blocks: dict
    models: dict
    response_evaluations: int = 0
    vehicle_simulations: int = 0
    points: pd.DataFrame | None = None
    point_blocks: dict | None = None
    resolution: dict = field(default_factory=dict)  #: wheel path → label of its damage grid

    @property
    def unconverged_laps(self) -> int:
        """Vehicle laps (of `vehicle_simulations`) that reached no periodic steady state, all wheel paths; the
        per-path running count is the ``unconverged_laps`` column of ``paths``."""
        if "unconverged_laps" not in self.paths:
            return 0
        return int(self.paths.groupby("wheel_path").unconverged_laps.max().sum())

    def at(self, cycles, table="stations") -> pd.DataFrame:
        """The station (or ``table="points"``) table at the output epoch nearest `cycles`."""
        df = getattr(self, table)
        epochs = np.unique(df.cycles)
        c = epochs[np.argmin(np.abs(epochs - cycles))]
        return df[df.cycles == c]


def reintegrate(model: DamageModel, blocks, key="station") -> pd.DataFrame:
    """Run one damage law over the recorded loads of a result (`WholeLifeResult.blocks`, or ``point_blocks``
    with ``key="point"``) without the feedback of its own deformation on the loads: rows wheel_path, `key`,
    cycles (every block end), value (deformation mm or damage)."""
    paths, rows, cycles, values = [], [], [], []
    for wp, history in blocks.items():
        n = history[0][2].n_stations
        state = model.initial_state(n)
        for before, n_cycles, loads, env in history:
            res = model.step(state, loads, n_cycles, before, env)
            state = res.state
            values.append(res.deformation_mm if model.kind == "deformation" else res.damage)
            cycles.append(np.full(n, int(round(before + n_cycles))))
            rows.append(np.arange(n))
            paths.append(np.full(n, wp, dtype=object))
    return pd.DataFrame({"wheel_path": np.concatenate(paths), key: np.concatenate(rows),
                         "cycles": np.concatenate(cycles), "value": np.concatenate(values)})


# ----------------------------------------------------------------------------------------------- model
class WholeLifeModel:
    """The Collop–Cebon whole-life model as a chain of replaceable sub-models (see the module docstring).

    Parameters beyond the stages: ``resolution`` (the damage grid: "profile", the default, "station" or a
    spacing in m) and ``carry`` ("properties", the default, or "response"; see the module docstring),
    ``contact_pressure_MPa`` (tyre contact pressure, assumed 0.7 MPa
    for the wide-base single tyre; the contact radius follows from the static load), ``n_iterations`` (equal
    blocks, in addition to the measurement epochs), ``influence_half_length_m`` (wheel offsets either side of a
    point at which the response is evaluated), ``modulus_tolerance`` and ``profile_tolerance_mm`` (reuse,
    above), ``stiffness_loss`` ("exponential" or "linear"), ``response_cache`` (a dict shared by several models
    on the same data so that they reuse each other's response evaluations), ``roughness`` (``f(elevation_m,
    spacing_m)`` in m/km, default ``wlppm.roughness.iri``), ``seed`` (passed to the construction stage; the rest
    of the loop is deterministic), ``progress`` (tqdm bar; None: only on a terminal), ``wheel_paths`` (default
    all of the data's).
    """

    def __init__(self, d, construction=None, vehicle=None, response=None, damage=None, environment=None,
                 update=None, *, resolution="profile", carry="properties",
                 contact_pressure_MPa=DEFAULT_CONTACT_PRESSURE_MPA, n_iterations=50, influence_half_length_m=1.2,
                 modulus_tolerance=0.5, profile_tolerance_mm=0.25, stiffness_loss="exponential", seed=0,
                 progress=None, wheel_paths=None, roughness=None, response_cache=None):
        self.d = d
        specs = {"construction": "measured", "vehicle": default_vehicle(d), "response": "layered_elastic",
                 "environment": "measured", "update": "collop_cebon"}
        given = {"construction": construction, "vehicle": vehicle, "response": response,
                 "environment": environment, "update": update}
        specs |= {stage: spec for stage, spec in given.items() if spec is not None}
        registries = stage_registries(stiffness_loss)
        self.construction, self.vehicle, self.response, self.environment, self.update = (
            resolve_stage(stage, specs[stage], registries[stage], d) for stage in
            ("construction", "vehicle", "response", "environment", "update"))
        self.damage = resolve_damage(damage_models.COLLOP_CEBON if damage is None else damage, registries["damage"])
        if n_iterations < 1:
            raise ValueError("n_iterations must be >= 1")
        if isinstance(resolution, str) and resolution not in RESOLUTIONS:
            raise ValueError(f"resolution must be one of {RESOLUTIONS} or a spacing in m, got {resolution!r}")
        if carry not in CARRY:
            raise ValueError(f"carry must be one of {CARRY}, got {carry!r}")
        self.resolution, self.carry = resolution, carry
        self.contact_pressure_MPa = float(contact_pressure_MPa)
        self.n_iterations = int(n_iterations)
        self.influence_half_length_m = float(influence_half_length_m)
        self.modulus_tolerance = float(modulus_tolerance)
        self.profile_tolerance_mm = float(profile_tolerance_mm)
        self.seed = seed
        self.progress = progress
        self.wheel_paths = list(wheel_paths or d.wheel_paths)
        self.roughness = roughness or iri
        self.response_cache = response_cache
        self.names = {"construction": _spec_name(specs["construction"]), "vehicle": _spec_name(specs["vehicle"]),
                      "response": getattr(self.response, "name", type(self.response).__name__),
                      "damage": [m.name for m in self.damage],
                      "environment": getattr(self.environment, "name", "custom")}

    def _cache(self, wp, stations, x_m, force):
        """The response cache of a wheel path, shared through ``response_cache`` (a dict) between models on the
        same data, response model and settings."""
        key = (self.names["response"], wp, int(pd.util.hash_pandas_object(stations, index=False).sum()),
               tuple(np.round(x_m, 9)), self.contact_pressure_MPa, force, self.modulus_tolerance)
        store = self.response_cache if self.response_cache is not None else {}
        if key not in store:
            store[key] = ResponseCache(self.response, stations, x_m, self.contact_pressure_MPa, force,
                                       self.modulus_tolerance)
        return store[key]

    # ------------------------------------------------------------------------------------------- schedule
    def schedule(self, total_cycles, epochs=None):
        """Block boundaries (cycles) and the output epochs."""
        total = float(total_cycles)
        if not np.isfinite(total) or total <= 0:
            raise ValueError(f"cycles must be > 0, got {total_cycles!r}")
        if epochs is None:
            epochs = self._data_epochs()
        epochs = np.unique(np.concatenate([[0.0], np.asarray(epochs, float), [total]]))
        epochs = epochs[epochs <= total]
        grid = np.linspace(0.0, total, self.n_iterations + 1)
        # load cycles are counts: whole numbers keep a grid point and an epoch from making a sliver block
        return np.unique(np.round(np.concatenate([grid, epochs]))), np.round(epochs)

    def _data_epochs(self):
        if getattr(self.d, "rutting", None) is not None:
            return np.unique(self.d.rutting.cycles.to_numpy(float))
        return captif_epochs(int(self.d.metadata.get("total_load_cycles", 1_700_000)))

    # ------------------------------------------------------------------------------------------------ run
    def run(self, cycles=None, epochs=None) -> WholeLifeResult:
        total = cycles if cycles is not None else self.d.metadata.get("total_load_cycles", 1_700_000)
        bounds, out_epochs = self.schedule(total, epochs)
        bar = None
        use_bar = self.progress if self.progress is not None else _on_terminal()
        if use_bar:
            from tqdm.auto import tqdm
            bar = tqdm(total=(len(bounds) - 1) * len(self.wheel_paths), desc="whole-life", unit="block")
        runs = []
        try:
            for wp in self.wheel_paths:
                run = _PathRun(self, wp)
                for i in range(len(bounds) - 1):
                    run.block(bounds[i], bounds[i + 1], first=i == 0,
                              record=bool(np.any(np.isclose(bounds[i + 1], out_epochs))))
                    if bar is not None:
                        bar.update(1)
                runs.append(run)
        finally:
            if bar is not None:
                bar.close()
        cat = lambda attr: _stack([part for r in runs for part in getattr(r, attr)])  # noqa: E731
        return WholeLifeResult(
            stations=cat("rows"), points=cat("point_rows"), profiles=cat("profile_rows"),
            paths=pd.DataFrame([row for r in runs for row in r.path_rows]),
            blocks={r.wp: r.history for r in runs}, point_blocks={r.wp: r.point_history for r in runs},
            models=dict(self.names), response_evaluations=sum(r.evaluations() for r in runs),
            vehicle_simulations=sum(r.simulations for r in runs),
            resolution={r.wp: r.grid.label for r in runs})


class _PathRun:
    """One wheel path of a `WholeLifeModel` run: the state carried between blocks and the steps of a block
    (environment, modulus and profile update, vehicle lap, loads of a pass, damage), with the output rows."""

    def __init__(self, model: WholeLifeModel, wp: str):
        self.model, self.wp, d = model, wp, model.d
        self.info = d.path_info(wp)
        stations, elevation = model.construction(d, wp, model.seed)
        self.stations = stations = stations.reset_index(drop=True)
        self.spacing = float(self.info["profile_spacing_m"])
        self.speed = float(self.info["speed_kmh"])
        self.lap_length = len(elevation) * self.spacing
        self.chain = stations["chainage_m"].to_numpy(float)
        self.grid = grid = damage_grid(model.resolution, self.chain, self.spacing, len(elevation))
        points = pd.DataFrame({c: grid.carry(stations[c].to_numpy(float)) for c in STATION_PROPERTIES})
        self.state = PathState(wp, stations, np.asarray(elevation, float), np.asarray(elevation, float).copy(),
                               self.spacing, self.speed, grid=grid, points=points,
                               asphalt_factor=np.ones(grid.n_points))
        for m in model.damage:
            self.state.damage_states[m.name] = m.initial_state(grid.n_points)
            if m.kind == "fatigue":
                self.state.damage_index[m.name] = np.zeros(grid.n_points)
                if m.layer != "asphalt_surface":
                    self.state.bottom_up.append(m.name)
        self.lap_fn = model.vehicle(d, wp)
        static = float(d.metadata["static_wheel_load_kN"])
        radius = contact_radius_m(static, model.contact_pressure_MPa)
        self.x_m, self.weights = wheel_offsets(radius, model.influence_half_length_m)
        self.positions = (grid.positions_m[:, None] + self.x_m[None, :]) % self.lap_length
        self.linear = bool(getattr(model.response, "linear", True))
        self.loading_time_s = float(wheel_loading_time_s(static, self.speed, model.contact_pressure_MPa))
        # the linear response is solved at the stations and interpolated, or solved at every point
        self.solve_at_points = model.carry == "properties" and not grid.at_stations
        solved = points if self.solve_at_points else stations
        self.cache = model._cache(wp, solved, self.x_m, static) if self.linear else None
        self._evaluations_before = self.cache.evaluations if self.cache is not None else 0
        self.base_modulus = points["asphalt_modulus_MPa"].to_numpy(float)
        self.rows, self.point_rows, self.path_rows, self.profile_rows = [], [], [], []
        self.history, self.point_history = [], []
        self.last_shape, self.lap, self.force, self.simulations, self.nonlinear_evaluations = None, None, None, 0, 0
        self.last_nonlinear, self.unconverged = None, 0

    def evaluations(self) -> int:
        """Response evaluations of this path (the shared cache's new ones for a linear model)."""
        if self.cache is None:
            return self.nonlinear_evaluations
        return self.nonlinear_evaluations + self.cache.evaluations - self._evaluations_before

    def block(self, c0, c1, first=False, record=False):
        """One block of cycles [c0, c1): environment, update, vehicle, loads, damage; record the outputs at
        the start (`first`) and at its end (`record`)."""
        model, state = self.model, self.state
        n = c1 - c0
        samples = c0 + (np.arange(5) + 0.5) / 5 * n
        env = model.environment.state(samples, loading_time_s=self.loading_time_s)
        state.environment_factor = float(np.mean(env.stiffness_factor))
        model.update(state)
        self._refresh_lap()
        loads = self._pass_loads()
        if first:
            self._record(0.0, loads)
        for m in model.damage:
            res = m.step(state.damage_states[m.name], loads, n, c0, env)
            state.damage_states[m.name] = res.state
            if m.kind == "deformation":
                state.model_deformation_mm[m.name] = res.deformation_mm
                state.layer_of[m.name] = m.layer
            else:
                state.damage_index[m.name] = res.damage
        self.point_history.append((c0, n, loads, env))
        self.history.append((c0, n, loads.take(self.grid.station_point), env))
        state.cycles = c1
        if record:
            model.update(state)
            self._record(c1, loads)

    def _refresh_lap(self):
        """Re-run the vehicle when the profile's shape moved by more than the tolerance (a uniform drop of the
        lap does not change the dynamics); the force at every (point, wheel offset) follows the new lap."""
        elevation = self.state.elevation_m
        shape = elevation - elevation.mean()
        if self.last_shape is None or np.max(np.abs(shape - self.last_shape)) * 1000 > \
                self.model.profile_tolerance_mm:
            self.lap, missed = _lap_recording_convergence(self.lap_fn, elevation, self.spacing, self.speed)
            self.force = lap_force_at(self.lap, self.positions, self.lap_length)
            self.unconverged += missed
            self.last_shape = shape
            self.simulations += 1

    def _pass_loads(self) -> PassLoads:
        """The loads of one pass at every damage point under the current lap's wheel force and asphalt modulus."""
        grid, factor = self.grid, self.state.asphalt_factor
        modulus = self.base_modulus * factor
        if self.linear:
            if self.solve_at_points:
                infl = self.cache(factor)
            else:
                infl = self.cache(factor, rows=grid.lo if grid.at_stations else np.stack([grid.lo, grid.hi]),
                                  weight=grid.weight)
            return pass_loads(infl, self.force, self.x_m, self.speed, self.state.points, modulus,
                              weights=self.weights)
        # a non-linear model: each point's influence lines at its own dynamic force, not scaled; re-evaluated
        # only when a point's force or asphalt modulus moved beyond the tolerances
        f_point = self.force[:, np.argmin(np.abs(self.x_m))]
        last = self.last_nonlinear
        if last is None or _moved(f_point, last[0], NONLINEAR_TOLERANCE) \
                or _moved(modulus, last[1], NONLINEAR_TOLERANCE):
            pts = self.state.points.copy()
            pts["asphalt_modulus_MPa"] = modulus
            infl = self.model.response.station_influence(pts, f_point, self.model.contact_pressure_MPa, self.x_m)
            self.last_nonlinear = (f_point, modulus, infl)
            self.nonlinear_evaluations += 1
        return pass_loads(self.last_nonlinear[2], self.force, self.x_m, self.speed, self.state.points, modulus,
                          scale_by_force=False, weights=self.weights)

    def _values(self, loads) -> dict:
        """The per-point columns of the output tables (without the crack lengths)."""
        state, n = self.state, self.grid.n_points
        return {
            "rut_depth_mm": state.rut_mm,
            **{f"rut_{k}_mm": np.asarray(state.deformation_mm.get(k, np.zeros(n)), float) * np.ones(n)
               for k in sorted({"asphalt", "basecourse", "subgrade", *state.deformation_mm})},
            **{f"{m.name}_damage": state.damage_index.get(m.name, np.zeros(n))
               for m in self.model.damage if m.kind == "fatigue"},
            "asphalt_modulus_MPa": self.base_modulus * state.asphalt_factor,
            "wheel_force_kN": loads.wheel_force_kN,
            "asphalt_bottom_strain_microstrain": loads.asphalt_bottom_strain * 1e6,
            "asphalt_surface_strain_microstrain": loads.asphalt_surface_strain * 1e6,
            "basecourse_strain_microstrain": loads.basecourse_strain_z * 1e6,
            "subgrade_strain_microstrain": loads.subgrade_strain_z * 1e6,
        }

    def _cracks(self, length_m, index=slice(None)):
        """(cracked length, {crack_length_<initiation>_m: ...}) of the fatigue laws at the points `index`, each
        standing for `length_m` of the path."""
        state = self.state
        cracks = {}
        for m in self.model.damage:
            if m.kind == "fatigue":
                col = f"crack_length_{'bottom_up' if m.name in state.bottom_up else 'top_down'}_m"
                cracks[col] = cracks.get(col, 0) + crack_fraction(state.damage_index[m.name][index]) * length_m
        n = len(np.arange(self.grid.n_points)[index])
        return np.minimum(sum(cracks.values()) if cracks else np.zeros(n), length_m), cracks

    def _record(self, cycles, loads):
        """Append the point, station, path and profile rows of the epoch `cycles`."""
        state, grid, wp, c = self.state, self.grid, self.wp, int(round(cycles))
        values = self._values(loads)
        crack, cracks = self._cracks(grid.spacing_m)
        self.point_rows.append({"wheel_path": wp, "point": np.arange(grid.n_points),
                                "distance_m": grid.positions_m, "cycles": c, **values,
                                "crack_length_m": crack, **cracks, "resolution": grid.label})
        at = grid.station_point
        st_crack, st_cracks = self._cracks(float(self.info["station_spacing_m"]), at)
        self.rows.append({"wheel_path": wp, "station": self.stations["station"].to_numpy(),
                          "chainage_m": self.chain, "cycles": c, **{k: v[at] for k, v in values.items()},
                          "crack_length_m": st_crack, **st_cracks, "resolution": grid.label})
        f = np.asarray(self.lap.wheel_force_kN, float)
        self.path_rows.append({
            "wheel_path": wp, "suspension": self.info.get("suspension"), "cycles": c,
            "iri_m_km": float(self.model.roughness(state.elevation_m, self.spacing)),
            "mean_rut_mm": float(state.rut_mm.mean()), "max_rut_mm": float(state.rut_mm.max()),
            "cracked_length_m": float(crack.sum()),
            "mean_fatigue_damage": float(np.mean([state.damage_index[k] for k in state.bottom_up]))
            if state.bottom_up else 0.0,
            "dlc": float(f.std() / f.mean()) if f.mean() > 0 else 0.0,
            "unconverged_laps": self.unconverged,
            "asphalt_temperature_C": float(np.ravel(self.model.environment.temperature(cycles))[0]),
            "resolution": grid.label, "damage_spacing_m": grid.spacing_m})
        self.profile_rows.append({"wheel_path": wp, "cycles": c,
                                  "distance_m": np.arange(len(state.elevation_m)) * self.spacing,
                                  "elevation_mm": state.elevation_m * 1000.0, "resolution": grid.label})


def _stack(parts: list) -> pd.DataFrame:
    """One table from the column dicts of `parts` (arrays of one length per part, or scalars repeated)."""
    out = {}
    for key in parts[0]:
        cols = []
        for part in parts:
            n = max(np.size(v) for v in part.values())
            cols.append(np.broadcast_to(np.asarray(part[key]), (n,)))
        out[key] = np.concatenate(cols)
    return pd.DataFrame(out)


def _lap_recording_convergence(lap_fn, elevation_m, spacing_m, speed_kmh):
    """Run one vehicle lap; a "no periodic steady state" RuntimeWarning of the vehicle simulation (a lap that
    did not converge on a rough late profile) is counted rather than shown. Returns (lap, 0 or 1); any other
    warning is re-issued."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lap = lap_fn(elevation_m, spacing_m, speed_kmh)
    missed = 0
    for w in caught:
        if issubclass(w.category, RuntimeWarning) and "steady state" in str(w.message):
            missed = 1
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return lap, missed


#: relative change of a station's dynamic force or asphalt modulus that makes a non-linear response model be
#: evaluated again (between evaluations its influence lines are reused as they are)
NONLINEAR_TOLERANCE = 0.05


def _moved(new, old, tolerance):
    return bool(np.max(np.abs(np.asarray(new) / np.asarray(old) - 1.0)) > tolerance)


def _on_terminal():
    try:
        get_ipython()  # noqa: F821 - defined in notebooks
        return False
    except NameError:
        return sys.stderr.isatty()
