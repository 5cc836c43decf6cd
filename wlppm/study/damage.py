"""The damage chapter (book/damage.ipynb): the whole-life run against the data — mismatch tables, the
steel/air wear ratio, the rut residual traced by layer, the closing of the rut loop with a granular
permanent-deformation sub-model — and the figures of a whole-life run.

The chapter runs on any folder in the contract: each section that needs an optional file, two wheel paths or a
given suspension is declared in `SECTIONS` (read by the page through `wlppm.study.report.section` and by
``python -m wlppm check``); `ChapterRuns` computes each whole-life run once, when a section first needs it; the
``*_view`` functions render the tables in words and the ``prose_*`` functions the prose of sections that may be
skipped; `glance_rows` and `exercises` give the chapter's results at a glance and the numbers of its exercises.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cached_property

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy.optimize import minimize_scalar, nnls

from wlppm.damage import (COLLOP_CEBON, AsphaltViscousFlow, BottomUpFatigue, GranularTsengLytton, SubgradePowerLaw,
                          TopDownCracking)
from wlppm.damage.fatigue import SHIFT_FACTOR_RANGE, crack_fraction
from wlppm import vehicles
from wlppm.data import synthetic_effects
from wlppm.defaults import DEFAULT_CONTACT_PRESSURE_MPA, contact_radius_m, wheel_loading_time_s
from wlppm.environment import from_data, mix_stiffness_MPa
from wlppm.model import WholeLifeModel, default_vehicle, named_vehicle, reintegrate, wheel_offsets
from wlppm.response import layered_elastic
from wlppm.roughness import iri
from wlppm.study import report
from wlppm.study.observables import whole_life_tables
from wlppm.study.residuals import residual_report
from wlppm.validation import LoopClosure, error_table


KEYS = ["wheel_path", "station", "cycles"]
MISSING = report.MISSING
#: the DIVINE findings (OECD 1998, technical report abstract): pavement wear under the steel suspension at least
#: 15 % faster than under air, and the concentration of dynamic loads for air about half that for steel
DIVINE_WEAR_RATIO = 1.15
DIVINE_CONCENTRATION_RATIO = 0.5
#: expected design life of the CAPTIF pavement under the 98 kN axle (seed paper §3); none of the failure
#: criteria was reached in 1.7 million cycles
DESIGN_LIFE_CYCLES = 450_000


def _need(d, attr, file):
    table = getattr(d, attr, None)
    if table is None:
        raise ValueError(f"this comparison needs {file}, which the data folder {getattr(d, 'path', '')} lacks")
    return table


def effects_note(d) -> str:
    """One paragraph for the chapter's warning: the provenance of rutting.csv and, for a generated folder, the
    effects the generator put in with their parameters, and what recovering them does and does not show."""
    label = d.label("rutting.csv" if getattr(d, "rutting", None) is not None else "profiles.csv")
    effects = synthetic_effects(d)
    if not effects:
        return (f"These data are {label}; metadata.json names no generated effects, so the differences "
                "between model and data below are findings about the pavement.")
    value = lambda v: f"{v:g}" if isinstance(v, (int, float)) else str(v)  # noqa: E731
    listed = "; ".join(f"{name} ({', '.join(f'{k} = {value(v)}' for k, v in (params or {}).items())})"
                       for name, params in effects.items())
    text = (f"These data are {label}: the generator put in these effects, with these parameters: {listed}. "
            "Where the model's residual points at one of them, recovering it checks the method (the trace and the "
            "added sub-model find what was planted); it is not evidence about CAPTIF.")
    base = effects.get("basecourse_compression", {})
    if "steel_factor" in base:
        text += (f" In particular the steel/air wear ratio of the data is imposed: the generator multiplies the "
                 f"steel path's basecourse compression by steel_factor = {base['steel_factor']:g}, a factor that "
                 "no vehicle model can reproduce.")
    return text


def data_facts(d) -> dict:
    """Plain-Python facts of the rut data that the chapter states: provenance label, number of epochs, the
    test's length (millions), the first two wheel paths (path_a, path_b) with their suspensions and final mean
    ruts (rut_a, rut_b, mm), the steel/air ratio of the final rut (wear_data) and `effects_note`."""
    rut = _need(d, "rutting", "rutting.csv")
    epochs = np.unique(rut.cycles)
    final = rut[rut.cycles == epochs[-1]].groupby("wheel_path").rut_depth_mm.mean()
    facts = {"rut_label": d.label("rutting.csv"), "n_epochs": int(len(epochs)),
             "total_cycles_M": float(epochs[-1] / 1e6), "effects_note": effects_note(d)}
    if has_suspensions(d):
        facts["wear_data"] = wear_ratio(rut, d, "rut_depth_mm")
    for key, wp in zip("ab", d.wheel_paths[:2]):
        facts |= {f"path_{key}": str(wp), f"susp_{key}": str(d.path_info(wp).get("suspension", "?")),
                  f"rut_{key}": float(final[wp])}
    return facts


def rut_comparison(d, result) -> pd.DataFrame:
    """The data's and the model's rut depth per (wheel_path, station, cycles) at the epochs of rutting.csv, with
    the modelled deformation of each layer; residual = data − modelled."""
    meas = _need(d, "rutting", "rutting.csv")[KEYS + ["rut_depth_mm"]].rename(columns={"rut_depth_mm": "data"})
    layer_cols = [c for c in result.stations.columns if c.startswith("rut_") and c != "rut_depth_mm"]
    model = result.stations[KEYS + ["rut_depth_mm"] + layer_cols].rename(columns={"rut_depth_mm": "modelled"})
    out = meas.merge(model, on=KEYS, how="inner")
    if out.empty:
        raise ValueError("the model run has none of the measurement epochs of rutting.csv; run it with "
                         "epochs=d.rutting.cycles")
    out["residual"] = out["data"] - out.modelled
    return out.set_index(KEYS).sort_index()


def has_suspensions(d, needed=("air", "steel")) -> bool:
    """Whether folder `d` has a wheel path under each suspension of `needed` (metadata.json)."""
    return set(needed) <= {d.path_info(wp).get("suspension") for wp in d.wheel_paths}


def wear_ratio(table, d, column) -> float:
    """Steel/air ratio of the mean of `column` (e.g. rut depth) at the last epoch of `table`; wheel paths are
    told apart by their suspension in metadata.json."""
    last = table[table.cycles == table.cycles.max()]
    by = {d.path_info(wp).get("suspension"): g[column].mean() for wp, g in last.groupby("wheel_path")}
    if not {"steel", "air"} <= set(by):
        raise ValueError("the wear ratio needs one wheel path with a steel and one with an air suspension")
    return float(by["steel"] / by["air"])


def data_iri(d, roughness=None) -> pd.DataFrame:
    """IRI (m/km) of every profile epoch of the data: wheel_path, cycles, iri_m_km."""
    roughness = iri if roughness is None else roughness
    rows = []
    for (wp, cyc), g in d.profiles.groupby(["wheel_path", "cycles"]):
        g = g.sort_values("distance_m")
        rows.append({"wheel_path": wp, "cycles": int(cyc), "iri_m_km": float(
            roughness(g.elevation_mm.to_numpy(float) / 1000.0, d.path_info(wp)["profile_spacing_m"]))})
    return pd.DataFrame(rows)


def mismatch_table(d, result, name="model") -> pd.DataFrame:
    """What the model predicts against what the data show at the last epoch, per wheel path: mean rut depth,
    rut rate over the second half of the test, IRI, cracked length (and by which initiation), plus the wear
    ratio steel/air against the data's and DIVINE's. Columns: observable, wheel_path, `name` (the model),
    data, error_model_minus_data (in the observable's unit)."""
    rows = []
    rc = rut_comparison(d, result).reset_index()
    last = rc.cycles.max()
    half = rc.cycles.unique()[np.argmin(np.abs(rc.cycles.unique() - last / 2))]
    iri_m = data_iri(d)
    for wp in sorted(rc.wheel_path.unique()):
        g = rc[rc.wheel_path == wp]
        end, mid = g[g.cycles == last], g[g.cycles == half]
        rate = lambda col: (end[col].mean() - mid[col].mean()) / ((last - half) / 1e6)  # noqa: E731
        rows += [("mean rut depth (mm)", wp, end.modelled.mean(), end["data"].mean()),
                 ("rut rate, second half (mm per million cycles)", wp, rate("modelled"), rate("data"))]
        mi = result.paths[(result.paths.wheel_path == wp)]
        di = iri_m[iri_m.wheel_path == wp]
        if len(di):
            rows.append(("IRI at the last profile (m/km)", wp, float(mi.iri_m_km.iloc[-1]),
                         float(di.sort_values("cycles").iri_m_km.iloc[-1])))
        st = result.stations[(result.stations.wheel_path == wp) & (result.stations.cycles == last)]
        if getattr(d, "cracking", None) is not None:
            c = d.cracking[(d.cracking.wheel_path == wp) & (d.cracking.cycles == d.cracking.cycles.max())]
            for ini, col in (("top-down", "crack_length_top_down_m"), ("bottom-up", "crack_length_bottom_up_m")):
                rows.append((f"cracked length, {ini} (m)", wp, float(st[col].sum()) if col in st else 0.0,
                             float(c[c.initiation == ini].crack_length_m.sum())))
    if has_suspensions(d):
        rows.append(("wear ratio steel/air (rut depth)", "both", wear_ratio(rc, d, "modelled"),
                     wear_ratio(rc, d, "data")))
    out = pd.DataFrame(rows, columns=["observable", "wheel_path", name, "data"])
    out["error_model_minus_data"] = out[name] - out["data"]
    return out


def rut_errors(d, runs: dict, cycles_min=0, cycles_max=np.inf) -> pd.DataFrame:
    """`wlppm.validation.error_table` of the rut depth of each named run over the epochs in
    [cycles_min, cycles_max] (the initial epoch, rut 0 by definition, is left out)."""
    preds, values = {}, None
    for name, result in runs.items():
        rc = rut_comparison(d, result)
        c = rc.index.get_level_values("cycles")
        rc = rc[(c > 0) & (c >= cycles_min) & (c <= cycles_max)]
        values = rc["data"] if values is None else values
        preds[name] = rc.modelled
    return error_table(values, **preds)


def rut_errors_by_path(d, runs: dict, cycles_min=0, cycles_max=np.inf) -> pd.DataFrame:
    """`rut_errors` per wheel path: rows (wheel_path, run), with the mean rut of model and data at the last
    epoch in the range; errors are model − data (mm)."""
    out = {}
    for wp in sorted(_need(d, "rutting", "rutting.csv").wheel_path.unique()):
        sub = {}
        for name, result in runs.items():
            rc = rut_comparison(d, result).xs(wp, level="wheel_path")
            c = rc.index.get_level_values("cycles")
            rc = rc[(c > 0) & (c >= cycles_min) & (c <= cycles_max)]
            last = rc[rc.index.get_level_values("cycles") == rc.index.get_level_values("cycles").max()]
            e = error_table(rc["data"], model=rc.modelled).loc["model"]
            sub[name] = {"rmse": float(e["rmse"]), "bias_model_minus_data": float(e["bias"]),
                         "final_rut_model_mm": float(last.modelled.mean()),
                         "final_rut_data_mm": float(last["data"].mean()), "n": int(e["n"])}
        out[wp] = pd.DataFrame(sub).T
    return pd.concat(out, names=["wheel_path", "run"])


def wear_mechanism(d, result, contact_pressure_MPa=DEFAULT_CONTACT_PRESSURE_MPA) -> pd.DataFrame:
    """Why the model's steel and air paths wear differently, per wheel path: speed, loading time of a point
    under the tyre (contact diameter / speed, the contact radius from the static load at
    `contact_pressure_MPa`), mean asphalt modulus, mean DLC of the laps, mean deviator impulse ∫σ_d dt of a
    pass at the first block (what drives the asphalt's viscous flow), and the final mean deformation of each
    layer; the row ``steel/air`` is the ratio of the two paths."""
    rows = {}
    load = float(d.metadata["static_wheel_load_kN"])
    for wp, g in result.stations.groupby("wheel_path"):
        info = d.path_info(wp)
        last = g[g.cycles == g.cycles.max()]
        p = result.paths[result.paths.wheel_path == wp]
        loads = result.blocks[wp][0][2]
        row = {"suspension": info.get("suspension"), "speed_kmh": float(info["speed_kmh"]),
               "loading_time_ms": float(1e3 * wheel_loading_time_s(load, info["speed_kmh"], contact_pressure_MPa)),
               "asphalt_modulus_MPa": float(g.asphalt_modulus_MPa.mean()), "dlc": float(p.dlc.mean()),
               "deviator_impulse_kPa_s": float(np.mean(loads.deviator_impulse_MPa_s) * 1e3)}
        for col in [c for c in last.columns if c.startswith("rut_") and c.endswith("_mm")]:
            row[col] = float(last[col].mean())
        rows[wp] = row
    out = pd.DataFrame(rows).T
    by = {r["suspension"]: r for r in rows.values()}
    if {"steel", "air"} <= set(by):
        out.loc["steel/air"] = {k: (by["steel"][k] / by["air"][k] if by["air"][k] else np.nan)
                                for k in out.columns if k != "suspension"} | {"suspension": "ratio"}
    return out


GAUGE_COLUMNS = ("gauges", "model_strain_at_gauges_microstrain", "gauge_strain_microstrain",
                 "Nf_at_gauges_model", "Nf_at_gauge_strain")


def fatigue_check(d, result, law=None) -> pd.DataFrame:
    """The bottom-up fatigue life at the first epoch, per wheel path, from the model's asphalt-bottom strain
    and, where strains.csv has working ``asphalt_longitudinal`` gauges, from the gauges' strain at those
    stations (same law, same modulus): median strains (microstrain) and median N_f, and the run's lives
    (`fatigue_lives`: first point, 10th percentile, median; cycles) against the design life."""
    law = law or BottomUpFatigue()
    fail = fatigue_lives(result)
    first = result.stations[result.stations.cycles == result.stations.cycles.min()]
    strains = getattr(d, "strains", None)
    shell = lambda e, s: law.cycles_to_failure(_Loads(np.asarray(e) * 1e-6, np.asarray(s)))  # noqa: E731
    rows = {}
    for wp, g in first.groupby("wheel_path"):
        g = g.set_index("station")
        row = {"asphalt_modulus_MPa": float(g.asphalt_modulus_MPa.median()),
               "model_strain_microstrain": float(g.asphalt_bottom_strain_microstrain.median()),
               "model_Nf_median": float(np.median(shell(g.asphalt_bottom_strain_microstrain,
                                                         g.asphalt_modulus_MPa)))}
        if strains is not None:
            gauge = strains[(strains.wheel_path == wp) & (strains.gauge == "asphalt_longitudinal")
                            & (strains.cycles == strains.cycles.min())].dropna(subset=["strain_microstrain"])
            gauge = gauge[gauge.station.isin(g.index)]
            if len(gauge):
                at = g.loc[gauge.station.to_numpy()]
                readings = gauge.strain_microstrain.to_numpy(float)
                row |= {"gauges": int(len(gauge)),
                        "model_strain_at_gauges_microstrain": float(np.median(at.asphalt_bottom_strain_microstrain)),
                        "gauge_strain_microstrain": float(np.median(readings)),
                        "Nf_at_gauges_model": float(np.median(shell(at.asphalt_bottom_strain_microstrain,
                                                                     at.asphalt_modulus_MPa))),
                        "Nf_at_gauge_strain": float(np.median(shell(readings, at.asphalt_modulus_MPa)))}
        for key in GAUGE_COLUMNS:  # NaN (not absent) without working asphalt gauges: the table keeps its shape
            row.setdefault(key, np.nan)
        row |= {key: float(fail.loc[wp, key]) for key in ("life_first_point", "life_p10", "life_median")}
        row["design_life_cycles"] = float(DESIGN_LIFE_CYCLES)
        rows[wp] = row
    return pd.DataFrame(rows).T


@dataclass
class _Loads:  # the two fields of PassLoads a bottom-up fatigue law reads
    asphalt_bottom_strain: np.ndarray
    asphalt_modulus_MPa: np.ndarray


def rut_trace(d, result, seed=0, n_permutations=499) -> dict:
    """The final rut residual of a whole-life run traced to its candidate explanations: the residuals study's
    report (`wlppm.study.residuals.residual_report`) of the observable ``rut_depth`` on the run's tables
    (`wlppm.study.observables.whole_life_tables`), so the candidates are those of ``python -m wlppm
    residuals``: the modelled deformation of each layer, the basecourse compression a Tseng–Lytton law gives on
    the run's loads, the layer thicknesses and moduli, the FWD deflection, the initial profile, and the run's
    wheel force and strains; permutations by rotation round each lap."""
    return residual_report(d, "rut_depth", whole_life_tables(result), seed=seed, n_permutations=n_permutations)


def granular_prediction(blocks, beta_s1, rho_factor, water_content_percent=5.0) -> pd.Series:
    """Basecourse deformation of a Tseng–Lytton law re-integrated on recorded loads, indexed by KEYS."""
    m = GranularTsengLytton(beta_s1=beta_s1, rho_factor=rho_factor, water_content_percent=water_content_percent)
    return reintegrate(m, blocks).set_index(KEYS)["value"]


def fit_rut_models(d, nominal, train_max_cycles, rho_grid=np.logspace(-3, 3, 25), wheel_path=None) -> dict:
    """Fit, on the rut depths of rutting.csv up to `train_max_cycles`, (a) the Collop–Cebon layers with their
    coefficients refitted: rut = c_a·asphalt + c_s·subgrade, and (b) the same plus the Tseng–Lytton basecourse
    law: + β_s1·basecourse(ρ-factor). The layer deformations are those of the nominal run (asphalt flow and the
    subgrade law scale exactly with c_a and c_s; the basecourse law is re-integrated on the nominal run's
    loads), so the fit is a non-negative least squares for each ρ-factor of a grid, refined in log ρ.

    `wheel_path`: fit on that path's stations only (None: every path).
    Returns ``{"collop_cebon": {...}, "granular": {...}}`` with the factors and the training RMSE (mm)."""
    rc = rut_comparison(d, nominal)
    if wheel_path is not None:
        rc = rc[rc.index.get_level_values("wheel_path") == wheel_path]
    c = rc.index.get_level_values("cycles")
    train = rc[(c > 0) & (c <= train_max_cycles)]
    if len(train) < 4:
        raise ValueError(f"too few rut depths in rutting.csv (n={len(train)}) up to {train_max_cycles} cycles to fit")
    y = train["data"].to_numpy()
    base = np.column_stack([train.rut_asphalt_mm, train.rut_subgrade_mm])
    coef, _ = nnls(base, y)
    out = {"collop_cebon": {"asphalt_factor": float(coef[0]), "subgrade_factor": float(coef[1]),
                            "rmse_train_mm": _rmse(y, base @ coef)}}

    def design(log_rho):
        g = granular_prediction(nominal.blocks, 1.0, float(np.exp(log_rho))).reindex(train.index).to_numpy()
        return np.column_stack([base, g])

    def solve(log_rho):
        return nnls(design(log_rho), y)

    costs = [solve(np.log(r))[1] for r in rho_grid]
    i = int(np.argmin(costs))
    lo, hi = np.log(rho_grid[max(i - 1, 0)]), np.log(rho_grid[min(i + 1, len(rho_grid) - 1)])
    best = minimize_scalar(lambda v: solve(v)[1], bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-3}) if hi > lo else None
    log_rho = best.x if best is not None and best.fun <= costs[i] else np.log(rho_grid[i])
    coef, _ = solve(log_rho)
    out["granular"] = {"asphalt_factor": float(coef[0]), "subgrade_factor": float(coef[1]),
                       "beta_s1": float(coef[2]), "rho_factor": float(np.exp(log_rho)),
                       "rmse_train_mm": _rmse(y, design(log_rho) @ coef), "n_train": int(len(y))}
    return out


