"""The wheel-force chapter (book/wheel_forces.ipynb): the SLAVE models against the suspension and damper records,
the identification of the suspension parameters from the record of each wheel path, the recovery check of the
identified parameters against what the generator planted (`planted`, `recovery_rows`, `recovery_over_seeds`),
and the chapter's closing of the loop (steel spring with its initial estimates before, identified after, scored
out of sample). `SECTIONS` says what each section needs; any path names, counts and speeds come from the folder.

Each function takes a loaded data set `d` (`wlppm.data.load`) or results computed from it; figures draw into
a given matplotlib axis and label data with their provenance (`d.label`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from wlppm import spectra
from wlppm.data import synthetic_effects
from wlppm.roughness import dynamic_load_coefficient, iri
from wlppm.study import report
from wlppm.study.report import Section
from wlppm.synthetic.vehicles import rig_truth
from wlppm.validation import LoopClosure, error_table
from wlppm.vehicles import from_parameters, simulate_lap, suspension_from_parameters
from wlppm.vehicles.identify import IdentificationResult, fit_damper, holdout_masks, identify
from wlppm.vehicles.parameters import UNITS, values
from wlppm.vehicles.suspensions import loop_energy

#: the data files the chapter reads, whose provenance it states
FILES = ("vehicles.json", "damper_test.csv", "suspension.csv", "profiles.csv")

#: parameters identified besides the suspension's own when the fit frees the body and the tyre
BODY_AND_TYRE = ("sprung_inertia", "tyre_stiffness")

#: what is identified per fit (masses other than the body, the tyre damping and the geometry stay at their
#: initial estimates). "air" frees the body's inertia and the tyre stiffness too: held at wrong initial
#: estimates they bias the suspension's parameters with residuals that still look like noise (the chapter's
#: recovery check, "air_suspension_only")
FITS = {
    "air": {"names": ("suspension_stiffness", "damping_bump", "damping_rebound", *BODY_AND_TYRE), "ties": {}},
    "air_suspension_only": {"names": ("suspension_stiffness", "damping_bump", "damping_rebound"), "ties": {}},
    "steel": {  # Fancher as the paper used it: one slope, a symmetric constant friction band
        "names": ("leaf_upper_stiffness", "leaf_upper_offset", "leaf_decay_length"),
        "ties": {"leaf_lower_stiffness": ("leaf_upper_stiffness", 1.0),
                 "leaf_lower_offset": ("leaf_upper_offset", -1.0)},
    },
    "steel_load_friction": {  # friction growing with spring load: envelope slopes free
        "names": ("leaf_upper_stiffness", "leaf_lower_stiffness", "leaf_upper_offset", "leaf_decay_length"),
        "ties": {"leaf_lower_offset": ("leaf_upper_offset", -1.0)},
    },
}


def _vehicles_for_every_path(d):
    missing = [wp for wp in d.wheel_paths if wp not in (d.vehicles or {})]
    return f"a `vehicles.json` entry for wheel path(s) {', '.join(missing)}" if missing else None


def _damper_rows(d):
    reason = _vehicles_for_every_path(d)
    if reason:
        return reason
    air = paths_with(d, "air")
    if not any((d.damper_test.wheel_path == wp).any() for wp in air):
        return "`damper_test.csv` rows of a wheel path with the air suspension"
    return None


def _records_and_vehicles(d):
    reason = _vehicles_for_every_path(d)
    if reason:
        return reason
    missing = [wp for wp in d.wheel_paths if not (d.suspension.wheel_path == wp).any()]
    return f"`suspension.csv` rows of wheel path(s) {', '.join(missing)}" if missing else None


def _planted_rig(d):
    reason = _records_and_vehicles(d)
    if reason:
        return reason
    return None if "synthetic" in d.metadata else "a generator's record of what it planted (`metadata.json` synthetic)"


_REC = ("vehicles.json", "suspension.csv")
#: the chapter's sections and what each needs (`wlppm.study.report.section`)
SECTIONS = {
    "vehicles": Section("vehicles", "The SLAVE models", "the parameters of each wheel path's SLAVE, the schematic "
                        "of the model (seed figure 7) and its natural frequencies", files=("vehicles.json",),
                        check=_vehicles_for_every_path),
    "damper": Section("damper", "The damper", "the damper test against the bi-modal damper",
                      files=("vehicles.json", "damper_test.csv"), suspensions=("air",), check=_damper_rows),
    "deflection_air": Section("deflection_air", "Figure 8: the air suspension over one lap", "the recorded and "
                              "modelled deflection of the air suspension (seed figure 8)", files=_REC,
                              suspensions=("air",), check=_records_and_vehicles),
    "deflection_steel": Section("deflection_steel", "Figure 9: the steel suspension over one lap", "the recorded "
                                "and modelled deflection of the steel suspension (seed figure 9)", files=_REC,
                                suspensions=("steel",), check=_records_and_vehicles),
    "records": Section("records", "Wheel forces, DLC, identification and alternatives", "wheel forces and "
                       "their spectra, the dynamic load coefficients, the identified parameters of each path and "
                       "other vehicle sub-models", files=_REC, check=_records_and_vehicles),
    "leaf": Section("leaf", "The leaf spring's hysteresis", "the force-deflection loop of the leaf spring",
                    files=_REC, suspensions=("steel",), check=_records_and_vehicles),
    "divine": Section("divine", "DLC air against steel (DIVINE)", "the ratio of the dynamic load coefficients "
                      "under air and steel, which DIVINE reported as about one half", files=_REC,
                      suspensions=("air", "steel"), check=_records_and_vehicles),
    "recovery": Section("recovery", "Recovery check: identified against planted parameters", "the identified "
                        "parameters against the values the data generator planted, with intervals and coverage",
                        files=_REC, check=_planted_rig),
    "loop": Section("loop", "Closing the loop", "the steel suspension's deflection error before and after "
                    "identification, out of sample", files=_REC, suspensions=("steel",),
                    check=_records_and_vehicles),
}


def paths_with(d, kind: str) -> list:
    """The wheel paths of `d` whose suspension is `kind` ('air', 'steel'), in the folder's order."""
    return [wp for wp in d.wheel_paths if d.path_info(wp).get("suspension") == kind]


