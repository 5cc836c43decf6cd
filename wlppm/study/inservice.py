"""In service (LTPP): forecast each later visit of each section and construction from its first visit.

Observables: IRI (mean of the two wheel paths, m/km) and rut depth (mean of the two wheel paths' wire-reference
depths, mm), from `wlppm.measured.load_ltpp` (measured). A *pair* is (origin = the construction's first visit
with the observable, target = a later visit); its horizon is the time between them (years).

Models (`MODELS`; each has ``name``, ``fit(pairs, observable)`` on training pairs and ``predict(pairs,
observable)``, and optionally ``intervals(pairs, observable)``):

* ``persistence``: the origin value;
* ``age_trend``: origin value + b × horizon, b the pooled least-squares rate of the training pairs;
* ``mepdg``: origin IRI + the MEPDG increment (`wlppm.mepdg.iri_increment_m_per_km`) with the distress changes
  *forecast from the origin* (each distress by its own pooled training rate, clipped at zero): the fair peer,
  given what the baselines are given plus climate and the subgrade PI;
* ``mepdg_nowcast``: the same equation with the *measured* distresses at the target visit (optimistic: it sees
  future distresses; where a distress is not measured at both visits, its forecast change is used).
  The MEPDG rut model needs layer strains (a mechanistic run), so both MEPDG columns are IRI only.

Missing MEPDG inputs: the subgrade PI, where empty, is the median of the training sections' known values;
transverse cracking is taken as ft/mi (unit not verified, see data/ltpp/README.md); climate is the section's
mean over its visit years.

Scoring: grouped cross-validation by section (`evaluate`: no section in both fit and score), or fit on one
folder and score on another (``fit=``). RMSE and bias (forecast − measured) per model and horizon band; the
floor is the measured run-to-run scatter of the visits' IRI (`iri_floor`).

Whole-life models (`wlppm.study.inservice_runs`: every section × construction run through the loop, the unknown
structure sampled): ``wlppm``, the first visit plus the loop's increment, median of the Monte Carlo samples, with a
90 % interval calibrated on training residuals (`IntervalCalibration`); ``wlppm_closed``, the same with the loop
closed on the training sections (`WholeLifeClosed`: the residual traced, the effect it points to added as a
correction chosen by grouped cross-validation). Their run inputs come from covariates only (never an observable)
of the reference folder: the fitting folder with ``fit=``, else the scored one, so the runs are made once.

Other data (issue 14): the chapter reads the LTPP contract (``DATA = "ltpp"``), from ``$WLPPM_LTPP`` if set
(a converted folder or one in the upstream raw format), else ``data/ltpp`` (`data_dir`). Optional columns may
be absent (`wlppm.measured.load_ltpp`). ``SECTIONS`` says what each part of the chapter needs (rut depths,
climate for MEPDG, traffic, climate and enough sections for the whole-life runs, more for the closed loop,
repeated profiler runs for the floor); `chapter_models` runs only what the folder supports.

The page (`errors_table`, `errors_figure`, `forecast_figure`, `coverage_table`, `trace_table`,
`mepdg_inputs_table`, `worst_errors`, `verdict`, `glance_rows`) and the exercises (``exercise_*``) are functions
here; the book's cells only call them.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from wlppm import mepdg
from wlppm.measured import DATA_DIR, load_ltpp
from wlppm.study import report
from wlppm.validation import error_table

OBSERVABLES = ("iri_m_per_km", "rut_depth_mm")
KEY = ["section_id", "construction_no"]
#: horizon bands (years since the first visit), [lo, hi)
HORIZON_BANDS = ((0.0, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, np.inf))
#: distresses of the MEPDG IRI model: column of `observations` and its lower/upper physical limit
DISTRESSES = {"fatigue_pct": (0.0, 100.0), "transverse_ft_per_mi": (0.0, np.inf), "rut_depth_mm": (0.0, np.inf)}


#: the chapter reads the LTPP contract (`wlppm.measured.load_ltpp`), not the CAPTIF-contract folder of $WLPPM_DATA
DATA = "ltpp"
#: environment variable naming another LTPP folder for the chapter (converted, or in the upstream raw format)
LTPP_ENV = "WLPPM_LTPP"


def data_dir(path=None) -> Path:
    """The LTPP folder to read: `path`, else ``$WLPPM_LTPP``, else the bundled ``data/ltpp``."""
    return Path(path or os.environ.get(LTPP_ENV) or DATA_DIR / "ltpp")


def load(path=None):
    """The LTPP folder of `data_dir` (a `wlppm.measured.LtppData`)."""
    return load_ltpp(data_dir(path))


# ---------------------------------------------------------------------------------------------- the frame
def observations(d) -> pd.DataFrame:
    """One row per visit: the observables, the MEPDG distresses, the IRI repeatability, climate and section."""
    v = d.visits
    runs = d.profiler_runs.assign(iri=lambda r: 0.5 * (r.iri_left_m_per_km + r.iri_right_m_per_km))
    scatter = runs.groupby(["state_code", "shrp_id", "construction_no", "visit_date"]).iri.agg(["var", "size"])
    scatter = scatter.reindex(pd.MultiIndex.from_frame(v[["state_code", "shrp_id", "construction_no", "visit_date"]]))
    obs = pd.DataFrame({
        "section_id": v.section_id, "construction_no": v.construction_no,
        "visit_date": pd.to_datetime(v.visit_date), "age_years": v.age_years_since_construction,
        "iri_m_per_km": 0.5 * (v.iri_left_m_per_km + v.iri_right_m_per_km),
        # variance of the visit's mean IRI from its runs' scatter (NaN for a single run)
        "iri_var_of_mean": (scatter["var"] / scatter["size"]).to_numpy(),
        "rut_depth_mm": 0.5 * (v.rut_left_wheelpath_wire_ref_mm + v.rut_right_wheelpath_wire_ref_mm),
        "fatigue_pct": v.cracking_mepdg_fatigue_percent,
        "transverse_ft_per_mi": v.cracking_mepdg_transverse_length,  # unit assumed ft/mi (not verified)
        "freeze_index_degC_days": v.freeze_index_degC_days, "annual_precip_mm": v.annual_precip_mm,
        "mean_annual_air_temp_C": v.mean_annual_air_temp_C, "kesal_per_year": v.kesal_per_year,
        "aadtt_trucks_per_day": v.aadtt_ltpp_lane_trucks_per_day})
    climate = obs.groupby(KEY)[["freeze_index_degC_days", "annual_precip_mm"]].transform("mean")
    obs[["section_fi_degC_days", "section_precip_mm"]] = climate.to_numpy()
    s = d.sections[KEY + ["pavement_family", "ac_thickness_mm", "subgrade_plasticity_index"]]
    return obs.merge(s, on=KEY, how="left", validate="many_to_one").sort_values(KEY + ["visit_date"],
                                                                               ignore_index=True)


def forecast_pairs(obs: pd.DataFrame, observable: str) -> pd.DataFrame:
    """(origin, target) pairs: the origin is each construction's first visit with `observable`, the targets its
    later visits with it. Columns ``origin_*`` and ``target_*`` for the observable and the distresses."""
    have = obs[obs[observable].notna()]
    first = have.groupby(KEY).visit_date.transform("min")
    origin, target = have[have.visit_date == first], have[have.visit_date > first]
    cols = ["visit_date", observable, "iri_var_of_mean", *DISTRESSES]
    cols = list(dict.fromkeys(cols))
    pairs = target.merge(origin[KEY + cols].rename(columns={c: f"origin_{c}" for c in cols}), on=KEY)
    pairs = pairs.rename(columns={c: f"target_{c}" for c in cols})
    pairs["horizon_years"] = (pairs.target_visit_date - pairs.origin_visit_date).dt.days / 365.25
    pairs["measured"] = pairs[f"target_{observable}"]
    pairs["origin_value"] = pairs[f"origin_{observable}"]
    return pairs.reset_index(drop=True)


# ---------------------------------------------------------------------------------------------- models
def _pooled_rate(origin, target, horizon) -> float:
    """Least-squares b of (target − origin) = b × horizon over the finite pairs (0 when there are none)."""
    ok = np.isfinite(origin) & np.isfinite(target) & np.isfinite(horizon)
    h = np.asarray(horizon)[ok]
    return float(np.sum((np.asarray(target)[ok] - np.asarray(origin)[ok]) * h) / np.sum(h**2)) if h.size else 0.0


class Persistence:
    name = "persistence"

    def fit(self, pairs, observable):
        return self

    def predict(self, pairs, observable):
        return pairs.origin_value.astype(float)


class AgeTrend:
    """origin + b × horizon, b pooled over the training pairs (per year)."""

    name = "age_trend"

    def fit(self, pairs, observable):
        self.rate_per_year = _pooled_rate(pairs.origin_value, pairs.measured, pairs.horizon_years)
        return self

    def predict(self, pairs, observable):
        return pairs.origin_value + self.rate_per_year * pairs.horizon_years


class MepdgForecast:
    """Origin IRI + the MEPDG increment with distress changes forecast from the origin (``nowcast=False``) or
    measured at the target visit (``nowcast=True``, falling back to the forecast where not measured twice)."""

    def __init__(self, nowcast: bool = False):
        self.nowcast = nowcast
        self.name = "mepdg_nowcast" if nowcast else "mepdg"

    def fit(self, pairs, observable):
        self.rates = {c: _pooled_rate(pairs[f"origin_{c}"], pairs[f"target_{c}"], pairs.horizon_years)
                      for c in DISTRESSES}
        known = pairs.drop_duplicates(KEY).subgrade_plasticity_index.dropna()
        self.plasticity_default = float(known.median()) if len(known) else 0.0
        return self

    def distress_changes(self, pairs) -> dict:
        out = {}
        for c, (lo, hi) in DISTRESSES.items():
            start = pairs[f"origin_{c}"].fillna(0.0)
            forecast = np.clip(start + self.rates[c] * pairs.horizon_years, lo, hi) - start
            measured = pairs[f"target_{c}"] - pairs[f"origin_{c}"]
            out[c] = measured.fillna(forecast) if self.nowcast else forecast
        return out

    def predict(self, pairs, observable):
        if observable != "iri_m_per_km":
            return pd.Series(np.nan, index=pairs.index)  # the MEPDG rut model needs layer strains
        dc = self.distress_changes(pairs)
        pi = pairs.subgrade_plasticity_index.fillna(self.plasticity_default)
        return pairs.origin_value + mepdg.iri_increment_m_per_km(
            pairs.horizon_years, dc["fatigue_pct"], dc["transverse_ft_per_mi"], dc["rut_depth_mm"], pi,
            pairs.section_precip_mm, pairs.section_fi_degC_days)


class WholeLife:
    """The whole-life model's forecast (`wlppm.study.inservice_runs`): the median of the Monte Carlo samples
    (columns ``wl_median``, ``wl_q05``, ``wl_q95``, ``wl_sd`` of the pairs, `attach_whole_life`). Nothing of it is
    fitted but its 90 % interval's calibration (`IntervalCalibration`): the raw interval is the samples' 5–95 %
    range."""

    name = "wlppm"

    def fit(self, pairs, observable):
        self.calibration = IntervalCalibration.fit(pairs.measured - pairs.wl_median, pairs.wl_sd,
                                                   pairs.horizon_years)
        return self

    def predict(self, pairs, observable):
        return pairs.wl_median.astype(float)

    def intervals(self, pairs, observable) -> dict:
        lo, hi = self.calibration.interval(pairs.wl_median, pairs.wl_sd, pairs.horizon_years)
        return {"raw_lo": pairs.wl_q05, "raw_hi": pairs.wl_q95, "lo": lo, "hi": hi}


class WholeLifeClosed(WholeLife):
    """The whole-life forecast with the loop closed on the training sections: the residual (measured − wlppm)
    traced against every covariate (`closed_loop_candidates`) with `wlppm.validation.trace`, permuted within
    sections (each section gives several visits: the base model is one mean per section, so what is tested is
    how the residual grows along a section's visits), and the selected candidates added as a correction whose
    family is chosen by grouped cross-validation by section (`wlppm.validation.fit_correction`). Nothing
    selected: no correction. The 90 % interval is calibrated on the corrected training residuals. With
    ``report=False`` (the fits inside the chapter's folds, which the outer cross-validation scores) the
    correction's own nested before/after is skipped: the same family and parameters, less time."""

    name = "wlppm_closed"
    #: permutations of the trace and bootstrap draws of the correction (held-out scoring needs neither many)
    settings = {"n_permutations": 499, "n_boot": 50, "seed": 0}
    #: fewest training pairs and sections for which the loop is closed (else no correction)
    min_rows, min_sections = 30, 10
    #: the correction families compared (`wlppm.validation.correction.FAMILIES` but the hinge, whose break
    #: search over several candidates costs more than the rest together: a time-budget choice)
    families = ("none", "constant", "linear", "power", "step", "monotone")

    def __init__(self, report: bool = False):
        self.report = report

    def fit(self, pairs, observable):
        from wlppm.validation import fit_correction, trace

        p = pairs[pairs.wl_median.notna()]
        residual = p.measured - p.wl_median
        cand = closed_loop_candidates(p)
        self.trace = self.correction = None
        if len(p) < self.min_rows or p.section_id.nunique() < self.min_sections:
            return super().fit(p, observable)  # too few training sections to trace and cross-validate
        self.trace = trace(residual, cand, groups=p.section_id, null="within", influence=False,
                           n_permutations=self.settings["n_permutations"], seed=self.settings["seed"])
        selected = list(self.trace.index[self.trace.selected])
        n_boot = self.settings["n_boot"] if self.report else 0
        self.correction = fit_correction(residual, cand[selected], groups=p.section_id.to_numpy(),
                                         families=self.families, n_boot=n_boot, seed=self.settings["seed"],
                                         nested=self.report) if selected else None
        corrected = p.assign(wl_median=p.wl_median + self._g(p))
        return super().fit(corrected, observable)

    def _g(self, pairs):
        if self.correction is None or self.correction.family == "none":
            return np.zeros(len(pairs))
        return self.correction.predict(closed_loop_candidates(pairs))

    def predict(self, pairs, observable):
        return pairs.wl_median.astype(float) + self._g(pairs)

    def intervals(self, pairs, observable) -> dict:
        g = self._g(pairs)
        return super().intervals(pairs.assign(wl_median=pairs.wl_median + g, wl_q05=pairs.wl_q05 + g,
                                              wl_q95=pairs.wl_q95 + g), observable)

    def effect(self, observable) -> dict | None:
        """The effect added, in the ``effects_added`` form of the JSON summary (None when none was)."""
        c = self.correction
        if c is None or c.family == "none":
            return None
        return {"observable": observable, "candidate": "intercept" if c.family == "constant" else " + ".join(c.candidates),
                "form": f"{c.mode} {c.family}", "parameters": {k: float(v) for k, v in c.parameters.items()}}


def closed_loop_candidates(pairs: pd.DataFrame) -> pd.DataFrame:
    """Every covariate of the data as a candidate explanation of a forecast residual: the horizon, the
    whole-life model's own increment, the target visit's age, and each section covariate times the horizon
    (an effect on the rate of change: within a section only that varies) — initial value, freezing index,
    precipitation, air temperature, traffic (ESAL/year as the runs used it: counted, else the samples' median),
    trucks/day, AC thickness, subgrade PI, and the families ACATB and ACTB (against ACUB)."""
    h = pairs.horizon_years.astype(float)
    rate = lambda col: pairs[col].astype(float) * h
    out = pd.DataFrame({
        "horizon_years": h, "model_increment": pairs.wl_median - pairs.origin_value,
        "age_at_target_years": pairs.age_years, "initial_value_x_horizon": rate("origin_value"),
        "freeze_index_x_horizon": rate("section_fi_degC_days"), "precipitation_x_horizon": rate("section_precip_mm"),
        "air_temperature_x_horizon": rate("mean_annual_air_temp_C"),
        "esal_per_year_x_horizon": rate("wl_esal_per_year"),
        "trucks_per_day_x_horizon": rate("aadtt_trucks_per_day"), "ac_thickness_x_horizon": rate("ac_thickness_mm"),
        "subgrade_pi_x_horizon": rate("subgrade_plasticity_index"),
        "acatb_x_horizon": (pairs.pavement_family == "ACATB") * h, "actb_x_horizon": (pairs.pavement_family == "ACTB") * h},
        index=pairs.index)
    return out


MODELS = {"persistence": Persistence, "age_trend": AgeTrend, "mepdg": MepdgForecast,
          "mepdg_nowcast": lambda: MepdgForecast(nowcast=True), "wlppm": WholeLife, "wlppm_closed": WholeLifeClosed}
#: the models that need the whole-life runs
WHOLE_LIFE = ("wlppm", "wlppm_closed")


# ---------------------------------------------------------------------------------------------- sections
def _n_forecast_sections(d, observable: str) -> int:
    """Sections with at least one forecast pair of `observable` (a construction with two visits having it)."""
    p = forecast_pairs(observations(d), observable)
    return int(p.section_id.nunique())


def _needs_columns(*columns):
    def check(d):
        empty = [f"`{c}`" for c in columns if d.visits[c].isna().all()]
        return f"values in visits.csv column {', '.join(empty)}" if empty else None
    return check


def _pairs_check(observable, what):
    def check(d):
        return None if _n_forecast_sections(d, observable) else f"a construction with two visits that have {what}"
    return check


def _whole_life_check(d):
    """The whole-life runs need a reference folder (`inservice_runs.reference_problem`) and at least
    `MIN_WHOLE_LIFE_SECTIONS` sections with IRI pairs, so that every fold calibrates its interval on three."""
    from wlppm.study.inservice_runs import reference_problem

    problem = reference_problem(d)
    if problem:
        return problem
    n = _n_forecast_sections(d, "iri_m_per_km")
    return (f"at least {MIN_WHOLE_LIFE_SECTIONS} sections with two IRI visits (the folder has {n})"
            if n < MIN_WHOLE_LIFE_SECTIONS else None)


def _closed_loop_check(d):
    problem = _whole_life_check(d)
    if problem:
        return problem
    n = _n_forecast_sections(d, "iri_m_per_km")
    need = int(np.ceil(WholeLifeClosed.min_sections * N_FOLDS / (N_FOLDS - 1)))
    return (f"at least {need} sections with two IRI visits, so that every fold trains on "
            f"{WholeLifeClosed.min_sections} (the folder has {n})") if n < need else None


def _floor_check(d):
    f = iri_floor(forecast_pairs(observations(d), "iri_m_per_km"))
    return None if f["n_pairs"] else "visits with at least two profiler runs at both ends of a forecast pair"


#: folds of the grouped cross-validation, and the fewest sections with IRI pairs for the whole-life runs (every
#: fold then trains on at least three)
N_FOLDS = 5
MIN_WHOLE_LIFE_SECTIONS = 4
_S = report.Section
SECTIONS = {
    "iri": _S("iri", "IRI forecasts", "every later visit's IRI forecast from the first visit, errors per horizon",
              check=_pairs_check("iri_m_per_km", "IRI")),
    "rut": _S("rut", "rut depth forecasts", "rut depth forecasts from the first visit and their errors per horizon",
              check=_pairs_check("rut_depth_mm", "a rut depth (`rut_left_wheelpath_wire_ref_mm`, "
                                                 "`rut_right_wheelpath_wire_ref_mm`)")),
    "mepdg": _S("mepdg", "the MEPDG IRI model", "the MEPDG / Pavement ME global IRI model as a forecast peer",
                check=_needs_columns("annual_precip_mm", "freeze_index_degC_days")),
    "floor": _S("floor", "the measurement floor", "the profiler's run-to-run scatter as the RMSE no model can beat",
                check=_floor_check),
    "whole_life": _S("whole_life", "the whole-life model on the sections",
                     "the Collop–Cebon loop run on every section with sampled structure, its errors and its "
                     "90 % intervals' coverage", check=_whole_life_check),
    "closed_loop": _S("closed_loop", "closing the loop on measured data",
                      "the whole-life residual traced against every covariate, the effect added and the error "
                      "before and after", check=_closed_loop_check),
}


def chapter_models(d) -> tuple:
    """The models the chapter runs on LTPP data `d`: the baselines always, MEPDG with the climate, the
    whole-life models with what their runs and the closed loop need (`SECTIONS`)."""
    can = {k: not SECTIONS[k].missing(d) for k in ("mepdg", "whole_life", "closed_loop")}
    return tuple(m for m in MODELS if m not in ("mepdg", "mepdg_nowcast", *WHOLE_LIFE)
                 or (m.startswith("mepdg") and can["mepdg"]) or (m == "wlppm" and can["whole_life"])
                 or (m == "wlppm_closed" and can["closed_loop"]))


# ---------------------------------------------------------------------------------------------- intervals
@dataclass
class IntervalCalibration:
    """A 90 % interval from a point forecast f, the Monte Carlo spread s and the horizon h, calibrated on
    training residuals r = measured − f: the model-error variance σ²(h) = a + b h (least squares of r² on h,
    a, b ≥ 0: a random walk from the origin plus the scatter of the measurement), then the half-width
    q · sqrt(s² + σ²(h)) with q the 90 % quantile of |r| / sqrt(s² + σ²(h)) on the training pairs (a split-
    conformal factor, so the training coverage is 90 % by construction and the held-out one is the test)."""

    a: float
    b: float
    q: float
    level: float = 0.9

    @classmethod
    def fit(cls, residual, spread, horizon, level: float = 0.9) -> "IntervalCalibration":
        r, s, h = (np.asarray(x, float) for x in (residual, spread, horizon))
        ok = np.isfinite(r) & np.isfinite(s) & np.isfinite(h)
        r, s, h = r[ok], s[ok], h[ok]
        if r.size < 3:
            raise ValueError("interval calibration needs at least 3 training residuals")
        from scipy.optimize import nnls

        (a, b), _ = nnls(np.column_stack([np.ones_like(h), h]), r**2)
        scale = np.sqrt(s**2 + a + b * h)
        q = float(np.quantile(np.abs(r) / np.where(scale > 0, scale, np.inf), level))
        return cls(float(a), float(b), q, level)

    def interval(self, forecast, spread, horizon):
        half = self.q * np.sqrt(np.asarray(spread, float) ** 2 + self.a + self.b * np.asarray(horizon, float))
        f = np.asarray(forecast, float)
        return f - half, f + half


def coverage(measured, lo, hi) -> float:
    """Share of the finite measured values inside [lo, hi] (pairs with an interval only)."""
    m, lo, hi = (np.asarray(x, float) for x in (measured, lo, hi))
    ok = np.isfinite(m) & np.isfinite(lo) & np.isfinite(hi)
    return float(np.mean((m[ok] >= lo[ok]) & (m[ok] <= hi[ok]))) if ok.any() else float("nan")


# ---------------------------------------------------------------------------------------------- scoring
def section_folds(sections, n_folds: int = 5, seed: int = 0) -> dict:
    """Section id -> fold (0..n_folds−1), a seeded shuffle of the sorted ids (no id is special)."""
    ids = np.array(sorted(set(sections)))
    order = np.random.default_rng(seed).permutation(ids.size)
    return dict(zip(ids[order], np.arange(ids.size) % n_folds))


def _predict(train, test, observable, models):
    out = pd.DataFrame(index=test.index)
    for name in models:
        model = MODELS[name]().fit(train, observable)
        out[name] = model.predict(test, observable).to_numpy()
        for key, values in (model.intervals(test, observable).items() if hasattr(model, "intervals") else ()):
            out[f"{name}_{key}"] = np.asarray(values, float)
    return out


@dataclass
class InserviceResult:
    """Forecast pairs with one column per model (``predictions[observable]``), how they were scored, and the
    IRI floor."""

    predictions: dict
    scheme: str
    models: tuple
    iri_floor: dict
    runs: dict | None = None  #: the whole-life runs ("score", "fit" tables, "reference", "inputs") if any
    effects_added: tuple = ()  #: [{observable, candidate, form, parameters}] of the closed loop
    closed: dict = None  #: observable -> `WholeLifeClosed` fitted on all fitting sections (trace, correction)

    def errors(self, observable: str) -> pd.DataFrame:
        """RMSE, bias, … per model over all horizons and per horizon band (error_table rows)."""
        p = self.predictions[observable]
        tables = [pd.DataFrame(columns=["horizon", "model", "rmse", "bias", "n", "n_sections"])]
        for lo, hi in ((0.0, np.inf), *HORIZON_BANDS):
            band = p[(p.horizon_years >= lo) & (p.horizon_years < hi)]
            if band.measured.notna().sum() == 0:
                continue
            t = error_table(band.measured, **{m: band[m] for m in self.models if band[m].notna().any()})
            label = "all" if (lo, hi) == (0.0, np.inf) else f"{lo:g}-{hi:g} y"
            tables.append(t.assign(horizon=label, n_sections=band.section_id.nunique()))
        if len(tables) == 1:
            return tables[0].set_index(["horizon", "model"])
        return pd.concat(tables[1:]).rename_axis("model").reset_index().set_index(["horizon", "model"])

    def summary(self) -> dict:
        """The ``inservice --json`` layout: per observable n_sections, n_visits, rmse and bias of the models of
        `JSON_MODELS` (null where a model gives no forecast of it or was not run on the folder) and the held-out
        coverage of the calibrated 90 % interval of the closed-loop forecast (of the load-only one where the loop
        was not closed); the effects added by closing the loop."""
        out = {}
        closed = "wlppm_closed" if "wlppm_closed" in self.models else "wlppm"
        for obs, p in self.predictions.items():
            e = self.errors(obs)
            e = e.loc["all"] if "all" in e.index.get_level_values("horizon") else e.droplevel("horizon")
            out[obs] = {"n_sections": int(p.section_id.nunique()), "n_visits": int(len(p)),
                        "rmse": {m: _num(e.rmse.get(m)) for m in JSON_MODELS},
                        "bias": {m: _num(e.bias.get(m)) for m in JSON_MODELS},
                        "coverage_90": _num(self.coverage(obs, closed).get("calibrated"))}
        return {"observables": out, "effects_added": list(self.effects_added)}

    def coverage(self, observable: str, model: str = "wlppm") -> dict:
        """Held-out share of measured values inside the model's raw (Monte Carlo 5–95 %) and calibrated 90 %
        intervals, over the pairs that have one."""
        p = self.predictions[observable]
        if f"{model}_lo" not in p:
            return {}
        return {"raw": coverage(p.measured, p[f"{model}_raw_lo"], p[f"{model}_raw_hi"]),
                "calibrated": coverage(p.measured, p[f"{model}_lo"], p[f"{model}_hi"])}


#: the models of the ``--json`` layout
JSON_MODELS = ("persistence", "age_trend", "mepdg", "wlppm", "wlppm_closed")


def _num(x):
    return None if x is None or not np.isfinite(x) else float(x)


#: Monte Carlo samples per section: the command's default, and the book's (chosen for its time budget)
DEFAULT_SAMPLES = 10
BOOK_SAMPLES = 3


def evaluate(score=None, fit=None, models=None, n_folds: int = N_FOLDS, seed: int = 0,
             samples: int = DEFAULT_SAMPLES, scheduler=None, progress: bool = False, cache=False) -> InserviceResult:
    """Forecast every later visit of `score` (an `LtppData`, default `load()`) from its first visit, by
    `models` (default: those the folder supports, `chapter_models` of the reference folder).

    Without `fit`: grouped cross-validation by section in `n_folds` seeded folds. With `fit` (another
    `LtppData`): every model is fitted on all of `fit` and scored on `score`, with no refit on it. The
    whole-life models run `samples` Monte Carlo samples per section (`inservice_runs.monte_carlo` with
    `scheduler`); their inputs come from the covariates of the reference folder (`fit`, else `score`).
    `cache`: False (default) runs them; None or a folder keeps the run table there (`inservice_runs.cached`:
    the same inputs, samples and package source give the stored table; the numbers are the same either way)."""
    score = score if score is not None else load()
    models = tuple(models) if models is not None else chapter_models(fit if fit is not None else score)
    obs = observations(score)
    fit_obs = observations(fit) if fit is not None else None
    runs = _whole_life_runs(score, fit, obs, fit_obs, samples, scheduler, progress, cache) \
        if any(m in WHOLE_LIFE for m in models) else None
    predictions, closed = {}, {}
    for observable in OBSERVABLES:
        pairs = forecast_pairs(obs, observable)
        if runs is not None:
            pairs = attach_whole_life(pairs, runs["score"], observable)
        if fit_obs is not None:
            train = forecast_pairs(fit_obs, observable)
            if runs is not None:
                train = attach_whole_life(train, runs["fit"], observable)
            pred = _predict(train, pairs, observable, models)
        else:
            fold = pairs.section_id.map(section_folds(obs.section_id, n_folds, seed))
            parts = [_predict(pairs[fold != k], pairs[fold == k], observable, models)
                     for k in range(n_folds) if (fold == k).any()]
            pred = pd.concat(parts).sort_index() if parts else pd.DataFrame(index=pairs.index, columns=list(models))
        predictions[observable] = pd.concat([pairs, pred], axis=1)
        fitting = train if fit_obs is not None else pairs
        if "wlppm_closed" in models and fitting.wl_median.notna().sum() >= 3:
            # the loop closed on all of the fitting sections: the effect reported
            closed[observable] = WholeLifeClosed(report=True).fit(fitting, observable)
    scheme = f"fit on {fit.path}" if fit is not None else f"grouped {n_folds}-fold cross-validation by section"
    effects = tuple(e for e in (m.effect(o) for o, m in closed.items()) if e is not None)
    return InserviceResult(predictions, scheme, tuple(models), iri_floor(predictions["iri_m_per_km"]), runs,
                           effects, closed)


def _whole_life_runs(score, fit, obs, fit_obs, samples, scheduler, progress, cache=False) -> dict:
    from wlppm.study import inservice_runs as wl

    reference = wl.Reference.from_data(fit if fit is not None else score)
    inputs = {"score": wl.section_inputs(score, reference, obs)}
    if fit is not None:
        inputs["fit"] = wl.section_inputs(fit, reference, fit_obs)
    every = [i for group in inputs.values() for i in group]
    table = wl.cached("monte_carlo", (every, samples), lambda: wl.monte_carlo(every, samples, scheduler, progress),
                      cache)
    out = {name: table[table.section_id.isin({i.section_id for i in group})] for name, group in inputs.items()}
    out["reference"] = reference
    out["inputs"] = inputs
    return out


def attach_whole_life(pairs: pd.DataFrame, runs: pd.DataFrame, observable: str) -> pd.DataFrame:
    """`pairs` with the whole-life forecast's median, 5 % and 95 % quantiles and standard deviation over the
    Monte Carlo samples that did not diverge (``wl_median``, ``wl_q05``, ``wl_q95``, ``wl_sd``) and the share of
    samples that diverged (``wl_diverged``)."""
    from wlppm.study.inservice_runs import forecast_samples

    x = forecast_samples(runs, pairs, observable)
    esal = runs.groupby(KEY).esal_per_year.median()  # counted, or the median of the samples' draws
    pairs = pairs.assign(wl_esal_per_year=esal.reindex(pd.MultiIndex.from_frame(pairs[KEY])).to_numpy())
    ok = np.isfinite(x)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all samples of a pair diverged: NaN, counted
        stats = {"wl_median": np.nanmedian(x, axis=1), "wl_q05": np.nanquantile(x, 0.05, axis=1),
                 "wl_q95": np.nanquantile(x, 0.95, axis=1),
                 "wl_sd": np.where(ok.sum(axis=1) > 1, np.nanstd(x, axis=1, ddof=1), 0.0),
                 "wl_diverged": 1.0 - ok.mean(axis=1)}
    return pairs.assign(**stats)


def iri_floor(pairs: pd.DataFrame) -> dict:
    """The RMSE no IRI forecast can beat: the measured run-to-run scatter of the visit means at both ends of
    each pair (the origin anchors every model), sqrt(mean(var_origin + var_target)), over pairs with ≥ 2 runs at
    both visits; and the rms standard error of one visit's mean."""
    v = pairs.origin_iri_var_of_mean + pairs.target_iri_var_of_mean
    ok, target = v.notna(), pairs.target_iri_var_of_mean.dropna()
    return {"rmse_floor_m_per_km": float(np.sqrt(v[ok].mean())) if ok.any() else float("nan"),
            "n_pairs": int(ok.sum()),
            "visit_mean_se_m_per_km": float(np.sqrt(target.mean())) if len(target) else float("nan")}


# ---------------------------------------------------------------------------------------------- the page
#: how the page names the models and the observables
LABELS = {"persistence": "persistence", "age_trend": "age trend", "mepdg": "MEPDG (forecast distresses)",
          "mepdg_nowcast": "MEPDG (measured distresses)", "wlppm": "whole-life model",
          "wlppm_closed": "whole-life, loop closed"}
UNITS = {"iri_m_per_km": "m/km", "rut_depth_mm": "mm"}
NAMES = {"iri_m_per_km": "IRI", "rut_depth_mm": "rut depth"}


def errors_by_horizon(result: InserviceResult, observable: str, stat: str = "rmse") -> pd.DataFrame:
    """One row per model, one column per horizon band (and "all"): the error statistic `stat` (rmse, bias),
    plus the number of pairs of each band in a last row."""
    e = result.errors(observable)
    if e.empty:
        return pd.DataFrame()
    wide = e[stat].unstack("horizon")
    order = [h for h in ["all", *(f"{lo:g}-{hi:g} y" for lo, hi in HORIZON_BANDS)] if h in wide.columns]
    wide = wide[order].reindex([m for m in result.models if m in wide.index])
    wide.index = [LABELS[m] for m in wide.index]
    pairs = e["n"].unstack("horizon")[order].max().rename("pairs (number)")
    return pd.concat([wide, pairs.to_frame().T]).rename_axis("model").reset_index()


def band_words(label: str) -> str:
    """A horizon band's label ("2-5 y", "10-inf y", "all") in words."""
    if label == "all":
        return "all horizons"
    lo, hi = label.removesuffix(" y").split("-")
    return f"{lo} years or more" if hi == "inf" else f"{lo}–{hi} years"


def errors_table(result: InserviceResult, observable: str, stat: str = "rmse"):
    """`errors_by_horizon` as a page table (columns: model, all horizons, each band; unit in the headers)."""
    wide = errors_by_horizon(result, observable, stat)
    unit = UNITS[observable]
    cols = {"model": "model"}
    cols.update({h: f"{band_words(h)} ({unit})" for h in wide.columns if h != "model"})
    what = {"rmse": "RMSE", "bias": "Bias (forecast − measured)"}.get(stat, stat)
    return report.table(wide, cols, digits=3,
                        caption=f"{what} of the {NAMES[observable]} forecasts ({unit}) per model and years since the "
                                "first visit, held-out LTPP sections (measured); the last row counts the pairs")


def errors_figure(result: InserviceResult, models=None):
    """RMSE per horizon band for each model, IRI (with the measurement floor) and rut depth side by side."""
    import matplotlib.pyplot as plt

    obs = [o for o in OBSERVABLES if not result.errors(o).empty]
    fig, axes = plt.subplots(1, len(obs), figsize=(7.0, 3.6), squeeze=False)
    for ax, o in zip(axes[0], obs):
        wide = result.errors(o).rmse.unstack("horizon")
        bands = [f"{lo:g}-{hi:g} y" for lo, hi in HORIZON_BANDS if f"{lo:g}-{hi:g} y" in wide.columns]
        x = np.arange(len(bands))
        for m, marker in zip(models or result.models, "os^vD<>"):
            if m in wide.index:
                ax.plot(x, wide.loc[m, bands], marker=marker, ms=4, lw=1.2, label=LABELS[m])
        if o == "iri_m_per_km" and np.isfinite(result.iri_floor["rmse_floor_m_per_km"]):
            ax.axhline(result.iri_floor["rmse_floor_m_per_km"], color="k", ls=":", lw=1, label="measurement floor")
        ax.set_xticks(x, [band_words(b).removesuffix(" years").replace(" years or more", "+") for b in bands],
                      fontsize=9)
        ax.set_xlabel("years since the first visit", fontsize=9)
        ax.set_ylabel(f"{NAMES[o]} RMSE ({UNITS[o]})", fontsize=9)
        ax.tick_params(labelsize=9)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.17, 1, 1))
    return fig


