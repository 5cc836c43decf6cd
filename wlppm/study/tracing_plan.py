"""How each observable's residual is traced: its systematic candidate set, built by rule
(`wlppm.validation.build_candidates`), and its documented null (`NULL_SCHEMES`), with the grouping of its rows
for a held-out score of a correction.

Candidate rule, the same for every observable: the builder's columns (`wlppm.study.observables`) are sorted by name
into station and epoch *properties*, the model's own *terms* (``model_*``: each layer's increment, each response),
environmental and load *covariates* (temperatures, cycles, the interval, the dynamic wheel force) and group
*indicators* (gauge type, wheel path); `build_candidates` then adds each term times each covariate (centred), in a
station x epoch panel each property times each covariate that changes over the epochs (a property of the station x
the season or the traffic), each indicator times each property (and for strains each term: an effect on one gauge
type), and the inverse, log and power −2 of each thickness, modulus and deflection per load (layered-elastic
strains and laws of damage go as powers of these), the shapes of each property that varies (`shape_columns`: hinges
and steps at its quartiles, a bend and an S: an effect is seldom linear in its carrier), the same shapes of each
covariate that varies over the rows of a series in time that is not centred per epoch (the rut increments'
interval temperature and cycles: a rate of rutting is far from linear in the temperature), the product of each
pair of those properties (an interaction), for a carrier with many distinct values on every wheel path (the
initial profile at the points of a lap) each shape on one path alone, and where the rows fall in classes with their
own variance (`NullScheme.classes`: the gauge types) each shape on one class alone. Near copies (|r| > 0.999) are
dropped; the family-wise correction pays for the rest (a max-statistic: closely related shapes of one carrier cost
little), and the count goes into the report.

Measured on blind folders (`benchmarks/blind_rates.py --seeds 20 --bases 4 --none-seeds 40 --oracle`, 999
permutations, SNR 1, each kind's own tier), on each observable's own p-values: the carrier first at p < 0.01
without a wrong cause in 58/60 folders of the thickness and suspension kinds and in 21/60 of the strain kinds,
whose null judges a property of the station on the 16 stations that carry gauges, not on their 42-48 readings
(`NULL_SCHEMES["strains"]`); no wrong cause (0/120), a hidden decoy named in 1/60, 39/40 no-effect folders clean.
Over the observables (Bonferroni) the trace passes in 68/120, a trace told only the carrier in 93/120 and one
told the planted effect itself (`wlppm.study.blind.oracle_trace`) in 105/120 (80-93 %); on the strain kinds 10/60,
33/60 and 45/60: the other 15 strain effects are beyond what these rows show under this null at this
signal-to-noise ratio. With more signal (``--snr``, the same folders, over the observables) the three pass in 95,
109 and 116/120 at SNR 2, and on the strain kinds in 44, 52 and 58/60 at SNR 3. The strains are judged by the
likelihood ratio with one variance per gauge type, with each shape on one type alone among the candidates: an
effect on one gauge type is then the trace's first candidate at p < 0.01 over the observables in 1, 9 and 13 of 20
folders at SNR 1, 2 and 3, and the planted effect in 19-20/20. Judged by the partial R² of the studentised
readings, without those shapes, the trace found it in 0/20 at every SNR and the planted effect in 12-16/20: an
effect on one type inflates that type's spread, so its partial R² is capped near the type's share of the readings.

The rut and profile kinds on whole-life folders (``--seeds 0 --none-seeds 0 --damage-seeds 20 --oracle``: seeds
2000-2019, eight observables, so the correction multiplies each p by 8), over the observables: the trace passes in
37/60, a trace told the carrier in 39/60 and one told the planted effect in 54/60; no wrong cause, a decoy named in
0/40, 20/20 no-effect folders clean. A form of the initial profile in the profile change passes in 20/20 and a
station property in the rut depth in 16/20. A form of the interval's mean asphalt temperature in the rut increments
passes in 1/20 (told the carrier 3/20, told the planted effect 15/20). The temperature is itself a smooth series in
time, and the increments' null (`NULL_SCHEMES["rut_increment"]`) is built to name nothing for a hidden smooth series
in time (0/20 such decoys named): a temperature shape is tested against surrogates just as smooth, and a dozen
shapes of the carrier reach more of them than the one exact curve does.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from wlppm.validation import build_candidates, trace

#: covariate columns (environment and load): exact names, and name prefixes
COVARIATES = ("interval_Mcycles", "cycles_mid", "log10_cycles_mid", "cycles", "log10_cycles", "model_wheel_force_kN")
COVARIATE_PREFIXES = ("mean_", "epoch_")
#: indicator columns: exact names and prefixes
INDICATORS = ()
INDICATOR_PREFIXES = ("gauge=", "wheel_path=")
#: properties that get the transforms (suffixes), and the transforms
TRANSFORMED_SUFFIXES = ("_thickness_mm", "_modulus_MPa", "_um_per_kN")
TRANSFORMS = ("inverse", "log", "power:-2")
#: each shape of a carrier on one wheel path alone where the carrier takes at least this many distinct values on
#: every path (the initial profile at the suspension and profile points; not the properties of a few dozen
#: stations, where each candidate costs the family-wise correction more than it can find)
PATH_SHAPE_MIN_VALUES = 100


def classify(columns) -> dict:
    """{"properties", "terms", "covariates", "indicators"}: the builder's columns by the naming rule above.
    Columns already built as products (``*_x_*``) stay properties (no product of a product)."""
    out = {"properties": [], "terms": [], "covariates": [], "indicators": []}
    for c in columns:
        if c in INDICATORS or c.startswith(INDICATOR_PREFIXES):
            out["indicators"].append(c)
        elif c in COVARIATES or c.startswith(COVARIATE_PREFIXES):
            out["covariates"].append(c)
        elif c.startswith("model_") and "_x_" not in c:
            out["terms"].append(c)
        else:
            out["properties"].append(c)
    return out


def systematic_candidates(basic: pd.DataFrame, observable: str) -> pd.DataFrame:
    """The systematic candidate set of `observable` from its builder's columns `basic` (see the module
    docstring); ``attrs`` of `build_candidates` (``n_candidates``, ``catalogue``, ``notes``)."""
    kinds = classify(list(basic.columns))
    table = lambda k: basic[kinds[k]] if kinds[k] else None
    # an indicator that is constant is no group: leave it out rather than build products of a constant
    inds = [c for c in kinds["indicators"] if basic[c].nunique(dropna=True) > 1]
    indicators = basic[inds] if inds else None
    hints = {c: list(TRANSFORMS) for c in kinds["properties"] if c.endswith(TRANSFORMED_SUFFIXES)}
    with_terms = ("properties", "terms") if observable == "strains" else ("properties",)
    carriers = [c for c in kinds["properties"] if "_x_" not in c and basic[c].nunique(dropna=True) > 3]
    paths = [c for c in inds if c.startswith("wheel_path=")]
    distinct = lambda c: min((basic.loc[basic[p] == 1, c].nunique() for p in paths), default=0)
    group_shapes = {p: [c for c in carriers if distinct(c) >= PATH_SHAPE_MIN_VALUES] for p in paths}
    scheme = NULL_SCHEMES.get(observable)
    if scheme is not None and scheme.classes is not None:  # an effect of any form on one class alone
        group_shapes.update({g: carriers for g in inds if g.startswith(f"{scheme.classes}=")})
    series = scheme is not None and scheme.time is not None and not scheme.demean
    in_series = list(kinds["covariates"]) if series else []  # `shape_columns` skips one with under four values
    return build_candidates(table("properties"), table("terms"), table("covariates"), indicators, transforms=hints,
                            indicator_interactions=with_terms, shapes=carriers + in_series, products=carriers,
                            indicator_shapes={g: c for g, c in group_shapes.items() if c},
                            property_covariates=_in_time(basic, kinds["covariates"], observable))


def _in_time(basic: pd.DataFrame, covariates, observable: str) -> list:
    """The covariates that change over the epochs of one unit of a station x epoch panel (temperature, cycles);
    none for other observables, whose rows have no time within a unit."""
    scheme = NULL_SCHEMES.get(observable)
    if scheme is None or scheme.time is None or not scheme.units or len(scheme.units) < 2:
        return []
    by = basic.groupby(level=list(scheme.units))
    return [c for c in covariates if by[c].nunique().max() > 1]


@dataclass(frozen=True)
class NullScheme:
    """The null of one observable's trace and the grouping of its rows for held-out scores.

    ``scheme``: the `trace` null; ``order``: the index level rows are ordered by along each group's line or
    lap; ``units``/``time``: index levels of a panel; ``unit_scheme``: how whole units move; ``time_scheme``:
    how a panel's epochs are rearranged (``block`` or ``spectral``, `wlppm.validation.nulls`); for the
    ``cluster`` scheme ``units`` are the clusters (no ``time``); ``skip_first``:
    the first so many positions of every line along ``order`` are left out of the trace (a start-up regime
    with its own noise, such as bedding-in; said in the null's description); ``weighting``:
    ``"none"``, ``"by:<level>"`` (each row weighted by 1 / the residual variance of its class about the class
    mean: studentised rows), ``"classes:<level>"`` (studentised so, and each class with its own variance in the
    statistic: the likelihood ratio with one variance per class instead of the partial R², `classes`);
    ``demean``: index levels whose cells the residual and candidates are centred in (two-way panel: what is
    common to a wheel path at an epoch is not tested); ``holdout``: how rows are grouped
    so that no group is in both the fit and the score of a correction (``segment`` = contiguous segments of
    each lap, ``level:<a>+<b>`` = one group per value of those levels); ``why``: the reason, in words."""

    scheme: str
    order: str | None
    holdout: str
    why: str
    units: tuple | None = None
    time: str | None = None
    unit_scheme: str = "exchangeable"
    weighting: str = "none"
    demean: tuple | None = None
    time_scheme: str = "block"
    skip_first: int = 0

    @property
    def classes(self) -> str | None:
        """The index level whose classes have their own variance (``weighting="classes:<level>"``), or None;
        `wlppm.validation.trace`'s ``classes``."""
        return self.weighting.partition(":")[2] if self.weighting.startswith("classes:") else None

    def as_dict(self) -> dict:
        return asdict(self)


_LAP = ("rows along a closed lap are autocorrelated (a smooth hidden field round the track): an independent "
        "random rotation of each wheel path's lap keeps that dependence and breaks only the alignment with the "
        "candidates (exact for any stationary field round the lap); a candidate that is non-zero on one wheel path "
        "only is weighed against that lap's rotations alone, so its p-value cannot go below 1 / (rows round the "
        "lap)")
_PROFILE_LAP = ("rows every few centimetres along a closed lap, driven by the profile, which is a smooth "
                "stationary Gaussian field (ISO 8608; the seed paper's displacement spectra): random phases of "
                "each wheel path's Fourier coefficients keep the lap's spectrum, so its autocorrelation, and break "
                "only the alignment with the candidates (exact for a stationary Gaussian field round the lap). The "
                "lap's rotations would keep it too, but there are only as many as rows, so a candidate that is "
                "non-zero on one wheel path only could not go below p = 1 / (rows round the lap)")
_PANEL = ("station x epoch rows: whole stations rotated round each lap and the epochs by one circular block "
          "permutation for all stations (block length from the autocorrelation; a rotation with fewer than 50 "
          "epochs), so a smooth field over the stations and a smooth series in time are both kept; the residual "
          "and the candidates are centred per wheel path and epoch (a change common to all stations at an epoch "
          "is rut_increment's question) and each epoch's rows are studentised (the spread of a rut grows with "
          "the cycles)")

#: observable -> its documented null (the residuals command and `residual_report` use it by default)
NULL_SCHEMES = {
    "basecourse_thickness": NullScheme("rotation", "station", "segment", _LAP),
    "rut_depth": NullScheme("rotation", "station", "segment", _LAP),
    "rut_increment": NullScheme(
        "panel", "cycles_from", "level:cycles_from",
        "successive intervals are a short time series (26 per path at CAPTIF) that the wheel paths share (a "
        "smooth hidden series in time): each path's series of intervals is rearranged by random sign flips of "
        "its cosine-transform coefficients, the same flips for both paths (phase-randomised surrogates in the "
        "DCT basis, Theiler et al. 1992; Prichard & Theiler 1994), so each surrogate keeps the residual's own "
        "power spectrum (its smoothness in time) and the correlation between the paths, and a smooth candidate "
        "such as a temperature is tested against equally smooth rearrangements. A block or rotation scheme "
        "needs blocks of many rows on such a series and then has too few arrangements (a rotation of 26: 12 % "
        "false positives at alpha 0.05 on smooth noise, no p below 0.02); the flips have 2ⁿ⁻¹ patterns (2²⁴ on "
        "CAPTIF's 25 intervals after the first) and hold the level "
        "on smooth, AR(1) and random-walk noise. The first interval (bedding-in) is left out: it carries its own, "
        "larger noise and is a high-leverage row for every candidate of the cycles, and a flip would spread its "
        "noise over the series (tests/test_residual_nulls.py); the other intervals carry the same measurement "
        "noise (a difference of two epochs' means), so rows are not weighted; influential intervals (Cook's "
        "distance) are reported and the trace repeated without them",
        units=("wheel_path",), time="cycles_from", time_scheme="spectral", skip_first=1),
    "strains": NullScheme(
        "cluster", None, "level:wheel_path+station",
        "one reading per gauge at one epoch, several gauges to a station (three at CAPTIF): a hidden value per "
        "station (local material, the gauges' common installation) moves a station's readings together, so "
        "readings are not exchangeable one by one. Whole stations are permuted within each wheel path (among "
        "stations with as many readings) and the readings shuffled within each station: a property of the "
        "station is tested against the stations (as many independent values as stations), an effect on one "
        "gauge type against the shuffles within stations, which the hidden station value does not touch. The "
        "gauge types differ in spread, so each reading is studentised by its gauge type's residual variance "
        "about the type's mean (weighted least squares), and a candidate is judged by the likelihood ratio with "
        "one variance per gauge type: an effect on one type inflates that type's spread, so its partial R² on the "
        "studentised readings would stay near the type's share of them, however strong; a bias of one gauge type "
        "(its indicator) is a candidate like any other, tested against the shuffles within stations",
        units=("wheel_path", "station"), weighting="classes:gauge"),
    "suspension_deflection": NullScheme("phase", "distance_m", "segment", _PROFILE_LAP),
    "profile_change": NullScheme("phase", "distance_m", "segment", _PROFILE_LAP),
    "rut_depth_panel": NullScheme("panel", "station", "segment", _PANEL, units=("wheel_path", "station"),
                                  time="cycles", unit_scheme="rotation", weighting="by:cycles",
                                  demean=("wheel_path", "cycles")),
    "profile_change_panel": NullScheme("panel", "station", "segment", _PANEL, units=("wheel_path", "station"),
                                       time="cycles", unit_scheme="rotation", weighting="by:cycles",
                                       demean=("wheel_path", "cycles")),
}

#: contiguous segments per lap for the held-out grouping ``segment``
N_SEGMENTS = 8


def _level(index: pd.Index, name: str) -> np.ndarray:
    return index.get_level_values(name).to_numpy()


def trace_keywords(scheme: NullScheme, index: pd.Index, residual: pd.Series) -> dict:
    """Keywords of `wlppm.validation.trace` for rows on `index` under `scheme` (groups = wheel path)."""
    kw = {"null": scheme.scheme}
    if scheme.scheme != "exchangeable":
        kw["groups"] = pd.Series(_level(index, "wheel_path"), index=index)
    if scheme.order is not None:
        kw["order"] = pd.Series(_level(index, scheme.order), index=index)
    if scheme.units is not None:
        kw["units"] = pd.Series(list(zip(*(_level(index, u) for u in scheme.units))), index=index).astype(str)
        if len(scheme.units) > 1:  # a station's rows (epochs, gauges) are influential together
            kw["influence_by"] = kw["units"]
    if scheme.time is not None:
        kw["time"] = pd.Series(_level(index, scheme.time), index=index)
        kw["unit_scheme"] = scheme.unit_scheme
        kw["time_scheme"] = scheme.time_scheme
    level = scheme.weighting.partition(":")[2]
    if level:
        kw["weights"] = class_weights(residual, _level(index, level))
    if scheme.classes is not None:
        kw["classes"] = pd.Series(_level(index, scheme.classes), index=index)
    return kw


def class_weights(residual: pd.Series, classes) -> pd.Series:
    """1 / the variance of the residual about its class mean, per row (studentised rows)."""
    r = pd.Series(np.asarray(residual, float), index=residual.index)
    dev = r - r.groupby(np.asarray(classes)).transform("mean")
    var = (dev**2).groupby(np.asarray(classes)).transform("mean")
    floor = 1e-12 * max(float((dev**2).mean()), 1e-300)
    return 1.0 / np.maximum(var, floor)


def demean(frame: pd.DataFrame | pd.Series, levels) -> pd.DataFrame | pd.Series:
    """`frame` less its mean in each cell of the index `levels` (e.g. wheel path × epoch)."""
    keys = [frame.index.get_level_values(l) for l in levels]
    return frame - frame.groupby(keys).transform("mean")


def holdout_groups(scheme: NullScheme, index: pd.Index) -> np.ndarray:
    """Label of each row's held-out group under `scheme.holdout` (see `NullScheme`)."""
    if scheme.holdout.startswith("level:"):
        parts = [_level(index, l).astype(str) for l in scheme.holdout[6:].split("+")]
        return np.array([":".join(v) for v in zip(*parts)])
    path = _level(index, "wheel_path")
    pos = pd.Series(_level(index, scheme.order).astype(float))
    lo = pos.groupby(path).transform("min").to_numpy()
    hi = pos.groupby(path).transform("max").to_numpy()
    seg = np.minimum((N_SEGMENTS * (pos.to_numpy() - lo) / np.maximum(hi - lo, 1e-12)).astype(int), N_SEGMENTS - 1)
    return np.array([f"{p}:{s}" for p, s in zip(path, seg)])


def trace_observable(residual: pd.Series, basic: pd.DataFrame, observable: str, *, systematic: bool = True,
                     **trace_kwargs):
    """`trace` of `observable`'s residual under its documented null (`NULL_SCHEMES`) on its systematic
    candidate set built from the builder's columns `basic` (or `basic` itself): the residual and candidates
    centred where the scheme says, rows weighted where it says. Returns (trace table, the residual traced,
    the candidates traced)."""
    scheme = NULL_SCHEMES[observable]
    cand = systematic_candidates(basic, observable) if systematic else basic
    attrs = dict(cand.attrs)
    skipped = ""
    if scheme.skip_first:
        keep = ~_start_up(basic.index, scheme)
        skipped = (f"; the first {scheme.skip_first} position(s) of each line along {scheme.order} left out "
                   f"(start-up regime: {int((~keep).sum())} row(s))")
        residual, cand = residual[keep], cand[keep]
    if scheme.demean:
        residual, cand = demean(residual, scheme.demean), demean(cand, scheme.demean)
    cand.attrs.update(attrs)
    kw = trace_keywords(scheme, cand.index, residual)
    table = trace(residual, cand, **kw, **trace_kwargs)
    table.attrs["null_description"] += skipped
    return table, residual, cand


def _start_up(index: pd.Index, scheme: NullScheme) -> np.ndarray:
    """Whether each row is among the first `scheme.skip_first` positions along `scheme.order` of its wheel
    path (the rows `trace_observable` leaves out)."""
    pos = pd.Series(_level(index, scheme.order)).groupby(_level(index, "wheel_path")).rank(method="dense")
    return (pos <= scheme.skip_first).to_numpy()
