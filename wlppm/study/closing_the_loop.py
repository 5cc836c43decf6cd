"""The closing chapter (book/closing_the_loop.ipynb): the loop closed on synthesised effects — residual, the
candidate it is traced to, the sub-model that adds the effect, the error after — a folder with one effect
chosen at random for the reader to find, its no-effect twin, and every chapter's loop in one table.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from wlppm import data, synthetic
from wlppm.construction import CorrelatedThickness
from wlppm.response.nonlinear import stress_dependent
from wlppm.study.damage import fit_rut_models, granular_prediction
from wlppm.study.observables import (OBSERVABLE_UNITS, NominalRun, gauge_strains, interval_mean, need_table,
                                     nominal_run, observable_builder, run_table)
from wlppm.study.residuals import close_traced, overview, plot_trace, residual_reports  # noqa: F401 - the chapter uses them
from wlppm.study.wheel_forces import identify_path
from wlppm.validation import LoopClosure, error_table


#: the synthesis parts (`wlppm.synthetic.PARTS`) whose files an observable needs; the rest of the contract's
#: files are optional, and the damage part alone runs a whole-life model, so a folder for an effect that
#: shows before it is written without it
OBSERVABLE_PARTS = {
    "basecourse_thickness": ("construction",),
    "suspension_deflection": ("construction", "vehicles"),
    "strains": ("construction", "vehicles", "response"),
}


def effect_dataset(out_dir, effects, seed: int, parts=None) -> Path:
    """`wlppm.synthetic.write_dataset` with `effects` (names of `EFFECT_LOOPS`, or ``["none"]``), running only
    the synthesis `parts` (default: those the effects' observables need; all of them for ``"none"``)."""
    if parts is None:
        needed = [OBSERVABLE_PARTS.get(EFFECT_LOOPS[e].observable, synthetic.PARTS) for e in effects if e != "none"]
        parts = max(needed, key=len) if needed and len(needed) == len(effects) else synthetic.PARTS
    return synthetic.write_dataset(out_dir, seed=seed, effects=list(effects), parts=parts)


def mystery_dataset(out_dir, seed: int, pool=None) -> Path:
    """Write a synthetic folder with one effect, chosen at random from `pool` (default: the traceable effects
    of `EFFECT_LOOPS` whose files come before the damage part, so the folder is quick to write) by `seed`, so a
    reader can trace it before being told (`revealed_effect` reads it back from the folder's metadata)."""
    pool = sorted(pool or [e for e, lp in EFFECT_LOOPS.items() if lp.observable in OBSERVABLE_PARTS and lp.traceable])
    effect = pool[int(np.random.default_rng(seed).integers(len(pool)))]
    return effect_dataset(out_dir, [effect], seed)


def revealed_effect(d) -> str:
    """The effect a synthetic folder was written with (its metadata), for a folder with exactly one."""
    effects = list(data.synthetic_effects(d))
    if len(effects) != 1:
        raise ValueError(f"expected a synthetic folder with exactly one effect, it has {effects or 'none'}")
    return effects[0]


@dataclass(frozen=True)
class NullCheck:
    """The residual steps on the twin of a one-effect synthetic folder: same seed, same files, no effect.

    ``floor`` is the error (RMSE, unit of the observable) of the nominal model on the twin: what is left with
    no effect at all (noise and the model's own approximations), against which an "after" is judged.
    ``p_value``: family-wise p-value of the twin's best candidate for `observable`; ``table``: `overview`
    of the twin's observables that ran; ``others``: its other observables with a significant candidate."""

    observable: str
    floor: float
    p_value: float
    table: pd.DataFrame
    others: str


def null_check(d, observable: str, out_dir, seed: int = 0, **kwargs) -> NullCheck:
    """Write the no-effect twin of one-effect synthetic folder `d` to `out_dir` (the synthesis parts its effect
    needs, `OBSERVABLE_PARTS`) and run `residual_reports` on it (`seed` and `kwargs` go there)."""
    

    effect = revealed_effect(d)
    parts = OBSERVABLE_PARTS.get(EFFECT_LOOPS[effect].observable)
    twin = data.load(effect_dataset(out_dir, ["none"], int(d.metadata["synthetic"]["seed"]), parts=parts))
    table = overview(residual_reports(twin, seed=seed, **kwargs))
    ok = table[table.status == "ok"]
    if observable not in ok.index:
        raise ValueError(f"observable {observable!r} could not be computed on the no-effect twin: "
                         f"{table.status.get(observable, 'not an observable of it')}")
    others = ok[(ok.n_significant > 0) & (ok.index != observable)]
    text = "; ".join(f"{o} (RMSE {r.rmse:.2g} {r.unit}, {r.first_candidate}, p = {r.p_value:.2g})"
                     for o, r in others.iterrows()) or "none"
    return NullCheck(observable, float(ok.at[observable, "rmse"]), float(ok.at[observable, "p_value"]), ok, text)


#: every chapter's loop as "module:function" (function ``close_loop`` when omitted), in the order of the book
CLOSE_LOOPS = ("wlppm.study.thickness", "wlppm.study.profile", "wlppm.study.wheel_forces", "wlppm.study.strains",
               "wlppm.study.damage")


def book_loops(d, loops=CLOSE_LOOPS) -> pd.DataFrame:
    """Every loop the book closes, one row per chapter: observable, metric, error before and after, the effect
    added and the improvement factor, from each entry's ``function(d)`` (`CLOSE_LOOPS`). An entry whose module
    or function cannot be imported, or whose call fails, is not dropped: its row says why in ``status``."""
    rows = []
    for name in loops:
        module, _, function = name.partition(":")
        try:
            rec = getattr(importlib.import_module(module), function or "close_loop")(d)
            if not isinstance(rec, LoopClosure):
                raise TypeError(f"{function or 'close_loop'} returned {type(rec).__name__}, not a LoopClosure")
            rows.append({"module": name, **rec.as_dict(), "status": "ok"})
        except Exception as err:  # reported in the table, never hidden
            rows.append({"module": name, "status": f"{type(err).__name__}: {err}"})
    cols = ["module", "chapter", "observable", "metric", "unit", "before", "after", "improvement_factor",
            "effect", "model_before", "model_after", "status"]
    return pd.DataFrame(rows).reindex(columns=cols)


@dataclass(frozen=True)
class EffectLoop:
    """How the loop closes for one synthesised effect: the observable whose residual shows it, the candidate
    column(s) that carry it, and `fit(d, run)` returning a run (tables like `NominalRun`'s) of the sub-model
    that adds the effect, fitted to the data."""

    effect: str
    observable: str
    carriers: tuple[str, ...]
    model_before: str
    model_after: str
    description: str
    fit: object
    #: False where `trace` cannot reach significance by design (see the effect's entry in `EFFECT_LOOPS`)
    traceable: bool = True


def _fit_correlated_thickness(d, run):
    """Basecourse thickness of the fitted correlated-basecourse construction model (`wlppm.construction`),
    as its conditional mean given each station's asphalt thickness: b̄ + ρ σ_b/σ_a (a − ā)."""
    out = []
    for wp in d.wheel_paths:
        st = d.stations_of(wp)
        m = CorrelatedThickness.fit(st, d.path_info(wp)["station_spacing_m"])
        a = st["asphalt_thickness_mm"]
        ratio = st["basecourse_thickness_mm"].std() / a.std()
        out.append(pd.DataFrame({"wheel_path": wp, "station": st["station"],
                                 "basecourse_thickness_mm": m.basecourse_mean_mm
                                 + m.correlation * ratio * (a - m.asphalt_mean_mm)}))
    return {"stations": pd.concat(out, ignore_index=True)}


def _whole_life_of(d, run):
    return run.whole_life if isinstance(run, NominalRun) else NominalRun(d).whole_life


def _fit_granular_basecourse(d, run):
    """The Tseng–Lytton basecourse law (`wlppm.damage.GranularTsengLytton`) added to the nominal run's layer
    deformations on the run's own loads (without the feedback of the extra rut on the loads): rut =
    c_a·asphalt + c_s·subgrade + β_s1·basecourse(ρ), fitted for each wheel path to the epochs in the first half
    of the test (`wlppm.study.damage.fit_rut_models`), so the last epoch is a prediction. Per path, because
    the paths carry different suspensions: the basecourse law's coefficient is a property of the load history
    as well as of the material (DIVINE: the steel path rutted ≥ 15 % faster than the air path), which one
    coefficient for both paths would split between them."""
    nominal = _whole_life_of(d, run)
    epochs = np.unique(need_table(d.rutting, "rutting.csv", "rut_depth")["cycles"])
    train_max = float(epochs[epochs <= 0.5 * epochs[-1]][-1])
    keys = ["wheel_path", "station", "cycles"]
    st = nominal.stations.set_index(keys)
    path = st.index.get_level_values("wheel_path")
    rut = pd.Series(np.nan, index=st.index)
    for wp in d.wheel_paths:
        fit = fit_rut_models(d, nominal, train_max, wheel_path=wp)["granular"]
        base = granular_prediction(nominal.blocks, 1.0, fit["rho_factor"]).reindex(st.index).fillna(0.0)
        m = np.asarray(path == wp)
        rut[m] = (fit["asphalt_factor"] * st["rut_asphalt_mm"] + fit["subgrade_factor"] * st["rut_subgrade_mm"]
                  + fit["beta_s1"] * base)[m]
    return {"rutting": rut.rename("rut_depth_mm").reset_index()}


def _fit_temperature_sensitive_flow(d, run):
    """Asphalt viscous flow whose rate is a·exp(k (T − T̄)) times the run's (T the mean asphalt temperature of
    each interval between epochs, T̄ its mean over the test), on the run's own loads (no feedback); a and k
    fitted by least squares to the folder's rut depth at every station and epoch, the other layers as run."""
    pred = need_table(run_table(run, "rutting"), "a model run with a 'rutting' table", "rut_increment")
    if "rut_asphalt_mm" not in pred.columns:
        raise ValueError("the temperature-sensitive flow fit needs the run's rut_asphalt_mm per epoch")
    temp = need_table(d.temperature, "temperature.csv", "rut_increment").sort_values("cycles")
    p = pred.sort_values(["wheel_path", "station", "cycles"]).reset_index(drop=True)
    by = p.groupby(["wheel_path", "station"])
    start = by["cycles"].shift(1).to_numpy(float)
    inner = np.isfinite(start)  # rows that end an interval (the first epoch of a station does not)
    ends = p["cycles"].to_numpy(float)
    intervals = np.unique(np.column_stack([start[inner], ends[inner]]), axis=0)  # the same for every station
    means = interval_mean(temp["cycles"].to_numpy(float), temp["asphalt_temperature_C"].to_numpy(float),
                           intervals[:, 0], intervals[:, 1])
    lookup = dict(zip(map(tuple, intervals), means))
    t_mean = np.zeros(len(p))
    t_mean[inner] = [lookup[k] for k in zip(start[inner], ends[inner])]
    t_ref = float(t_mean[inner].mean())
    d_flow = by["rut_asphalt_mm"].diff().fillna(0.0).to_numpy()
    other = (p["rut_depth_mm"] - p["rut_asphalt_mm"]).to_numpy()
    groups = by.ngroup().to_numpy()
    meas = p[["wheel_path", "station", "cycles"]].merge(d.rutting, on=["wheel_path", "station", "cycles"], how="left")
    y = meas["rut_depth_mm"].to_numpy(float)
    ok = np.isfinite(y)

    def predict(theta):
        inc = d_flow * theta[0] * np.exp(theta[1] * (t_mean - t_ref))
        return other + pd.Series(inc).groupby(groups).cumsum().to_numpy()

    sol = least_squares(lambda th: (predict(th) - y)[ok], x0=[1.0, 0.0], bounds=([0.0, -1.0], [100.0, 1.0]))
    return {"rutting": p[["wheel_path", "station", "cycles"]].assign(rut_depth_mm=predict(sol.x))}


def _fit_stress_dependent(d, run):
    """Strains at the gauges from the stress-dependent response (`wlppm.response.nonlinear`: k–θ basecourse,
    stress-softening subgrade, iterated to convergence) with its default laws, same loads and moduli."""
    stations = run.gauge_stations if isinstance(run, NominalRun) else NominalRun(d).gauge_stations
    return {"strains": gauge_strains(d, stress_dependent(), stations)}


def _fit_identified_rig(d, run):
    """Each SLAVE's suspension parameters identified from the folder's deflection records (`wlppm.vehicles.identify`,
    least squares, the path's suspension kind): the deflection over the lap with them."""
    rows = []
    for wp in d.wheel_paths:
        lap = identify_path(d, wp).lap_after
        rows.append(pd.DataFrame({"wheel_path": wp, "distance_m": lap.distance_m,
                                  "suspension_deflection_mm": lap.suspension_deflection_mm,
                                  "wheel_force_kN": lap.wheel_force_kN}))
    return {"suspension": pd.concat(rows, ignore_index=True)}


EFFECT_LOOPS = {
    "correlated_thickness": EffectLoop(
        "correlated_thickness", "basecourse_thickness", ("asphalt_thickness_mm",), "collop_cebon",
        "correlated_basecourse", "basecourse thickness varying with a correlation to the asphalt thickness",
        _fit_correlated_thickness),
    "basecourse_compression": EffectLoop(
        "basecourse_compression", "rut_depth",
        ("model_basecourse_compression_mm", "model_basecourse_strain_microstrain", "basecourse_thickness_mm",
         "basecourse_modulus_MPa"),
        "Collop-Cebon damage (asphalt flow, subgrade)",
        "+ Tseng-Lytton basecourse on the same loads, all layers fitted per wheel path on the first half",
        "permanent deformation of the granular basecourse", _fit_granular_basecourse),
    "temperature_dependent_rut_rate": EffectLoop(
        "temperature_dependent_rut_rate", "rut_increment",
        ("model_asphalt_flow_increment_x_temperature_anomaly", "mean_asphalt_temperature_C", "mean_air_temperature_C"),
        "asphalt flow with the bitumen viscosity's temperature dependence", "+ fitted exp(k (T - T_mean)) on the flow rate",
        "asphalt flow more sensitive to temperature than the bitumen viscosity", _fit_temperature_sensitive_flow),
    "stress_dependent_granular": EffectLoop(
        "stress_dependent_granular", "strains",
        ("model_strain_microstrain", "gauge=basecourse_vertical", "gauge=subgrade_vertical", "gauge=asphalt_longitudinal",
         "gauge_depth_mm"),
        "layered_elastic", "stress_dependent", "stress-dependent basecourse (k-theta) and subgrade moduli",
        _fit_stress_dependent),
    "rig_mismatch": EffectLoop(
        "rig_mismatch", "suspension_deflection",
        ("model_suspension_deflection_mm", "model_deflection_rate_mm_per_s", "model_wheel_force_kN",
         *(f"model_sensitivity_{g}_mm" for g in NominalRun.SENSITIVITY_GROUPS)),
        "SLAVE with the initial parameter estimates", "SLAVE with identified suspension parameters",
        # a lap of deflection is narrow-band (body bounce, ~9 cycles a lap): under the lap-rotation null a
        # few dozen effective samples cannot make any of a dozen candidates significant; identification,
        # which uses the model's structure rather than a test, still closes the loop
        "rig parameters that differ from the initial estimates", _fit_identified_rig, traceable=False),
}


def close_effect_loop(d, effect: str, run=None, *, observable: str | None = None, **kwargs) -> LoopClosure:
    """The loop for `effect` on data `d`: RMSE of its observable under the nominal run (`before`) and under
    the fitted sub-model that adds the effect (`after`).

    An effect without a sub-model in `EFFECT_LOOPS` (any other name: an effect nobody declared) is traced
    and closed generically (`close_traced`): on `observable` when given, else on the observable whose trace
    is the most significant over every observable (Bonferroni over observables, `residual_reports`); the
    record's metric is then the held-out RMSE about the base model. `kwargs` go to `residual_reports`."""
    if effect not in EFFECT_LOOPS:
        return close_unknown_effect(d, effect, run, observable=observable, **kwargs)
    loop = EFFECT_LOOPS[effect]
    run = nominal_run(d) if run is None else run
    values, before, _ = observable_builder(loop.observable)(d, run)
    _, after, _ = observable_builder(loop.observable)(d, loop.fit(d, run))
    errors = error_table(values, before=before, after=after)
    return LoopClosure(chapter="closing_the_loop", observable=loop.observable, metric="rmse",
                       unit=OBSERVABLE_UNITS[loop.observable], before=float(errors.at["before", "rmse"]),
                       after=float(errors.at["after", "rmse"]), effect=loop.description,
                       model_before=loop.model_before, model_after=loop.model_after)


def close_unknown_effect(d, effect: str, run=None, *, observable: str | None = None, **kwargs) -> LoopClosure:
    """`close_effect_loop` for an effect with no sub-model of its own: trace, pick the observable, close by
    `close_traced`; the record's ``effect`` names `effect` and the correction."""
    run = nominal_run(d) if run is None else run
    if observable is not None:
        rec = close_traced(d, observable, run, **kwargs)
    else:
        reports = {k: v for k, v in residual_reports(d, run, **kwargs).items() if "skipped" not in v}
        if not reports:
            raise ValueError(f"effect {effect!r}: no observable of this folder could be traced")
        best = min(reports, key=lambda k: reports[k]["trace"]["p_value_all_observables"].min())
        rec = close_traced(d, best, run, report=reports[best], alpha=kwargs.get("alpha", 0.05),
                           seed=kwargs.get("seed", 0))
    return replace(rec, chapter="closing_the_loop", effect=f"{effect} (traced): {rec.effect}")


# --------------------------------------------------------------------------------------------------------------
# the chapter as a report: a blind mystery folder, the cause chosen from the trace, the generic correction,
# the truth read at the end, the blind rates (`wlppm.study.blind`), and the sections that need the data folder

from wlppm.study import blind, cache, report  # noqa: E402 - helpers of the report, kept apart from the loops above
from wlppm.validation.correction import fit_correction  # noqa: E402

#: the chapter reads the data folder only in its SECTIONS: folders on which the same sections run give the same
#: page (the variant-folder test runs one folder per such pattern)
FOLDER_ONLY_IN_SECTIONS = True

#: the chapter's sections that read the data folder ($WLPPM_DATA); the mystery and the blind rates are written
#: by the chapter itself and need nothing from it
SECTIONS = {
    "book_loops": report.Section(
        "book_loops", "Every loop closed in the book",
        "each sub-model chapter's loop on this folder: the error before and after the effect its chapter adds",
        files=("rutting.csv", "strains.csv", "fwd.csv", "suspension.csv", "vehicles.json", "temperature.csv"),
        wheel_paths=2, suspensions=("air", "steel")),
}

#: the kinds a mystery folder is drawn from: effects (no decoys) on observables of a folder with strain gauges
#: and no damage files (an effect on the basecourse thickness is left out: it would change an input of the
#: other observables' nominal run)
MYSTERY_KINDS = tuple(k for k in blind.QUICK_KINDS if not blind.KINDS[k].decoy and blind.KINDS[k].tier != "thickness")
#: the tier of every mystery folder (`blind.TIERS`): the same files whatever the effect, so they reveal nothing
MYSTERY_TIER = "strains"


def mystery_folder(seed: int, workdir) -> Path:
    """A blind folder (`wlppm.study.blind`) with one effect of a kind drawn from `MYSTERY_KINDS` by `seed`, made
    from the no-effect folder `twin_folder(seed)`; its truth is beside it (``<folder>.truth.json``), for
    `blind.read_truth` at the end."""
    kind = MYSTERY_KINDS[int(np.random.default_rng([seed, 77]).integers(len(MYSTERY_KINDS)))]
    base = twin_folder(seed)
    return blind.write_blind(Path(workdir) / "mystery", kind, seed, base, run=blind.base_run(base)[1])[0]


def twin_folder(seed: int) -> Path:
    """The no-effect folder a mystery folder of `seed` is made from (same seed, same files, no effect)."""
    return blind.base_folder(seed, MYSTERY_TIER)


def chosen_cause(reports: dict, level: float = blind.LEVEL):
    """The cause the trace points at: over every observable, the first-ranked candidate selected with p <
    `level`, the smallest p first, then the largest share. None when nothing is named."""
    rows = [(float(r["trace"]["p_value"].iloc[0]), -float(r["trace"]["share"].iloc[0]), obs, str(r["trace"].index[0]))
            for obs, r in reports.items() if "skipped" not in r and bool(r["trace"]["selected"].iloc[0])
            and float(r["trace"]["p_value"].iloc[0]) < level]
    return None if not rows else tuple(min(rows)[2:])


def holdout_groups(d, frame: pd.DataFrame, observable: str, blocks_per_path: int = 8) -> pd.Series:
    """Groups for the grouped hold-out of a correction: one per station for readings at stations (strains, rut
    depth), else contiguous blocks of the lap (`blocks_per_path` per wheel path) for rows along it, so that
    neighbouring, correlated rows are never split between fit and score."""
    idx = frame.index
    paths = idx.get_level_values("wheel_path").astype(str)
    if "station" in idx.names and observable != "basecourse_thickness":
        return pd.Series(paths + ":" + idx.get_level_values("station").astype(str), index=idx)
    if "station" in idx.names:
        pos = idx.get_level_values("station").to_numpy(float)
        size = {wp: len(d.stations_of(wp)) for wp in d.wheel_paths}
        frac = pos / np.array([size[p] for p in paths])
    elif "distance_m" in idx.names:
        frac = idx.get_level_values("distance_m").to_numpy(float) / np.array(
            [float(d.path_info(p)["path_length_m"]) for p in paths])
    else:  # epochs or intervals: one group per row
        return pd.Series(np.arange(len(idx)).astype(str), index=idx)
    block = np.minimum((frac * blocks_per_path).astype(int), blocks_per_path - 1)
    return pd.Series(paths + ":" + block.astype(str), index=idx)


def close_on_candidate(d, rep: dict, candidate: str, seed: int = 0, n_boot: int = 100):
    """The generic step on a traced cause: `fit_correction` of `rep`'s residual (a `residual_report`) on
    `candidate`, families chosen by grouped cross-validation, scored on held-out groups (`holdout_groups`)."""
    frame = rep["traced"]  # the residual as traced beside the whole candidate set
    return fit_correction(frame["residual"], frame[[candidate]], holdout_groups(d, frame, rep["observable"]),
                          seed=seed, n_boot=n_boot)


def plot_correction(rep: dict, correction, candidate: str, ax):
    """Residual against the traced candidate with the fitted correction (its chosen family) over it."""
    frame = rep["traced"].dropna(subset=["residual", candidate])
    paths = frame.index.get_level_values("wheel_path")
    for wp in pd.unique(paths):
        f = frame[paths == wp]
        ax.plot(f[candidate], f["residual"], "o", ms=3.5, alpha=0.6, label=f"{wp} wheel path")
    x = np.linspace(frame[candidate].min(), frame[candidate].max(), 200)
    ax.plot(x, correction.predict(x[:, None]), "k-", lw=1.8, label=f"fitted correction ({correction.family})")
    ax.set_xlabel(candidate.replace("_", " "), fontsize=10)
    ax.set_ylabel(f"residual, data − nominal model ({rep['unit']})", fontsize=10)
    ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=3, frameon=False)
    return ax