def forecast_figure(result: InserviceResult, observable: str = "iri_m_per_km", models=None, ax=None):
    """Forecast against measured (LTPP) for each model, with the line of equality. Returns the axes."""
    import matplotlib.pyplot as plt

    p = result.predictions[observable]
    models = [m for m in (models or result.models) if m in p and p[m].notna().any()]
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 5.0))
    for m, marker in zip(models, "os^vD<>"):
        ax.plot(p.measured, p[m], marker, ms=3, alpha=0.45, label=LABELS.get(m, m))
    lim = [np.nanmin(p.measured), np.nanmax(p.measured)]
    ax.plot(lim, lim, "k-", lw=1, label="equality")
    unit = UNITS[observable]
    ax.set_xlabel(f"measured {NAMES[observable]} (LTPP, {unit})", fontsize=9)
    ax.set_ylabel(f"forecast {NAMES[observable]} ({unit})", fontsize=9)
    ax.tick_params(labelsize=9)
    ax.set_xlim(lim)
    ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, frameon=False)
    ax.grid(alpha=0.3)
    return ax


def coverage_table(result: InserviceResult):
    """Held-out share of measured values inside the raw (Monte Carlo 5–95 %) and calibrated 90 % intervals."""
    rows = [{"observable": NAMES[o], "model": LABELS[m], "raw": 100 * c["raw"], "calibrated": 100 * c["calibrated"]}
            for o in OBSERVABLES for m in WHOLE_LIFE if m in result.models
            for c in [result.coverage(o, m)] if c]
    return report.table(pd.DataFrame(rows), {"observable": "observable", "model": "model",
                                             "raw": "raw interval (% inside)", "calibrated": "calibrated (% inside)"},
                        digits=3, caption="Share of the measured values of held-out LTPP sections inside the "
                                          "whole-life forecasts' raw and calibrated 90 % intervals")