def _rmse(values, predicted) -> float:
    return float(error_table(values, fit=predicted).at["fit", "rmse"])


def fitted_damage(fit: dict) -> tuple:
    """The damage sub-models of one entry of `fit_rut_models`: the Collop–Cebon laws with their fitted
    factors (a factor 0 drops the law), bottom-up fatigue, and the fitted basecourse law if the entry has one."""
    models = [BottomUpFatigue()]
    if fit["asphalt_factor"] > 0:
        models.append(AsphaltViscousFlow(stiffening=AsphaltViscousFlow().stiffening / fit["asphalt_factor"]))
    if fit["subgrade_factor"] > 0:
        models.append(SubgradePowerLaw(a=SubgradePowerLaw().a * fit["subgrade_factor"]))
    if fit.get("beta_s1", 0) > 0:
        models.append(GranularTsengLytton(beta_s1=fit["beta_s1"], rho_factor=fit["rho_factor"]))
    return tuple(models)


@dataclass
class RutLoop:
    """The closing of the rut loop: the nominal (Collop–Cebon as published) run, the fits, the runs with the
    refitted Collop–Cebon laws (the control: as many fitted constants, no new mechanism) and with the granular
    sub-model added, the error tables on the training and the test epochs, and the `LoopClosure` record."""

    runs: dict
    fit: dict
    train_max_cycles: float
    errors: pd.DataFrame
    closure: object
    errors_by_path: pd.DataFrame = None  # test epochs, per wheel path (`rut_errors_by_path`)

    @property
    def nominal(self):
        return self.runs[PUBLISHED]

    @property
    def with_granular(self):
        return self.runs[GRANULAR]


def _rescaled(result, fit):
    """A copy of a result whose asphalt and subgrade deformations are scaled by the fitted factors."""
    out = copy.copy(result)
    st = result.stations.copy()
    st["rut_asphalt_mm"] *= fit["asphalt_factor"]
    st["rut_subgrade_mm"] *= fit["subgrade_factor"]
    st["rut_depth_mm"] = st[[c for c in st.columns if c.startswith("rut_") and c != "rut_depth_mm"]].sum(axis=1)
    out.stations = st
    return out


PUBLISHED, REFITTED, GRANULAR = "Collop-Cebon as published", "Collop-Cebon refitted", "+ granular basecourse"


def close_rut_loop(d, model_factory, nominal=None, train_fraction=0.5, control=True) -> RutLoop:
    """Fit on the measurement epochs in the first `train_fraction` of the test's cycles, rerun the whole-life
    loop with the fitted sub-models, and compare the rut error on the later epochs.

    ``model_factory(damage) -> WholeLifeModel`` builds the loop with the given damage sub-models (so the caller
    chooses the other stages); ``nominal`` is an existing run of the nominal model on the data's epochs;
    ``control`` also runs the refitted Collop–Cebon laws without the new mechanism."""
    all_epochs = np.unique(_need(d, "rutting", "rutting.csv").cycles)
    epochs = all_epochs[all_epochs > 0]
    train = epochs[epochs <= train_fraction * epochs[-1]] if len(epochs) else epochs
    if len(train) < 2 or len(train) == len(epochs):
        raise ValueError(f"closing the rut loop needs measurement epochs on both sides of {train_fraction} of the "
                         f"test (epochs after the first: {len(epochs)})")
    train_max = float(train[-1])
    runs = {PUBLISHED: nominal if nominal is not None else model_factory(COLLOP_CEBON).run(epochs=all_epochs)}
    fit = fit_rut_models(d, runs[PUBLISHED], train_max)
    if control:
        runs[REFITTED] = model_factory(fitted_damage(fit["collop_cebon"])).run(epochs=all_epochs)
    else:  # the refitted laws on the published run's layer deformations (exact up to the feedback)
        runs[REFITTED] = _rescaled(runs[PUBLISHED], fit["collop_cebon"])
    runs[GRANULAR] = model_factory(fitted_damage(fit["granular"])).run(epochs=all_epochs)
    errors = pd.concat({"train": rut_errors(d, runs, 1, train_max), "test": rut_errors(d, runs, train_max + 1)},
                       names=["epochs"])
    closure = LoopClosure(
        chapter="damage", observable="rut depth",
        metric=f"RMSE on the test epochs, every station of the {' and '.join(map(str, sorted(d.wheel_paths)))} "
               "paths pooled", unit="mm",
        before=float(errors.loc[("test", PUBLISHED), "rmse"]),
        after=float(errors.loc[("test", GRANULAR), "rmse"]),
        effect="basecourse compression (granular permanent deformation)",
        model_before="Collop-Cebon: asphalt viscous flow + subgrade power law",
        model_after="+ Tseng-Lytton basecourse, fitted with the layer coefficients on the first half of the test")
    by_path = rut_errors_by_path(d, runs, train_max + 1)
    return RutLoop(runs, fit, train_max, errors, closure, by_path)


def feedback_table(result) -> pd.DataFrame:
    """How dynamic loads and profile feed back on each other, per wheel path: DLC and IRI at the first and the
    last epoch, and the correlation between the dynamic wheel force at a station at the start and the station's
    rut at the end (a positive value: the heavier-loaded spots rut more)."""
    rows = []
    for wp, g in result.stations.groupby("wheel_path"):
        first, last = g[g.cycles == g.cycles.min()], g[g.cycles == g.cycles.max()]
        p = result.paths[result.paths.wheel_path == wp].sort_values("cycles")
        rows.append({"wheel_path": wp, "suspension": p.suspension.iloc[0], "dlc_first": p.dlc.iloc[0],
                     "dlc_last": p.dlc.iloc[-1], "iri_first_m_km": p.iri_m_km.iloc[0],
                     "iri_last_m_km": p.iri_m_km.iloc[-1],
                     "force_rut_correlation": float(np.corrcoef(first.wheel_force_kN.to_numpy(),
                                                                last.rut_depth_mm.to_numpy())[0, 1])})
    return pd.DataFrame(rows).set_index("wheel_path")


def top_down_check(d, result, shift_factor=1.0) -> pd.DataFrame:
    """The surface-tensile-strain criterion (`wlppm.damage.top_down.TopDownCracking`, uncalibrated) integrated
    on the run's loads, against the observed top-down cracking at the last epoch of cracking.csv, per wheel
    path: observed cracked length, predicted length, and the rank correlation between the predicted damage and
    the observed crack length over the stations."""
    cracks = _need(d, "cracking", "cracking.csv")
    last = cracks.cycles.max()
    td = reintegrate(TopDownCracking(shift_factor=shift_factor), result.blocks)
    td = td[td.cycles == td.cycles.max()].set_index(["wheel_path", "station"]).value
    obs = cracks[cracks.cycles == last].set_index(["wheel_path", "station"])
    rows = []
    for wp in sorted(obs.index.get_level_values(0).unique()):
        o = obs.loc[wp]
        top = o.crack_length_m.where(o.initiation == "top-down", 0.0)
        damage = td.loc[wp].reindex(o.index)
        spacing = d.path_info(wp)["station_spacing_m"]
        rows.append({"wheel_path": wp, "observed_top_down_m": float(top.sum()),
                     "observed_bottom_up_m": float(o.crack_length_m.where(o.initiation == "bottom-up", 0).sum()),
                     "predicted_top_down_m": float((crack_fraction(damage) * spacing).sum()),
                     "rank_correlation": float(pd.Series(damage.to_numpy()).corr(pd.Series(top.to_numpy()),
                                                                                 method="spearman"))})
    return pd.DataFrame(rows).set_index("wheel_path")


# ------------------------------------------------------------------------------ one stiffness curve
def stiffness_table(d, temperatures_C=(9.0, 15.0, 20.0), contact_pressure_MPa=DEFAULT_CONTACT_PRESSURE_MPA):
    """The one asphalt stiffness curve of the loop (`wlppm.environment.MixStiffness`) for data `d`: per
    temperature, the bitumen→mix chain's own level at the FWD loading time (MPa) and the curve anchored at the
    median back-calculated asphalt modulus at the FWD test (the first epoch's temperature and the FWD loading
    time), at the FWD loading time and at each wheel path's wheel loading time (MPa). Attributes: anchor
    modulus, temperature and loading times."""
    env = from_data(d)
    curve = env.stiffness
    anchor = float(np.median(d.stations.asphalt_modulus_MPa))
    load = float(d.metadata["static_wheel_load_kN"])
    times = {wp: float(wheel_loading_time_s(load, d.path_info(wp)["speed_kmh"], contact_pressure_MPa))
             for wp in d.wheel_paths}
    t = np.asarray(temperatures_C, float)
    out = pd.DataFrame({"chain_MPa": mix_stiffness_MPa(t, curve.reference_loading_time_s, **curve.asphalt),
                        "anchored_fwd_MPa": curve.modulus_MPa(anchor, t)}, index=pd.Index(t, name="temperature_C"))
    for wp, lt in times.items():
        out[f"anchored_{wp}_MPa"] = curve.modulus_MPa(anchor, t, lt)
    out.attrs = {"anchor_MPa": anchor, "anchor_temperature_C": curve.reference_temperature_C,
                 "fwd_loading_time_ms": 1e3 * curve.reference_loading_time_s,
                 "loading_time_ms": {wp: 1e3 * v for wp, v in times.items()}}
    return out


