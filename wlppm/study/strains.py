"""The strain chapter (book/strains.ipynb): modelled strains against the gauge readings at the instrumented section
(seed paper section 4.4).

`strain_comparison` puts every gauge reading of strains.csv (start of the test) beside the strains that the
response models predict at the gauge (`wlppm.response.gauges.predict_gauges`) with the static wheel load and
with the dynamic wheel force at the gauge station (suspension.csv). Each model gets its moduli from the FWD bowls
of fwd.csv at the same stations, back-calculated with itself as the forward model (`default_models`; the seed
paper used the Boussinesq-Odemark moduli of Kenis & Wang 1997 in the linear model). `close_loop` is the chapter's
closing of the loop: linear elastic before, stress-dependent basecourse and subgrade moduli after; on a folder
that `wlppm.synthetic` wrote, `noise_floor_check` makes it a recovery check against the gauge errors the generator
planted. `alva_results` is the chapter's test on measured data: the DTU 2019 FWD bowl (`wlppm.study.alva_bowl`).

`SECTIONS` declares what each section needs from the folder (`wlppm.study.report.Section`); the figure and table
functions shape the page (7 in wide, text of 9 pt, legends off the data, tables of few columns).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from wlppm.data import GAUGES, synthetic_effects
from wlppm.defaults import DEFAULT_CONTACT_PRESSURE_MPA, DEFAULT_POISSON, contact_radius_m
from wlppm.response import OdemarkSystem, backcalculate
from wlppm.response.backcalc import LAYER_NAMES, backcalculate_fwd, bowl, compare_methods
from wlppm.response.gauges import MODULUS_COLUMNS, gauge_moduli, predict_gauges, station_wheel_force
from wlppm.response.influence import layered_elastic, response_history
from wlppm.response.nonlinear import DEFAULT_LAWS, StressDependentModel, StressDependentSystem
from wlppm.study import alva_bowl, report
from wlppm.study.report import Section
from wlppm.validation import LoopClosure, error_table


def strain_comparison(d, models=None, contact_pressure_MPa: float = DEFAULT_CONTACT_PRESSURE_MPA) -> pd.DataFrame:
    """Every gauge reading at the earliest epoch beside the predictions, static and dynamic, of each model.

    models: {label: (response model, gauge stations with their moduli)}; default `default_models` (linear
    elastic with the layered back-calculation, stress dependent with its own back-calculation of the bowls).
    Columns: wheel_path, station, chainage_m, gauge, depth_mm, reading, wheel_force_kN and
    ``<label>_static`` / ``<label>_dynamic`` (microstrain)."""
    if d.strains is None:
        raise ValueError("strains.csv is absent from the data folder")
    models = default_models(d) if models is None else models
    strains = d.strains[d.strains["cycles"] == d.strains["cycles"].min()].reset_index(drop=True)
    static = float(d.metadata["static_wheel_load_kN"])
    first = next(iter(models.values()))[1]
    table = strains[["wheel_path", "station", "gauge", "depth_mm"]].merge(
        first[["wheel_path", "station", "chainage_m"]], on=["wheel_path", "station"], how="left")
    table["reading"] = strains["strain_microstrain"].to_numpy(float)
    force = dict(zip(zip(first["wheel_path"], first["station"]), station_wheel_force(d, first)))
    table["wheel_force_kN"] = [force[k] for k in zip(table["wheel_path"], table["station"])]
    for label, (model, stations) in models.items():
        f = station_wheel_force(d, stations)
        table[f"{label}_static"] = predict_gauges(strains, stations, model, static, static, contact_pressure_MPa)
        table[f"{label}_dynamic"] = predict_gauges(strains, stations, model, f, static, contact_pressure_MPa)
    return table


def default_models(d, linear: pd.DataFrame | None = None, nonlinear: pd.DataFrame | None = None) -> dict:
    """The chapter's two response models with their moduli: ``layered_elastic`` (moduli of the layered
    back-calculation, `linear`) and ``stress_dependent`` (E_ref of the stress-dependent back-calculation of the
    same bowls, `nonlinear`; `StressDependentModel` with ``calibration="reference"``). Tables not given are
    back-calculated from fwd.csv (`gauge_moduli`)."""
    lin = gauge_moduli(d, "layered", backcalculated=linear)
    if nonlinear is None:
        fwd = d.fwd[d.fwd["cycles"] == d.fwd["cycles"].min()].merge(lin[["wheel_path", "station"]])
        seed = lin.assign(cycles=int(fwd["cycles"].min()))
        nonlinear = backcalculate_fwd(fwd, lin, method="stress_dependent", seed=seed)
    return {"layered_elastic": (layered_elastic(), lin),
            "stress_dependent": (StressDependentModel(calibration="reference"),
                                 gauge_moduli(d, "stress_dependent", backcalculated=nonlinear))}


def error_by_gauge(table: pd.DataFrame, predictions) -> pd.DataFrame:
    """Per gauge type and prediction: gauges used (failed ones skipped), mean reading and predicted, bias
    (predicted - reading), RMSE (microstrain), relative RMSE (RMSE / rms of the readings, %) and the mean ratio
    reading/predicted."""
    rows = []
    for gauge, g in table.groupby("gauge", sort=False):
        ok = g["reading"].notna()
        m = g.loc[ok, "reading"]
        errors = error_table(m, **{col: g.loc[ok, col] for col in predictions})
        for col in predictions:
            p, e = g.loc[ok, col], errors.loc[col]
            rows.append({"gauge": gauge, "prediction": col, "n": int(ok.sum()), "reading_mean": m.mean(),
                         "predicted_mean": p.mean(), "bias": e["bias"], "rmse": e["rmse"],
                         "relative_rmse_pct": 100 * e["rmse"] / float(np.sqrt(np.mean(m**2))),
                         "ratio_reading_predicted": (m / p).mean()})
    return pd.DataFrame(rows).set_index(["gauge", "prediction"])


def pooled_error(table: pd.DataFrame, column: str) -> float:
    """The loop's pooled metric (%): the mean over the gauge types of the relative RMSE (`error_by_gauge`), so
    that the small asphalt strains weigh as much as the large vertical ones."""
    return float(error_by_gauge(table, [column])["relative_rmse_pct"].mean())


def close_loop(d, table: pd.DataFrame | None = None):
    """The strain chapter's closing of the loop (`wlppm.validation.LoopClosure`): the mean over all three
    gauge types of the relative RMSE (`pooled_error`) of the linear elastic model (before) and of the model
    with stress-dependent basecourse and subgrade moduli (after), each with the dynamic wheel force and its own
    back-calculation of the FWD bowls (`strain_comparison` with `default_models`)."""
    table = strain_comparison(d) if table is None else table
    return LoopClosure(
        chapter="strains", observable="strain at all gauges (asphalt, basecourse, subgrade)",
        metric="mean over gauge types of RMSE / rms reading", unit="%",
        before=pooled_error(table, "layered_elastic_dynamic"), after=pooled_error(table, "stress_dependent_dynamic"),
        effect="stress-dependent basecourse (k-theta) and subgrade (stress softening) moduli",
        model_before="layered_elastic", model_after="stress_dependent")


def _station_system(row):
    """Stress-dependent system (default laws) of one station row with E_ref moduli."""
    return StressDependentSystem(row[list(MODULUS_COLUMNS)].to_numpy(float), DEFAULT_POISSON,
                                 row[["asphalt_thickness_mm", "basecourse_thickness_mm"]].to_numpy(float) * 1e-3)


def effect_note(d, laws=None) -> str:
    """The chapter's warning, before any result: whether the folder's generator put the stress-dependent effect
    in (with its parameters, against the model's exponents `laws`, default `DEFAULT_LAWS`), and that it computes
    the true strains with the same code (`wlppm.response.nonlinear`) as the chapter's "after" model."""
    laws = DEFAULT_LAWS if laws is None else laws
    effect = synthetic_effects(d).get("stress_dependent_granular")
    model = f"the model's literature exponents are k2 = {laws[1].k2:g} and k3 = {laws[2].k3:g}"
    if effect:
        params = ", ".join(f"{k} = {v:g}" for k, v in effect.items())
        return (f"This folder is synthetic and its generator switched on the effect stress_dependent_granular "
                f"({params}); {model}. The generator computes the bowls and the gauge strains with the same "
                f"stress-dependent code (`wlppm.response.nonlinear`) as the stress-dependent model below, so the "
                f"residual of the linear model is planted and its removal is a recovery check of the method on "
                f"data with CAPTIF's published properties: it is not evidence about CAPTIF.")
    if d.strains is not None and d.label("strains.csv") == "measured":
        return f"strains.csv is measured: any gain below is evidence about this pavement ({model})."
    return (f"This folder is synthetic and its generator declares no stress-dependent effect ({model}): "
            f"the stress-dependent model should gain nothing here.")


def sublayer_table(fwd: pd.DataFrame, linear: pd.DataFrame, nonlinear: pd.DataFrame, static_kN: float,
                   index: int = 0, contact_pressure_MPa: float = DEFAULT_CONTACT_PRESSURE_MPA):
    """Sub-layer moduli of gauge station `index` of `nonlinear` (E_ref table of the stress-dependent
    back-calculation): the linear back-calculation (`linear`), E_ref, converged under the station's FWD drop
    (fwd: its bowls) and under the static wheel. Returns (table, converged `StressDependentSystem` under the
    wheel)."""
    row = nonlinear.iloc[index]
    key = (linear["wheel_path"] == row["wheel_path"]) & (linear["station"] == row["station"])
    e_lin = linear.loc[key, list(MODULUS_COLUMNS)].to_numpy(float)[0]
    e_ref = row[list(MODULUS_COLUMNS)].to_numpy(float)
    s = _station_system(row)
    b = fwd[(fwd["wheel_path"] == row["wheel_path"]) & (fwd["station"] == row["station"])]
    a_fwd = float(b["plate_radius_mm"].iloc[0]) * 1e-3
    under_fwd = s.converge(float(b["load_kN"].iloc[0]) * 1e-3 / (np.pi * a_fwd**2), a_fwd).copy()
    radius = contact_radius_m(static_kN, contact_pressure_MPa)
    under_wheel = s.converge(contact_pressure_MPa, radius).copy()
    out = pd.DataFrame({"sub-layer mid-depth (mm)": np.round(1e3 * s.stress_depth_m),
                        "layer": np.array(LAYER_NAMES)[s.sub_owner],
                        "linear back-calculation (MPa)": e_lin[s.sub_owner],
                        "E_ref, stress-dependent back-calculation (MPa)": e_ref[s.sub_owner],
                        "under the FWD (MPa)": under_fwd, "under the wheel (MPa)": under_wheel})
    return out, s


def asphalt_compression(table: pd.DataFrame, nonlinear: pd.DataFrame, column: str = "stress_dependent_dynamic",
                        static_kN: float = 49.0) -> pd.DataFrame:
    """The gauge stations where `column` predicts compression at the bottom of the asphalt, with the asphalt
    modulus and the modulus of the top basecourse sub-layer converged under the static wheel (MPa): compression
    where the stiffened top of the base is stiffer than the asphalt (the asphalt no longer bends over it)."""
    a = table[(table["gauge"] == "asphalt_longitudinal") & (table[column] < 0)]
    rows = []
    for _, t in a.iterrows():
        row = nonlinear[(nonlinear["wheel_path"] == t["wheel_path"]) & (nonlinear["station"] == t["station"])]
        s = _station_system(row.iloc[0])
        s.converge(DEFAULT_CONTACT_PRESSURE_MPA, contact_radius_m(static_kN))
        rows.append({"wheel_path": t["wheel_path"], "station": int(t["station"]), "predicted": t[column],
                     "data": t["reading"], "asphalt_modulus_MPa": float(s.sub_moduli_MPa[0]),
                     "top_basecourse_modulus_MPa": float(s.sub_moduli_MPa[1])})
    return pd.DataFrame(rows, columns=["wheel_path", "station", "predicted", "data", "asphalt_modulus_MPa",
                                       "top_basecourse_modulus_MPa"])


# ------------------------------------------------------------------------------------------------- sections
SECTIONS = {
    "fwd": Section("fwd", "FWD bowls and back-calculated moduli",
                   "the FWD bowls of every station, the two forward models on the folder's mean structure and the "
                   "moduli back-calculated from every bowl by each", files=("fwd.csv",)),
    "influence": Section("influence", "Influence functions and response histories",
                         "the strains at the gauge depths against the distance from the wheel and the asphalt "
                         "strain as the wheel passes a gauge station", files=("fwd.csv", "strains.csv")),
    "gauges": Section("gauges", "Gauge readings against the linear elastic model (paper Figs. 10–15)",
                      "each gauge reading beside the linear elastic strain with the static and the dynamic load, "
                      "and the error per gauge type", files=("fwd.csv", "strains.csv")),
    "suspensions": Section("suspensions", "Dynamic load on the air and the steel path",
                           "how much the dynamic wheel force changes the predicted strains on each suspension",
                           files=("fwd.csv", "strains.csv", "suspension.csv"), wheel_paths=2,
                           suspensions=("air", "steel")),
    "loop": Section("loop", "Closing the loop: stress-dependent basecourse and subgrade",
                    "the stress-dependent back-calculation of the gauge stations' bowls, the strains it predicts "
                    "and the error before and after", files=("fwd.csv", "strains.csv")),
}

#: seed paper figure per (gauge, suspension of the wheel path): Figs. 10-15 show the air path, then the steel one
PAPER_FIGURE = {("asphalt_longitudinal", "air"): 10, ("asphalt_longitudinal", "steel"): 11,
                ("basecourse_vertical", "air"): 12, ("basecourse_vertical", "steel"): 13,
                ("subgrade_vertical", "air"): 14, ("subgrade_vertical", "steel"): 15}
GAUGE_WORDS = {"asphalt_longitudinal": "asphalt (longitudinal)", "basecourse_vertical": "basecourse (vertical)",
               "subgrade_vertical": "subgrade (vertical)"}
#: matplotlib settings of the chapter's figures: 7 in wide at most, no text below 9 pt
FONT = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "xtick.labelsize": 9, "ytick.labelsize": 9,
        "legend.fontsize": 9}


