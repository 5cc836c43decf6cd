"""The profile chapter (book/profile.ipynb): the spectra of the initial surface profile, the power-law fits
(Whittle likelihood and the seed paper's log-log regression) against ISO 8608 (w = 2) and Collop–Cebon
(w = 2.5), cross-validated between the wheel paths, and the chapter's closing of the loop.

Every function takes a loaded data set `d` (`wlppm.data.load`); spectral conventions: `wlppm.spectra`. The
correlation of the layer thicknesses with the profile is the thickness chapter's
(`wlppm.study.thickness.thickness_profile_correlations`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from wlppm import construction, spectra
from wlppm.measured import DATA_DIR
from wlppm.study import plotting, report, road_profile
from wlppm.study.thickness import (GENERATOR, not_generated, provenance_note,  # noqa: F401 - the chapter shows them
                                   thickness_profile_correlations)
from wlppm.synthetic import construction as generator
from wlppm.validation import LoopClosure

#: rms of log10 of a χ²₂/2 periodogram ordinate about its mean log: the log-spectral error of a perfect model
FLOOR_LOG10 = float(np.pi / np.sqrt(6) / np.log(10))
#: the wheel-hop band of a heavy vehicle (Hz), which the short wavelengths of the profile excite
WHEEL_HOP_HZ = (10.0, 15.0)


def generator_settings(d) -> dict | None:
    """What the generator planted in folder `d`'s initial profiles: the slope w and G(0.1 cycle/m) (m³) of
    S_z = C n^-w. None for a folder the generator did not write."""
    if (d.metadata.get("synthetic") or {}).get("generator") != GENERATOR:
        return None
    return {"w": float(generator.PROFILE_W), "psd_at_0.1_cpm_m3": float(generator.PROFILE_PSD_AT_N0)}


def _no_road(d):
    return None if (DATA_DIR / "road_profile").is_dir() else "the measured road profile `data/road_profile`"


#: the chapter's sections that need more than the required files (`wlppm.study.report.Section`)
SECTIONS = {
    "recovery": report.Section(
        "recovery", "Recovery of the planted profile slope",
        "the slope the generator planted against the slope fitted per wheel path and pooled, with 95 % intervals",
        check=not_generated),
    "cross_validation": report.Section(
        "cross_validation", "Mismatch table and closing the loop",
        "each profile sub-model fitted on one wheel path and scored on another, and the error before and after "
        "the fitted exponent", wheel_paths=2),
    "road": report.Section(
        "road", "A measured road profile beside the folder's",
        "the spectrum, slope, ISO 8608 class and IRI of a measured road next to the folder's laps",
        check=_no_road),
}


def profile_spectra(d, cycles: int = 0) -> dict[str, spectra.Spectrum]:
    """One-sided PSD (m³) of every wheel path's profile at the epoch `cycles`."""
    return {wp: spectra.periodogram(d.profile(wp, cycles).elevation_mm.to_numpy() / 1000.0,
                                    d.path_info(wp)["profile_spacing_m"]) for wp in d.wheel_paths}


def close_loop(d, cycles: int = 0) -> LoopClosure:
    """The profile chapter's loop: log-spectral rms error (log10, bias-corrected; floor 0.557 for a perfect
    model), mean over the wheel paths, each model fitted on the other path: before Collop–Cebon w = 2.5, after
    the fitted exponent."""
    m = profile_mismatch(d, cycles).groupby("model").log10_rms_error.mean()
    return LoopClosure(chapter="profile", observable="initial profile PSD",
                       metric=f"log10 rms spectral error, fitted on the other wheel path (a perfect model: "
                              f"{FLOOR_LOG10:.3f} on average)",
                       unit="log10", before=float(m["collop_cebon_w2.5"]), after=float(m["fitted_w"]),
                       effect="short-wavelength unevenness of hand laying (a shallower spectrum)",
                       model_before="collop_cebon (w = 2.5)", model_after="fitted power law")