def trace_table(result: InserviceResult, observable: str):
    """The closed loop's trace on all fitting sections: candidate, selected, share of variance, coefficient,
    family-wise p-value."""
    t = result.closed[observable].trace.reset_index(names="candidate")
    t["candidate"] = t.candidate.str.replace("_", " ")
    return report.table(t, {"candidate": "candidate", "selected": "selected", "share": "share of variance",
                            "coefficient": f"coefficient ({UNITS[observable]} per unit)",
                            "p_value": "p (family-wise)"}, digits=3,
                        caption=f"The {NAMES[observable]} residual of the whole-life forecast (measured − model) "
                                "traced against each covariate on all LTPP sections, the null permuted within sections")


MEPDG_INPUTS = (
    ("IRI_0, the as-built IRI", "not measured", "the forecast anchors on the first visit's IRI; the model is "
     "linear, so only increments between two visits are needed"),
    ("Age", "construction date, often missing", "enters only through the elapsed time between the visits"),
    ("FC_Total, wheel-path fatigue cracking (% of lane area)", "MEPDG alligator cracking only",
     "longitudinal wheel-path cracking left out (its length unit is not verified): FC_Total under-stated"),
    ("TC, transverse cracking (ft/mi)", "a length with its unit not verified", "taken as ft/mi (magnitudes fit)"),
    ("RD, mean rut depth (in)", "wire-reference rut per wheel path (mm)", "mean of the two paths, / 25.4"),
    ("PI, subgrade plasticity index (%)", "about one section in six", "the training sections' median elsewhere"),
    ("Precip (in/year), FI (°F-days)", "per calendar year (mm, °C-days)", "section means; / 25.4 and × 1.8"),
    ("distresses at the target visit", "measured, but in the future",
     "forecast from the first visit by pooled training rates (the fair peer); the nowcast row uses the measured"),
)