def show(fig) -> None:
    """Display `fig` as the cell's one image output and close it (the notebook's figure cells call this, so that
    the image is there whatever the backend makes of figures drawn inside `plt.rc_context`)."""
    import matplotlib.pyplot as plt
    from IPython.display import display

    display(fig)
    plt.close(fig)


def first_epoch(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of the earliest epoch (``cycles``) of a table of the folder."""
    return table[table["cycles"] == table["cycles"].min()]


def path_words(d, wheel_path: str) -> str:
    """``"inner path (air)"``: a wheel path with its suspension as the folder names them."""
    susp = d.path_info(wheel_path).get("suspension")
    return f"{wheel_path} path ({susp})" if susp else f"{wheel_path} path"


def _panels(n: int, height_in: float, **kw):
    import matplotlib.pyplot as plt

    with plt.rc_context(FONT):
        fig, axes = plt.subplots(1, n, figsize=(7.0, height_in), squeeze=False, constrained_layout=True, **kw)
    return fig, axes[0]


def _legend_below(fig, ax, ncol: int = 2):
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, frameon=False, fontsize=9)


# ------------------------------------------------------------------------------------------------- FWD
def data_facts(d) -> dict:
    """What the folder's FWD and gauge files hold, for the prose (counts, drop, plate, provenance)."""
    out = {"paths": ", ".join(path_words(d, p) for p in d.wheel_paths)}
    if d.fwd is not None:
        f = first_epoch(d.fwd)
        out |= {"n_bowls": f.groupby(["wheel_path", "station"]).ngroups, "fwd_load_kN": float(f["load_kN"].mean()),
                "plate_radius_mm": float(f["plate_radius_mm"].iloc[0]), "n_geophones": int(f["offset_mm"].nunique()),
                "fwd_status": d.label("fwd.csv")}
    if d.strains is not None:
        s = first_epoch(d.strains)
        a = s[s["gauge"] == "asphalt_longitudinal"]
        out |= {"n_gauge_stations": s.groupby(["wheel_path", "station"]).ngroups, "n_asphalt": len(a),
                "n_failed": int(a["strain_microstrain"].isna().sum()), "strains_status": d.label("strains.csv")}
    return out


def fwd_figure(d):
    """The first-epoch FWD bowls of every station, one panel per wheel path."""
    f = first_epoch(d.fwd)
    fig, axes = _panels(len(d.wheel_paths), 2.8, sharey=True)
    for ax, wp in zip(axes, d.wheel_paths):
        for _, b in f[f["wheel_path"] == wp].groupby("station"):
            ax.plot(b["offset_mm"], b["deflection_um"], color="C0", lw=0.6, alpha=0.5)
        ax.set(title=f"{path_words(d, wp)}, {d.label('fwd.csv')}", xlabel="geophone offset (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("deflection (µm)")
    return fig


def model_difference_pct(d) -> float:
    """Largest difference (%) between the Odemark and the layered bowl over the geophones, on the folder's mean
    structure (mean thicknesses and moduli of stations.csv) under the mean drop and plate of fwd.csv."""
    f = first_epoch(d.fwd)
    kw = dict(moduli_MPa=d.stations[list(MODULUS_COLUMNS)].mean().to_numpy(), poisson=DEFAULT_POISSON,
              thickness_m=1e-3 * d.stations[["asphalt_thickness_mm", "basecourse_thickness_mm"]].mean().to_numpy(),
              load_kN=float(f["load_kN"].mean()), plate_radius_m=1e-3 * float(f["plate_radius_mm"].mean()),
              offsets_m=np.sort(f["offset_mm"].unique()) * 1e-3)
    return float(100 * np.max(np.abs(bowl("odemark", **kw) / bowl("layered", **kw) - 1)))


def backcalculate_folder(d) -> dict:
    """Moduli of every first-epoch bowl of fwd.csv: ``{"Odemark": table, "layered": table}`` (the layered fit
    starts from the Odemark one; `backcalculate_fwd`)."""
    f = first_epoch(d.fwd)
    bc = {"Odemark": backcalculate_fwd(f, d.stations, method="odemark")}
    bc["layered"] = backcalculate_fwd(f, d.stations, method="layered", seed=bc["Odemark"])
    return bc


def methods_table(bc: dict):
    """The two back-calculations per layer (page table): means, mean and rms difference, correlation."""
    c = compare_methods(bc["Odemark"], bc["layered"]).reset_index()
    return report.table(c, {"layer": "layer", "mean_a_MPa": "Odemark, mean (MPa)", "mean_b_MPa": "layered, mean (MPa)",
                            "mean_difference_pct": "layered − Odemark, mean (%)",
                            "rms_difference_pct": "difference, rms (%)", "correlation": "correlation"}, digits=3,
                        caption="Layer moduli back-calculated from every fwd.csv bowl, Odemark against layered, "
                                "compared per layer")


def moduli_figure(d, moduli: dict):
    """Moduli per station (log scale) of each back-calculation ``{label: table}``: one row of panels per layer
    (asphalt, basecourse, subgrade), one column per wheel path; legend below."""
    import matplotlib.pyplot as plt

    paths = d.wheel_paths
    with plt.rc_context(FONT):
        fig, axes = plt.subplots(len(LAYER_NAMES), len(paths), figsize=(7.0, 7.0), squeeze=False, sharex="col",
                                 constrained_layout=True)
    for i, layer in enumerate(LAYER_NAMES):
        for j, wp in enumerate(paths):
            ax = axes[i][j]
            for (label, t), style in zip(moduli.items(), (".-", "x--", "+:")):
                s = t[t["wheel_path"] == wp].sort_values("station")
                ax.plot(s["station"], s[f"{layer}_modulus_MPa"], style, label=label, lw=0.8, ms=4)
            ax.set_yscale("log")
            ax.set_title(f"{layer}, {path_words(d, wp)}")
            ax.grid(alpha=0.3, which="both")
        axes[i][0].set_ylabel("modulus (MPa)")
    for ax in axes[-1]:
        ax.set_xlabel("station")
    _legend_below(fig, axes[0][0], ncol=len(moduli))
    return fig


# ------------------------------------------------------------------------------------------------- gauges
def influence_functions_figure(d, model, stations: pd.DataFrame, half_width_m: float = 1.5,
                               contact_pressure_MPa: float = DEFAULT_CONTACT_PRESSURE_MPA):
    """The three gauge strains at the first of `stations` against the distance from the wheel centre (static
    load)."""
    static = float(d.metadata["static_wheel_load_kN"])
    x = np.linspace(-half_width_m, half_width_m, 121)
    infl = model.station_influence(stations.iloc[[0]], static, contact_pressure_MPa, x)
    fig, (ax,) = _panels(1, 3.0)
    for k, label in (("asphalt_bottom_strain_x", "asphalt bottom, longitudinal"),
                     ("basecourse_mid_strain_z", "basecourse middle, vertical"),
                     ("subgrade_top_strain_z", "subgrade top, vertical")):
        ax.plot(x, 1e6 * infl[k][0], label=label)
    ax.set(xlabel="distance from the wheel centre x (m)", ylabel="strain (microstrain)",
           title=f"{path_words(d, stations['wheel_path'].iloc[0])}, station {stations['station'].iloc[0]}")
    ax.grid(alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    return fig


def response_history_figure(d, model, stations: pd.DataFrame, half_width_m: float = 1.5):
    """The asphalt strain at the first gauge station of each path as the wheel passes, with the dynamic wheel
    force of suspension.csv (the static load without it; `response_history`)."""
    static = float(d.metadata["static_wheel_load_kN"])
    fig, (ax,) = _panels(1, 3.0)
    for wp in dict.fromkeys(stations["wheel_path"]):
        st = stations[stations["wheel_path"] == wp].iloc[[0]]
        lap = float(d.path_info(wp)["path_length_m"])
        pos = st["chainage_m"].iloc[0] + np.arange(-half_width_m, half_width_m, 0.02)  # wheel around the gauge
        force = np.full(pos.size, static)
        if d.suspension is not None:
            sp = d.suspension[d.suspension["wheel_path"] == wp].sort_values("distance_m")
            force = np.interp(pos % lap, sp["distance_m"], sp["wheel_force_kN"], period=lap)
        hist = response_history(model, st, pos, force, static, period_m=lap, keys=["asphalt_bottom_strain_x"])
        ax.plot(pos - st["chainage_m"].iloc[0], 1e6 * hist["asphalt_bottom_strain_x"][0],
                label=f"{path_words(d, wp)}, station {st['station'].iloc[0]}")
    ax.set(xlabel="wheel position from the gauge (m)", ylabel="asphalt strain (microstrain)",
           title="dynamic force of suspension.csv" if d.suspension is not None else "static load")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", frameon=False)
    return fig


def gauge_figure(d, table: pd.DataFrame, gauge: str, columns: dict, reading_label: str = "readings"):
    """One gauge type (seed Figs. 10-15: strain against station): one panel per wheel path, the readings as
    markers and each ``{label: column}`` of `table` as a line; panel titles name the paper figure of the path's
    suspension; legend below."""
    paths = list(dict.fromkeys(table["wheel_path"]))
    fig, axes = _panels(len(paths), 3.0, sharey=True)
    for ax, wp in zip(axes, paths):
        g = table[(table["gauge"] == gauge) & (table["wheel_path"] == wp)].sort_values("station")
        ax.plot(g["station"], g["reading"], "ko", label=reading_label)
        for (label, col), style in zip(columns.items(), ("-s", "--^", ":v", "-.d")):
            ax.plot(g["station"], g[col], style, label=label, ms=4)
        fig_no = PAPER_FIGURE.get((gauge, d.path_info(wp).get("suspension")))
        ax.set_title(path_words(d, wp) + (f": paper Fig. {fig_no}" if fig_no else ""))
        ax.set_xlabel("station")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"{gauge.split('_')[0]} strain (microstrain)")
    _legend_below(fig, axes[0], ncol=len(columns) + 1)
    return fig


PREDICTION_WORDS = {"layered_elastic_static": "linear elastic, static load",
                    "layered_elastic_dynamic": "linear elastic, dynamic load",
                    "stress_dependent_static": "stress dependent, static load",
                    "stress_dependent_dynamic": "stress dependent, dynamic load"}


def _in_words(err: pd.DataFrame) -> pd.DataFrame:
    e = err.reset_index()
    return e.assign(gauge=e["gauge"].map(GAUGE_WORDS).fillna(e["gauge"]),
                    prediction=e["prediction"].map(PREDICTION_WORDS).fillna(e["prediction"]))


def error_tables(err: pd.DataFrame, readings: str = "readings"):
    """`error_by_gauge` as two page tables of few columns: (means, errors). `readings`: the gauge readings in
    words for the captions, with their provenance (e.g. "readings (reconstructed)")."""
    e = _in_words(err)
    means = report.table(e, {"gauge": "gauge", "prediction": "prediction", "n": "gauges used",
                             "reading_mean": "mean reading (microstrain)",
                             "predicted_mean": "mean predicted (microstrain)"}, digits=3,
                         caption=f"Mean gauge {readings} and predicted strains per gauge type and prediction, "
                                 "failed gauges skipped")
    errors = report.table(e, {"gauge": "gauge", "prediction": "prediction", "bias": "bias (microstrain)",
                              "rmse": "RMSE (microstrain)", "relative_rmse_pct": "RMSE / rms reading (%)",
                              "ratio_reading_predicted": "reading / predicted, mean"}, digits=3,
                          caption=f"Error of each prediction against the gauge {readings}, per gauge type")
    return means, errors


def dynamic_change(d, table: pd.DataFrame) -> pd.DataFrame:
    """Per wheel path: its suspension and the mean change (%) of the predicted strain from the static load to
    the dynamic wheel force (linear elastic)."""
    change = 100 * (table["layered_elastic_dynamic"] / table["layered_elastic_static"] - 1).abs()
    out = change.groupby(table["wheel_path"], sort=False).mean().rename("change_pct").reset_index()
    return out.assign(suspension=[d.path_info(p).get("suspension", "–") for p in out["wheel_path"]])


# ------------------------------------------------------------------------------------------------- loop
def loop_figure(table: pd.DataFrame, columns: dict):
    """Predicted against gauge reading, one panel per gauge type, for each ``{label: column}``; the 1:1 line."""
    fig, axes = _panels(len(GAUGES), 2.9)
    for ax, gauge in zip(axes, GAUGES):
        g = table[(table["gauge"] == gauge) & table["reading"].notna()]
        for (label, col), marker in zip(columns.items(), ("o", "^", "s")):
            ax.plot(g["reading"], g[col], marker, ms=4, mfc="none", label=label)
        lim = np.array([min(g["reading"].min(), *(g[c].min() for c in columns.values())),
                        max(g["reading"].max(), *(g[c].max() for c in columns.values()))])
        ax.plot(lim, lim, "k-", lw=0.8, label="predicted = reading")
        ax.set(title=gauge.split("_")[0], xlabel="reading (microstrain)")
        ax.locator_params(nbins=4)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("predicted (microstrain)")
    _legend_below(fig, axes[0], ncol=len(columns) + 1)
    return fig


def loop_table(err: pd.DataFrame, before: str = "layered_elastic_dynamic", after: str = "stress_dependent_dynamic"):
    """Per gauge type: RMSE and relative RMSE before and after, and the factor before/after (page table)."""
    e = err.reset_index()
    b, a = (e[e["prediction"] == c].set_index("gauge") for c in (before, after))
    t = pd.DataFrame({"gauge": [GAUGE_WORDS.get(g, g) for g in b.index], "rmse_before": b["rmse"].to_numpy(),
                      "rmse_after": a["rmse"].to_numpy(), "rel_before": b["relative_rmse_pct"].to_numpy(),
                      "rel_after": a["relative_rmse_pct"].to_numpy(),
                      "factor": (b["rmse"] / a["rmse"]).to_numpy()})
    return report.table(t, {"gauge": "gauge", "rmse_before": "RMSE, linear (microstrain)",
                            "rmse_after": "RMSE, stress dependent (microstrain)",
                            "rel_before": "relative, linear (%)", "rel_after": "relative, stress dependent (%)",
                            "factor": "RMSE linear / stress dependent"}, digits=3,
                        caption="Strain error per gauge type of the linear and the stress-dependent model, "
                                "both with the dynamic wheel force")


def generator_noise(d) -> dict | None:
    """The gauge errors that `wlppm.synthetic` puts into strains.csv, ``{"reading_ue": {gauge: sd},
    "gauge_factor_cov": cov}``; None for a folder the generator did not write."""
    if (d.metadata.get("synthetic") or {}).get("generator") != "wlppm.synthetic.write_dataset":
        return None
    from wlppm.synthetic.response import GAUGE_FACTOR_COV, READING_NOISE_UE

    return {"reading_ue": dict(READING_NOISE_UE), "gauge_factor_cov": GAUGE_FACTOR_COV}


def noise_floor_check(d, table: pd.DataFrame, column: str = "stress_dependent_dynamic", n_draws: int = 4000,
                      seed: int = 0) -> pd.DataFrame | None:
    """Recovery check on a generated folder: the RMSE (microstrain) that the generator's gauge errors alone give
    each gauge type (reading noise and gauge-factor error about the model's strain `column`, the stand-in for the
    unknown true strain; median and 95 % range over `n_draws` seeded draws), against the RMSE of `column` and of
    the linear model. ``covers``: the model's RMSE lies inside the noise-only range. None without the generator."""
    noise = generator_noise(d)
    if noise is None:
        return None
    rng = np.random.default_rng(seed)
    rows = []
    for gauge, g in table[table["reading"].notna()].groupby("gauge", sort=False):
        sd = np.hypot(noise["reading_ue"][gauge], noise["gauge_factor_cov"] * g[column].to_numpy(float))
        draws = np.sqrt(np.mean((sd * rng.standard_normal((n_draws, sd.size))) ** 2, axis=1))
        lo, med, hi = np.quantile(draws, [0.025, 0.5, 0.975])
        rmse = float(np.sqrt(np.mean((g[column] - g["reading"]) ** 2)))
        rmse_lin = float(np.sqrt(np.mean((g["layered_elastic_dynamic"] - g["reading"]) ** 2)))
        rows.append({"gauge": gauge, "n": len(g), "floor": med, "lo": lo, "hi": hi, "rmse": rmse,
                     "rmse_linear": rmse_lin, "covers": bool(lo <= rmse <= hi)})
    return pd.DataFrame(rows)


def noise_floor_table(check: pd.DataFrame):
    """`noise_floor_check` as a page table."""
    t = check.assign(gauge=check["gauge"].map(GAUGE_WORDS),
                     range=[f"{report.number(a)}–{report.number(b)}" for a, b in zip(check["lo"], check["hi"])])
    return report.table(t, {"gauge": "gauge", "floor": "planted noise alone, median (microstrain)",
                            "range": "noise alone, 95 % range", "rmse": "stress dependent (microstrain)",
                            "covers": "inside the range", "rmse_linear": "linear (microstrain)"}, digits=3,
                        caption="Recovery check: RMSE the planted gauge errors alone would leave, against each "
                                "model's RMSE, per gauge type")


# ------------------------------------------------------------------------------------------------- measured bowl
def alva_results(b=None) -> dict:
    """The measured DTU 2019 bowl (`wlppm.study.alva_bowl`): the forward table, the back-calculation table, the
    flatness of ALVA's objective (conditional ranges), and the numbers the chapter quotes."""
    b = b or alva_bowl.load()
    fwd, bc = alva_bowl.forward_table(b), alva_bowl.backcalc_table(b)
    flat = alva_bowl.flatness_table(b, tol=float(b.metadata["alva_tolfun"]), profile=False)
    bonded, friction = (f"{name} in wlppm's bonded model" for name in alva_bowl.ALVA_SETS)
    lay, ode = bc.loc["wlppm layered (bonded)"], bc.loc["wlppm odemark (bonded)"]
    misfit = fwd[f"{next(iter(alva_bowl.ALVA_SETS))}: misfit_pct"]
    n = {"alva_bonded_rms_pct": bc.loc[bonded, "misfit_rms_pct"],
         "alva_friction_rms_pct": bc.loc[friction, "misfit_rms_pct"],
         "layered_rms_pct": lay["misfit_rms_pct"], "odemark_rms_pct": ode["misfit_rms_pct"],
         "alva_bonded_min_pct": misfit.min(), "alva_bonded_max_pct": misfit.max(),
         "alva_bonded_outer_pct": misfit.iloc[-1],
         "flat_sub_lo": flat.loc["subgrade", "conditional_lo_MPa"],
         "flat_sub_hi": flat.loc["subgrade", "conditional_hi_MPa"],
         "opt_sub": flat.loc["subgrade", "E_opt_MPa"], "objective_min": flat.loc["subgrade", "objective_min"],
         "tolfun": float(b.metadata["alva_tolfun"]),
         "tolx_pct": 100 * (10 ** (8 * float(b.metadata["alva_tolx"])) - 1),  # x = log10(E)/8 moves by TolX
         "spring_MPa_mm": float(b.metadata["alva_interface_spring_MPa_per_mm"])}
    for k, layer in enumerate(alva_bowl.LAYERS):
        n[f"layered_{layer}"], n[f"odemark_{layer}"] = lay[f"E_{layer}_MPa"], ode[f"E_{layer}_MPa"]
        n[f"alva_{layer}"] = float(b.structure["E_backcalc_bonded_MPa"].iloc[k])
        n[f"alva_friction_{layer}"] = float(b.structure["E_backcalc_frictionless_MPa"].iloc[k])
    n["alva_sub_over_ours_pct"] = 100 * (n["alva_subgrade"] / n["layered_subgrade"] - 1)
    return {"bowl": b, "forward": fwd, "backcalc": bc, "flatness": flat, "numbers": {k: float(v) for k, v in n.items()}}


def alva_forward_table(fwd: pd.DataFrame):
    """Per geophone: the measured deflection and the misfit of the bonded layered model with each ALVA set."""
    cols = {"offset_mm": "offset (mm)", "measured_um": "measured (µm)"}
    for name, short in zip(alva_bowl.ALVA_SETS, ("ALVA bonded set", "ALVA frictionless set")):
        cols[f"{name}: model_um"] = f"{short}, model (µm)"
        cols[f"{name}: misfit_pct"] = f"{short}, misfit (%)"
    return report.table(fwd.reset_index(), cols, digits=3,
                        caption="Measured DTU 2019 bowl per geophone against the package's bonded layered model "
                                "with each of ALVA's moduli sets")


def alva_backcalc_table(bc: pd.DataFrame):
    """Moduli and misfit of the package's back-calculations and of ALVA's sets (page table)."""
    t = bc.reset_index()
    t["fit"] = t["fit"].replace({"wlppm odemark (bonded)": "wlppm Odemark"})
    t["fit"] = t["fit"].str.replace(" in wlppm's bonded model", ", in wlppm's bonded model", regex=False)
    return report.table(t, {"fit": "fit", "E_asphalt_MPa": "asphalt (MPa)", "E_base_MPa": "base (MPa)",
                            "E_subgrade_MPa": "subgrade (MPa)", "misfit_rms_pct": "misfit, rms (%)",
                            "E_subgrade_se_pct": "subgrade standard error (%)"}, digits=3,
                        caption="Moduli and misfit for the measured DTU 2019 bowl: the package's back-calculations "
                                "and ALVA's published sets")


def alva_figure(res: dict):
    """The measured bowl and the bonded layered model with ALVA's sets and with the package's own fit (top),
    the misfit in % per geophone (bottom)."""
    import matplotlib.pyplot as plt

    b, fwd, bc = res["bowl"], res["forward"], res["backcalc"]
    r = fwd.index.to_numpy(float)
    lay = bc.loc["wlppm layered (bonded)", [f"E_{k}_MPa" for k in alva_bowl.LAYERS]].to_numpy(float)
    curves = {f"ALVA bonded set ({report.number(bc.iloc[2]['E_subgrade_MPa'])} MPa subgrade)":
              fwd[f"{next(iter(alva_bowl.ALVA_SETS))}: model_um"].to_numpy(),
              "ALVA frictionless set": fwd[f"{list(alva_bowl.ALVA_SETS)[1]}: model_um"].to_numpy(),
              "wlppm layered fit": alva_bowl.forward_um(b, lay)}
    with plt.rc_context(FONT):
        fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.2), sharex=True, constrained_layout=True,
                                      height_ratios=(3, 2))
    ax.plot(r, fwd["measured_um"], "ko", label="measured (DTU 2019)")
    for (label, m), style in zip(curves.items(), ("-", "--", ":")):
        ax.plot(r, m, style, label=label)
        ax2.plot(r, 100 * (m / fwd["measured_um"].to_numpy() - 1), style + "o", ms=3, label=label)
    ax.set_ylabel("deflection (µm)")
    ax.legend(loc="upper right", frameon=False)
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set(xlabel="geophone offset (mm)", ylabel="model − measured (%)")
    for a in (ax, ax2):
        a.grid(alpha=0.3)
    return fig