def profile_fit_table(d, cycles: int = 0) -> pd.DataFrame:
    """Fitted profile slope w (and C) per wheel path and pooled, by Whittle likelihood and by the log-log
    regression of the seed paper, with standard errors and the z-scores of w = 2 (ISO) and 2.5 (Collop–Cebon)."""
    specs = profile_spectra(d, cycles)
    groups = {**{wp: [s] for wp, s in specs.items()}, "pooled": list(specs.values())}
    rows = []
    for name, group in groups.items():
        for method in ("whittle", "loglog"):
            f = spectra.fit_power_law(group, method=method)
            w, se = f.params["w"], f.stderr["w"]
            rows.append({"wheel_path": name, "method": method, "w": w, "w_se": se, "C": f.params["C"],
                         "z_iso_w2": (construction.ISO8608_W - w) / se,
                         "z_collop_cebon_w2.5": (construction.COLLOP_CEBON_W - w) / se, "n_ordinates": f.n_ordinates})
    return pd.DataFrame(rows).set_index(["wheel_path", "method"])


def profile_mismatch(d, cycles: int = 0) -> pd.DataFrame:
    """Log-spectral rms error (log10 units, bias-corrected: 0.557 is the floor of a perfect model) of each
    profile sub-model on each wheel path: Collop–Cebon w = 2.5, ISO 8608 w = 2 (C fitted at fixed w), and the
    free fit — cross-validated, i.e. fitted on the *other* wheel path(s) and scored on this one."""
    specs = profile_spectra(d, cycles)
    rows = []
    for wp, spec in specs.items():
        others = [s for k, s in specs.items() if k != wp] or [spec]
        models = {"collop_cebon_w2.5": spectra.fit_power_law(others, w=construction.COLLOP_CEBON_W),
                  "iso8608_w2": spectra.fit_power_law(others, w=construction.ISO8608_W),
                  "fitted_w": spectra.fit_power_law(others)}
        for name, fit in models.items():
            rows.append({"wheel_path": wp, "model": name, "w": fit.params["w"],
                         "log10_rms_error": spectra.log_spectral_error(spec, fit)})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------------- the page
#: what the seed paper (§4.2) reports, for the results-at-a-glance rows
PAPER = {"fig6": "w = 1.4 (regression)", "references": "lower than 2 and 2.5 (hand laying)",
         "correlation": "−0.2 to 0.4, no pattern", "in_service": "higher w in service (2 or 2.5)"}


def pooled_fit(d, cycles: int = 0):
    """Whittle power-law fit to every wheel path's profile spectrum pooled."""
    return spectra.fit_power_law(list(profile_spectra(d, cycles).values()))


def spectra_figure(d, cycles: int = 0):
    """The paper's Fig. 6: the profile spectra of the wheel paths with the pooled fit and the ISO 8608 and Collop–Cebon
    exponents (level C fitted at fixed w). Returns the axes."""
    specs = profile_spectra(d, cycles)
    pooled = list(specs.values())
    fit = spectra.fit_power_law(pooled)
    curves = {f"fitted, w = {fit.params['w']:.2f}": fit,
              "ISO 8608, w = 2": spectra.fit_power_law(pooled, w=construction.ISO8608_W),
              "Collop–Cebon, w = 2.5": spectra.fit_power_law(pooled, w=construction.COLLOP_CEBON_W)}
    return plotting.spectrum_figure(specs, curves, ylabel="profile PSD (m³)", provenance=d.label("profiles.csv"))


#: columns of `profile_fit_table` for the page
FIT_COLUMNS = {"wheel_path": "wheel path", "method": "method", "w": "w", "w_se": "standard error of w",
               "z_iso_w2": "z of ISO's w = 2", "z_collop_cebon_w2.5": "z of Collop–Cebon's w = 2.5"}
#: columns of `profile_mismatch` (pivoted by `mismatch_view`) for the page
MODEL_NAMES = {"collop_cebon_w2.5": "Collop–Cebon, w = 2.5", "iso8608_w2": "ISO 8608, w = 2",
               "fitted_w": "fitted w"}


def mismatch_view(mismatch: pd.DataFrame) -> pd.DataFrame:
    """`profile_mismatch` for the page: one row per sub-model, one column per wheel path (log10 error)."""
    t = mismatch.pivot(index="model", columns="wheel_path", values="log10_rms_error").loc[list(MODEL_NAMES)]
    t.columns = [f"{c} (log10)" for c in t.columns]
    t.insert(0, "sub-model", [MODEL_NAMES[m] for m in t.index])
    return t.reset_index(drop=True)