def mepdg_inputs_table():
    """Each input of the MEPDG IRI model, what the LTPP extract has, and how the chapter handles it."""
    return report.table(pd.DataFrame(MEPDG_INPUTS, columns=["input", "in the data", "handled"]),
                        caption="Each input of the MEPDG IRI model, what the LTPP extract holds of it, and how the "
                                "chapter supplies it")


def worst_errors(result: InserviceResult, model: str = "wlppm", share: float = 0.05) -> dict:
    """The `share` of IRI pairs with `model`'s largest absolute errors against all pairs: the share of
    over-forecasts, the median air temperature, traffic, horizon and measured change."""
    p = result.predictions["iri_m_per_km"]
    p = p[p[model].notna()]
    err = (p[model] - p.measured).abs()
    worst = p[err >= err.quantile(1 - share)]
    med = lambda df, c: float(df[c].median())
    return {"n": len(worst), "over_pct": 100 * float((worst[model] > worst.measured).mean()),
            "temp_worst_C": med(worst, "mean_annual_air_temp_C"), "temp_all_C": med(p, "mean_annual_air_temp_C"),
            "kesal_worst": med(worst, "wl_esal_per_year") / 1e3, "kesal_all": med(p, "wl_esal_per_year") / 1e3,
            "horizon_worst_y": med(worst, "horizon_years"), "horizon_all_y": med(p, "horizon_years"),
            "change_worst": float((worst.measured - worst.origin_value).median()),
            "change_all": float((p.measured - p.origin_value).median()),
            "model_change_worst": float((worst[model] - worst.origin_value).median())}