def overview_table(reports: dict):
    """`overview` of residual reports as a page table (observables that ran)."""
    t = overview(reports)
    t = t[t.status == "ok"].reset_index()
    t["observable"] = t["observable"].str.replace("_", " ")
    t["first_candidate"] = t["first_candidate"].str.replace("_", " ")
    return report.table(t, {"observable": "observable", "unit": "unit", "n": "rows", "rmse": "RMSE of the nominal",
                            "first_candidate": "first-ranked candidate", "share": "share of the residual variance",
                            "p_value": "family-wise p", "n_significant": "named at p < 0.01"}, digits=2)


def trace_table(rep: dict, rows: int = 5):
    """The first `rows` ranked candidates of one residual report as a page table."""
    t = rep["trace"].head(rows).reset_index()
    t["candidate"] = t["candidate"].str.replace("_", " ")
    return report.table(t, {"candidate": "candidate", "share": "share of the residual variance",
                            "marginal_share": "share on its own", "p_value": "family-wise p",
                            "significant": "named"}, digits=2)


def rates_table(rates: pd.DataFrame):
    """`blind.rate_table` as a page table."""
    t = rates.assign(interval=[f"{lo:.0%} to {hi:.0%}" for lo, hi in zip(rates.low, rates.high)],
                     meets=[("yes" if m else "no") if m is not None else "–" for m in rates.meets])
    return report.table(t, {"what": "outcome", "folders": "folders", "count": "count", "value": "rate",
                            "interval": "95 % interval", "required": "issue 10 requires", "meets": "meets it"},
                        digits=2)