def path_inputs(d, wheel_path: str, cycles: int = 0):
    """(elevation_m, spacing_m, speed_kmh) of one wheel path's profile lap in data set `d`."""
    info = d.path_info(wheel_path)
    lap = d.profile(wheel_path, cycles)
    spacing = float(info.get("profile_spacing_m", np.diff(lap.distance_m.to_numpy()).mean()))
    return lap.elevation_mm.to_numpy() / 1e3, spacing, float(info["speed_kmh"])


def recorded_deflection(d, wheel_path: str, n_points: int):
    """The recorded suspension deflection of a wheel path (mm, suspension.csv) at the profile points."""
    if d.suspension is None:
        raise ValueError("the data set has no suspension.csv")
    s = d.suspension[d.suspension.wheel_path == wheel_path].sort_values("distance_m")
    if len(s) != n_points:
        raise ValueError(f"suspension.csv has {len(s)} points for {wheel_path!r}, the profile lap {n_points}")
    return s.suspension_deflection_mm.to_numpy()


def deflection_errors(model_mm, record_mm) -> dict:
    """rmse_mm and correlation (`wlppm.validation.error_table`) and peak_error_mm (largest |model| minus largest
    |record|: negative when the model under-predicts the largest displacements) of two deflection series."""
    a = np.asarray(model_mm, dtype=float)
    b = np.asarray(record_mm, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 3:
        raise ValueError(f"model and recorded deflections must be 1-D and of equal length, got {a.shape}, {b.shape}")
    e = error_table(b, model=a).loc["model"]
    return {"rmse_mm": float(e["rmse"]), "correlation": float(e["correlation"]),
            "peak_error_mm": float(np.max(np.abs(a)) - np.max(np.abs(b)))}


@dataclass
class ScoredIdentification(IdentificationResult):
    """An identification (`wlppm.vehicles.identify.IdentificationResult`) with its deflection errors
    (`deflection_errors`): before (initial estimates) and after over the whole lap, and the same on the points
    not fitted (`test_before`, `test_after`: out of sample; None when every point was fitted)."""

    before: dict | None = None
    after: dict | None = None
    test_before: dict | None = None
    test_after: dict | None = None


def scored(res: IdentificationResult, initial_mm=None) -> ScoredIdentification:
    """`res` with its deflection errors; `initial_mm`: the deflection of the initial estimates that "before"
    refers to (default the lap of `res`'s own start values)."""
    record = res.record_mm
    before = res.lap_before.suspension_deflection_mm if initial_mm is None else np.asarray(initial_mm, float)
    after = res.lap_after.suspension_deflection_mm
    held = None if res.fit_mask is None or res.fit_mask.all() else ~res.fit_mask
    return ScoredIdentification(
        **vars(res), before=deflection_errors(before, record), after=deflection_errors(after, record),
        test_before=None if held is None else deflection_errors(before[held], record[held]),
        test_after=None if held is None else deflection_errors(after[held], record[held]))


def identify_path(d, wheel_path: str, fit: str | None = None, start: dict | None = None,
                  n_blocks: int | None = 2) -> ScoredIdentification:
    """Run the `FITS` entry `fit` (default: the path's suspension kind) on wheel path `wheel_path` of `d`,
    starting from `start` (vehicles.json form; default the data set's vehicles.json entry). The fit uses the
    even-numbered of `n_blocks` alternate blocks of the lap (`holdout_masks`; default: the first half) and
    scores the rest out of sample; `n_blocks=None` fits the whole lap (in sample only)."""
    if d.vehicles is None or wheel_path not in d.vehicles:
        raise ValueError(f"the data set has no vehicles.json entry for wheel path {wheel_path!r}")
    kind = d.path_info(wheel_path)["suspension"]
    spec = FITS[fit or kind]
    y, dx, speed = path_inputs(d, wheel_path)
    record = recorded_deflection(d, wheel_path, y.size)
    params = d.vehicles[wheel_path] if start is None else start
    mask = None if n_blocks is None else holdout_masks(y.size, n_blocks)
    res = identify(params, y, dx, speed, record, spec["names"], ties=spec["ties"], fit_mask=mask)
    initial = None
    if start is not None:  # errors "before" always refer to the data set's initial estimates
        initial = simulate_lap(from_parameters(d.vehicles[wheel_path]), y, dx, speed).suspension_deflection_mm
    return scored(res, initial)


def close_loop(d, result: ScoredIdentification | None = None):
    """Closing of the loop for the wheel-force chapter, on the (first) steel SLAVE of data set `d`: RMSE of the
    suspension deflection with Fancher's leaf spring at its initial estimates (the data of a similar spring
    that started the paper's ad hoc tuning) vs the same spring with stiffness, friction and decay length
    identified from the record, both scored out of sample: on the half of the lap not used for fitting
    (`identify_path` default). `result`: an `identify_path(d, wheel_path, "steel")` already computed, with a
    held-out part."""
    steel = [wp for wp in d.wheel_paths if d.path_info(wp)["suspension"] == "steel"]
    if not steel:
        raise ValueError("close_loop needs a wheel path with a steel suspension in the data set")
    res = result if result is not None else identify_path(d, steel[0], "steel")
    if res.test_after is None:
        raise ValueError("close_loop scores out of sample: pass an identification with a held-out part "
                         "(identify_path(..., n_blocks=2)), not one fitted to the whole lap")
    return LoopClosure(
        chapter="wheel_forces",
        observable=f"suspension deflection, {steel[0]} wheel path (steel leaf spring)",
        metric="RMSE, out of sample (half of the lap not fitted)",
        unit="mm",
        before=res.test_before["rmse_mm"],
        after=res.test_after["rmse_mm"],
        effect="the rig's own leaf-spring stiffness, friction band and decay length (not a similar spring's), "
        "identified by least squares from the suspension-deflection record of the other half of the lap",
        model_before="Fancher leaf spring, initial estimates (vehicles.json)",
        model_after="Fancher leaf spring, parameters identified on half the lap (scipy.optimize.least_squares)",
    )


def kind_of(d, wp):
    return d.path_info(wp)["suspension"]


def plain_glue(glue):
    """put(key, value): `glue` (myst_nb's) a text as it is or a number as a plain Python float."""
    return lambda key, value: glue(key, value if isinstance(value, str) else float(value), display=False)


def setup(d) -> dict:
    """Facts of data set `d` that hold for any folder, as {glue key: value}: the provenance label of each of
    `FILES` present (label_<stem>; "absent" otherwise), the number of wheel paths and the centreline speed
    (km/h) and static wheel load (kN) of metadata.json."""
    facts = {f"label_{f.split('.')[0]}": d.label(f) if f in d.files else "absent" for f in FILES}
    facts["n_paths"] = float(len(d.wheel_paths))
    facts["speed_centre"] = float(d.metadata["speed_kmh"])
    facts["static_load"] = float(d.metadata["static_wheel_load_kN"])
    return facts


def paths_text(d) -> str:
    """One line per wheel path: its suspension and speed (for the page's prose)."""
    return "; ".join(f"{wp}: {kind_of(d, wp)} suspension at {report.number(d.path_info(wp)['speed_kmh'])} km/h"
                     for wp in d.wheel_paths)


def parameter_table(d) -> pd.DataFrame:
    """vehicles.json as a table: one row per parameter, a value column per wheel path, and the sources."""
    rows = {}
    for wp, params in d.vehicles.items():
        for name, e in params.items():
            row = rows.setdefault(name, {"parameter": name, "unit": e["unit"]})
            row[f"{wp} ({kind_of(d, wp)})"] = e["value"]
            row.setdefault("source", e["source"])
    out = pd.DataFrame(list(rows.values())).fillna("")
    return out[[c for c in out.columns if c != "source"] + ["source"]]


def vehicles(d, params=None) -> dict:
    """{wheel path: SLAVE} built from `params` ({path: vehicles.json entry}; default d.vehicles)."""
    params = params or d.vehicles
    return {wp: from_parameters(params[wp]) for wp in d.wheel_paths}


def laps(d, params=None) -> dict:
    """{wheel path: LapResult} of the SLAVE models on the initial profile of each path."""
    out = {}
    for wp, veh in vehicles(d, params).items():
        out[wp] = simulate_lap(veh, *path_inputs(d, wp))
    return out


def record(d, wp) -> pd.DataFrame:
    """The suspension.csv rows of wheel path `wp`, along the path."""
    s = d.suspension
    return s[s.wheel_path == wp].sort_values("distance_m").reset_index(drop=True)


def frequency_table(d, speed_factor: float = 1.0) -> pd.DataFrame:
    """Natural frequencies of the linearised SLAVEs (initial estimates) and the profile wavenumbers (cycle/m)
    that excite them at each path's own speed (times `speed_factor`), n = f / v."""
    rows = []
    for wp, veh in vehicles(d).items():
        f1, f2 = veh.natural_frequencies_hz()
        v = float(d.path_info(wp)["speed_kmh"]) / 3.6 * speed_factor
        rows.append({"wheel path": wp, "suspension": kind_of(d, wp), "body bounce (Hz)": f1, "wheel hop (Hz)": f2,
                     "speed (km/h)": v * 3.6, "body-bounce wavenumber (cycle/m)": f1 / v,
                     "wheel-hop wavenumber (cycle/m)": f2 / v,
                     "static suspension force (kN)": veh.static_suspension_force_N / 1e3})
    return pd.DataFrame(rows)


def legend_below(ax, ncol=2):
    """The legend of `ax` under its x label, off the data (font 9 pt)."""
    ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol, frameon=False)