def verdict(result: InserviceResult) -> str:
    """Whether the closed-loop model beats the load-only one, persistence and MEPDG in held-out IRI RMSE, by how
    much, where the age trend stands, and whether its 90 % intervals cover 85–95 % (markdown)."""
    e = result.errors("iri_m_per_km").loc["all"].rmse
    cw = e["wlppm_closed"]
    rivals = [m for m in ("wlppm", "persistence", "mepdg", "age_trend") if m in e.index]
    beaten = [m for m in rivals if cw < e[m]]
    lost = [m for m in rivals if cw >= e[m]]
    fmt = lambda ms: ", ".join(f"{LABELS[m]} ({cw:.3f} against {e[m]:.3f} m/km)" for m in ms)
    parts = []
    if beaten:
        parts.append("On held-out sections the closed-loop model beats " + fmt(beaten))
    if lost:
        parts.append(("it does not beat " if beaten else "On held-out sections the closed-loop model does not beat ")
                     + fmt(lost))
    if "age_trend" in lost:
        parts.append(f"it trails the age trend by {cw - e['age_trend']:.3f} m/km because, with the load-driven "
                     "increment traced away, what the closed loop adds is a growth with time, which is what the age "
                     "trend already is, fitted with more parameters on the same training sections")
    cov = 100 * result.coverage("iri_m_per_km", "wlppm_closed")["calibrated"]
    off = "inside" if 85 <= cov <= 95 else f"outside, by {min(abs(cov - 85), abs(cov - 95)):.1f} points,"
    parts.append(f"its calibrated 90 % intervals cover {cov:.1f} % of the held-out IRI ({off} the 85–95 % asked for)")
    return "; ".join(parts) + "."