# ------------------------------------------------------------------------------------------------- exercises
def exercises(b=None, moduli_MPa=None) -> dict:
    """The numbers of the chapter's exercises, on the measured DTU bowl (always available):

    1. ``uniform_*``: the centre deflection (µm) of the package's layered solver when all three layers have the
       subgrade modulus of the layered fit (a half-space), and the measured centre deflection;
    2. ``odemark_depth_m``: Odemark's equivalent depth of the top of the subgrade (`OdemarkSystem`) with the
       Odemark back-calculated moduli, and the moduli it used;
    3. ``outer_subgrade_MPa``: the subgrade modulus from the outermost geophone alone,
       E = (1 − ν²) P / (π r d(r)) (Boussinesq point load; the AASHTO 1993 form with ν = 0.5 is 0.24 P/(r d)),
       beside the layered back-calculation's and ALVA's.
    """
    b = b or alva_bowl.load()
    r, d, nu, h = b.bowl.offset_mm.to_numpy() * 1e-3, b.bowl.deflection_um.to_numpy(), \
        b.structure.poisson_ratio.to_numpy(), b.thickness_m
    fits = {m: backcalculate(r, d * 1e-6, h, b.load_kN, b.plate_radius_mm * 1e-3, method=m, poisson=tuple(nu))
            for m in ("layered", "odemark")}
    e_sub = float(fits["layered"].moduli_MPa[-1])
    uniform = alva_bowl.forward_um(b, [e_sub] * 3)[0]
    ode = fits["odemark"].moduli_MPa
    system = OdemarkSystem(ode, nu, h)
    p_N = b.contact_pressure_MPa * 1e6 * np.pi * (b.plate_radius_mm * 1e-3) ** 2
    outer = (1 - nu[-1] ** 2) * p_N / (np.pi * r[-1] * d[-1] * 1e-6) / 1e6
    alva_sub = float(b.structure["E_backcalc_bonded_MPa"].iloc[-1])
    return {"uniform_modulus_MPa": e_sub, "uniform_centre_um": float(uniform), "measured_centre_um": float(d[0]),
            "spread_factor": float(uniform / d[0]), "odemark_depth_m": float(system.equivalent_depth_m[-1]),
            "odemark_f": float(system.f[-1]), **{f"odemark_E{i + 1}_MPa": float(e) for i, e in enumerate(ode)},
            "h1_m": float(h[0]), "h2_m": float(h[1]), "odemark_asphalt_factor": float(np.cbrt(ode[0] / ode[-1])),
            "outer_offset_mm": float(1e3 * r[-1]), "outer_deflection_um": float(d[-1]), "load_kN": p_N / 1e3,
            "outer_subgrade_MPa": float(outer), "layered_subgrade_MPa": e_sub,
            "alva_subgrade_MPa": alva_sub, "outer_below_alva_pct": float(100 * (1 - outer / alva_sub))}