def exercise_numbers(mystery_path, truth: dict, twin, twin_run, rep: dict, candidate: str, n_observables: int) -> dict:
    """The numbers of the chapter's exercises: the RMSE of the mystery's observable on its no-effect twin
    (``rmse0``), the twin's residual standard deviation (``sd0``), the RMSE predicted at twice the
    signal-to-noise ratio (``predicted``: mean squares add) and found (``actual``, the same effect written again
    at snr 2), the smallest p of 99 draws on the traced candidate (``p99``), and the chance of a named cause over
    `n_observables` observables at `blind.LEVEL` (``bound`` if independent, ``bonferroni`` in any case), in %."""
    from wlppm.study.observables import observation
    from wlppm.validation import trace

    strong = blind.write_blind(Path(mystery_path).parent / "strong", truth["kind"], truth["seed"], twin.path,
                               snr=2.0, run=twin_run)[0]
    res0 = observation(twin, truth["observable"], twin_run)["residual"]
    res2 = observation(data.load(strong), truth["observable"], twin_run)["residual"]
    quick = trace(rep["traced"]["residual"], rep["traced"][[candidate]], n_permutations=99)
    return {"rmse0": float((res0**2).mean() ** 0.5), "sd0": float(res0.std()),
            "predicted": float(((res0**2).mean() + (2 * res0.std()) ** 2) ** 0.5),
            "actual": float((res2**2).mean() ** 0.5), "p99": float(quick["p_value"].min()), "m": int(n_observables),
            "bound": 100 * (1 - (1 - blind.LEVEL) ** n_observables), "bonferroni": 100 * n_observables * blind.LEVEL}