def glance_rows(result: InserviceResult | None) -> list[dict]:
    """The chapter's rows of the results-at-a-glance table (`report.glance`): the LTPP sections are measured and
    outside the seed paper, nothing is planted. `result` None: the rows say the chapter did not run."""
    base = {"paper figure or section": "– (LTPP: beyond the paper)", "paper": "not in the paper",
            "series": "measured", "planted by the generator": "–", "recovered against the truth": "–"}
    quantities = ("IRI forecast RMSE, held out", "rut forecast RMSE, held out", "90 % interval coverage of IRI")
    if result is None:
        return [{**base, "quantity": q, "book": "not run on this folder", "verdict": "–"} for q in quantities]
    rows = []
    for o, q in zip(OBSERVABLES, quantities):
        e = result.errors(o)
        if e.empty:
            rows.append({**base, "quantity": q, "book": "not run on this folder", "verdict": "–"})
            continue
        r = e.loc["all"].rmse
        best = min((m for m in r.index if m != "wlppm_closed"), key=lambda m: r[m])
        unit = "m/km" if o == "iri_m_per_km" else "mm"
        if "wlppm_closed" in r.index:
            book = f"closed loop {r['wlppm_closed']:.3f} {unit}; best other: {LABELS[best]} {r[best]:.3f} {unit}"
            v = "beats every other model" if r["wlppm_closed"] < r[best] else f"loses to {LABELS[best]}"
        else:
            book = f"best: {LABELS[best]} {r[best]:.3f} {unit}"
            v = "the whole-life model not run on this folder"
        rows.append({**base, "quantity": q, "book": book, "verdict": v})
    cov = result.coverage("iri_m_per_km", "wlppm_closed") if "wlppm_closed" in result.models else {}
    rows.append({**base, "quantity": quantities[2],
                 "book": f"{100 * cov['calibrated']:.1f} % (raw {100 * cov['raw']:.1f} %)" if cov
                 else "not run on this folder",
                 "verdict": ("inside 85–95 %" if 85 <= 100 * cov["calibrated"] <= 95 else "outside 85–95 %")
                 if cov else "–"})
    return rows