def plot_deflection(ax, d, wp, modelled: dict):
    """Seed figures 8/9: recorded and modelled suspension deflection over one lap. `modelled`:
    {label: LapResult}."""
    m = record(d, wp)
    ax.plot(m.distance_m, m.suspension_deflection_mm, "k-", lw=1.4, label=f"data ({d.label('suspension.csv')})")
    for (label, lap), style in zip(modelled.items(), ("C3--", "C0-", "C2:")):
        ax.plot(lap.distance_m, lap.suspension_deflection_mm, style, lw=1.1, label=label)
    ax.set_xlabel("distance along the wheel path (m)")
    ax.set_ylabel("suspension deflection (mm, compression +)")
    ax.set_title(f"{wp} wheel path ({kind_of(d, wp)} suspension)")
    legend_below(ax, ncol=3)


def damper_comparison(d, wp):
    """The damper test and the bi-modal model of vehicles.json on the same stroke: (test, model force kN,
    fit of the test, rmse kN of the model)."""
    test = d.damper_test[d.damper_test.wheel_path == wp].sort_values("time_s")
    susp = suspension_from_parameters(d.vehicles[wp], "air")
    rate = np.gradient(test.stroke_mm.to_numpy() / 1e3, test.time_s.to_numpy())
    model = susp.damper_force(rate) / 1e3
    fit = fit_damper(test.time_s, test.stroke_mm, test.force_kN)
    rmse = float(error_table(test.force_kN.to_numpy(), model=model).at["model", "rmse"])
    return test, model, fit, rmse