# --------------------------------------------------------------------------------------------------------------
# the chapter's long computations, kept: they read the synthesised mystery, twin and blind folders only (not
# $WLPPM_DATA), so the chapter on another data folder, and the variant-folder test, reuse them
def cached_reports(d, run, **kwargs) -> dict:
    """`residual_reports` ``(d, run, **kwargs)``, kept in ``.cache/closing_the_loop`` (`wlppm.study.cache`)
    under the digest of the folder of `d` (`run` is its nominal run), the arguments and the package's source."""
    return cache.cached("residual_reports", (cache.folder_digest(d.path), sorted(kwargs.items())),
                        lambda: residual_reports(d, run, **kwargs), cache.cache_dir("closing_the_loop"))


def book_trials(n_seeds: int, n_none: int, mystery_seed: int) -> tuple[pd.DataFrame, float]:
    """The chapter's blind trials (`blind.blind_trials`): `n_seeds` seeds of every quick kind made from the
    mystery's twin (`mystery_seed`, its strains tier) and `n_none` no-effect folders of the suspension tier
    (seeds 100, 101, ...), with the yardsticks (`blind.oracle_trace`) and the held-out cuts (`blind.close_score`) of
    the effect and decoy folders; and the seconds they took when computed. Kept like `cached_reports`."""
    def compute():
        t0 = time.perf_counter()
        trials = pd.concat([
            blind.blind_trials(range(n_seeds), blind.QUICK_KINDS, none_seeds=[mystery_seed], bases=[mystery_seed],
                               oracle=True, close=True),
            blind.blind_trials([], none_seeds=range(100, 100 + n_none), none_tier="suspension")], ignore_index=True)
        return trials, time.perf_counter() - t0

    return cache.cached("blind_trials", (int(n_seeds), int(n_none), int(mystery_seed), "oracle", "close"), compute,
                        cache.cache_dir("closing_the_loop"))