def stiffening_comparison(result: InserviceResult, every: int = 10, cache=False) -> dict:
    """The package's CAPTIF asphalt-flow stiffening against the field value on every `every`-th run section
    (one sample each): the 5–95 % range of the loop's rut change from the first to the last visit with each, the
    runs that left the sub-models' range, and the measured rut change over the same sections' pairs."""
    from wlppm.damage import AsphaltViscousFlow
    from wlppm.study import inservice_runs as wl

    ref = result.runs["reference"]
    sub = result.runs["inputs"]["score"][::every]
    r_captif = AsphaltViscousFlow().stiffening
    def q(x):  # 5-95 % of the finite values (NaN where every run diverged)
        x = np.asarray(x, float)
        x = x[np.isfinite(x)]
        return [float(v) for v in np.percentile(x, [5, 95])] if x.size else [np.nan, np.nan]

    captif = wl.cached("rut_growth", (sub, r_captif), lambda: wl.rut_growth_at(sub, r_captif), cache)
    field = wl.cached("rut_growth", (sub, ref.asphalt_stiffening),
                      lambda: wl.rut_growth_at(sub, ref.asphalt_stiffening), cache)
    pr = result.predictions["rut_depth_mm"]
    last = pr.sort_values("target_visit_date").groupby(KEY).tail(1).merge(captif[KEY], on=KEY)
    return {"n": len(sub), "r_captif": r_captif, "r_field": ref.asphalt_stiffening,
            "ratio": ref.asphalt_stiffening / r_captif, "captif_range_mm": q(captif.rut_growth_mm),
            "field_range_mm": q(field.rut_growth_mm), "captif_diverged": int(captif.rut_growth_mm.isna().sum()),
            "measured_range_mm": q(last.measured - last.origin_value) if len(last) else [np.nan, np.nan]}