def recovery_table(d, cycles: int = 0) -> pd.DataFrame:
    """Recovery check of the planted slope (folder written by the generator): per wheel path and pooled, by
    Whittle likelihood and by the log-log regression, the fitted w and its 95 % interval (± 1.96 se) against
    the planted w; ``covers``: the interval contains it."""
    truth = generator_settings(d)
    if truth is None:
        raise ValueError(f"{d.path}: not written by {GENERATOR}; nothing was planted")
    z = stats.norm.ppf(0.975)
    t = profile_fit_table(d, cycles).reset_index()
    out = pd.DataFrame({"wheel_path": t.wheel_path, "method": t.method, "planted": truth["w"], "recovered": t.w,
                        "low": t.w - z * t.w_se, "high": t.w + z * t.w_se})
    out["covers"] = (out.low <= out.planted) & (out.planted <= out.high)
    return out


def recovery_view(rec: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({"wheel path": rec.wheel_path, "method": rec.method, "planted w": rec.planted,
                         "recovered w (95 % interval)": [f"{report.number(r.recovered)} ({report.number(r.low)} "
                                                         f"to {report.number(r.high)})" for r in rec.itertuples()],
                         "covers": rec.covers})


def slope_text(d, fits: pd.DataFrame) -> str:
    """The prose of figure 6 (markdown): the pooled slope, the reference exponents' z-scores, and what they mean
    on this folder."""
    p, ll = fits.loc[("pooled", "whittle")], fits.loc[("pooled", "loglog")]
    text = (f"Pooled over the wheel paths the slope is $w$ = {report.number(p.w)} ± {report.number(p.w_se, 2)} "
            f"(Whittle) and {report.number(ll.w)} ± {report.number(ll.w_se, 2)} by the log-log regression the paper "
            f"used. ISO's $w = 2$ is {report.number(p.z_iso_w2, 2)} standard errors away, Collop–Cebon's 2.5 is "
            f"{report.number(p['z_collop_cebon_w2.5'], 2)}.")
    truth = generator_settings(d)
    if truth:
        return text + (f" On this folder the slope is the generator's setting, $w$ = {report.number(truth['w'])} "
                       "(the published value), recovered: the recovery check below scores it. The z-scores say how "
                       "well a survey of this length separates the exponents, not that CAPTIF's profile does.")
    return text + f" The paper fitted {PAPER['fig6']} to CAPTIF's DIPstick profiles."


def loop_text(d, loop: LoopClosure, mismatch: pd.DataFrame) -> str:
    iso = float(mismatch.groupby("model").log10_rms_error.mean()["iso8608_w2"])
    text = (f"Averaged over the wheel paths, the log-spectral error is {report.number(loop.before)} for "
            f"Collop–Cebon's $w = 2.5$, {report.number(iso)} for ISO's $w = 2$ and {report.number(loop.after)} for "
            f"the exponent fitted on the other wheel path, against the floor of {report.number(FLOOR_LOG10)}.")
    if generator_settings(d):
        text += (" The folder's profiles were drawn with a shallower slope than both references, so the fitted "
                 "exponent had to win: the loop shows the method finds a planted slope, not why CAPTIF's is shallow.")
    return text


def wheel_hop_band_cpm(d) -> tuple[float, float]:
    """Wavenumbers (cycle/m) that excite the wheel-hop band `WHEEL_HOP_HZ` at the speeds of the wheel paths:
    n = f / v."""
    speeds_m_s = [d.path_info(wp)["speed_kmh"] / 3.6 for wp in d.wheel_paths]
    return WHEEL_HOP_HZ[0] / max(speeds_m_s), WHEEL_HOP_HZ[1] / min(speeds_m_s)


def correlation_summary(d) -> dict:
    """The thickness–profile correlations of every path and layer: range, the ±1.96/√N band of no correlation,
    how many lie outside it, and the chance that at least one would if all were zero (%)."""
    corr = thickness_profile_correlations(d)
    r = corr[["asphalt_vs_profile", "basecourse_vs_profile"]].to_numpy().ravel()
    band = 1.96 / np.sqrt(corr.n_stations.min())
    return {"table": corr, "min": float(r.min()), "max": float(r.max()), "band": float(band), "n": int(r.size),
            "outside": int(np.sum(np.abs(r) > band)), "p_any_outside_percent": float(100 * (1 - 0.95 ** r.size))}


CORRELATION_COLUMNS = {"asphalt_vs_profile": "asphalt thickness vs profile",
                       "basecourse_vs_profile": "basecourse thickness vs profile", "n_stations": "stations"}


def road_figure(d, road=None, cycles: int = 0):
    """The measured road's Welch spectrum with its slope fit beside the folder's lap periodograms. Returns
    the axes."""
    road = road or road_profile.load()
    spec = road_profile.spectrum(road)
    fit = road_profile.slope_fit(spec)
    specs = {f"road ({road.label.split(' (')[0]})": spec,
             **{f"{d.path.name} {wp} ({d.label('profiles.csv')})": s for wp, s in profile_spectra(d, cycles).items()}}
    lo, hi = road_profile.FIT_BAND_CPM
    curve = lambda n: np.where((n >= lo) & (n <= hi), fit["C"] * np.asarray(n) ** -fit["w"], np.nan)  # noqa: E731
    return plotting.spectrum_figure(specs, {f"road fit, w = {fit['w']:.2f} ({lo:g}–{hi:g} cycle/m)": curve},
                                    ylabel="profile PSD (m³)")


ROAD_COLUMNS = {"profile": "profile", "w_text": "w (± standard error)",
                "Gd_n0_micro_m3": "G at 0.1 cycle/m, w = 2 (10⁻⁶ m³)", "iso8608_class": "ISO 8608 class",
                "iri_m_per_km": "IRI (m/km)", "length_m": "length (m)"}
IRI_COLUMNS = {"iri_m_per_km": "IRI (m/km)"}


def road_view(table: pd.DataFrame) -> pd.DataFrame:
    """`road_profile.comparison_table` for the page: w with its standard error in words, G_d(n0) in 10⁻⁶ m³."""
    out = table.copy()
    out["w_text"] = [f"{report.number(w)} ± {report.number(se, 2)}" for w, se in zip(out.w, out.w_se)]
    out["Gd_n0_micro_m3"] = 1e6 * out.Gd_n0_m3
    return out


def road_text(table: pd.DataFrame) -> str:
    road = table.iloc[0]
    z_iso = (road.w - construction.ISO8608_W) / road.w_se
    z_cc = (road.w - construction.COLLOP_CEBON_W) / road.w_se
    return (f"The measured road's slope is $w$ = {report.number(road.w)} ± {report.number(road.w_se, 2)} (1–100 m "
            f"wavelengths): {report.number(abs(z_cc), 2)} standard errors from Collop–Cebon's 2.5 and "
            f"{report.number(abs(z_iso), 2)} from ISO's 2. Its level is ISO 8608 class {road.iso8608_class} and its "
            f"IRI {report.number(road.iri_m_per_km, 2)} m/km over {report.number(road.length_m)} m. On this one road "
            "(origin undocumented) the paper's remark that in-service roads need a higher $w$ than CAPTIF's holds, "
            "and of the two candidates it favours 2.5. The folder's short periodic laps are in the same table for "
            "scale; their slopes are fitted over all their wavenumbers, the road's over the band of the IRI.")


def glance_rows(d, fits: pd.DataFrame, loop: LoopClosure | None, corr: dict, road: pd.DataFrame | None) -> list[dict]:
    """The chapter's rows of the results-at-a-glance table (`wlppm.study.report.glance`)."""
    series = d.label("profiles.csv")
    truth = generator_settings(d)
    p = fits.loc[("pooled", "whittle")]
    if truth:
        rec = recovery_table(d)
        r = rec[(rec.wheel_path == "pooled") & (rec.method == "whittle")].iloc[0]
        planted = f"w = {report.number(truth['w'])}"
        recovered = (f"{report.number(r.low)} to {report.number(r.high)}, covers {report.number(bool(r.covers))}; "
                     f"{int(rec.covers.sum())} of {len(rec)} cover")
    else:
        planted = recovered = report.MISSING
    rows = [{"paper figure or section": "Fig. 6", "quantity": "initial profile slope w", "paper": PAPER["fig6"],
             "book": f"{report.number(p.w)} ± {report.number(p.w_se, 2)} (Whittle, pooled)",
             "verdict": "recovery check" if truth else "compare with 1.4", "series": series,
             "planted by the generator": planted, "recovered against the truth": recovered},
            {"paper figure or section": "§4.2", "quantity": "reference exponents 2 and 2.5",
             "paper": PAPER["references"],
             "book": f"z = {report.number(p.z_iso_w2, 2)}, {report.number(p['z_collop_cebon_w2.5'], 2)}",
             "verdict": "both rejected" if min(abs(p.z_iso_w2), abs(p["z_collop_cebon_w2.5"])) > 2 else "not rejected",
             "series": series, "planted by the generator": planted if truth else report.MISSING,
             "recovered against the truth": report.MISSING},
            {"paper figure or section": "§4.2", "quantity": "thickness–profile correlation",
             "paper": PAPER["correlation"],
             "book": f"{report.number(corr['min'], 2)} to {report.number(corr['max'], 2)}; {corr['outside']} of "
                     f"{corr['n']} outside ±{report.number(corr['band'], 2)}",
             "verdict": "consistent with none" if corr["outside"] <= 1 else "some outside the band",
             "series": series,
             "planted by the generator": "none (independent)" if truth else report.MISSING,
             "recovered against the truth": report.MISSING}]
    if loop is None:
        book, verdict = "not run on this folder", report.MISSING
    else:
        book = (f"log10 error {report.number(loop.before)} → {report.number(loop.after)} "
                f"(floor {report.number(FLOOR_LOG10)})")
        verdict = "lower with the fitted w" if loop.after < loop.before else "no gain"
    rows.append({"paper figure or section": "§4.2", "quantity": "closing the loop",
                 "paper": "2.5 too steep here", "book": book, "verdict": verdict, "series": series,
                 "planted by the generator": planted, "recovered against the truth": report.MISSING})
    if road is not None:
        r = road.iloc[0]
        rows.append({"paper figure or section": "§4.2", "quantity": "a measured road's w",
                     "paper": PAPER["in_service"],
                     "book": f"{report.number(r.w)} ± {report.number(r.w_se, 2)}; class {r.iso8608_class}; "
                             f"IRI {report.number(r.iri_m_per_km, 2)} m/km",
                     "verdict": ("nearer 2.5" if abs(r.w - construction.COLLOP_CEBON_W)
                                 < abs(r.w - construction.ISO8608_W) else "nearer 2"), "series": "measured",
                     "planted by the generator": report.MISSING, "recovered against the truth": report.MISSING})
    return rows


def exercise_answers(d, fits: pd.DataFrame) -> dict:
    """The numbers of the chapter's exercises: the wheel-hop wavenumbers at the folder's speeds, the PSD ratio
    across a decade of the fitted slope against Collop–Cebon's, and the floor of a perfect model's error."""
    lo, hi = wheel_hop_band_cpm(d)
    w = float(fits.loc[("pooled", "whittle"), "w"])
    fit = pooled_fit(d)
    cc = spectra.fit_power_law(list(profile_spectra(d).values()), w=construction.COLLOP_CEBON_W)
    # how much more of the fitted profile's power sits at 1 cycle/m, relative to 0.1, than Collop–Cebon's
    ratio = (fit(1.0) / fit(0.1)) / (cc(1.0) / cc(0.1))
    return {"hop_lo_cpm": lo, "hop_hi_cpm": hi, "w": w, "decade_ratio": float(ratio), "floor": FLOOR_LOG10,
            "speed_min_kmh": min(d.path_info(wp)["speed_kmh"] for wp in d.wheel_paths),
            "speed_max_kmh": max(d.path_info(wp)["speed_kmh"] for wp in d.wheel_paths)}