def further_trials(n_seeds: int, mystery_seed: int) -> pd.DataFrame:
    """`book_trials`' effect folders of the kinds that draw a form (`blind.FORM_KINDS`, quick ones), with the
    effect's form drawn from `blind.FURTHER_FORMS` instead (forms the candidate rules were not written for), with
    the yardsticks. Kept like `cached_reports`."""
    kinds = tuple(k for k in blind.FORM_KINDS if k in blind.QUICK_KINDS)

    def compute():
        return blind.blind_trials(range(n_seeds), kinds, none_seeds=[], bases=[mystery_seed], oracle=True,
                                  forms=blind.FURTHER_FORMS)

    return cache.cached("further_trials", (int(n_seeds), int(mystery_seed), blind.FURTHER_FORMS), compute,
                        cache.cache_dir("closing_the_loop"))


def further_forms_text(further: pd.DataFrame, seen: pd.DataFrame) -> str:
    """The reading of `further_trials` beside the same kinds and seeds with the forms of `blind.FORMS` (`seen`):
    the hits of the trace and of the two told traces, over the observables, each with its exact interval."""
    new, old = (blind.oracle_table(t).set_index("kind").loc["all"] for t in (further, seen))

    def share(row, key):
        return blind.share_text([int(row[key])], [int(row["folders"])], [row[f"{key}_low"]],
                                [row[f"{key}_high"]])[0]

    diff = int(new["method"] - old["method"])
    than = ("as many folders as" if diff == 0 else
            f"{abs(diff)} folder{'s' if abs(diff) > 1 else ''} {'more' if diff > 0 else 'fewer'} than")
    strains = blind.oracle_table(further[further.kind.str.startswith("strain")]).set_index("kind").loc["all"]
    misses = int(new["folders"] - new["method"])
    where = (f"the strain kinds hold {int(strains['folders'] - strains['method'])} of its {misses} misses here"
             if misses else "it misses none here")
    return (f"On these forms the trace passes {share(new, 'method')}, told the carrier {share(new, 'carrier')} and "
            f"told the planted effect {share(new, 'planted')}. On the same kinds and seeds with the four forms "
            f"above: {share(old, 'method')}, {share(old, 'carrier')} and {share(old, 'planted')}. The trace passes "
            f"{than} on the forms its candidates were written with; {where}. These are {int(new['folders'])} "
            "folders made from one no-effect folder; `benchmarks/blind_rates.py --oracle --forms further` runs many "
            "more.")