def plot_damper_loop(ax, d, wp):
    test, model, _, _ = damper_comparison(d, wp)
    ax.plot(test.stroke_mm, test.force_kN, "k.", ms=2, label=f"damper test ({d.label('damper_test.csv')})")
    ax.plot(test.stroke_mm, model, "C3-", lw=1, label="bi-modal damper (vehicles.json)")
    ax.set_xlabel("stroke (mm, compression +)")
    ax.set_ylabel("damper force (kN, compression +)")
    ax.set_title("damper force-displacement loop")
    legend_below(ax, ncol=1)


def leaf_cycle(spring, amplitude_m, n=2000):
    """One steady cycle of a leaf spring driven between -A and +A: (deflection mm, dynamic force kN,
    energy dissipated J = loop area)."""
    t = np.linspace(0, 4, 4 * n + 1)
    delta = amplitude_m * np.sin(2 * np.pi * t)
    force = spring.loop(delta)
    last = t >= 3
    return delta[last] * 1e3, force[last] / 1e3, loop_energy(delta[last], force[last])


def plot_leaf_loop(axes, d, springs: dict, lap):
    """Leaf-spring hysteresis: (left) force against deflection over the steady lap of `lap`; (right) one
    steady cycle at the lap's largest deflection for each of `springs` ({label: suspension}), with the
    envelopes of the first."""
    ax0, ax1 = axes
    ax0.plot(lap.detail["suspension_deflection_mm"], lap.detail["suspension_force_kN"], "C0-", lw=0.5)
    ax0.set_title("over one lap (identified model)")
    amp = float(np.max(np.abs(lap.detail["suspension_deflection_mm"]))) / 1e3
    first = None
    for (label, spring), style in zip(springs.items(), ("C3-", "C0-")):
        x, f, e = leaf_cycle(spring, amp)
        ax1.plot(x, f, style, lw=1.2, label=f"{label}: {e:.1f} J per cycle")
        first = first or spring
    x = np.array([-amp, amp])
    for loading in (True, False):
        ax1.plot(x * 1e3, first.envelope(x, loading) / 1e3, "k:", lw=0.8,
                 label="envelopes (first)" if loading else None)
    ax1.set_title(f"one cycle of ±{amp * 1e3:.1f} mm")
    ax0.set_ylabel("leaf-spring force (kN, total)")
    ax1.set_ylabel("leaf-spring force (kN, dynamic)")
    for ax in axes:
        ax.set_xlabel("deflection (mm, compression +)")
    legend_below(ax1, ncol=1)


def plot_force_history(ax, d, wp, lap, label="SLAVE model"):
    m = record(d, wp)
    ax.plot(m.distance_m, m.wheel_force_kN, "k-", lw=1.2, label=f"data ({d.label('suspension.csv')})")
    ax.plot(lap.distance_m, lap.wheel_force_kN, "C3--", lw=1, label=label)
    ax.set_xlabel("distance along the wheel path (m)")
    ax.set_ylabel("wheel force (kN)")
    ax.set_title(f"{wp} ({kind_of(d, wp)})")
    legend_below(ax, ncol=1)


def force_spectrum(force_kN, spacing_m, speed_kmh):
    """(frequency Hz, one-sided PSD kN^2/Hz) of a periodic wheel-force lap (`wlppm.spectra.periodogram`)."""
    s = spectra.periodogram(np.asarray(force_kN) - np.mean(force_kN), spacing_m)
    v = speed_kmh / 3.6
    return s.wavenumber_cpm * v, s.psd / v


def dominant_frequency(force_kN, spacing_m, speed_kmh) -> float:
    """Frequency (Hz) of the largest ordinate of the wheel-force spectrum."""
    f, g = force_spectrum(force_kN, spacing_m, speed_kmh)
    return float(f[np.argmax(g)])