# ---------------------------------------------------------------------------------------------- exercises
def exercise_mepdg(d, years: float = 5.0) -> dict:
    """Exercise: the MEPDG IRI increment over `years` on a section with the folder's median climate and the
    training median PI, with the distress changes at the pooled rates fitted on all pairs (`MepdgForecast`):
    the inputs and each term in m/km (site, fatigue, transverse, rut) and their sum."""
    obs = observations(d)
    pairs = forecast_pairs(obs, "iri_m_per_km")
    m = MepdgForecast().fit(pairs, "iri_m_per_km")
    sec = obs.drop_duplicates(KEY)
    x = {"years": years, "precip_mm": float(sec.section_precip_mm.median()),
         "fi_degC_days": float(sec.section_fi_degC_days.median()), "pi_pct": m.plasticity_default,
         **{f"rate_{c}": m.rates[c] for c in DISTRESSES}}
    change = {c: max(m.rates[c], 0.0) * years for c in DISTRESSES}  # clipped at zero, as the forecast
    args = (x["pi_pct"], x["precip_mm"], x["fi_degC_days"])
    terms = {"site": mepdg.iri_increment_m_per_km(years, 0.0, 0.0, 0.0, *args),
             "fatigue": mepdg.iri_increment_m_per_km(0.0, change["fatigue_pct"], 0.0, 0.0, *args),
             "transverse": mepdg.iri_increment_m_per_km(0.0, 0.0, change["transverse_ft_per_mi"], 0.0, *args),
             "rut": mepdg.iri_increment_m_per_km(0.0, 0.0, 0.0, change["rut_depth_mm"], *args)}
    terms = {k: float(v) for k, v in terms.items()}
    x.update({f"change_{c}": v for c, v in change.items()}, terms_m_per_km=terms, total_m_per_km=sum(terms.values()),
             largest=max(terms, key=terms.get))
    return x


def exercise_esal(d, reference, years: float = 10.0) -> dict:
    """Exercise: the ESAL/year of a section that counts only trucks, at the folder's median trucks/day, by the
    runs' conversion (trucks × 365.25 × ESAL per truck of `reference`, an `inservice_runs.Reference`), its
    ESALs over `years`, against the median counted ESAL/year."""
    from wlppm.study.inservice_runs import DAYS_PER_YEAR

    v = d.visits
    trucks = float(v.aadtt_ltpp_lane_trucks_per_day.median())
    esal = trucks * DAYS_PER_YEAR * reference.esal_per_truck
    return {"esal_per_truck": reference.esal_per_truck, "trucks_per_day": trucks, "esal_per_year": esal,
            "years": years, "esal_total": esal * years,
            "counted_median_esal_per_year": float(v.kesal_per_year.median()) * 1000}


def exercise_age_trend(d, start_m_per_km: float = 1.0, years: float = 10.0) -> dict:
    """Exercise: the age trend's pooled rate b fitted on all IRI pairs and its forecast for a section starting
    at `start_m_per_km` after `years`; the same as a share of the start."""
    pairs = forecast_pairs(observations(d), "iri_m_per_km")
    b = AgeTrend().fit(pairs, "iri_m_per_km").rate_per_year
    return {"rate_per_year": b, "start_m_per_km": start_m_per_km, "years": years,
            "forecast_m_per_km": start_m_per_km + b * years, "n_pairs": len(pairs),
            "change_pct": 100 * b * years / start_m_per_km}


# ---------------------------------------------------------------------------------------------- command line
def add_arguments(parser):
    parser.add_argument("data", nargs="?", default=str(DATA_DIR / "ltpp"), help="LTPP folder to score")
    parser.add_argument("--fit", metavar="FIT_DIR", help="fit on this LTPP folder (no refit on DATA)")
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES,
                        help=f"Monte Carlo samples of the unknown structure per section (default {DEFAULT_SAMPLES})")
    parser.add_argument("--scheduler", metavar="ADDRESS", default="local",
                        help="dask.distributed scheduler address, 'local' (a 2-worker LocalCluster on this "
                             "machine, the default) or 'serial' (no dask)")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run_cli(args) -> int:
    import json
    import sys

    score = load_ltpp(args.data)
    fit = load_ltpp(args.fit) if args.fit else None
    if args.samples < 1:
        print(f"error: --samples must be >= 1, got {args.samples}", file=sys.stderr)
        return 2
    result = evaluate(score, fit, samples=args.samples, scheduler=args.scheduler,
                      progress=not args.no_progress and sys.stderr.isatty())
    if args.json:
        print(json.dumps(result.summary(), indent=2))
        return 0
    skipped = [m for m in MODELS if m not in result.models]
    if skipped:
        reasons = {k: "; ".join(SECTIONS[k].missing(score if fit is None else fit))
                   for k in ("mepdg", "whole_life", "closed_loop")}
        print("not run on this folder: " + ", ".join(skipped) + " ("
              + "; ".join(f"{k}: needs {r}" for k, r in reasons.items() if r) + ")")
    for obs in OBSERVABLES:
        print(f"{obs} ({result.scheme})")
        e = result.errors(obs)
        print(e[["rmse", "bias", "n", "n_sections"]].round(3).to_string() if not e.empty
              else "no forecast pairs in this folder")
        cov = result.coverage(obs)
        if cov:
            print(f"coverage of the 90 % interval: raw {cov['raw']:.3f}, calibrated {cov['calibrated']:.3f}")
    print(f"IRI floor (run-to-run scatter): {result.iri_floor['rmse_floor_m_per_km']:.4f} m/km")
    return 0