def close_cut_table(trials: pd.DataFrame):
    """`blind.close_table` as a page table: per kind, the held-out cut of ``residuals --close`` on the truth's
    observable beside the cut of removing the planted effect itself."""
    t = blind.close_table(trials)
    t["kind"] = t["kind"].str.replace("_", " ")
    t["reach"] = blind.share_text(t.reach, t.folders, t.reach_low, t.reach_high)
    t["reach_planted"] = [f"{k}/{n}" for k, n in zip(t.reach_planted, t.folders)]
    for col in ("median_cut", "median_cut_planted"):
        t[col] = [f"{v:.0%}" for v in t[col]]
    need = f"≥ {100 * blind.CLOSE_CUT:.0f} %"
    return report.table(t, {"kind": "kind", "folders": "folders", "corrected": "corrected",
                            "median_cut": "median cut", "reach": f"cut {need}",
                            "median_cut_planted": "planted: median cut", "reach_planted": f"planted: cut {need}"},
                        caption="Held-out RMS error removed by residuals --close on the observable of each "
                                "folder's effect (the cut, 1 − after/before; a folder without a correction cut by "
                                f"0), with the 95 % Clopper–Pearson interval of the share cut by {need}, beside "
                                "the cut of removing the planted effect itself; synthetic folders, a recovery "
                                "check")


def yardstick_table(trials: pd.DataFrame, caption: str | None = None):
    """`blind.oracle_table` as a page table: per kind, the method's hits beside those of a trace told the carrier
    or the planted effect, judged over the observables; `caption` leads the default caption's reading."""
    t = blind.oracle_table(trials)
    t["kind"] = t["kind"].str.replace("_", " ")
    for key in ("method", "carrier", "planted"):
        t[key] = blind.share_text(t[key], t.folders, t[f"{key}_low"], t[f"{key}_high"])
    return report.table(t, {"kind": "kind", "folders": "folders", "method": "the trace", "carrier": "told the carrier",
                            "planted": "told the planted effect"},
                        caption=(f"{caption}: folders" if caption else "Folders") + " whose planted carrier is "
                                "named first at p < 0.01, each p multiplied by the number of the folder's observables "
                                "(Bonferroni): hits/folders (95 % Clopper–Pearson interval); synthetic folders, a "
                                "recovery check")