# ------------------------------------------------------------------------------------------------- at a glance
NOT_RUN = "not run on this folder"


def glance_rows(d, err=None, loop=None, floor=None, alva=None) -> list[dict]:
    """The chapter's rows of the results-at-a-glance table (`report.glance`), short cells; a section that did not
    run (``err``/``loop`` None) gives a row saying so."""
    series = d.label("strains.csv") if d.strains is not None else "–"
    effect = synthetic_effects(d).get("stress_dependent_granular")
    planted = (", ".join(f"{k.split('_')[-1]} {v:g}".replace("-", "−") for k, v in effect.items())
               if effect else "–")
    rows = []
    if err is not None:
        ratio = err["ratio_reading_predicted"].xs("layered_elastic_dynamic", level="prediction")
        for gauge, figs, paper in (("asphalt_longitudinal", "Figs. 10–11", "lower"),
                                   ("subgrade_vertical", "Figs. 14–15", "higher")):
            v = float(ratio[gauge])
            rows.append({"paper figure or section": figs,
                         "quantity": f"{gauge.split('_')[0]} strain, reading / linear model",
                         "paper": f"readings {paper}", "book": report.number(v, 2),
                         # with the stress dependence planted, the direction is the generator's: a recovery check
                         "verdict": ({True: "planted direction recovered", False: "planted direction not recovered"}
                                     if effect else {True: "same direction", False: "opposite"})[
                             (v < 1) == (paper == "lower")],
                         "series": series, "planted by the generator": planted, "recovered against the truth": "–"})
    else:
        rows.append({"paper figure or section": "Figs. 10–15", "quantity": "gauge strains, linear model",
                     "paper": "asphalt over-, subgrade under-predicted", "book": NOT_RUN, "verdict": NOT_RUN})
    if loop is not None:
        rec = "–"
        if floor is not None:
            misses = [g.split("_")[0] for g, c in zip(floor["gauge"], floor["covers"]) if not c]
            rec = (f"{int(floor['covers'].sum())} of {len(floor)} gauge types at the planted noise floor"
                   + (f" (not: {', '.join(misses)})" if misses else ""))
        rows.append({"paper figure or section": "§4.4, loop closed", "quantity": "strain error, mean relative RMSE",
                     "paper": "linear model has “some limitations”",
                     "book": f"{report.number(loop.before)} → {report.number(loop.after)} %",
                     "verdict": "lower with stress dependence" if loop.after < loop.before else "no gain",
                     "series": series, "planted by the generator": planted, "recovered against the truth": rec})
    else:
        rows.append({"paper figure or section": "§4.4, loop closed", "quantity": "strain error, stress dependent",
                     "paper": "linear model has “some limitations”", "book": NOT_RUN, "verdict": NOT_RUN})
    if alva is not None:
        n = alva["numbers"]
        rows.append({"paper figure or section": "– (measured FWD bowl)", "quantity": "bowl misfit, rms, DTU 2019",
                     "paper": "–", "book": f"ALVA's moduli {report.number(n['alva_bonded_rms_pct'], 2)} %, own fit "
                                           f"{report.number(n['layered_rms_pct'])} %",
                     "verdict": f"ALVA's subgrade {report.number(n['alva_subgrade'])} MPa outside the flat range "
                                f"{report.number(n['flat_sub_lo'], 4)}–{report.number(n['flat_sub_hi'], 4)} MPa",
                     "series": "measured", "planted by the generator": "–", "recovered against the truth": "–"})
    return rows