def deviator_impulse_by_depth(d, wheel_path, n_depths=5, contact_pressure_MPa=DEFAULT_CONTACT_PRESSURE_MPA,
                              half_length_m=1.2) -> pd.DataFrame:
    """The net deviator impulse ∫σ_d dx (MPa·m) of one static pass at each station of `wheel_path`, layered
    elastic response at the as-built moduli, over the loop's wheel offsets (`wlppm.model.wheel_offsets`): at
    mid-depth of the asphalt (the one-point rule of `wlppm.damage.AsphaltViscousFlow`) and averaged over the
    layer's depth (Gauss–Legendre, `n_depths` points), tension positive (a positive impulse lifts the surface)."""
    st = d.stations_of(wheel_path).reset_index(drop=True)
    load = float(d.metadata["static_wheel_load_kN"])
    x, w = wheel_offsets(contact_radius_m(load, contact_pressure_MPa), half_length_m)
    t, gw = np.polynomial.legendre.leggauss(n_depths)
    h = st.asphalt_thickness_mm.to_numpy(float)[:, None] / 1000.0
    depths = np.hstack([h / 2, (t + 1) / 2 * h])
    r = layered_elastic().respond_stations(st, load, contact_pressure_MPa, x, depths)
    impulse = (r["stress_z_MPa"] - 0.5 * (r["stress_r_MPa"] + r["stress_t_MPa"])) @ w
    return pd.DataFrame({"station": st.station, "mid_depth_MPa_m": impulse[:, 0],
                         "depth_average_MPa_m": impulse[:, 1:] @ (gw / 2)})


# ------------------------------------------------------------------------------------------ fatigue lives
def fatigue_lives(result, column="fatigue_damage", level=1.0) -> pd.DataFrame:
    """Per wheel path, the bottom-up fatigue life of the damage points: the cycles at which each point's Miner
    sum reaches `level`, interpolated linearly between the output epochs and, for a point that has not failed
    by the end, extrapolated at its rate over the last interval; then the life of the first point to fail, the
    10th percentile and the median (cycles), and the share of points whose life is extrapolated."""
    rows = {}
    for wp, g in result.points.groupby("wheel_path"):
        table = g.pivot(index="cycles", columns="point", values=column).sort_index()
        c, dmg = table.index.to_numpy(float), table.to_numpy()
        lives = np.empty(dmg.shape[1])
        for j in range(dmg.shape[1]):
            k = int(np.argmax(dmg[:, j] >= level)) if np.any(dmg[:, j] >= level) else -1
            if k > 0:
                lives[j] = np.interp(level, dmg[k - 1:k + 1, j], c[k - 1:k + 1])
            elif k == 0:
                lives[j] = c[0]
            else:
                rate = (dmg[-1, j] - dmg[-2, j]) / (c[-1] - c[-2])
                lives[j] = c[-1] + (level - dmg[-1, j]) / rate if rate > 0 else np.inf
        rows[wp] = {"life_first_point": float(lives.min()), "life_p10": float(np.quantile(lives, 0.1)),
                    "life_median": float(np.median(lives)),
                    "extrapolated_share": float(np.mean(np.all(dmg < level, axis=0)))}
    return pd.DataFrame(rows).T


def fatigue_verdict(runs: dict) -> pd.DataFrame:
    """`fatigue_lives` of several runs (name → result), with the median asphalt-bottom strain at the first
    epoch and the lives as multiples of the design life: rows (run, wheel_path)."""
    out = {}
    for name, result in runs.items():
        lives = fatigue_lives(result)
        first = result.points[result.points.cycles == result.points.cycles.min()]
        lives["strain_median_microstrain"] = first.groupby("wheel_path").asphalt_bottom_strain_microstrain.median()
        for col in ("life_first_point", "life_p10", "life_median"):
            lives[f"{col}_over_design"] = lives[col] / DESIGN_LIFE_CYCLES
        out[name] = lives
    return pd.concat(out, names=["run", "wheel_path"])


# ------------------------------------------------------------------------- suspensions on the same path
#: the vehicle labels of the suspension comparison besides each path's SLAVE (by its suspension)
STATIC = "static"


def suspension_runs(d, nominal=None, **model_kwargs) -> dict:
    """Every wheel path run under every path's SLAVE (vehicles.json; the path's structure and speed, the other
    path's vehicle) and under the static load (no dynamics, the control): {(wheel_path, vehicle): result}, the
    vehicle labelled by its suspension (``"air"``, ``"steel"``) or ``"static"``. ``nominal``: a run of both
    paths under their own SLAVEs with the same settings, reused for those cases; ``model_kwargs`` go to
    `WholeLifeModel` (default `BOOK_SETTINGS`)."""
    kwargs = {"progress": False, **BOOK_SETTINGS, **model_kwargs}
    owner = {d.path_info(wp).get("suspension"): wp for wp in d.wheel_paths}
    runs = {}
    for wp in d.wheel_paths:
        for label, source in [*owner.items(), (STATIC, None)]:
            if nominal is not None and source == wp:
                runs[(wp, label)] = nominal
                continue
            vehicle = STATIC if source is None else named_vehicle("captif_slave", parameters_of=source)
            runs[(wp, label)] = WholeLifeModel(d, vehicle=vehicle, wheel_paths=[wp], **kwargs).run()
    return runs


def wear_table(d, runs: dict) -> pd.DataFrame:
    """The wear measures of `suspension_runs`, rows (wheel_path, vehicle): DLC (σ(F)/F_static of the first
    lap); the fourth-power aggregate force at the points, (F/F_static)^4 of the first lap (one vehicle repeated:
    the aggregate force of Cole & Cebon per pass), its mean and 95th percentile; at the last epoch the mean rut
    (mm), its standard deviation along the path (mm), the mean and 90th percentile of the bottom-up fatigue
    damage (Miner's sum), and the IRI growth since the start (m/km)."""
    static = float(d.metadata["static_wheel_load_kN"])
    rows = {}
    for (wp, label), result in runs.items():
        pts = result.points[result.points.wheel_path == wp]
        first, last = pts[pts.cycles == pts.cycles.min()], pts[pts.cycles == pts.cycles.max()]
        f = first.wheel_force_kN.to_numpy() / static
        p = result.paths[result.paths.wheel_path == wp].sort_values("cycles")
        rows[(wp, label)] = {
            "dlc": float(np.std(f)), "force4_mean": float(np.mean(f ** 4)),
            "force4_p95": float(np.quantile(f ** 4, 0.95)),
            "mean_rut_mm": float(last.rut_depth_mm.mean()), "rut_sd_mm": float(last.rut_depth_mm.std()),
            "fatigue_mean": float(last.fatigue_damage.mean()), "fatigue_p90": float(last.fatigue_damage.quantile(0.9)),
            "iri_growth_m_km": float(p.iri_m_km.iloc[-1] - p.iri_m_km.iloc[0])}
    out = pd.DataFrame(rows).T
    out.index.names = ["wheel_path", "vehicle"]
    return out


WEAR_MEASURES = ("mean_rut_mm", "rut_sd_mm", "fatigue_mean", "fatigue_p90", "iri_growth_m_km", "force4_p95")


def wear_ratios(table: pd.DataFrame) -> pd.DataFrame:
    """Steel/air (and steel/static, air/static) ratios of each wear measure on each path, with DIVINE's findings
    beside them: wear under steel at least 15 % faster (`DIVINE_WEAR_RATIO`), and the air suspension's
    concentration of dynamic loads about half the steel's (`DIVINE_CONCENTRATION_RATIO`), which is compared
    with the model's air/steel ratio of the dynamic excess of the 95th-percentile aggregate force (force4_p95
    − 1) and of the DLC."""
    rows = {}
    for wp, g in table.groupby(level="wheel_path"):
        g = g.droplevel("wheel_path")
        with np.errstate(divide="ignore", invalid="ignore"):  # a measure that is 0 under the static load
            for num, den in (("steel", "air"), ("steel", STATIC), ("air", STATIC)):
                rows[(wp, f"{num}/{den}")] = {m: g.loc[num, m] / g.loc[den, m] for m in WEAR_MEASURES}
        rows[(wp, "steel/air")] |= {
            "concentration_air_over_steel": (g.loc["air", "force4_p95"] - 1) / (g.loc["steel", "force4_p95"] - 1),
            "dlc_air_over_steel": g.loc["air", "dlc"] / g.loc["steel", "dlc"]}
    out = pd.DataFrame(rows).T
    out.index.names = ["wheel_path", "ratio"]
    out["divine_wear_ratio_at_least"] = np.where(out.index.get_level_values("ratio") == "steel/air",
                                                 DIVINE_WEAR_RATIO, np.nan)
    out["divine_concentration_air_over_steel"] = np.where(out.index.get_level_values("ratio") == "steel/air",
                                                          DIVINE_CONCENTRATION_RATIO, np.nan)
    return out


def load_moments(d, runs: dict, powers=(1, 2, 5)) -> pd.DataFrame:
    """What the force alone predicts, without feedback: per (wheel_path, vehicle), the mean over the points of
    (F/F_static)^p of the first lap for the powers of the damage laws in the load (1: the asphalt flow, linear
    in the deviator impulse; 2: the subgrade law, m = 2 in the stress; 5: the Shell law, ε^−5 with ε ∝ F)."""
    static = float(d.metadata["static_wheel_load_kN"])
    rows = {}
    for (wp, label), result in runs.items():
        pts = result.points[(result.points.wheel_path == wp) & (result.points.cycles == result.points.cycles.min())]
        f = pts.wheel_force_kN.to_numpy() / static
        rows[(wp, label)] = {f"force{p}_mean": float(np.mean(f ** p)) for p in powers}
    out = pd.DataFrame(rows).T
    out.index.names = ["wheel_path", "vehicle"]
    return out


# ------------------------------------------------------------------------------------- the rut pattern
def wheel_hop_wavenumbers(d) -> pd.DataFrame:
    """Per (wheel_path, vehicle): the body-bounce and wheel-hop frequencies of the SLAVE (the linearised
    vehicle's natural frequencies, Hz) and their wavenumbers at the path's speed (cycles/m), with the station
    wavenumber and the alias |k − m k_s| at which the station grid shows the wheel hop (cycles/m)."""
    rows = {}
    for wp in d.wheel_paths:
        info = d.path_info(wp)
        ks, v = 1.0 / info["station_spacing_m"], info["speed_kmh"] / 3.6
        for src in d.wheel_paths:
            bounce, hop = (float(f) for f in vehicles.from_parameters(d.vehicles[src]).natural_frequencies_hz()[:2])
            k = hop / v
            rows[(wp, d.path_info(src).get("suspension"))] = {
                "body_bounce_hz": bounce, "body_bounce_c_per_m": bounce / v, "wheel_hop_hz": hop,
                "wavenumber_c_per_m": k, "wavelength_m": 1 / k, "station_wavenumber_c_per_m": ks,
                "alias_c_per_m": abs(k - round(k / ks) * ks)}
    out = pd.DataFrame(rows).T
    out.index.names = ["wheel_path", "vehicle"]
    return out


def divine_requirements(table: pd.DataFrame, ratio=DIVINE_WEAR_RATIO) -> pd.DataFrame:
    """What it would take the model's dynamic loads to give DIVINE's steel/air wear `ratio` through a damage law
    ∝ F^p alone (Gaussian force, E[(1 + s Z)^p] = 1 + p(p−1)/2 s² to second order; exactly 1 + 6s² + 3s⁴ for
    p = 4), per wheel path of `wear_table`: the DLCs, the exponent p that the model's DLCs would need, and the
    steel DLC that a fourth-power law would need with the air DLC as it is."""
    rows = {}
    for wp, g in table.groupby(level="wheel_path"):
        s_steel, s_air = g.loc[(wp, "steel"), "dlc"], g.loc[(wp, "air"), "dlc"]
        # p (p - 1) / 2 = (ratio - 1) / (s_steel^2 - ratio s_air^2), the second-order ratio set to `ratio`
        half = (ratio - 1) / (s_steel ** 2 - ratio * s_air ** 2)
        air4 = 1 + 6 * s_air ** 2 + 3 * s_air ** 4
        # 3 s^4 + 6 s^2 + 1 = ratio * air4, a quadratic in s^2
        s2 = (-6 + np.sqrt(36 - 12 * (1 - ratio * air4))) / 6
        rows[wp] = {"dlc_steel": float(s_steel), "dlc_air": float(s_air),
                    "exponent_needed": float(0.5 + np.sqrt(0.25 + 2 * half)),
                    "dlc_steel_for_fourth_power": float(np.sqrt(s2))}
    return pd.DataFrame(rows).T


def rut_spectrum(d, result, wheel_path, table="points", cycles=None) -> pd.DataFrame:
    """One-sided amplitude spectrum (mm) of the rut round the lap at epoch `cycles` (default the last), from
    the ``points`` or the ``stations`` table of `result`: wavenumber_c_per_m (the harmonics of the lap) and
    amplitude_mm."""
    df = getattr(result, table)
    df = df[df.wheel_path == wheel_path]
    rut = df[df.cycles == (df.cycles.max() if cycles is None else cycles)].rut_depth_mm.to_numpy()
    return _spectrum(rut, d.path_info(wheel_path)["path_length_m"])


def band_share(spectrum: pd.DataFrame, wavenumber, half_width=0.1) -> float:
    """Share of the variance of a `rut_spectrum` within ±`half_width` (relative) of `wavenumber`."""
    k, var = spectrum.wavenumber_c_per_m.to_numpy(), spectrum.amplitude_mm.to_numpy() ** 2 / 2
    inside = np.abs(k - wavenumber) <= half_width * wavenumber
    return float(var[inside].sum() / var.sum()) if var.sum() > 0 else 0.0


def dynamic_rut(result, static, wheel_path, table="points") -> pd.DataFrame:
    """The dynamic part of the final rut: the rut under the vehicle less the rut under the static load on the
    same structure (`table` "points" or "stations" of both runs): position_m and dynamic_rut_mm."""
    def final(r):
        df = getattr(r, table)
        df = df[df.wheel_path == wheel_path]
        return df[df.cycles == df.cycles.max()]
    a, b = final(result), final(static)
    pos = "distance_m" if table == "points" else "chainage_m"
    return pd.DataFrame({"position_m": a[pos].to_numpy(),
                         "dynamic_rut_mm": a.rut_depth_mm.to_numpy() - b.rut_depth_mm.to_numpy()})


def _spectrum(values, lap_length_m) -> pd.DataFrame:
    v = np.asarray(values, float)
    amp = 2 * np.abs(np.fft.rfft(v - v.mean())) / len(v)
    return pd.DataFrame({"wavenumber_c_per_m": np.arange(len(amp)) / lap_length_m, "amplitude_mm": amp})