def plot_force_spectra(ax, d, wp, lap):
    _, dx, speed = path_inputs(d, wp)
    m = record(d, wp)
    for series, style, label in ((m.wheel_force_kN, "k-", f"data ({d.label('suspension.csv')})"),
                                 (lap.wheel_force_kN, "C3--", "SLAVE model")):
        f, g = force_spectrum(series, dx, speed)
        ax.loglog(f, g, style, lw=1, label=label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("wheel-force PSD (kN$^2$/Hz)")
    ax.set_title(f"{wp} ({kind_of(d, wp)})")
    legend_below(ax, ncol=1)


def dlc_table(d, modelled: dict) -> pd.DataFrame:
    rows = []
    for wp in d.wheel_paths:
        m = record(d, wp)
        static = modelled[wp].static_wheel_load_kN
        rows.append({"wheel path": wp, "suspension": kind_of(d, wp),
                     "DLC data": dynamic_load_coefficient(m.wheel_force_kN, static),
                     "DLC model": modelled[wp].dlc})
    return pd.DataFrame(rows)


def iri_table(d, cycles=0) -> pd.DataFrame:
    rows = []
    for wp in d.wheel_paths:
        y, dx, _ = path_inputs(d, wp, cycles)
        rows.append({"wheel path": wp, "IRI open profile (m/km)": iri(y, dx),
                     "IRI closed lap (m/km)": iri(y, dx, periodic=True)})
    return pd.DataFrame(rows)


def deflection_error_table(d, results: dict) -> pd.DataFrame:
    """Deflection errors with the initial estimates and with the identified parameters, per wheel path, over
    the whole lap and (rmse_mm out of sample) on the points not used for fitting.
    `results`: {wheel path: IdentificationResult}."""
    rows = []
    for wp, r in results.items():
        for when, e, t in (("initial estimates", r.before, r.test_before), ("identified", r.after, r.test_after)):
            rows.append({"wheel path": wp, "suspension": kind_of(d, wp), "parameters": when, **e,
                         "rmse_mm out of sample": np.nan if t is None else t["rmse_mm"]})
    return pd.DataFrame(rows)


#: the unit each SI unit of vehicles.json is shown in, with the factor from SI
SHOWN_UNITS = {"N/m": ("kN/m", 1e-3), "N s/m": ("kN s/m", 1e-3), "N": ("kN", 1e-3), "m": ("mm", 1e3)}

#: the generator's counterparts (`wlppm.synthetic.vehicles.rig_truth` keys) of the Fancher parameters: the rig's
#: steel spring follows another law (Bouc-Wen friction growing with the load, on a stiffening spring)
STEEL_COUNTERPARTS = {
    "leaf_upper_stiffness": ("rig_leaf_stiffness", "spring rate at the static position"),
    "leaf_upper_offset": ("rig_leaf_static_friction", "friction force at the static load"),
    "leaf_decay_length": ("rig_leaf_yield_length", "Bouc-Wen yield length"),
}


#: short names of the identified parameters for tables
SHORT_NAMES = {"suspension_stiffness": "air-spring rate", "damping_bump": "bump damping",
               "damping_rebound": "rebound damping", "sprung_inertia": "body inertia about the hinge",
               "tyre_stiffness": "tyre rate", "leaf_upper_stiffness": "leaf envelope slope",
               "leaf_lower_stiffness": "leaf unloading slope", "leaf_upper_offset": "leaf friction band",
               "leaf_decay_length": "leaf decay length"}


def shown(name: str):
    """(meaning, unit shown, factor from SI) of a vehicles.json parameter (`SHORT_NAMES` where there is one)."""
    unit, meaning = UNITS[name]
    meaning = SHORT_NAMES.get(name, meaning)
    u, f = SHOWN_UNITS.get(unit, (unit, 1.0))
    return meaning, u, f


def planted(d, wp) -> dict | None:
    """What the generator planted for the SLAVE of wheel path `wp`: {parameter: (SI value, same law?)}, from
    the folder's metadata (``synthetic.effects.rig_mismatch``) and the generator's rig
    (`wlppm.synthetic.vehicles.rig_truth`); without rig_mismatch the rig is vehicles.json itself. For the
    steel spring under rig_mismatch the Fancher parameters get their `STEEL_COUNTERPARTS` (same law: False).
    None for a folder that no generator wrote (measured data: nothing is planted)."""
    if "synthetic" not in d.metadata:
        return None
    params, kind = d.vehicles[wp], kind_of(d, wp)
    truth = rig_truth(params, kind, synthetic_effects(d).get("rig_mismatch"))
    out = {n: (v, True) for n, v in {**values(params), **truth}.items() if n in UNITS}
    if kind == "steel" and truth:
        out.update({n: (truth[key], False) for n, (key, _) in STEEL_COUNTERPARTS.items()})
    return out


def estimates_table(d, results: dict) -> pd.DataFrame:
    """The identified parameters of each wheel path ({wheel path: IdentificationResult}): initial estimate,
    identified value and 95 % interval (Newey-West), in the units shown (`SHOWN_UNITS`)."""
    rows = []
    for wp, r in results.items():
        for name, e in r.estimates.items():
            meaning, unit, f = shown(name)
            rows.append({"wheel path": f"{wp} ({kind_of(d, wp)})", "parameter": f"{meaning} ({unit})",
                         "initial": values(d.vehicles[wp])[name] * f, "identified": e.value * f,
                         "95 % interval": f"{report.number(e.ci_low * f)} to {report.number(e.ci_high * f)}"})
    return pd.DataFrame(rows)


def recovery_rows(d, fits: dict) -> pd.DataFrame:
    """Recovered against planted (`planted`) for every identified parameter: `fits` {label: (wheel path,
    IdentificationResult)}; one row per parameter and covariance ('fisher', 'hac') with the interval, whether
    it covers the planted value and whether the planted value is of the same law (False: a counterpart)."""
    rows = []
    for label, (wp, r) in fits.items():
        truth = planted(d, wp) or {}
        for cov, estimates in r.intervals.items():
            for name, e in estimates.items():
                value, same = truth.get(name, (np.nan, False))
                meaning, unit, f = shown(name)
                rows.append({"fit": label, "wheel path": wp, "covariance": cov, "name": name,
                             "parameter": f"{meaning} ({unit})", "planted": value * f, "recovered": e.value * f,
                             "low": e.ci_low * f, "high": e.ci_high * f, "covers": bool(e.covers(value)),
                             "same law": same, "recovered / planted": e.value / value})
    return pd.DataFrame(rows)


def recovery_table(rows: pd.DataFrame, fit: str) -> pd.DataFrame:
    """`recovery_rows` of one fit for the page: planted, recovered, and per covariance the 95 % interval as
    text and whether it covers (`recovery_caption` says when the planted values are counterparts)."""
    r = rows[rows.fit == fit]
    out = None
    for cov, label in (("hac", "Newey–West"), ("fisher", "Fisher")):
        c = r[r.covariance == cov].reset_index(drop=True)
        part = pd.DataFrame({f"{label} 95 % interval": [f"{report.number(a)} to {report.number(b)}"
                                                       for a, b in zip(c.low, c.high)],
                             f"{label} covers": np.where(c.covers, "yes", "no")})
        out = c[["parameter", "planted", "recovered"]].join(part) if out is None else out.join(part)
    return out


def recovery_caption(rows: pd.DataFrame, fit: str) -> str:
    """The caption of `recovery_table`: the fit, and whether its planted values are of another law."""
    other = not rows[rows.fit == fit]["same law"].all()
    return (f"Recovery check of the identified parameters (fit: {fit}): planted against recovered, with the 95 % "
            "intervals and whether they cover the planted value"
            + (" (planted: counterparts in the rig's other friction law)" if other else ""))


def rig_planted(d) -> bool:
    """Whether a generator wrote `d` with a rig that differs from its vehicles.json (``rig_mismatch``)."""
    return "synthetic" in d.metadata and "rig_mismatch" in synthetic_effects(d)


def _covering(rows, fit, cov):
    r = rows[(rows.fit == fit) & (rows.covariance == cov)]
    return f"{int(r.covers.sum())} of {len(r)}"


def recovery_prose(d, rows: pd.DataFrame) -> str:
    """What the recovery tables of `recovery_rows` show, in words with their numbers."""
    fits = list(dict.fromkeys(rows.fit))
    out = []
    if "air, suspension only" in fits and rig_planted(d):
        only = rows[(rows.fit == "air, suspension only") & (rows.covariance == "hac")]
        out.append(
            "Held at their initial estimates, the body's inertia and the tyre rate bias the suspension's "
            "parameters (fit \"air, suspension only\", as the paper tuned them): recovered over planted "
            + ", ".join(report.number(x) for x in only["recovered / planted"])
            + f"; {_covering(rows, 'air, suspension only', 'hac')} Newey–West intervals and "
            f"{_covering(rows, 'air, suspension only', 'fisher')} Fisher intervals cover the planted values. "
            "The residuals of that fit look like noise (its RMSE is the noise level), so no covariance can widen "
            "the interval enough: the miss is a bias from a fixed parameter, not noise. Freed, the five air "
            f"parameters give wider intervals, and {_covering(rows, 'air', 'hac')} (Newey–West) and "
            f"{_covering(rows, 'air', 'fisher')} (Fisher) cover.")
    elif "air" in fits:
        out.append(f"The generator planted the rig of `vehicles.json` itself; {_covering(rows, 'air', 'hac')} "
                   f"Newey–West and {_covering(rows, 'air', 'fisher')} Fisher intervals of the air fit cover it.")
    if "air" in fits:
        out.append(
            "`tests/test_study_wheel_forces.py` checks the coverage of the five-parameter intervals against the "
            "planted rig over folders the generator writes at six other seeds (a new profile, damper test and "
            "noise each): at least 25 of 30, the binomial 1 % quantile of a 95 % coverage. Over more seeds they "
            "cover a little less often than 95 %, Newey–West (whose own variance estimate is noisier) less "
            "than Fisher: read them as slightly narrow.")
    if "steel" in fits and rig_planted(d):
        out.append("The steel rows are counterparts in another law, not truths: their misses are the friction "
                   "law's, which the closing of the loop below is about.")
    return " ".join(out)


def recovery_over_seeds(seeds, fit: str = "air", effects=("rig_mismatch",), workdir=None) -> pd.DataFrame:
    """`recovery_rows` of the `fit` of the air SLAVE on folders written by the generator at each seed (only
    the construction and vehicle parts: a new profile, rig and noise per seed), one block of rows per seed
    (column ``seed``). The coverage of the intervals over seeds is the check of their honesty."""
    import tempfile

    from wlppm import data, synthetic

    out = []
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for seed in seeds:
            folder = synthetic.write_dataset(f"{tmp}/{seed}", seed=int(seed), effects=list(effects),
                                             parts=("construction", "vehicles"))
            d = data.load(folder)
            wp = paths_with(d, "air")[0]
            rows = recovery_rows(d, {fit: (wp, identify_path(d, wp, fit))})
            out.append(rows.assign(seed=int(seed)))
    return pd.concat(out, ignore_index=True)


def mismatch_table(d, modelled: dict, damper_rmse_kN: float) -> pd.DataFrame:
    """What the SLAVE models with the initial estimates predict, what the data show, and the error."""
    rows = []
    dlc = dlc_table(d, modelled).set_index("wheel path")
    for wp in d.wheel_paths:
        m = record(d, wp).suspension_deflection_mm.to_numpy()
        lap = modelled[wp]
        e = deflection_errors(lap.suspension_deflection_mm, m)
        k = kind_of(d, wp)
        rows += [
            {"quantity": f"RMS suspension deflection, {wp} ({k})", "unit": "mm",
             "model": float(np.std(lap.suspension_deflection_mm)), "data": float(np.std(m))},
            {"quantity": f"largest |deflection|, {wp} ({k})", "unit": "mm",
             "model": float(np.max(np.abs(lap.suspension_deflection_mm))), "data": float(np.max(np.abs(m)))},
            {"quantity": f"DLC, {wp} ({k})", "unit": "-", "model": dlc.loc[wp, "DLC model"],
             "data": dlc.loc[wp, "DLC data"]},
        ]
        rows[-3]["rmse of the lap"] = e["rmse_mm"]
    air = [wp for wp in d.wheel_paths if kind_of(d, wp) == "air"]
    steel = [wp for wp in d.wheel_paths if kind_of(d, wp) == "steel"]
    if air and steel:
        rows.append({"quantity": "DLC air / DLC steel (DIVINE: about 0.5)", "unit": "-",
                     "model": dlc.loc[air[0], "DLC model"] / dlc.loc[steel[0], "DLC model"],
                     "data": dlc.loc[air[0], "DLC data"] / dlc.loc[steel[0], "DLC data"]})
    rows.append({"quantity": "damper force, bi-modal model vs damper test (RMSE)", "unit": "kN",
                 "model": np.nan, "data": np.nan, "rmse of the lap": damper_rmse_kN})
    out = pd.DataFrame(rows)
    out["error"] = out["model"] - out["data"]
    return out[["quantity", "unit", "model", "data", "error", "rmse of the lap"]]


def alternatives_table(d, results: dict) -> pd.DataFrame:
    """Deflection errors and DLC of alternative vehicle sub-models on each wheel path: the SLAVE with the
    initial estimates and identified, the kinetically equivalent quarter car (the Collop-Cebon default),
    and for air the SLAVE with a linear damper at the mean of the bump and rebound rates."""
    rows = []
    for wp in d.wheel_paths:
        y, dx, speed = path_inputs(d, wp)
        m = recorded_deflection(d, wp, y.size)
        params = d.vehicles[wp]
        models = {
            "SLAVE, initial estimates": from_parameters(params),
            "SLAVE, identified": from_parameters(results[wp].params) if wp in results else None,
            "quarter car, initial estimates": from_parameters(params, "quarter_car"),
        }
        if kind_of(d, wp) == "air":
            models["SLAVE, linear damper (mean rate)"] = from_parameters(params, suspension="linear")
        for name, veh in models.items():
            if veh is None:
                continue
            lap = simulate_lap(veh, y, dx, speed)
            rows.append({"wheel path": wp, "suspension": kind_of(d, wp), "model": name,
                         **deflection_errors(lap.suspension_deflection_mm, m), "DLC": lap.dlc})
    return pd.DataFrame(rows)


def plot_slave_schematic(ax, veh):
    """The hinged-arm geometry of the SLAVE model (seed figure 7 as modelled here), to scale along the arm."""
    from matplotlib.patches import Circle

    g = veh.geometry
    big_l, l_w, l_s, l_c = g["L"], g["l"], g["l_s"], g["l_c"]
    xb, xs, xc, xw = big_l, big_l + l_s, big_l + l_c, big_l + l_w
    body_y, arm_y = 0.55, 0.0
    ax.plot([0, xb], [body_y, body_y], "k-", lw=3)  # unit, from hinge A to pivot B (drawn above the arm)
    ax.plot([xb, xb], [body_y, arm_y], "k-", lw=3)
    ax.plot([xb, xw + 0.05], [body_y, body_y], "k-", lw=3)
    ax.plot([xb, xw], [arm_y, arm_y], "C0-", lw=4)  # unsprung arm
    zz = np.linspace(arm_y, body_y, 9)
    ax.plot(xs + 0.03 * np.where(np.arange(9) % 2, 1, -1) * (np.arange(9) % 8 > 0), zz, "C3-", lw=1.5)
    ax.add_patch(Circle((xw, arm_y - 0.22), 0.2, fill=False, lw=2))
    ax.plot([xw - 0.3, xw + 0.3], [arm_y - 0.43, arm_y - 0.43], "k-", lw=1)
    ax.plot(xc, arm_y, "C0o", ms=8)
    ax.plot([0, xb], [body_y, arm_y], "ko", ms=7, mfc="w")
    ax.annotate("A", (0, body_y + 0.08), ha="center", fontsize=11)
    ax.annotate("B", (xb - 0.06, arm_y + 0.06), ha="right", fontsize=11)
    for x0, x1, y, label in ((0, xb, 0.85, "$L$"), (xb, xs, -0.6, "$l_s$"), (xb, xc, -0.75, "$l_c$"),
                             (xb, xw, -0.9, "$l$")):
        ax.annotate("", (x1, y), (x0, y), arrowprops={"arrowstyle": "<->", "lw": 0.8})
        ax.annotate(label, ((x0 + x1) / 2, y + 0.03), ha="center", fontsize=10)
    ax.annotate(r"$\theta$: whole unit about A", (0.05, 0.3), fontsize=9)
    ax.annotate(r"$\varphi$: arm about B, relative to the unit", (xb - 0.2, -0.25), fontsize=9, ha="right")
    ax.annotate("suspension", (xs + 0.06, 0.3), fontsize=9, color="C3")
    ax.annotate("tyre $k_t$, $c_t$", (xw + 0.25, arm_y - 0.3), fontsize=9)
    ax.set_xlim(-0.2, xw + 0.7)
    ax.set_ylim(-1.0, 1.0)
    ax.set_aspect("equal")
    ax.axis("off")


# ------------------------------------------------------------------------------------------------ the page
def identify_all(d) -> dict:
    """{wheel path: `identify_path` with the path's default fit} for every wheel path of `d`."""
    return {wp: identify_path(d, wp) for wp in d.wheel_paths}


def parameter_view(d) -> pd.DataFrame:
    """`parameter_table` for the page: parameters in words with the units shown, a value column per wheel
    path and the basis of each value in a word or two (assumed, reconstructed estimate, ...)."""
    rows = []
    for _, row in parameter_table(d).iterrows():
        name = row["parameter"]
        meaning, unit, f = (UNITS[name][1], *shown(name)[1:]) if name in UNITS else (name, row["unit"], 1.0)
        if row["unit"] == "kN":
            f = 1.0
        src = str(row["source"])
        basis = ("assumed" if src.startswith("assumed") else "reconstructed estimate"
                 if src.startswith("reconstructed") else src.split(":")[0][:30])
        out = {"parameter": f"{meaning} ({unit})"}
        for wp in d.vehicles:
            col = f"{wp} ({kind_of(d, wp)})"
            out[col] = row[col] * f if isinstance(row.get(col), (int, float)) else np.nan
        out["basis"] = basis
        rows.append(out)
    return pd.DataFrame(rows)


NOT_RUN = "not run on this folder"


def glance_rows(d, results: dict, recovery: pd.DataFrame | None, dlc: pd.DataFrame | None,
                loop: LoopClosure | None) -> list:
    """The chapter's rows of the results at a glance (`wlppm.study.report.glance`): seed figures 8 and 9,
    the DIVINE ratio of DLCs and the closing of the loop; a row whose section did not run says so."""
    series = d.label("suspension.csv") if "suspension.csv" in d.files else NOT_RUN
    planted_rig = rig_planted(d)
    rows = []
    for kind, fig, paper in (("air", "Fig. 8", "match reasonably good (no number)"),
                             ("steel", "Fig. 9", "good on detail, larger displacements off (no number)")):
        wp = next((w for w in results if kind_of(d, w) == kind), None)
        row = {"paper figure or section": fig, "quantity": f"{kind} suspension deflection, RMSE out of sample",
               "paper": paper, "series": series}
        if wp is None:
            rows.append({**row, "book": NOT_RUN, "verdict": NOT_RUN})
            continue
        r = results[wp]
        row["book"] = (f"{report.number(r.test_before['rmse_mm'])} → {report.number(r.test_after['rmse_mm'])} mm;"
                       f" peak {report.number(r.test_after['peak_error_mm'], 2)} mm" if r.test_after else NOT_RUN)
        row["verdict"] = "as the paper" if kind == "air" else "same pattern: the largest displacements missed"
        if planted_rig and recovery is not None:
            sub = recovery[(recovery["wheel path"] == wp) & (recovery.covariance == "hac")
                           & (recovery.fit == kind)]
            if kind == "air":
                row["planted by the generator"] = "the rig's air spring, damping, body inertia and tyre"
                row["recovered against the truth"] = f"{int(sub.covers.sum())} of {len(sub)} 95 % intervals cover"
            else:
                row["planted by the generator"] = "Bouc-Wen friction growing with load (the model: Fancher)"
                row["recovered against the truth"] = "another law: counterparts only, " + \
                    f"{int(sub.covers.sum())} of {len(sub)} intervals cover"
        rows.append(row)
    row = {"paper figure or section": "DIVINE (section 4.3)", "quantity": "DLC air / DLC steel",
           "paper": "about 0.5", "series": series}
    if dlc is None or not (paths_with(d, "air") and paths_with(d, "steel")):
        rows.append({**row, "book": NOT_RUN, "verdict": NOT_RUN})
    else:
        ratio = dlc_ratio(d, dlc)
        row["book"] = f"{report.number(ratio['data'], 2)} records, {report.number(ratio['model'], 2)} model"
        row["verdict"] = "same direction" if ratio["data"] < 1 else "opposite direction"
        if planted_rig:
            row["planted by the generator"] = "no target: follows from the planted rig"
        rows.append(row)
    row = {"paper figure or section": "Fig. 9 (loop)", "quantity": "steel deflection RMSE out of sample",
           "paper": "hand tuning could not improve it", "series": series}
    if loop is None:
        rows.append({**row, "book": NOT_RUN, "verdict": NOT_RUN})
    else:
        rows.append({**row, "book": f"{report.number(loop.before)} → {report.number(loop.after)} mm",
                     "verdict": "identification improves it" if loop.after < loop.before else "no improvement"})
    return rows


def loop_table(loop: LoopClosure) -> pd.DataFrame:
    """A loop record as two columns (what, value): narrow enough for the page."""
    rows = [("observable", loop.observable), ("metric", f"{loop.metric} ({loop.unit})"),
            ("model before", loop.model_before), ("model after", loop.model_after),
            ("error before", report.number(loop.before)), ("error after", report.number(loop.after)),
            ("error ratio after/before", report.number(loop.after / loop.before if loop.before else np.nan))]
    return pd.DataFrame(rows, columns=["", "closing of the loop"])


def dlc_ratio(d, dlc: pd.DataFrame) -> dict:
    """{'data', 'model'}: DLC of the first air path over that of the first steel path (`dlc_table` rows)."""
    t = dlc.set_index("wheel path")
    air, steel = paths_with(d, "air")[0], paths_with(d, "steel")[0]
    return {k: float(t.loc[air, f"DLC {k}"] / t.loc[steel, f"DLC {k}"]) for k in ("data", "model")}


# ------------------------------------------------------------------------------------------------ exercises
def exercise_quarter_car(d, wp) -> dict:
    """Exercise 1: the kinetically equivalent quarter car of the SLAVE of `wp` (masses seen at the wheel,
    lever ratio r, so the suspension rate at the wheel is r^2 k_s) and its undamped natural frequencies (Hz)
    as the model computes them (eigenvalues of the linearised vehicle)."""
    params = d.vehicles[wp]
    v = values(params)
    qc = from_parameters(params, "quarter_car")
    f1, f2 = qc.natural_frequencies_hz()
    k_s = qc.suspension.linear_stiffness
    return {"sprung_mass_kg": qc.sprung_mass, "unsprung_mass_kg": qc.unsprung_mass, "lever_ratio": qc.lever_ratio,
            "suspension_rate_at_wheel_N_per_m": qc.lever_ratio ** 2 * k_s,
            "tyre_stiffness_N_per_m": v["tyre_stiffness"],
            "bounce_hz": float(f1), "hop_hz": float(f2)}


def exercise_wavelength(d, wp) -> dict:
    """Exercise 2: the profile wavelength (m) that excites the wheel hop of `wp` at the path's speed and at
    twice that speed (from the chapter's `frequency_table`)."""
    row = frequency_table(d).set_index("wheel path").loc[wp]
    lam = 1.0 / row["wheel-hop wavenumber (cycle/m)"]
    return {"speed_kmh": float(row["speed (km/h)"]), "hop_hz": float(row["wheel hop (Hz)"]),
            "wavelength_m": float(lam), "wavelength_double_speed_m": float(1.0 / frequency_table(
                d, speed_factor=2.0).set_index("wheel path").loc[wp, "wheel-hop wavenumber (cycle/m)"])}


def exercise_fixed_body(d, recovery: pd.DataFrame) -> dict:
    """Exercise 3: with the body's inertia and the tyre held at their initial estimates, the air SLAVE's
    recovered/planted ratio of each suspension parameter, against the rig's planted inertia factor."""
    r = recovery[(recovery.fit == "air, suspension only") & (recovery.covariance == "hac")].set_index("name")
    mis = synthetic_effects(d)["rig_mismatch"]
    return {"inertia_factor": float(mis["inertia_factor"]), "tyre_factor": float(mis["tyre_stiffness_factor"]),
            **{f"ratio_{n}": float(r.loc[n, "recovered / planted"]) for n in r.index},
            "covers": int(r.covers.sum()), "n": len(r)}