def roughening_table(d, runs: dict, longest_m=5.0) -> pd.DataFrame:
    """How the dynamic loads change the profile, per (wheel_path, vehicle) of `suspension_runs`: the standard
    deviation of the dynamic part of the final rut (`dynamic_rut`, mm), the wavenumber of its largest harmonic
    (cycles/m) and the share of its variance within ±10 % of the SLAVE's wheel-hop wavenumber; the correlation
    of the first lap's wheel force, and of the dynamic rut, with the initial profile's components shorter than
    `longest_m`; and the IRI of the initial profile, of the initial profile lowered by the dynamic part of the
    rut alone, and at the end (m/km). A positive correlation means the extra rut falls on the bumps, which
    flattens the profile."""
    hop = wheel_hop_wavenumbers(d)
    rows = {}
    for (wp, label), result in runs.items():
        if label == STATIC:
            continue
        info = d.path_info(wp)
        spacing, lap = info["profile_spacing_m"], info["path_length_m"]
        z0 = d.profile(wp, 0).elevation_mm.to_numpy(float)
        k = np.fft.rfftfreq(len(z0), spacing)
        short = np.fft.irfft(np.where(k > 1 / longest_m, np.fft.rfft(z0), 0), len(z0))
        dyn = dynamic_rut(result, runs[(wp, STATIC)], wp).dynamic_rut_mm.to_numpy()
        force = result.points[(result.points.wheel_path == wp) & (result.points.cycles == 0)].wheel_force_kN
        s = _spectrum(dyn, lap)
        p = result.paths[result.paths.wheel_path == wp].sort_values("cycles")
        rows[(wp, label)] = {
            "dynamic_rut_sd_mm": float(dyn.std()),
            "dynamic_peak_c_per_m": float(s.wavenumber_c_per_m.iloc[1 + np.argmax(s.amplitude_mm.iloc[1:])]),
            "dynamic_hop_share": band_share(s, hop.loc[(wp, label), "wavenumber_c_per_m"]),
            "corr_force_profile": float(np.corrcoef(force, short)[0, 1]),
            "corr_dynamic_rut_profile": float(np.corrcoef(dyn, short)[0, 1]),
            "iri_initial_m_km": float(p.iri_m_km.iloc[0]),
            "iri_initial_less_dynamic_rut_m_km": float(iri((z0 - dyn) / 1000.0, spacing)),
            "iri_final_m_km": float(p.iri_m_km.iloc[-1])}
    out = pd.DataFrame(rows).T
    out.index.names = ["wheel_path", "vehicle"]
    return out


# ----------------------------------------------------------------------------------- calibrated constants
def calibration_table(d, nominal, fit: dict, train_max_cycles, n_boot=200, seed=0) -> pd.DataFrame:
    """The constants of the rut laws calibrated by the granular fit of `fit_rut_models` (``fit["granular"]``,
    on the rut depths of `d` at the epochs up to `train_max_cycles`): the asphalt-flow stiffening R (= R_default
    / the asphalt factor: the flow is linear in 1/R), the subgrade strength σ_s (= σ_default / √ subgrade
    factor: the law goes as σ_s^−m, m = 2) and the basecourse level β_s1, each with a 90 % interval from a
    bootstrap of the stations (each path's stations resampled with replacement, all epochs of a station kept
    together; the ρ factor held at its fitted value, so the intervals are conditional on it), and, for a
    synthetic folder, the value the generator planted and whether the interval covers it."""
    rc = rut_comparison(d, nominal)
    c = rc.index.get_level_values("cycles")
    train = rc[(c > 0) & (c <= train_max_cycles)]
    g = fit["granular"]
    base = granular_prediction(nominal.blocks, 1.0, g["rho_factor"]).reindex(train.index).to_numpy()
    X = np.column_stack([train.rut_asphalt_mm, train.rut_subgrade_mm, base])
    y = train["data"].to_numpy()
    groups = pd.MultiIndex.from_arrays([train.index.get_level_values("wheel_path"),
                                        train.index.get_level_values("station")])
    codes, uniques = pd.factorize(groups)
    paths = uniques.get_level_values(0).to_numpy()
    rng = np.random.default_rng(seed)
    rows_of = [np.flatnonzero(codes == i) for i in range(len(uniques))]
    draws = []
    for _ in range(n_boot):
        pick = np.concatenate([rng.choice(np.flatnonzero(paths == p), (paths == p).sum()) for p in np.unique(paths)])
        rows = np.concatenate([rows_of[i] for i in pick])
        draws.append(nnls(X[rows], y[rows])[0])
    draws = np.array(draws)
    r0, s0 = AsphaltViscousFlow().stiffening, SubgradePowerLaw().strength_MPa
    # a factor of 0 (the layer not needed) is a constant without bound: inf, not a warning
    convert = (lambda v: np.divide(r0, v, out=np.full_like(np.asarray(v, float), np.inf), where=np.asarray(v) != 0),
               lambda v: np.divide(s0, np.sqrt(v), out=np.full_like(np.asarray(v, float), np.inf),
                                   where=np.asarray(v) != 0),
               lambda v: v)
    planted = _planted_constants(d)
    out = []
    for i, (name, unit, default) in enumerate((("asphalt-flow stiffening R", "-", r0),
                                               ("subgrade strength σ_s", "MPa", s0),
                                               ("basecourse level β_s1", "-", GranularTsengLytton().beta_s1))):
        fitted = float(convert[i](np.array([g["asphalt_factor"], g["subgrade_factor"], g["beta_s1"]])[i]))
        with np.errstate(divide="ignore"):
            lo, hi = np.sort(convert[i](np.quantile(draws[:, i], [0.05, 0.95])))
        truth = planted.get(name, np.nan)
        out.append({"constant": name, "unit": unit, "default": default, "fitted": fitted, "lo_5pct": float(lo),
                    "hi_95pct": float(hi), "planted": truth,
                    "covered": bool(lo <= truth <= hi) if np.isfinite(truth) else None})
    table = pd.DataFrame(out).set_index("constant")
    table.attrs = {"n_train": int(len(y)), "n_stations": int(len(uniques)), "rho_factor": float(g["rho_factor"]),
                   "n_boot": int(n_boot)}
    return table


def _planted_constants(d) -> dict:
    """The rut-law constants of a synthetic folder's hidden truth (`wlppm.synthetic.damage`: the package
    defaults times the ``basecourse_compression`` effect's factors); {} for a measured folder."""
    base = synthetic_effects(d).get("basecourse_compression", {})
    if not base:
        return {}
    return {"asphalt-flow stiffening R": AsphaltViscousFlow().stiffening / base["flow_factor"],
            "subgrade strength σ_s": SubgradePowerLaw().strength_MPa / np.sqrt(base["subgrade_factor"])}


# ------------------------------------------------------------------------------------------ figures
#: legend font size of the book's figures (legible at the page width, figures at most 7 in wide)
LEGEND_FONTSIZE = 9


def _legend_below(ax, handles=None, labels=None, ncol=2, offset=-0.2):
    """A legend under the axes, off the data."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles, labels, fontsize=LEGEND_FONTSIZE, ncol=ncol, loc="upper center",
              bbox_to_anchor=(0.5, offset), frameon=False)


def rut_figure(result, d=None, ax=None):
    """Mean rut depth of each wheel path against cycles: model lines, data points (labelled by provenance)."""
    ax = ax or plt.subplots(figsize=(6.4, 3.8))[1]
    for i, (wp, g) in enumerate(result.paths.groupby("wheel_path")):
        colour = f"C{i}"
        ax.plot(g.cycles / 1e6, g.mean_rut_mm, color=colour, label=f"{wp} ({g.suspension.iloc[0]}): model")
        if d is not None and d.rutting is not None:
            m = d.rutting[d.rutting.wheel_path == wp].groupby("cycles").rut_depth_mm.mean()
            ax.plot(m.index / 1e6, m.values, "o", color=colour, ms=4,
                    label=f"{wp}: rut depth ({d.label('rutting.csv')})")
    ax.set(xlabel="load cycles (millions)", ylabel="mean rut depth (mm)")
    ax.grid(alpha=0.3)
    _legend_below(ax)
    return ax.figure


def roughness_figure(result, d=None, roughness=None, ax=None):
    """IRI of each wheel path's lap against cycles: model, and the IRI of the data's profiles."""
    ax = ax or plt.subplots(figsize=(6.4, 3.8))[1]
    for i, (wp, g) in enumerate(result.paths.groupby("wheel_path")):
        ax.plot(g.cycles / 1e6, g.iri_m_km, color=f"C{i}", label=f"{wp}: model")
    if d is not None and roughness is not None:
        for i, (wp, g) in enumerate(data_iri(d, roughness).groupby("wheel_path")):
            ax.plot(g.cycles / 1e6, g.iri_m_km, "o", color=f"C{i}", ms=4,
                    label=f"{wp}: IRI of profiles ({d.label('profiles.csv')})")
    ax.set(xlabel="load cycles (millions)", ylabel="IRI (m/km)")
    ax.grid(alpha=0.3)
    _legend_below(ax)
    return ax.figure


def cracking_figure(result, d=None, ax=None):
    """Cracked length of each wheel path against cycles: model (by initiation) and data."""
    ax = ax or plt.subplots(figsize=(6.4, 3.8))[1]
    kinds = [k.removeprefix("crack_length_").removesuffix("_m").replace("_", "-")
             for k in result.stations.columns if k.startswith("crack_length_") and k != "crack_length_m"]
    for i, (wp, g) in enumerate(result.paths.groupby("wheel_path")):
        ax.plot(g.cycles / 1e6, g.cracked_length_m, color=f"C{i}",
                label=f"{wp}: model ({', '.join(kinds) or 'no fatigue law'})")
        if d is not None and d.cracking is not None:
            cr = d.cracking[d.cracking.wheel_path == wp]
            c = cr.groupby("cycles").crack_length_m.sum()
            seen = sorted(cr.initiation[cr.crack_length_m > 0].dropna().unique()) or ["none"]
            ax.plot(c.index / 1e6, c.values, "s", color=f"C{i}", ms=4,
                    label=f"{wp}: cracking, {', '.join(seen)} ({d.label('cracking.csv')})")
    ax.set(xlabel="load cycles (millions)", ylabel="cracked length (m)")
    ax.grid(alpha=0.3)
    _legend_below(ax, ncol=1)
    return ax.figure


def profile_figure(result, d=None, epochs=None):
    """Profile of each wheel path at a few epochs (model), with the data's profile at the last one."""
    paths = sorted(result.profiles.wheel_path.unique())
    fig, axes = plt.subplots(len(paths), 1, figsize=(7, 2.8 * len(paths)), squeeze=False)
    all_epochs = np.unique(result.profiles.cycles)
    epochs = all_epochs[[0, len(all_epochs) // 2, -1]] if epochs is None else epochs
    for ax, wp in zip(axes[:, 0], paths):
        p = result.profiles[result.profiles.wheel_path == wp]
        for j, c in enumerate(epochs):
            g = p[p.cycles == c]
            ax.plot(g.distance_m, g.elevation_mm, color=plt.cm.viridis(j / max(len(epochs) - 1, 1)),
                    label=f"model, {c / 1e6:.2f} M cycles")
        if d is not None:
            last = d.profiles[(d.profiles.wheel_path == wp)]
            c = last.cycles.max()
            g = last[last.cycles == c].sort_values("distance_m")
            ax.plot(g.distance_m, g.elevation_mm, "k.", ms=3,
                    label=f"profile at {c / 1e6:.2f} M cycles ({d.label('profiles.csv')})")
        ax.set(ylabel="elevation (mm)", title=f"{wp} ({d.path_info(wp).get('suspension') if d else ''})")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("distance along the wheel path (m)")
    fig.tight_layout()
    _legend_below(axes[-1, 0], offset=-0.3)
    return fig


def summary_figures(result, d=None):
    """The figures the command line writes."""
    return {"rut_depth": rut_figure(result, d), "roughness": roughness_figure(result, d, iri),
            "cracking": cracking_figure(result, d), "profiles": profile_figure(result, d)}


def loop_figure(d, loop):
    """Mean rut depth per wheel path against cycles: the data, the published Collop–Cebon run, the refitted
    control and the run with the granular basecourse; the training epochs shaded. One panel per path, stacked."""
    paths = sorted(d.rutting.wheel_path.unique())
    fig, axes = plt.subplots(len(paths), 1, figsize=(6.4, 3.0 * len(paths)), sharex=True, squeeze=False)
    for ax, wp in zip(axes[:, 0], paths):
        m = d.rutting[d.rutting.wheel_path == wp].groupby("cycles").rut_depth_mm.mean()
        ax.axvspan(0, loop.train_max_cycles / 1e6, color="0.92", label="fitting epochs")
        ax.plot(m.index / 1e6, m.values, "ko", ms=4, label=f"rut depth ({d.label('rutting.csv')})")
        for (name, run), style in zip(loop.runs.items(), ("C3--", "C1:", "C0-")):
            g = run.stations[run.stations.wheel_path == wp].groupby("cycles").rut_depth_mm.mean()
            ax.plot(g.index / 1e6, g.values, style, label=name)
        ax.set(title=f"{wp} ({d.path_info(wp).get('suspension')})", ylabel="mean rut depth (mm)")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("load cycles (millions)")
    fig.tight_layout()
    _legend_below(axes[-1, 0], offset=-0.3)
    return fig


def layer_figure(result):
    """Mean deformation of each layer against cycles, per wheel path (stacked areas, one panel per path)."""
    paths = sorted(result.stations.wheel_path.unique())
    fig, axes = plt.subplots(len(paths), 1, figsize=(6.4, 2.8 * len(paths)), sharex=True, squeeze=False)
    for ax, wp in zip(axes[:, 0], paths):
        g = result.stations[result.stations.wheel_path == wp].groupby("cycles").mean(numeric_only=True)
        layers = [c for c in ("rut_asphalt_mm", "rut_basecourse_mm", "rut_subgrade_mm")
                  if c in g and g[c].abs().max() > 0]
        ax.stackplot(g.index / 1e6, *[g[c] for c in layers],
                     labels=[c.removeprefix("rut_").removesuffix("_mm") for c in layers], alpha=0.8)
        ax.set(title=wp, ylabel="deformation (mm)")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("load cycles (millions)")
    fig.tight_layout()
    _legend_below(axes[-1, 0], ncol=3, offset=-0.3)
    return fig


def data_figure(d):
    """The damage data, one panel each: mean rut depth, asphalt temperature (if temperature.csv) and cracked
    length (if cracking.csv) against cycles."""
    panels = ["rut"] + (["temperature"] if d.temperature is not None else []) \
        + (["cracking"] if d.cracking is not None else [])
    fig, axes = plt.subplots(len(panels), 1, figsize=(4.4, 2.8 * len(panels)), sharex=True, squeeze=False)
    ax = dict(zip(panels, axes[:, 0]))
    for i, (wp, g) in enumerate(d.rutting.groupby("wheel_path")):
        m = g.groupby("cycles").rut_depth_mm.mean()
        ax["rut"].plot(m.index / 1e6, m.values, "o-", ms=3, color=f"C{i}",
                       label=f"{wp} ({d.path_info(wp).get('suspension')}), {d.label('rutting.csv')}")
    ax["rut"].set(ylabel="mean rut depth (mm)")
    if "temperature" in ax:
        t = d.temperature
        ax["temperature"].plot(t.cycles / 1e6, t.asphalt_temperature_C, "C3.-",
                               label=f"asphalt ({d.label('temperature.csv')})")
        ax["temperature"].plot(t.cycles / 1e6, t.air_temperature_C, "C7.-", label=f"air ({d.label('temperature.csv')})")
        ax["temperature"].set(ylabel="temperature (°C)")
    if "cracking" in ax:
        for i, (wp, g) in enumerate(d.cracking.groupby("wheel_path")):
            for ini, style in (("top-down", "-"), ("bottom-up", "--")):
                c = g[g.initiation == ini].groupby("cycles").crack_length_m.sum().reindex(
                    sorted(g.cycles.unique()), fill_value=0.0)
                ax["cracking"].plot(c.index / 1e6, c.values, style, color=f"C{i}",
                                    label=f"{wp} {ini} ({d.label('cracking.csv')})")
        ax["cracking"].set(ylabel="cracked length (m)")
    axes[-1, 0].set_xlabel("load cycles (millions)")
    for a in axes[:, 0]:
        a.grid(alpha=0.3)
        a.legend(fontsize=LEGEND_FONTSIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    return fig


def feedback_figure(result):
    """Per wheel path: the dynamic wheel force at each station at the first and the last epoch, and the final
    rut (right axis): where the force is high the pavement ruts more, and the rutted profile changes the force."""
    paths = sorted(result.stations.wheel_path.unique())
    fig, axes = plt.subplots(len(paths), 1, figsize=(7, 2.8 * len(paths)), squeeze=False)
    for ax, wp in zip(axes[:, 0], paths):
        g = result.stations[result.stations.wheel_path == wp]
        first, last = g[g.cycles == g.cycles.min()], g[g.cycles == g.cycles.max()]
        ax.plot(first.chainage_m, first.wheel_force_kN, "C0-", label="wheel force, first epoch (model)")
        ax.plot(last.chainage_m, last.wheel_force_kN, "C3-", label="wheel force, last epoch (model)")
        ax.set(ylabel="force (kN)", title=wp)
        twin = ax.twinx()
        twin.bar(last.chainage_m, last.rut_depth_mm, width=0.6 * np.diff(last.chainage_m.to_numpy()[:2])[0],
                 color="0.8", zorder=0, label="final rut (model)")
        twin.set_ylabel("final rut (mm)")
        ax.set_zorder(twin.get_zorder() + 1)
        ax.patch.set_visible(False)
    handles, labels = axes[-1, 0].get_legend_handles_labels()
    bars = twin.get_legend_handles_labels()
    axes[-1, 0].set_xlabel("chainage along the wheel path (m)")
    fig.tight_layout()
    _legend_below(axes[-1, 0], handles + bars[0], labels + bars[1], ncol=2, offset=-0.3)
    return fig


def rut_pattern_figure(d, runs: dict, station_run, station_static):
    """Per wheel path (a row), the dynamic part of the final rut (`dynamic_rut`: the path's own SLAVE less the
    static load) along the path and its amplitude spectrum: at profile resolution (the points of
    `suspension_runs` `runs`) and at station resolution (`station_run` less `station_static`, at the stations),
    with the SLAVE's body-bounce and wheel-hop wavenumbers and the wheel hop's alias on the station grid."""
    hop = wheel_hop_wavenumbers(d)
    fig, axes = plt.subplots(len(d.wheel_paths), 2, figsize=(7, 3.0 * len(d.wheel_paths)), squeeze=False)
    for row, wp in zip(axes, d.wheel_paths):
        susp = d.path_info(wp).get("suspension")
        h = hop.loc[(wp, susp)]
        lap = d.path_info(wp)["path_length_m"]
        for dyn, style, label in ((dynamic_rut(runs[(wp, susp)], runs[(wp, STATIC)], wp), "C0-", "profile resolution"),
                                  (dynamic_rut(station_run, station_static, wp, "stations"), "C3o-",
                                   "station resolution")):
            row[0].plot(dyn.position_m, dyn.dynamic_rut_mm, style, ms=3, lw=0.9, label=label)
            spec = _spectrum(dyn.dynamic_rut_mm, lap)
            row[1].plot(spec.wavenumber_c_per_m[1:], spec.amplitude_mm[1:], style, ms=3, lw=0.9)
        row[1].axvline(h.body_bounce_c_per_m, color="0.5", ls="-.", lw=0.8)
        row[1].axvline(h.wavenumber_c_per_m, color="k", ls="--", lw=0.8)
        row[1].axvline(h.alias_c_per_m, color="k", ls=":", lw=0.8)
        row[0].set(ylabel="dynamic rut (mm)", title=f"{wp} ({susp}): along the path")
        row[1].set(ylabel="amplitude (mm)", xlim=(0, 2.1), title=f"{wp}: spectrum")
        for a in row:
            a.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("distance (m)")
    axes[-1, 1].set_xlabel("wavenumber (cycles/m)")
    fig.tight_layout()
    lines = axes[-1, 0].get_lines()[:2] + [plt.Line2D([], [], color="0.5", ls="-."),
                                           plt.Line2D([], [], color="k", ls="--"),
                                           plt.Line2D([], [], color="k", ls=":")]
    fig.legend(lines, ["profile resolution", "station resolution", "body bounce", "wheel hop",
                       "wheel hop's alias on the stations"], fontsize=LEGEND_FONTSIZE, ncol=3, loc="upper center",
               bbox_to_anchor=(0.5, 0.0), frameon=False)
    return fig


# ------------------------------------------------------------------------------------- the book's runs
#: the settings of the book's whole-life runs, chosen to fit the chapter's time budget: the default (layered
#: elastic) response at profile resolution with coarser reuse — response nodes a factor 2 apart in asphalt
#: modulus, 10 equal blocks besides the measurement epochs, the vehicle re-run when the profile shape changed by
#: 0.5 mm. On the reconstruction, when these were chosen, the final mean rut of each path differed from the
#: defaults' by 0.5 % and the mean fatigue damage by 2 %. `python -m wlppm run` uses the defaults of
#: `WholeLifeModel`.
BOOK_SETTINGS = {"modulus_tolerance": 1.0, "n_iterations": 10, "profile_tolerance_mm": 0.5}


def rut_loop(d, control=False, nominal=None, **model_kwargs):
    """`RutLoop` of data `d`: the rut residual of the Collop–Cebon damage models closed
    with a granular basecourse sub-model fitted on the first half of the test. ``model_kwargs`` go to
    `WholeLifeModel` (default `BOOK_SETTINGS`); ``control`` also runs the refitted Collop–Cebon laws;
    ``nominal`` reuses a run of the published model on the data's epochs."""
    kwargs = {"vehicle": default_vehicle(d), "progress": False, "response_cache": {}, **BOOK_SETTINGS,
              **model_kwargs}
    return close_rut_loop(d, lambda damage: WholeLifeModel(d, damage=damage, **kwargs), nominal=nominal,
                          control=control)


def close_loop(d, **model_kwargs):
    """The damage chapter's closing of the loop (`wlppm.validation.LoopClosure`) for the rut depth."""
    return rut_loop(d, **model_kwargs).closure


# ------------------------------------------------------------------------------------------ the page
def _loop_epochs(d):
    """Why the rut loop cannot be closed on `d` (None if it can): it needs epochs on both sides of half the test."""
    epochs = np.unique(d.rutting.cycles)
    epochs = epochs[epochs > 0]
    train = epochs[epochs <= 0.5 * epochs[-1]] if len(epochs) else epochs
    if len(train) < 2 or len(train) == len(epochs):
        return "rut depths at two or more epochs in each half of the test"
    return None


_S = report.Section
#: what each section of the damage chapter needs from a data folder, and what it shows (`report.section`)
SECTIONS = {s.key: s for s in (
    _S("rut_data", "The rut data", "the rut depth of each wheel path against the load cycles, with the asphalt "
       "temperature and the cracks where the folder has them", files=("rutting.csv",)),
    _S("temperature", "The asphalt temperature", "the record of asphalt temperature that sets the bitumen "
       "viscosity and the asphalt stiffness of each block (without it the loop runs at a constant 20 °C)",
       files=("temperature.csv",)),
    _S("gauges", "Fatigue at the strain gauges", "the Shell life from the recorded asphalt strain against the "
       "life from the model's strain at the gauge stations", files=("strains.csv",)),
    _S("rut_pattern", "The dynamic part of the rut", "the rut that the SLAVE's dynamic loads add to the static "
       "load's, along each path and as a spectrum at the wheel-hop wavenumber", files=("vehicles.json",)),
    _S("suspensions", "Steel against air on the same structure", "each suspension run on each path (same "
       "structure, same speed) and a static control, beside DIVINE's published findings",
       files=("vehicles.json",), wheel_paths=2, suspensions=("air", "steel")),
    _S("wear_paths", "The wear ratio path against path", "the model's steel/air ratio of the final rut between "
       "the two wheel paths, as the data must be compared", files=("rutting.csv",), wheel_paths=2,
       suspensions=("air", "steel")),
    _S("feedback", "Dynamic loads and profile feed back", "the correlation of a station's dynamic wheel force "
       "with its final rut and the growth of the dynamic load coefficient", files=("vehicles.json",)),
    _S("mismatch", "Error table", "the published model against the data at the last epoch: rut, rut rate, "
       "IRI, cracking", files=("rutting.csv",)),
    _S("trace", "The rut residual traced", "the candidate explanations of the final rut residual ranked by "
       "the share of its variance they explain", files=("rutting.csv",)),
    _S("loop", "Closing the rut loop", "a granular basecourse sub-model fitted on the first half of the test "
       "and scored on the second", files=("rutting.csv",), check=_loop_epochs),
    _S("calibration", "The calibrated constants", "the asphalt-flow stiffening R and the subgrade strength σ_s "
       "fitted on the rut depths with bootstrap intervals (a recovery check on a reconstructed folder)",
       files=("rutting.csv",), check=_loop_epochs),
    _S("top_down", "Top-down cracking", "a surface-tensile-strain criterion against the surveyed top-down "
       "cracks", files=("cracking.csv",)),
)}
del _S


class ChapterRuns:
    """The chapter's whole-life runs of folder `d`, each computed once, when a section first asks for it, all
    sharing one response cache (the cache is keyed by response model, structure and settings, so runs that
    differ in damage laws or vehicle reuse each other's solves). Settings `BOOK_SETTINGS`."""

    def __init__(self, d, **model_kwargs):
        self.d = d
        self.kw = {"progress": False, "response_cache": {}, **BOOK_SETTINGS, **model_kwargs}

    def model(self, **kw) -> WholeLifeModel:
        return WholeLifeModel(self.d, **{**self.kw, **kw})

    @cached_property
    def nominal(self):
        """The Collop–Cebon model as published, at the data's epochs (rutting.csv, else the CAPTIF schedule)."""
        return self.model(damage=COLLOP_CEBON).run()

    @cached_property
    def loop(self) -> "RutLoop":
        return close_rut_loop(self.d, lambda damage: self.model(damage=damage), nominal=self.nominal, control=False)

    @cached_property
    def odemark(self):
        return self.model(response="odemark").run()

    @cached_property
    def shifted(self):
        """The published model with the least cited lab-to-field shift factor."""
        return self.model(damage=(BottomUpFatigue(shift_factor=SHIFT_FACTOR_RANGE[0]), "asphalt_flow",
                                  "subgrade_power")).run()

    @cached_property
    def suspensions(self) -> dict:
        return suspension_runs(self.d, self.nominal, **self.kw)

    @cached_property
    def station(self):
        return self.model(resolution="station").run()

    @cached_property
    def station_static(self):
        return self.model(resolution="station", vehicle=STATIC).run()

    @cached_property
    def verdict(self) -> pd.DataFrame:
        return fatigue_verdict({VERDICT_RUNS[0]: self.nominal, VERDICT_RUNS[1]: self.odemark,
                                VERDICT_RUNS[2]: self.shifted})

    @cached_property
    def trace(self) -> pd.DataFrame:
        """`rut_trace` of the published run (`TRACE_PERMUTATIONS` rotations, seed 0)."""
        return rut_trace(self.d, self.nominal, seed=0, n_permutations=TRACE_PERMUTATIONS)["trace"]

    @cached_property
    def calibration(self) -> pd.DataFrame:
        """`calibration_table` of the loop's granular fit (`CALIBRATION_BOOTSTRAP` resamples, seed 0)."""
        return calibration_table(self.d, self.nominal, self.loop.fit, self.loop.train_max_cycles,
                                 n_boot=CALIBRATION_BOOTSTRAP, seed=0)

    @cached_property
    def wear(self) -> pd.DataFrame:
        return wear_table(self.d, self.suspensions)


#: rotations of the rut trace's permutation test and bootstrap resamples of the calibration in the chapter
TRACE_PERMUTATIONS = 499
CALIBRATION_BOOTSTRAP = 200


VERDICT_RUNS = ("layered elastic, lab law", "Odemark, lab law", f"layered elastic, SF = {SHIFT_FACTOR_RANGE[0]:g}")


def path_list(d, text=lambda wp: wp) -> str:
    """`text(wp)` of every wheel path of `d`, joined in words ("a", "a and b", "a, b and c")."""
    items = [text(wp) for wp in d.wheel_paths]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _n(x, digits=3) -> str:
    return report.number(x, digits)


def _kcycles(x) -> str:
    return f"{_n(x / 1e3)} thousand" if x < 1e6 else f"{_n(x / 1e6)} million"


# ------------------------------------------------------------------------------- tables of the page
# The chapter runs on any folder, so a caption takes the status of the series it shows from the folder's
# provenance (`data_status`) rather than naming it, and calls a table a recovery check only where the folder's
# generator planted what the table recovers (`recovery_note`).
def data_status(d, *files) -> str:
    """The provenance status of the folder's `files` in words: one word if they share it, else file by file."""
    labels = {f: d.label(f) for f in files if f in d.files}
    if len(set(labels.values())) == 1:
        return next(iter(labels.values()))
    return ", ".join(f"{f} {status}" for f, status in labels.items())


def basecourse_planted(d) -> bool:
    """Whether the generator planted the basecourse compression that the rut loop adds (then finding and adding
    it is a recovery check)."""
    return "basecourse_compression" in synthetic_effects(d)


def recovery_note(d) -> str:
    """A caption's tail for a table of the rut loop: a recovery check where `basecourse_planted`, else nothing."""
    return "; a recovery check of the planted basecourse compression" if basecourse_planted(d) else ""


def stiffness_view(stiff):
    cols = {"temperature_C": "asphalt temperature (°C)", "chain_MPa": "bitumen→mix chain alone (MPa)",
            "anchored_fwd_MPa": "anchored, FWD loading time (MPa)"}
    cols |= {c: f"anchored, {c.removeprefix('anchored_').removesuffix('_MPa')} wheel (MPa)"
             for c in stiff.columns if c.startswith("anchored_") and c != "anchored_fwd_MPa"}
    return report.table(stiff.reset_index(), cols,
                        caption="Asphalt stiffness (MPa) per temperature: the bitumen→mix chain alone and the curve "
                                "anchored at the back-calculated modulus, at the FWD's and each path's loading time")


def impulse_view(impulse: dict):
    rows = [{"wheel path": wp, "mean, mid-depth": t.mid_depth_MPa_m.mean(), "mean, depth average":
             t.depth_average_MPa_m.mean(), "tensile, mid-depth": 100 * (t.mid_depth_MPa_m > 0).mean(),
             "tensile, depth average": 100 * (t.depth_average_MPa_m > 0).mean()} for wp, t in impulse.items()]
    return report.table(pd.DataFrame(rows), {
        "wheel path": "wheel path", "mean, mid-depth": "mean impulse, mid-depth (MPa·m)",
        "mean, depth average": "mean impulse, depth average (MPa·m)",
        "tensile, mid-depth": "stations tensile, mid-depth (%)",
        "tensile, depth average": "stations tensile, depth average (%)"},
        caption="Net deviator impulse of one static pass at the as-built moduli per wheel path, at mid-depth "
                "and averaged over the depth; model output")


def verdict_view(verdict):
    v = verdict.reset_index()
    for col in ("life_first_point", "life_p10", "life_median"):
        v[col] = v[col] / 1e3
    v["extrapolated_share"] *= 100
    return report.table(v, {"run": "response and law", "wheel_path": "wheel path",
                            "strain_median_microstrain": "median strain (µε)",
                            "life_first_point": "first point fails (thousand cycles)",
                            "life_p10": "10 % failed (thousand cycles)", "life_median": "median life (thousand cycles)",
                            "extrapolated_share": "lives extrapolated (%)"},
                        caption="Fatigue lives of the damage points per response model and fatigue law and per wheel "
                                "path, with the median asphalt strain at the first epoch; model output")


def gauge_view(d, fatigue):
    f = fatigue.reset_index(names="wheel_path")
    f["gauges"] = [MISSING if pd.isna(n) else str(int(n)) for n in f.gauges]
    return report.table(f, {
        "wheel_path": "wheel path", "gauges": "gauges", "model_strain_at_gauges_microstrain": "model strain (µε)",
        "gauge_strain_microstrain": "gauge strain (µε)", "Nf_at_gauges_model": "Shell life, model strain (cycles)",
        "Nf_at_gauge_strain": "Shell life, gauge strain (cycles)"},
        caption=f"Asphalt strain at the strain-gauge stations at the first epoch, from the model and from the gauge "
                f"records ({data_status(d, 'strains.csv')}), and the Shell life of each")


def roughening_view(rough):
    r = rough.reset_index()
    r["dynamic_hop_share"] *= 100
    r["wavelength"] = 1 / r.dynamic_peak_c_per_m
    return report.table(r, {"wheel_path": "wheel path", "vehicle": "vehicle",
                            "dynamic_rut_sd_mm": "dynamic rut, SD (mm)",
                            "wavelength": "largest harmonic (m)", "dynamic_hop_share": "variance at wheel hop (%)",
                            "corr_force_profile": "r, force and short waves",
                            "iri_initial_less_dynamic_rut_m_km": "IRI, initial less dynamic rut (m/km)"},
                        caption="The dynamic part of the final rut (the SLAVE's rut less the static load's) per "
                                "wheel path and vehicle, and what it does to the IRI; model output")


def wear_views(wear):
    """The wear table in two parts: the loads, and the wear at the last epoch."""
    w = wear.reset_index()
    keys = {"wheel_path": "wheel path", "vehicle": "vehicle"}
    loads = report.table(w, keys | {"dlc": "DLC", "force4_mean": "mean (F/F_static)⁴",
                                    "force4_p95": "95th percentile (F/F_static)⁴"},
                         caption="Dynamic loads of the first lap, each vehicle on each path's structure and speed; "
                                 "model output")
    damage = report.table(w, keys | {"mean_rut_mm": "mean rut (mm)", "rut_sd_mm": "rut SD along the path (mm)",
                                     "fatigue_mean": "mean Miner sum", "fatigue_p90": "90th percentile Miner sum",
                                     "iri_growth_m_km": "IRI growth (m/km)"},
                          caption="Wear at the last epoch, each vehicle on each path's structure and speed; "
                                  "model output")
    return loads, damage


RATIO_ROWS = {"mean_rut_mm": "mean rut", "rut_sd_mm": "rut SD along the path", "fatigue_mean": "mean Miner sum",
              "fatigue_p90": "90th percentile Miner sum", "iri_growth_m_km": "IRI growth",
              "force4_p95": "95th percentile (F/F_static)⁴"}


def ratios_view(ratios):
    """Steel/air ratios of each measure, one column per path (the model), beside DIVINE's published findings."""
    rows = []
    for measure, name in RATIO_ROWS.items():
        rows.append({"measure": f"steel/air, {name}", "divine": f"at least {DIVINE_WEAR_RATIO:g} (wear)"
                     if measure in ("mean_rut_mm", "iri_growth_m_km", "fatigue_mean") else MISSING} |
                    {wp: ratios.loc[(wp, "steel/air"), measure] for wp in ratios.index.get_level_values(0).unique()})
    for measure, name, ratio in (("iri_growth_m_km", "IRI growth", "steel/static"),
                                 ("iri_growth_m_km", "IRI growth", "air/static")):
        rows.append({"measure": f"{ratio}, {name}", "divine": MISSING} |
                    {wp: ratios.loc[(wp, ratio), measure] for wp in ratios.index.get_level_values(0).unique()})
    for measure, name in (("concentration_air_over_steel", "dynamic excess of the 95th percentile (F/F_static)⁴"),
                          ("dlc_air_over_steel", "DLC")):
        rows.append({"measure": f"air/steel, {name}", "divine": f"about {DIVINE_CONCENTRATION_RATIO:g} (concentration)"}
                    | {wp: ratios.loc[(wp, "steel/air"), measure] for wp in ratios.index.get_level_values(0).unique()})
    df = pd.DataFrame(rows)
    paths = [c for c in df.columns if c not in ("measure", "divine")]
    return report.table(df, {"measure": "ratio"} | {wp: f"model, {wp} path" for wp in paths}
                        | {"divine": "DIVINE, measured (OECD 1998)"},
                        caption="Ratios of each wear and load measure between the vehicles on each path (model), "
                                "beside DIVINE's published findings")


def mechanism_view(mechanism):
    names = {"speed_kmh": "speed (km/h)", "loading_time_ms": "loading time (ms)",
             "asphalt_modulus_MPa": "mean asphalt modulus (MPa)", "dlc": "mean DLC",
             "deviator_impulse_kPa_s": "mean deviator impulse (kPa·s)", "rut_asphalt_mm": "asphalt flow (mm)",
             "rut_basecourse_mm": "basecourse (mm)", "rut_subgrade_mm": "subgrade (mm)"}
    t = mechanism.drop(columns="suspension").T
    t = t.loc[[c for c in names if c in t.index and (t.loc[c].drop("steel/air", errors="ignore") != 0).any()]]
    t = t.rename(index=names)
    cols = {c: (f"{c} ({mechanism.loc[c, 'suspension']})" if c != "steel/air" else "steel/air") for c in t.columns}
    return report.table(t.astype(float), {"quantity": "quantity"} | cols, index="quantity",
                        caption="Loading, asphalt modulus and final deformation of each layer on each path under "
                                "its own SLAVE, with the steel/air ratio; model output")


def feedback_view(feedback):
    return report.table(feedback.reset_index(), {
        "wheel_path": "wheel path", "suspension": "suspension", "dlc_first": "DLC, first epoch",
        "dlc_last": "DLC, last epoch", "iri_first_m_km": "IRI, first (m/km)", "iri_last_m_km": "IRI, last (m/km)",
        "force_rut_correlation": "r, force and final rut"},
        caption="DLC and IRI of each path at the first and the last epoch, and the correlation of a station's "
                "initial dynamic force with its final rut; model output")


def mismatch_view(d, mismatch, name="Collop-Cebon"):
    status = data_status(d, "rutting.csv", "profiles.csv", "cracking.csv")
    return report.table(mismatch, {"observable": "observable", "wheel_path": "wheel path", name: "model",
                                   "data": "data", "error_model_minus_data": "model − data"},
                        caption=f"The {name} model as published against the folder's data ({status}) at the last "
                                "epoch, per observable and wheel path")


ERROR_COLUMNS = {"rmse": "RMSE (mm)", "bias": "bias, model − data (mm)", "mae": "mean absolute error (mm)",
                 "correlation": "correlation", "n": "rut depths"}


def errors_view(d, errors):
    """An error table (`wlppm.validation.error_table`, optionally under an ``epochs`` level) in words."""
    e = errors.reset_index()
    e["n"] = e.n.astype(int).astype(str)
    keys = {"epochs": "epochs"} if "epochs" in e else {}
    over = "on the fitting and the test epochs" if keys else "over the epochs"
    return report.table(e, keys | {"prediction": "run"} | ERROR_COLUMNS,
                        caption=f"Rut error of each run against the folder's rut depths "
                                f"({data_status(d, 'rutting.csv')}), {over}{recovery_note(d)}")


def by_path_view(d, by_path):
    return report.table(by_path.reset_index(), {
        "wheel_path": "wheel path", "run": "run", "rmse": "RMSE (mm)", "bias_model_minus_data": "bias (mm)",
        "final_rut_model_mm": "final mean rut, model (mm)", "final_rut_data_mm": "final mean rut, data (mm)"},
        caption=f"Rut error on the test epochs and final mean rut per wheel path and run, against the folder's rut "
                f"depths ({data_status(d, 'rutting.csv')})")


UNIT_SUFFIXES = {"_mm": " (mm)", "_MPa": " (MPa)", "_microstrain": " (µε)", "_kN": " (kN)", "_m": " (m)"}


def candidate_name(name: str) -> str:
    """A traced candidate's column name in words: underscores as spaces, the unit suffix in brackets."""
    for suffix, unit in UNIT_SUFFIXES.items():
        if name.endswith(suffix):
            return name.removesuffix(suffix).replace("_", " ") + unit
    return name.replace("_", " ")


def trace_view(d, traced, n=8):
    t = traced.head(n).reset_index(names="candidate")
    t["candidate"] = t.candidate.map(candidate_name)
    t["rank"] = t["rank"].astype(int).astype(str)
    t["share"] *= 100
    return report.table(t, {"rank": "rank", "candidate": "candidate", "share": "share of residual variance (%)",
                            "coefficient": "coefficient", "p_value": "p-value", "significant": "significant"},
                        caption="The first-ranked candidates for the final rut residual (data − model, "
                                f"{data_status(d, 'rutting.csv')} rut depths), with permutation p-values"
                                f"{recovery_note(d)}")


def fit_view(d, fit: dict):
    rows = [{"model": {"collop_cebon": REFITTED, "granular": GRANULAR}.get(k, k), **v} for k, v in fit.items()]
    return report.table(pd.DataFrame(rows), {
        "model": "model", "asphalt_factor": "asphalt-flow factor", "subgrade_factor": "subgrade factor",
        "beta_s1": "basecourse level β_s1", "rho_factor": "ρ factor", "rmse_train_mm": "RMSE, fitting epochs (mm)"},
        caption=f"Constants of each refitted model, fitted on the {data_status(d, 'rutting.csv')} rut depths of the "
                "first half of the test")


def loop_views(d, loop: RutLoop) -> tuple:
    """The rut loop's tables: the fitted constants, the errors on the fitting and the test epochs, the errors per
    wheel path, and the record before and after."""
    closure = report.before_after(loop.closure).set_caption(
        f"The rut error before and after the basecourse law is added, on the test epochs{recovery_note(d)}")
    return fit_view(d, loop.fit), errors_view(d, loop.errors), by_path_view(d, loop.errors_by_path), closure


def interval_text(lo, hi) -> str:
    """A bootstrap interval in words; an infinite upper end (resamples that drop a term) said so."""
    if np.isfinite(hi):
        return f"{_n(lo)} to {_n(hi)}"
    return f"above {_n(lo)} (no upper end: some resamples drop the term)"


def calibration_view(cal):
    """The recovery check of the calibrated constants: fitted with its 90 % interval, the planted value and
    whether the interval covers it."""
    c = cal.reset_index()
    c["constant"] = [f"{k} ({u})" if u != "-" else k for k, u in zip(c.constant, c.unit)]
    c["interval"] = [interval_text(lo, hi) for lo, hi in zip(c.lo_5pct, c.hi_95pct)]
    c["covers"] = [MISSING if v is None else ("yes" if v else "no") for v in c.covered]
    return report.table(c, {"constant": "constant", "default": "hand-set default",
                            "fitted": "fitted", "interval": "90 % interval", "planted": "planted by the generator",
                            "covers": "interval covers the planted value"},
                        caption="Rut-law constants fitted on the rut depths, with 90 % bootstrap intervals over the "
                                "stations" + (", against the values the generator planted: a recovery check"
                                              if np.isfinite(c.planted.astype(float)).any() else ""))


def top_down_view(d, top):
    return report.table(top.reset_index(), {
        "wheel_path": "wheel path", "observed_top_down_m": "top-down cracks, data (m)",
        "observed_bottom_up_m": "bottom-up cracks, data (m)", "predicted_top_down_m": "top-down, criterion (m)",
        "rank_correlation": "rank correlation over the stations"},
        caption=f"Cracked length per wheel path at the last survey ({data_status(d, 'cracking.csv')}) against the "
                "uncalibrated surface-strain criterion")



# ------------------------------------------------------------------------------------------ exercises
def exercise_miner(d, strains_microstrain=(300.0, 500.0), passes=(200_000, 50_000), law=None) -> dict:
    """Miner's sum of two blocks of passes at two strain levels under the Shell law (`BottomUpFatigue.step`),
    at the median back-calculated asphalt modulus of `d`: the modulus (MPa), each level's life (cycles) and the
    sum D = Σ n_i / N_i."""
    law = law or BottomUpFatigue()
    modulus = float(np.median(d.stations.asphalt_modulus_MPa))
    state, lives = law.initial_state(1), []
    for strain, n in zip(strains_microstrain, passes):
        loads = _Loads(np.array([strain * 1e-6]), np.array([modulus]))
        lives.append(float(law.cycles_to_failure(loads)[0]))
        state = law.step(state, loads, n, 0.0, None).state
    return {"modulus_MPa": modulus, "strains_microstrain": tuple(map(float, strains_microstrain)),
            "passes": tuple(map(int, passes)), "lives": tuple(lives), "miner_sum": float(state["damage"][0])}


def exercise_life_ratio(strain_1_microstrain, strain_2_microstrain, modulus_MPa, law=None) -> dict:
    """The Shell life at strain 1 over the life at strain 2, same modulus, from the law itself."""
    law = law or BottomUpFatigue()
    n1, n2 = (float(law.cycles_to_failure(_Loads(np.array([e * 1e-6]), np.array([modulus_MPa])))[0])
              for e in (strain_1_microstrain, strain_2_microstrain))
    return {"strain_1": float(strain_1_microstrain), "strain_2": float(strain_2_microstrain),
            "life_1": n1, "life_2": n2, "life_ratio": n1 / n2}


@dataclass
class _SubgradeLoads:  # the field of PassLoads the subgrade law reads
    subgrade_stress_z_MPa: np.ndarray


def exercise_subgrade_rut(stress_MPa, cycles=(850_000, 1_700_000), law=None) -> dict:
    """The subgrade rut (mm) of `SubgradePowerLaw` at constant vertical stress `stress_MPa` after each number of
    `cycles`, integrated block by block with the law's strain hardening, and the ratio of the last to the first."""
    law = law or SubgradePowerLaw()
    state, done, ruts = law.initial_state(1), 0.0, []
    loads = _SubgradeLoads(np.array([float(stress_MPa)]))
    for c in cycles:
        result = law.step(state, loads, c - done, done, None)
        state, done = result.state, float(c)
        ruts.append(float(result.deformation_mm[0]))
    return {"stress_MPa": float(stress_MPa), "cycles": tuple(map(float, cycles)), "ruts_mm": tuple(ruts),
            "ratio": ruts[-1] / ruts[0], "b": law.b}


def exercises(d, runs: ChapterRuns) -> dict:
    """The numbers of the chapter's exercises on folder `d` (text for glue): Miner's sum of two levels, the
    life ratio of the Odemark and layered elastic median strains, and the subgrade rut after twice the cycles."""
    miner = exercise_miner(d)
    wp = d.wheel_paths[0]
    v = runs.verdict
    e_le = float(v.loc[(VERDICT_RUNS[0], wp), "strain_median_microstrain"])
    e_od = float(v.loc[(VERDICT_RUNS[1], wp), "strain_median_microstrain"])
    ratio = exercise_life_ratio(e_od, e_le, miner["modulus_MPa"])
    p10 = float(v.loc[(VERDICT_RUNS[1], wp), "life_p10"] / v.loc[(VERDICT_RUNS[0], wp), "life_p10"])
    loads = runs.nominal.blocks[wp][0][2]
    stress = float(np.median(loads.subgrade_stress_z_MPa))
    total = float(d.metadata.get("total_load_cycles", 1_700_000))
    sub = exercise_subgrade_rut(stress, (total / 2, total))
    return {
        "ex_modulus": _n(miner["modulus_MPa"]), "ex_eps1": _n(miner["strains_microstrain"][0]),
        "ex_eps2": _n(miner["strains_microstrain"][1]), "ex_n1": _n(miner["passes"][0]),
        "ex_n2": _n(miner["passes"][1]), "ex_N1": _n(miner["lives"][0]), "ex_N2": _n(miner["lives"][1]),
        "ex_D": _n(miner["miner_sum"]), "ex_path": wp, "ex_le": _n(e_le), "ex_od": _n(e_od),
        "ex_ratio": _n(ratio["life_ratio"]), "ex_p10_ratio": _n(p10), "ex_stress": _n(stress),
        "ex_half_M": _n(total / 2e6), "ex_total_M": _n(total / 1e6), "ex_rut_half": _n(sub["ruts_mm"][0]),
        "ex_rut_total": _n(sub["ruts_mm"][1]), "ex_rut_ratio": _n(sub["ratio"]), "ex_b": _n(sub["b"])}


# ------------------------------------------------------------------------------------------ at a glance
def glance_rows(d, runs: ChapterRuns) -> list[dict]:
    """The chapter's rows of the results at a glance (`report.glance`), from the runs of the sections that the
    folder can run; a section it cannot run gives a row that says so."""
    can = {k: not s.missing(d) for k, s in SECTIONS.items()}
    effects = synthetic_effects(d)
    base = effects.get("basecourse_compression", {})
    series = d.label("rutting.csv") if can["rut_data"] else MISSING
    planted_base = ("basecourse compression, " + ", ".join(f"{k} = {v:g}" for k, v in base.items()
                                                          if k in ("level_mm", "steel_factor"))) if base else MISSING
    skipped = "not run on this folder"
    rows = []
    if can["mismatch"]:
        final = runs.nominal.at(runs.nominal.stations.cycles.max()).groupby("wheel_path").rut_depth_mm.mean()
        data = d.rutting[d.rutting.cycles == d.rutting.cycles.max()].groupby("wheel_path").rut_depth_mm.mean()
        t = runs.trace
        rows.append({"paper figure or section": "§4.5 (text)", "quantity": "final mean rut, published model",
                     "paper": "rut mostly basecourse compression, which the model lacks",
                     "book": "; ".join(f"{wp}: model {_n(final[wp], 2)} mm, data {_n(data[wp], 2)} mm"
                                       for wp in d.wheel_paths),
                     "verdict": "under-predicted" if (final < data).all() else "mixed",
                     "series": series, "planted by the generator": planted_base,
                     "recovered against the truth": f"trace ranks {candidate_name(t.index[0])} first "
                                                    f"(p = {_n(t.p_value.iloc[0], 2)})"})
    else:
        rows.append({"paper figure or section": "§4.5 (text)", "quantity": "final mean rut", "book": skipped})
    if can["loop"]:
        c = runs.loop.closure
        rows.append({"paper figure or section": "§4.5, §5", "quantity": "rut RMSE on the test epochs (mm)",
                     "paper": "damage models need extending", "book": f"{_n(c.before)} → {_n(c.after)} mm",
                     "verdict": "lower" if c.after < c.before else "not lower", "series": series,
                     "planted by the generator": planted_base,
                     "recovered against the truth": "the planted mechanism, in kind: a basecourse law lowers "
                                                    "the error (its constants: next rows)"
                     if base and c.after < c.before else MISSING})
        for name, unit in (("asphalt-flow stiffening R", ""), ("subgrade strength σ_s", " MPa")):
            r = runs.calibration.loc[name]
            rows.append({"paper figure or section": "§4.5 (text)", "quantity": f"calibrated {name}",
                         "paper": "set by hand (Collop & Cebon)", "book": f"{_n(r.fitted)}{unit}",
                         "verdict": MISSING if r.covered is None else
                         ("recovery check passes" if r.covered else "recovery check fails"), "series": series,
                         "planted by the generator": _n(r.planted) + unit if np.isfinite(r.planted) else MISSING,
                         "recovered against the truth": (f"{_n(r.fitted)}, 90 %: {interval_text(r.lo_5pct, r.hi_95pct)}"
                                                         f"; covers: {'yes' if r.covered else 'no'}")
                         if r.covered is not None else MISSING})
    else:
        rows.append({"paper figure or section": "§4.5, §5", "quantity": "closing the rut loop", "book": skipped})
    lives = runs.verdict.xs(VERDICT_RUNS[0])
    rows.append({"paper figure or section": "§3, §4.5", "quantity": "fatigue life of the first point (lab law)",
                 "paper": f"no failure in 1.7 M cycles; design life {_n(DESIGN_LIFE_CYCLES)}",
                 "book": "; ".join(f"{wp}: {_kcycles(lives.loc[wp, 'life_first_point'])}" for wp in d.wheel_paths),
                 "verdict": "fails too early" if (lives.life_first_point < DESIGN_LIFE_CYCLES).all() else "mixed",
                 "series": "model", "planted by the generator": MISSING, "recovered against the truth": MISSING})
    if can["top_down"]:
        top = top_down_check(d, runs.nominal)
        td = effects.get("top_down_cracking", {})
        rows.append({"paper figure or section": "§4.5 (text)", "quantity": "crack initiation",
                     "paper": "mostly top-down (Kenis & Wang)",
                     "book": f"model bottom-up only; surface criterion {_n(top.predicted_top_down_m.sum())} m "
                             f"against {_n(top.observed_top_down_m.sum())} m",
                     "verdict": "not reproduced", "series": d.label("cracking.csv"),
                     "planted by the generator": f"top-down cracking, calibration {td['calibration']:g}"
                     if "calibration" in td else MISSING,
                     "recovered against the truth": f"rank correlation {_n(top.rank_correlation.mean(), 2)} with the "
                                                    "cracks (level uncalibrated)" if td else MISSING})
    if can["suspensions"]:
        r = wear_ratios(runs.wear)
        sa = r.xs("steel/air", level="ratio")
        rows.append({"paper figure or section": "DIVINE (OECD 1998)", "quantity": "steel/air wear, same path",
                     "paper": f"at least {DIVINE_WEAR_RATIO:g} (measured)",
                     "book": "; ".join(f"{wp}: rut {_n(sa.loc[wp, 'mean_rut_mm'])}, fatigue "
                                       f"{_n(sa.loc[wp, 'fatigue_mean'])}, IRI growth "
                                       f"{_n(sa.loc[wp, 'iri_growth_m_km'])}" for wp in sa.index),
                     "verdict": "below DIVINE" if (sa[["mean_rut_mm", "fatigue_mean"]] < DIVINE_WEAR_RATIO).all().all()
                     else "mixed", "series": "model", "planted by the generator": MISSING,
                     "recovered against the truth": MISSING})
        rows.append({"paper figure or section": "DIVINE (OECD 1998)",
                     "quantity": "air/steel concentration of dynamic loads",
                     "paper": f"about {DIVINE_CONCENTRATION_RATIO:g} (measured)",
                     "book": "; ".join(f"{wp}: {_n(sa.loc[wp, 'concentration_air_over_steel'], 2)}" for wp in sa.index),
                     "verdict": "about as DIVINE" if sa.concentration_air_over_steel.between(0.3, 0.7).all()
                     else "differs", "series": "model", "planted by the generator": MISSING,
                     "recovered against the truth": MISSING})
    else:
        rows.append({"paper figure or section": "DIVINE (OECD 1998)", "quantity": "steel against air, same path",
                     "book": skipped})
    if can["wear_paths"]:
        rows.append({"paper figure or section": "DIVINE (OECD 1998)",
                     "quantity": "steel/air final rut, path against path",
                     "paper": f"at least {DIVINE_WEAR_RATIO:g} (measured)",
                     "book": f"model {_n(wear_ratio(runs.nominal.stations, d, 'rut_depth_mm'))}, data "
                             f"{_n(wear_ratio(d.rutting, d, 'rut_depth_mm'))}",
                     "verdict": "model below the data", "series": series,
                     "planted by the generator": f"steel_factor = {base['steel_factor']:g}"
                     if "steel_factor" in base else MISSING,
                     "recovered against the truth": "not recoverable by a vehicle model" if "steel_factor" in base
                     else MISSING})
    return rows


# ------------------------------------------------------------------------------------ prose of the page
# For the sections a folder may lack: their prose is written here and shown by `report.say`, so a skipped
# section leaves no glue key behind. Numbers go through `report.number`.
def _each(d, fmt) -> str:
    return path_list(d, lambda wp: f"{fmt(wp)} ({wp})")


def prose_data(d) -> str:
    f = data_facts(d)
    final = d.rutting[d.rutting.cycles == d.rutting.cycles.max()].groupby("wheel_path").rut_depth_mm.mean()
    text = (f"The rut depth of every station is recorded at {f['n_epochs']} epochs up to {_n(f['total_cycles_M'])} "
            f"million cycles. **These series are {f['rut_label']}.** At the end the mean rut is "
            f"{_each(d, lambda wp: f'{_n(final[wp], 2)} mm')}")
    if "wear_data" in f:
        text += f": a steel/air ratio of {_n(f['wear_data'])} in the data"
    return text + " ({numref}`fig-damage-data`)."


def prose_stiffness(d, stiff) -> str:
    a = stiff.attrs
    t0, ratio = stiff.index[0], stiff.chain_MPa.iloc[0] / stiff.anchored_fwd_MPa.iloc[0]
    lt = _each(d, lambda wp: f"{_n(a['loading_time_ms'][wp])} ms")
    return (f"The bitumen-to-mix chain alone, with the assumed bitumen, gives {_n(stiff.chain_MPa.iloc[0])} MPa at "
            f"{_n(t0, 2)} °C ({_n(a['fwd_loading_time_ms'])} ms), {_n(ratio, 2)} "
            f"times what the FWD tests gave: its level means little, and only its shape in temperature and loading "
            f"time is used. The curve is anchored at the median back-calculated modulus of {_n(a['anchor_MPa'])} MPa "
            f"at {_n(a['anchor_temperature_C'], 2)} °C (the loop's temperature at the first epoch). The wheel loads a point for "
            f"{lt}; a shorter loading time makes the asphalt stiffer at the same temperature.")


def prose_impulse(d, impulse) -> str:
    tens = _each(d, lambda wp: f"{_n(100 * (impulse[wp].mid_depth_MPa_m > 0).mean(), 2)} %")
    return (f"Under one static pass at the as-built moduli the net deviator impulse at mid-depth is tensile — the "
            f"flow lifts the surface — at {tens} of the stations. The viscous-flow rut of a thin asphalt is the "
            "small difference of two large lobes: its sign and level rest on the one-point rule over the depth and "
            "on the stiffening $R$ (fitted below); the loop allows negative increments, so a station's asphalt rut "
            "can fall between epochs.")


def prose_run(d, runs) -> str:
    r = runs.nominal
    final = r.at(r.stations.cycles.max(), "points").groupby("wheel_path")[
        ["rut_depth_mm", "rut_asphalt_mm", "rut_subgrade_mm"]].mean()
    laps = r.unconverged_laps, r.vehicle_simulations
    return (f"The published model predicts a final mean rut of "
            f"{_each(d, lambda wp: _n(final.loc[wp, 'rut_depth_mm'], 2) + ' mm')}, made of asphalt flow "
            f"({_each(d, lambda wp: _n(final.loc[wp, 'rut_asphalt_mm'], 2) + ' mm')}) and subgrade deformation "
            f"({_each(d, lambda wp: _n(final.loc[wp, 'rut_subgrade_mm'], 2) + ' mm')}) only "
            "({numref}`fig-damage-rut`, {numref}`fig-damage-layers`). The vehicle is re-run on the profile "
            f"whenever its shape has changed; {laps[0]} of the {laps[1]} vehicle laps of this run reached no "
            "periodic steady state (their last lap is used).")


def prose_fatigue(d, runs) -> str:
    v = runs.verdict
    le, od, sf = (v.xs(k) for k in VERDICT_RUNS)
    factor = le.life_p10 / od.life_p10
    early = (le.life_first_point < DESIGN_LIFE_CYCLES).all()
    return (("**With the laboratory law, fatigue fails far too early.** " if early else "")
            + f"The first point fails after "
            f"{_each(d, lambda wp: _kcycles(le.loc[wp, 'life_first_point']) + ' cycles')}, against the CAPTIF "
            f"pavement's design life of about {_n(DESIGN_LIFE_CYCLES)} cycles (seed paper §3) and no fatigue failure "
            "in its 1.7 million cycles. "
            f"The Odemark response, with its higher asphalt strain, shortens the 10th-percentile life by a factor "
            f"{_n(factor.min(), 2)} to {_n(factor.max(), 2)}: the response model alone moves the lives by nearly that "
            f"much. With a shift factor of {SHIFT_FACTOR_RANGE[0]:g} the first point fails after "
            f"{_each(d, lambda wp: _kcycles(sf.loc[wp, 'life_first_point']) + ' cycles')}. The units are not the "
            "cause: the strain enters as a strain, $S_{mix}$ in Pa and $V_B$ in % by volume, and the law reproduces "
            "the Austroads form of the same relationship (`tests/test_damage.py`). No CAPTIF shift factor is "
            "published, so none is fitted; the bottom-up cracking the law predicts was not seen.")


def prose_gauges(d, fatigue) -> str:
    g = fatigue.dropna(subset=["gauge_strain_microstrain"])
    if g.empty:
        return "strains.csv has no working asphalt longitudinal gauge at the first epoch: no comparison."
    def each(col):
        return _each(d, lambda wp: f"{_n(g.loc[wp, col])} µε" if wp in g.index else MISSING)

    return (f"At the strain-gauge stations the model's strain is {each('model_strain_at_gauges_microstrain')}"
            f" against {each('gauge_strain_microstrain')}"
            f" in the gauge records ({d.label('strains.csv')}), and with the recorded strain the same law gives a "
            "median life several times longer (table below): the level of the strain, not the law's units, drives "
            "the early failure.")


def prose_pattern(d, runs) -> str:
    hop = wheel_hop_wavenumbers(d)
    rough = roughening_table(d, runs.suspensions)
    own = {wp: (wp, d.path_info(wp).get("suspension")) for wp in d.wheel_paths}
    static_sd = {wp: runs.suspensions[(wp, STATIC)].at(runs.nominal.stations.cycles.max(), "points") for wp in own}
    static_sd = {wp: t[t.wheel_path == wp].rut_depth_mm.std() for wp, t in static_sd.items()}
    return (f"The SLAVEs hop at {_each(d, lambda wp: _n(hop.loc[own[wp], 'wheel_hop_hz']) + ' Hz')}, a wavelength "
            f"of {_each(d, lambda wp: _n(hop.loc[own[wp], 'wavelength_m']) + ' m')} at the test speeds. On the "
            f"station grid these fold to {_each(d, lambda wp: _n(1 / hop.loc[own[wp], 'alias_c_per_m'], 2) + ' m')} "
            "(the alias $|k - m k_s|$), where they cannot be told from a long-wave pattern "
            "({numref}`fig-damage-rut-pattern`). At profile resolution the dynamic part of the rut has a standard "
            f"deviation of {_each(d, lambda wp: _n(rough.loc[own[wp], 'dynamic_rut_sd_mm'], 2) + ' mm')}, against "
            f"{_each(d, lambda wp: _n(static_sd[wp], 2) + ' mm')} for the whole rut under the static load: the "
            "structure, not the dynamic load, makes most of the rut's variation along the path. The loop's "
            "treatment of this pattern is checked against a hand calculation in `tests/test_model_resolution.py`.")


def prose_suspensions(d, runs) -> str:
    r = wear_ratios(runs.wear).xs("steel/air", level="ratio")
    need = divine_requirements(runs.wear)
    each = lambda col, digits=3: _each(d, lambda wp: _n(r.loc[wp, col], digits))  # noqa: E731
    return (
        "DIVINE's findings are published measurements {cite}`oecd1998divine`: pavement wear under the steel "
        f"suspension *at least {_n(100 * (DIVINE_WEAR_RATIO - 1), 2)} % faster* than under air, and the air "
        f"suspension's concentration of dynamic loads *about {_n(DIVINE_CONCENTRATION_RATIO, 2)} times* "
        "of the steel's. The model's numbers beside them are model results, each suspension run on the same "
        "structure at the same speed:\n\n"
        f"* **Concentration of dynamic loads**: the air SLAVE's dynamic excess of the 95th-percentile aggregate "
        f"force is {each('concentration_air_over_steel', 2)} of the steel's, its DLC "
        f"{each('dlc_air_over_steel', 2)} (the report does not say which measure it used).\n"
        f"* **Mean rut**: steel/air {each('mean_rut_mm')}. The asphalt flow is linear in the force, whose mean "
        "along the path is the static load, and the subgrade law goes as its square.\n"
        f"* **Fatigue**: the mean Miner sum is {each('fatigue_mean')} times higher under steel (90th percentile "
        f"{each('fatigue_p90')}).\n"
        f"* **Roughness**: steel/air IRI growth {each('iri_growth_m_km', 2)}; a ratio below 1 is the opposite of "
        "DIVINE: the first lap's wheel force is correlated with the short-wave profile, so the dynamic part of the "
        "rut falls on the bumps and flattens them.\n\n"
        f"**Why the model's ratio is not DIVINE's.** With the model's DLCs a damage law $\\propto F^p$ would reach "
        f"a steel/air ratio of {DIVINE_WEAR_RATIO:g} only for $p \\approx$ "
        f"{_each(d, lambda wp: _n(need.loc[wp, 'exponent_needed'], 2))}, and a fourth-power law only with a steel "
        f"DLC of {_each(d, lambda wp: _n(need.loc[wp, 'dlc_steel_for_fourth_power'], 2))} (the model's: "
        f"{_each(d, lambda wp: _n(need.loc[wp, 'dlc_steel'], 2))}). The model's laws are of power 1, 2 and 5 in the "
        "load. What is missing or too weak is one of: dynamic loads several times larger than the SLAVE model "
        "gives, a permanent-deformation mechanism far more sensitive to the peak load (the basecourse, whose "
        "compression dominated the post-mortem), or a force–profile phase that deepens the dips rather than the "
        "bumps (the point-contact tyre follows short waves that a real tyre envelopes). No constant is tuned to hit "
        "DIVINE.")


def prose_wear_paths(d, runs) -> str:
    m = wear_mechanism(d, runs.nominal)
    model = wear_ratio(runs.nominal.stations, d, "rut_depth_mm")
    data = wear_ratio(d.rutting, d, "rut_depth_mm")
    steel = m.index[m.suspension == "steel"][0]
    air = m.index[m.suspension == "air"][0]
    text = (f"Compared path against path, as the data must be, the model's steel path ({steel}) ruts "
            f"{'less' if model < 1 else 'more'} than its air path ({air}): a ratio of {_n(model)}, against "
            f"{_n(data)} in the data ({d.label('rutting.csv')}) and 'at least {DIVINE_WEAR_RATIO:g}' in the DIVINE "
            f"report. The paths differ in speed ({_n(m.loc[steel, 'speed_kmh'])} against "
            f"{_n(m.loc[air, 'speed_kmh'])} km/h), so a point is loaded for {_n(m.loc[steel, 'loading_time_ms'])} "
            f"instead of {_n(m.loc[air, 'loading_time_ms'])} ms, and in structure; the asphalt flow ends at a "
            f"steel/air ratio of {_n(m.loc['steel/air', 'rut_asphalt_mm'])} and the subgrade term at "
            f"{_n(m.loc['steel/air', 'rut_subgrade_mm'])}.")
    base = synthetic_effects(d).get("basecourse_compression", {})
    if "steel_factor" in base:
        text += (f" The data's ratio is planted: the generator multiplies the steel path's basecourse compression "
                 f"by steel_factor = {base['steel_factor']:g}, which no vehicle model can reproduce.")
    return text


def prose_feedback(d, feedback) -> str:
    f = feedback
    return (f"The spots where the dynamic force is high rut more: the correlation between a station's initial "
            f"dynamic force and its final rut is {_each(d, lambda wp: _n(f.loc[wp, 'force_rut_correlation'], 2))}; "
            f"the dynamic load coefficient goes from {_each(d, lambda wp: _n(f.loc[wp, 'dlc_first']))} to "
            f"{_each(d, lambda wp: _n(f.loc[wp, 'dlc_last']))} ({{numref}}`fig-damage-feedback`).")


def prose_mismatch(d, runs) -> str:
    iri_d = data_iri(d).sort_values("cycles").groupby("wheel_path").iri_m_km
    iri_m = runs.nominal.paths.sort_values("cycles").groupby("wheel_path").iri_m_km
    e = rut_errors(d, {PUBLISHED: runs.nominal}, 1)
    return (f"Over every station and epoch the rut error of the published model is {_n(e.rmse.iloc[0])} mm RMSE. "
            f"**Roughness** is under-predicted: the IRI of the profiles ({d.label('profiles.csv')}) goes from "
            f"{_each(d, lambda wp: _n(iri_d.first()[wp]))} to {_each(d, lambda wp: _n(iri_d.last()[wp]))} m/km; "
            f"the model starts from the same profiles and ends at {_each(d, lambda wp: _n(iri_m.last()[wp]))} m/km "
            "({numref}`fig-damage-iri`). The profile changes by the difference in rut between neighbouring points, "
            "and with asphalt flow and subgrade deformation that difference is smaller than in the data.")


def prose_trace(d, traced) -> str:
    base = basecourse_planted(d)
    text = (f"The first-ranked explanation is **{candidate_name(traced.index[0])}**, with "
            f"{_n(100 * traced.share.iloc[0], 2)} % of the residual variance (p = {_n(traced.p_value.iloc[0], 2)}).")
    if base:
        text += (" On this folder the basecourse compression is an effect the generator planted "
                 "(`basecourse_compression`, see the warning at the top): finding it is a recovery check of the trace, "
                 "not evidence about CAPTIF. At CAPTIF the evidence is the post-mortem {cite}`kenis1997wang`.")
    return text


def prose_loop(d, loop) -> str:
    c, bp = loop.closure, loop.errors_by_path
    base = basecourse_planted(d)
    each = lambda run, col: _each(d, lambda wp: _n(bp.loc[(wp, run), col], 2))  # noqa: E731
    text = (f"Fitted on the epochs up to {_n(loop.train_max_cycles / 1e6)} million cycles, the model with the "
            f"basecourse sub-model predicts the later epochs with an RMSE of {_n(c.after)} mm, against {_n(c.before)} "
            f"mm for the published model and {_n(loop.errors.loc[('test', REFITTED), 'rmse'])} mm for the refitted "
            f"Collop–Cebon layers (a factor {_n(c.improvement_factor, 2)}; {{numref}}`fig-damage-loop`). The fitted "
            "level is "
            f"$\\beta_{{s1}}$ = {_n(loop.fit['granular']['beta_s1'])} (the MEPDG's global calibration is 1). Per path "
            f"the RMSE goes from {each(PUBLISHED, 'rmse')} to {each(GRANULAR, 'rmse')} mm.")
    if base and c.after < c.before:
        text += (" The lower error recovers an effect the generator planted, not a finding about CAPTIF; and one "
                 "basecourse law for all paths cannot produce a steel/air difference that the generator imposed by a "
                 "factor on one path.")
    return text


def prose_calibration(d, cal) -> str:
    r, s = cal.loc["asphalt-flow stiffening R"], cal.loc["subgrade strength σ_s"]
    text = (f"On {cal.attrs['n_train']} rut depths of {cal.attrs['n_stations']} stations the fit gives $R$ = "
            f"{_n(r.fitted)} (90 % interval {interval_text(r.lo_5pct, r.hi_95pct)}; hand-set default {_n(r.default)}) "
            f"and $\\sigma_s$ = {_n(s.fitted)} MPa ({interval_text(s.lo_5pct, s.hi_95pct)}; default {_n(s.default)}); "
            f"{cal.attrs['n_boot']} bootstrap resamples.")
    if np.isfinite(r.planted):
        text += (f" These data are {d.label('rutting.csv')}, so the fit is a **recovery check** against what the "
                 f"generator planted ($R$ = {_n(r.planted)}, $\\sigma_s$ = {_n(s.planted)} MPa), not a calibration "
                 f"for CAPTIF: the interval of $R$ {'covers' if r.covered else 'does not cover'} the planted value "
                 f"and that of $\\sigma_s$ {'covers' if s.covered else 'does not cover'} it. The recovery check "
                 "fails because the basecourse law the fit uses (Tseng–Lytton) is not the generator's (a power "
                 "law in strain and cycles, larger on the steel path), and the asphalt and subgrade terms take up the "
                 "difference; the intervals are conditional on the fitted ρ factor and reflect the scatter between "
                 "stations only, not this model error. The defaults of the package stay the hand-set values, listed "
                 "as assumptions.")
    return text


def prose_top_down(d, top) -> str:
    return (f"Observed top-down cracking ({d.label('cracking.csv')}): {_n(top.observed_top_down_m.sum())} m over "
            f"all paths; the uncalibrated surface criterion: {_n(top.predicted_top_down_m.sum())} m; rank correlation "
            f"over the stations {_n(top.rank_correlation.mean(), 2)} (mean of the paths). The reconstructed cracking "
            "was itself made with a surface-strain criterion, so an agreement here is not evidence about CAPTIF.")
