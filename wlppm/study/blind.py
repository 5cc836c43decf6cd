"""Blind trials of the residual tracer: effects the package was never told about (issue 10).

A *blind folder* is a ``python -m wlppm synthesize --effect none`` folder (`base_folder`) into whose data
series this module adds one effect of its own, written here and independent of `wlppm.synthetic`'s five:

- other **functional forms** of a carrier x (`FORMS`): a threshold (a step or a hinge at a random break), a
  power of x, an exponential, a sinusoid over x's range; and, for a check on forms the rates were not measured
  on, `FURTHER_FORMS` (a bump, a V, a ramp, a logarithm);
- other **carriers**: any station property (thickness, modulus, chainage), the initial profile at a point
  (elevation, slope, curvature), the mean asphalt temperature of an interval between epochs;
- **gauge-specific** and **path-specific** effects (one gauge type, one wheel path), **interactions** (the
  product of two station properties);
- **hidden decoys**: an effect driven by a variable that is *not* in the folder (a hidden value per station, a
  hidden smooth field along the lap, a hidden smooth series in time). A tracer that names a cause for one names
  a wrong cause.

The effect's amplitude is set from the signal-to-noise ratio `snr`: the standard deviation of the effect over
the observable's rows is ``snr`` times that of the nominal model's residual on the no-effect folder (noise and
the model's own approximations). The effect changes the data series only (strains, suspension deflection,
basecourse thickness, rut depth, later profiles), never an input of the nominal model, so the nominal run of
the no-effect folder is the nominal run of every blind folder made from it (`blind_trial` reuses it).

The truth (kind, observable, carrier, form, parameters) is returned and written *beside* the folder
(``<folder>.truth.json``), never into it, so a trace cannot read it; `score` compares it with the trace at the
end. `blind_trial` runs `wlppm.study.residuals.residual_reports` (the public API) on a blind folder and scores:

- **hit**: a candidate carrying the effect (its name contains every term of the truth's carrier) is ranked first
  for the observable and selected with p < `LEVEL`;
- **wrong cause**: some observable has a selected candidate at p < `LEVEL` that is not the effect: one that
  carries none of the terms, nor does any of its aliases (the candidates the trace reports as not separable
  from it in this data: the named cause is that set, issue 10's rule for confounded candidates), or one named
  in an observable of another data file (a named carrier in a sibling view of the same file, such as the
  station x epoch panel of the rut depths, is the same effect seen twice); **wrong cause, strict**: the same
  without the aliases, the named candidate alone judged;
- **decoy named** (decoy kinds): any candidate of any observable at p < `LEVEL`;
- **clean** (``kind="none"``): no candidate of any observable at p < `LEVEL`.

Each score is judged twice (`SCORES`): on each observable's own family-wise p-value (a max-statistic over its
candidates), and on the correction over the m observables traced (Bonferroni, ``min(1, m p)``), which is what
keeps a folder with many observables, such as a full ``synthesize --effect none`` folder with eight, from naming
a cause in about 1 − 0.99^m of its no-effect draws. The effect folders of a kind hold the fewest files the kind
needs (its `tier`) unless `blind_trial` is given ``tier="damage"``: then every observable of a full folder is
traced, and a false report in any of them counts as a wrong cause.

Issue 10's thresholds (`THRESHOLDS`): hit without a wrong cause in ≥ 90 % of effect folders, a decoy named in
≤ 5 %, no-effect folders clean in ≥ 95 % (counted over every observable). The second half of the loop is judged by
`close_score`: the held-out cut of ``residuals --close`` on the truth's observable (issue 10 asks for
`CLOSE_CUT`), beside the cut of removing the planted effect itself. All data here is synthetic: a hit is a
recovery check (the traced carrier against the planted one), never agreement with a measurement.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from wlppm import data, synthetic
from wlppm.study import tracing_plan
from wlppm.study.observables import OBSERVABLE_FILES, nominal_run, observable_builder, observation
from wlppm.study.residuals import about_base, close_traced_correction, residual_reports

#: significance level of every score (issue 10: "with p < 0.01")
LEVEL = 0.01
#: issue 10's requirements: (rate, direction) — at least / at most
THRESHOLDS = {"hit": (0.90, "at least"), "decoy_named": (0.05, "at most"), "clean": (0.95, "at least")}
#: the score fields that `blind_trial` also gives judged on the correction over the observables traced
#: (``<field>_over_observables``: Bonferroni, `wlppm.study.residuals.family_wise`), for `rate_table`
SCORES = ("hit", "hit_or_alias", "wrong_cause", "wrong_cause_strict", "decoy_named", "clean", "success",
          "success_strict")
#: synthesis parts of the no-effect folder of each tier (the parts the tier's observables need)
TIERS = {"thickness": ("construction",), "suspension": ("construction", "vehicles"),
         "strains": ("construction", "vehicles", "response"), "damage": tuple(synthetic.PARTS)}
#: the carriers of a station (stations.csv columns that vary from station to station)
STATION_CARRIERS = ("asphalt_thickness_mm", "basecourse_thickness_mm", "asphalt_modulus_MPa",
                    "basecourse_modulus_MPa", "subgrade_modulus_MPa", "chainage_m")
#: the initial profile at a point (named as `wlppm.study.observables` names its candidates)
PROFILE_CARRIERS = ("initial_elevation_mm", "initial_slope_mm_per_m", "initial_curvature_mm_per_m2")
FORMS = ("threshold", "power", "exponential", "sinusoid")
#: forms the benchmark's own rates were not measured on, to check that the trace generalises beyond `FORMS`
#: (``write_blind(..., forms=FURTHER_FORMS)``, ``benchmarks/blind_rates.py --forms further``): a narrow bump, a
#: V about a random point, a ramp between two breaks, and a logarithm
FURTHER_FORMS = ("bump", "vshape", "ramp", "log")


# --------------------------------------------------------------------------------------------------------------
# functional forms of a carrier


def _form(x: np.ndarray, form: str, rng: np.random.Generator) -> tuple[np.ndarray, dict]:
    """Values of `form` at carrier values `x` (any scale) and its parameters (in x's unit)."""
    lo, hi = float(np.nanmin(x)), float(np.nanmax(x))
    u = (x - lo) / (hi - lo)  # 0..1 over the rows
    if form == "threshold":
        at = float(np.quantile(x, rng.uniform(0.3, 0.7)))
        kind = str(rng.choice(["step", "hinge"]))
        side = int(rng.choice([-1, 1]))
        f = (side * (x - at) > 0).astype(float) if kind == "step" else np.maximum(0.0, side * (x - at))
        return f, {"type": kind, "break": at, "side": "above" if side > 0 else "below"}
    if form == "power":
        exponent = float(rng.choice([-1, 1]) * rng.uniform(2.0, 4.0))
        return (u + 0.1) ** exponent, {"exponent_of_shifted_carrier": exponent, "shift_origin": lo - 0.1 * (hi - lo),
                                      "scale": hi - lo}
    if form == "exponential":
        z = (x - np.mean(x)) / np.std(x)
        rate = float(rng.choice([-1, 1]) * rng.uniform(1.0, 2.0))
        return np.exp(rate * z), {"rate_per_sd": rate, "mean": float(np.mean(x)), "sd": float(np.std(x))}
    if form == "sinusoid":
        cycles, phase = float(rng.uniform(0.75, 1.5)), float(rng.uniform(0, 2 * np.pi))
        return np.sin(2 * np.pi * cycles * u + phase), {"period": (hi - lo) / cycles, "phase_rad": phase,
                                                         "origin": lo}
    at = lambda v: lo + v * (hi - lo)  # noqa: E731  (a fraction of the range in x's unit)
    if form == "bump":
        centre, width = float(rng.uniform(0.25, 0.75)), float(rng.uniform(0.1, 0.2))
        return np.exp(-0.5 * ((u - centre) / width) ** 2), {"centre": at(centre), "sd": width * (hi - lo)}
    if form == "vshape":
        centre = float(rng.uniform(0.3, 0.7))
        return np.abs(u - centre), {"vertex": at(centre)}
    if form == "ramp":
        a = float(rng.uniform(0.15, 0.45))
        b = a + float(rng.uniform(0.25, 0.4))
        return np.clip((u - a) / (b - a), 0.0, 1.0), {"from": at(a), "to": at(b)}
    if form == "log":
        return np.log(u + 0.02), {"shift_origin": lo - 0.02 * (hi - lo), "scale": hi - lo}
    raise ValueError(f"unknown form {form!r}; expected one of {', '.join(FORMS + FURTHER_FORMS)}")


def _scaled(f: np.ndarray, on: np.ndarray, target_sd: float, rng: np.random.Generator, centre=None) -> np.ndarray:
    """`f` centred (on the rows `on`, or within each label of `centre`) and scaled so its standard deviation
    over the rows `on` is `target_sd`, with a random sign."""
    f = np.asarray(f, float).copy()
    if centre is None:
        f -= f[on].mean()
    else:
        for lab in np.unique(centre):
            m = centre == lab
            f[m] -= f[m & on].mean() if (m & on).any() else f[m].mean()
    sd = f[on].std()
    if not sd > 0:
        raise ValueError("the effect does not vary over the observable's rows")
    return rng.choice([-1.0, 1.0]) * target_sd * f / sd


def _periodic_field(rng: np.random.Generator, position: np.ndarray, length: float, harmonics: int = 3) -> np.ndarray:
    """A hidden smooth field round a closed lap of `length` (harmonics 1..`harmonics`, random phases)."""
    t = 2 * np.pi * np.asarray(position, float) / length
    return sum(rng.normal() * np.cos(k * t) + rng.normal() * np.sin(k * t) for k in range(1, harmonics + 1))


# --------------------------------------------------------------------------------------------------------------
# carriers on the rows of each data file (computed here from the files, not by the package's candidates)


def _station_values(d, keys: pd.DataFrame) -> pd.DataFrame:
    st = d.stations.set_index(["wheel_path", "station"])
    return st.reindex(pd.MultiIndex.from_frame(keys[["wheel_path", "station"]])).reset_index(drop=True)


def _profile_at(d, wheel_path: str, distance_m: np.ndarray) -> dict:
    """Initial elevation (mm), slope (mm/m) and curvature (mm/m²) of a lap at `distance_m`, periodic."""
    p = d.profile(wheel_path, int(d.profiles[d.profiles.wheel_path == wheel_path].cycles.min()))
    x, z = p.distance_m.to_numpy(float), p.elevation_mm.to_numpy(float)
    length = float(d.path_info(wheel_path)["path_length_m"])
    h = float(np.mean(np.diff(x)))
    slope = (np.roll(z, -1) - np.roll(z, 1)) / (2 * h)
    curv = (np.roll(z, -1) - 2 * z + np.roll(z, 1)) / h**2
    at = np.mod(distance_m, length)
    xs = np.r_[x, x[0] + length]
    return {name: np.interp(at, xs, np.r_[v, v[0]]) for name, v in zip(PROFILE_CARRIERS, (z, slope, curv))}


def _interval_mean_temperature(d, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    t = d.temperature.sort_values("cycles")
    c, v = t.cycles.to_numpy(float), t.asphalt_temperature_C.to_numpy(float)
    out = []
    for a, b in zip(lo, hi):
        grid = np.unique(np.r_[a, c[(c > a) & (c < b)], b])
        out.append(np.trapezoid(np.interp(grid, c, v), grid) / (b - a))
    return np.array(out)


# --------------------------------------------------------------------------------------------------------------
# the kinds of blind effect: each adds to one file and says what it planted


@dataclass(frozen=True)
class BlindKind:
    """One kind of blind effect: the observable it shows in, the tier of its no-effect folder, whether it is a
    decoy (no carrier in the folder), and `make(d, rng, target_sd, forms) -> ({file: table}, truth)` (`forms`:
    the functional forms to draw from; `drawn_form`: whether the kind draws its form from them)."""

    name: str
    observable: str
    tier: str
    description: str
    make: object
    decoy: bool = False
    drawn_form: bool = True


def _strain_rows(d):
    s = d.strains.copy()
    on = (s.cycles == s.cycles.min()).to_numpy() & s.strain_microstrain.notna().to_numpy()
    return s, on


def _strain_station(d, rng, target_sd, forms=FORMS):
    s, on = _strain_rows(d)
    st = _station_values(d, s)
    carrier, form = str(rng.choice(STATION_CARRIERS)), str(rng.choice(forms))
    f, params = _form(st[carrier].to_numpy(float), form, rng)
    s["strain_microstrain"] += _scaled(f, on, target_sd, rng)
    return {"strains.csv": s}, {"carrier": [carrier], "form": form, "parameters": params}


def _strain_gauge(d, rng, target_sd, forms=FORMS):
    s, on = _strain_rows(d)
    counts = s[on].gauge.value_counts()
    gauge = str(rng.choice(sorted(counts[counts >= 6].index)))
    st = _station_values(d, s)
    carrier, form = str(rng.choice(STATION_CARRIERS)), str(rng.choice(forms))
    mine = (s.gauge == gauge).to_numpy()
    f, params = _form(st[carrier].to_numpy(float), form, rng)
    effect = _scaled(f, on & mine, target_sd * np.sqrt(on.sum() / (on & mine).sum()), rng)
    s["strain_microstrain"] += np.where(mine, effect, 0.0)
    return {"strains.csv": s}, {"carrier": [gauge, carrier], "form": form, "parameters": {"gauge": gauge, **params}}


def _strain_interaction(d, rng, target_sd, forms=FORMS):
    s, on = _strain_rows(d)
    st = _station_values(d, s)
    a, b = (str(c) for c in rng.choice(STATION_CARRIERS, size=2, replace=False))
    z = lambda c: (st[c] - st[c][on].mean()).to_numpy(float) / st[c][on].std()
    s["strain_microstrain"] += _scaled(z(a) * z(b), on, target_sd, rng)
    return {"strains.csv": s}, {"carrier": [a, b], "form": "product of the standardised carriers", "parameters": {}}


def _strain_decoy(d, rng, target_sd, forms=FORMS):
    s, on = _strain_rows(d)
    hidden = {k: rng.normal() for k in sorted(set(zip(s.wheel_path, s.station)))}
    s["strain_microstrain"] += _scaled(np.array([hidden[k] for k in zip(s.wheel_path, s.station)]), on, target_sd, rng)
    return {"strains.csv": s}, {"carrier": [], "form": "a hidden value per station (not in the folder)",
                                "parameters": {}}


def _suspension_carriers(d, s):
    out = pd.DataFrame(index=s.index, columns=list(PROFILE_CARRIERS), dtype=float)
    for wp, g in s.groupby("wheel_path"):
        for name, v in _profile_at(d, wp, g.distance_m.to_numpy(float)).items():
            out.loc[g.index, name] = v
    return out


def _suspension_profile(d, rng, target_sd, forms=FORMS, one_path=False):
    s = d.suspension.copy()
    on = np.ones(len(s), bool)
    carrier, form = str(rng.choice(PROFILE_CARRIERS)), str(rng.choice(forms))
    x = _suspension_carriers(d, s)[carrier].to_numpy(float)
    terms, params = [carrier], {}
    if one_path and len(d.wheel_paths) > 1:
        path = str(rng.choice(d.wheel_paths))
        mine = (s.wheel_path == path).to_numpy()
        f, params = _form(x[mine], form, rng)
        full = np.zeros(len(s))
        full[mine] = _scaled(f, np.ones(mine.sum(), bool), target_sd * np.sqrt(len(s) / mine.sum()), rng)
        s["suspension_deflection_mm"] += full
        terms, params = [carrier, "wheel_path"], {"wheel_path": path, **params}
    else:
        f, params = _form(x, form, rng)
        s["suspension_deflection_mm"] += _scaled(f, on, target_sd, rng, centre=s.wheel_path.to_numpy())
    return {"suspension.csv": s}, {"carrier": terms, "form": form, "parameters": params}


def _lap_decoy_values(d, keys: pd.DataFrame, position: str, rng) -> np.ndarray:
    out = np.zeros(len(keys))
    for wp in d.wheel_paths:
        m = (keys.wheel_path == wp).to_numpy()
        out[m] = _periodic_field(rng, keys[position].to_numpy(float)[m], float(d.path_info(wp)["path_length_m"]))
    return out


def _suspension_decoy(d, rng, target_sd, forms=FORMS):
    s = d.suspension.copy()
    f = _lap_decoy_values(d, s, "distance_m", rng)
    s["suspension_deflection_mm"] += _scaled(f, np.ones(len(s), bool), target_sd, rng, centre=s.wheel_path.to_numpy())
    return {"suspension.csv": s}, {"carrier": [], "form": "a hidden smooth field along the lap (not in the folder)",
                                   "parameters": {}}


def _thickness(d, rng, target_sd, forms=FORMS, decoy=False):
    st = d.stations.copy()
    on = np.ones(len(st), bool)
    if decoy:
        f = _lap_decoy_values(d, st, "chainage_m", rng)
        truth = {"carrier": [], "form": "a hidden smooth field along the lap (not in the folder)", "parameters": {}}
    else:
        carrier = str(rng.choice([c for c in STATION_CARRIERS if c != "basecourse_thickness_mm"]))
        form = str(rng.choice(forms))
        f, params = _form(st[carrier].to_numpy(float), form, rng)
        truth = {"carrier": [carrier], "form": form, "parameters": params}
    st["basecourse_thickness_mm"] += _scaled(f, on, target_sd, rng, centre=st.wheel_path.to_numpy())
    return {"stations.csv": st}, truth


def _growth(r: pd.DataFrame) -> np.ndarray:
    """cycles / the path's last epoch: how much of a rut effect has grown by each row's epoch."""
    return (r.cycles / r.groupby("wheel_path").cycles.transform("max")).to_numpy(float)


def _rut_station(d, rng, target_sd, forms=FORMS):
    r = d.rutting.copy()
    last = (r.cycles == r.groupby("wheel_path").cycles.transform("max")).to_numpy()
    st = _station_values(d, r)
    carrier, form = str(rng.choice(STATION_CARRIERS)), str(rng.choice(forms))
    f, params = _form(st[carrier].to_numpy(float), form, rng)
    r["rut_depth_mm"] += _growth(r) * _scaled(f, last, target_sd, rng, centre=r.wheel_path.to_numpy())
    return {"rutting.csv": r}, {"carrier": [carrier], "form": form, "parameters": params}


def _rut_in_time(d, rng, target_sd, forms=FORMS, decoy=False):
    """An extra rut increment per interval between epochs, the same at every station of a path: a form of the
    interval's mean asphalt temperature, or (decoy) a hidden smooth series over the intervals."""
    r = d.rutting.copy()
    form = str(rng.choice(forms))
    extra = np.zeros(len(r))
    plan = []
    for wp in d.wheel_paths:
        epochs = np.unique(r.cycles[r.wheel_path == wp].to_numpy(float))
        plan.append((wp, epochs))
    lo = np.concatenate([e[:-1] for _, e in plan])
    hi = np.concatenate([e[1:] for _, e in plan])
    if decoy:
        n = len(lo)
        k = np.exp(-np.arange(-8, 9) ** 2 / 16.0)
        f = np.convolve(rng.normal(size=n + 16), k, mode="valid")
        truth = {"carrier": [], "form": "a hidden smooth series in time (not in the folder)", "parameters": {}}
    else:
        f, params = _form(_interval_mean_temperature(d, lo, hi), form, rng)
        truth = {"carrier": ["mean_asphalt_temperature_C"], "form": form, "parameters": params}
    inc = _scaled(f, np.ones(len(f), bool), target_sd, rng)
    at = 0
    for wp, epochs in plan:
        cum = np.r_[0.0, np.cumsum(inc[at:at + len(epochs) - 1])]
        at += len(epochs) - 1
        m = (r.wheel_path == wp).to_numpy()
        extra[m] = np.interp(r.cycles[m].to_numpy(float), epochs, cum)
    r["rut_depth_mm"] += extra
    return {"rutting.csv": r}, truth


def _profile_change(d, rng, target_sd, forms=FORMS, decoy=False):
    p = d.profiles.copy()
    last = (p.cycles == p.groupby("wheel_path").cycles.transform("max")).to_numpy()
    if decoy:
        f = _lap_decoy_values(d, p, "distance_m", rng)
        truth = {"carrier": [], "form": "a hidden smooth field along the lap (not in the folder)", "parameters": {}}
    else:
        carrier, form = str(rng.choice(PROFILE_CARRIERS)), str(rng.choice(forms))
        x = np.zeros(len(p))
        for wp in d.wheel_paths:
            m = (p.wheel_path == wp).to_numpy()
            x[m] = _profile_at(d, wp, p.distance_m.to_numpy(float)[m])[carrier]
        f, params = _form(x, form, rng)
        truth = {"carrier": [carrier], "form": form, "parameters": params}
    p["elevation_mm"] += _growth(p) * _scaled(f, last, target_sd, rng, centre=p.wheel_path.to_numpy())
    return {"profiles.csv": p}, truth


KINDS = {k.name: k for k in (
    BlindKind("strain_station", "strains", "strains", "a form of a station property on every gauge", _strain_station),
    BlindKind("strain_gauge", "strains", "strains", "a form of a station property on one gauge type only",
              _strain_gauge),
    BlindKind("strain_interaction", "strains", "strains", "the product of two station properties",
              _strain_interaction, drawn_form=False),
    BlindKind("strain_decoy", "strains", "strains", "a hidden value per station", _strain_decoy, decoy=True),
    BlindKind("suspension_profile", "suspension_deflection", "suspension",
              "a form of the initial profile at the point", _suspension_profile),
    BlindKind("suspension_path", "suspension_deflection", "suspension",
              "a form of the initial profile on one wheel path only",
              lambda d, rng, sd, forms=FORMS: _suspension_profile(d, rng, sd, forms, one_path=True)),
    BlindKind("suspension_decoy", "suspension_deflection", "suspension", "a hidden smooth field along the lap",
              _suspension_decoy, decoy=True),
    BlindKind("thickness_station", "basecourse_thickness", "thickness", "a form of another station property",
              _thickness),
    BlindKind("thickness_decoy", "basecourse_thickness", "thickness", "a hidden smooth field along the lap",
              lambda d, rng, sd, forms=FORMS: _thickness(d, rng, sd, forms, decoy=True), decoy=True),
    BlindKind("rut_station", "rut_depth", "damage", "a form of a station property, growing with the cycles",
              _rut_station),
    BlindKind("rut_temperature", "rut_increment", "damage", "a form of the interval's mean asphalt temperature",
              _rut_in_time),
    BlindKind("rut_time_decoy", "rut_increment", "damage", "a hidden smooth series in time",
              lambda d, rng, sd, forms=FORMS: _rut_in_time(d, rng, sd, forms, decoy=True), decoy=True),
    BlindKind("profile_point", "profile_change", "damage", "a form of the initial profile, growing with the cycles",
              _profile_change),
    BlindKind("profile_decoy", "profile_change", "damage", "a hidden smooth field along the lap, growing",
              lambda d, rng, sd, forms=FORMS: _profile_change(d, rng, sd, forms, decoy=True), decoy=True),
)}
#: kinds whose no-effect folder has no damage files (quick to write and to run)
QUICK_KINDS = tuple(k for k, v in KINDS.items() if v.tier != "damage")
#: kinds whose effect takes a form drawn from `forms` (not a decoy, not a fixed product)
FORM_KINDS = tuple(k for k, v in KINDS.items() if v.drawn_form and not v.decoy)


# --------------------------------------------------------------------------------------------------------------
# folders


def default_cache() -> Path:
    path = Path(tempfile.gettempdir()) / "wlppm-blind"
    path.mkdir(parents=True, exist_ok=True)
    return path


def base_folder(seed: int, tier: str, cache_dir=None) -> Path:
    """The no-effect folder of `tier` (`TIERS`) for `seed`, written once into `cache_dir` (default
    `default_cache`) and reused. Safe for processes sharing the cache: each writes its own temporary folder
    and the first to rename it into place wins."""
    if tier not in TIERS:
        raise ValueError(f"unknown tier {tier!r}; expected one of {', '.join(TIERS)}")
    out = Path(cache_dir or default_cache()) / f"none-{tier}-{int(seed)}"
    if not (out / "metadata.json").exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f"{out.name}.", suffix=".partial", dir=out.parent))
        synthetic.write_dataset(tmp, seed=int(seed), effects=[], parts=TIERS[tier])
        try:
            tmp.rename(out)
        except OSError:  # a folder is in the way: another process's copy (keep it) or a stale one (replace it)
            if (out / "metadata.json").exists():
                shutil.rmtree(tmp)
            else:
                shutil.rmtree(out)
                tmp.rename(out)
    return out


_RUNS: dict = {}


def base_run(folder):
    """(data, nominal run) of a no-effect folder, kept in memory: every blind folder made from it shares it."""
    key = str(Path(folder).resolve())
    if key not in _RUNS:
        d = data.load(folder)
        _RUNS[key] = (d, nominal_run(d))
    return _RUNS[key]


def noise_sd(d, observable: str, run) -> float:
    """Standard deviation of the nominal model's residual of `observable` on no-effect folder `d`."""
    return float(observation(d, observable, run)["residual"].std())


def write_blind(out_dir, kind: str, seed: int, base, *, snr: float = 1.0, run=None,
                forms=FORMS) -> tuple[Path, dict]:
    """Copy no-effect folder `base` to `out_dir` with a blind effect of `kind` (`KINDS`, or ``"none"``) drawn
    by `seed` at signal-to-noise ratio `snr`, its form drawn from `forms` (`FORMS`, `FURTHER_FORMS`); write the
    truth to ``<out_dir>.truth.json`` (outside the folder) and return (folder, truth)."""
    if kind != "none" and kind not in KINDS:
        raise ValueError(f"unknown blind kind {kind!r}; expected 'none' or one of {', '.join(KINDS)}")
    unknown = [f for f in forms if f not in FORMS + FURTHER_FORMS]
    if unknown or not len(forms):
        raise ValueError(f"forms {list(forms)}: expected some of {', '.join(FORMS + FURTHER_FORMS)}")
    d, run = base_run(base) if run is None else (data.load(base), run)
    out = Path(out_dir)
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(base, out)
    truth = {"kind": kind, "seed": int(seed), "snr": snr, "base": str(base), "decoy": False, "observable": None,
             "carrier": [], "form": "no effect", "parameters": {}}
    if kind != "none":
        k = KINDS[kind]
        rng = np.random.default_rng([int(seed), 1010])
        sd = snr * noise_sd(d, k.observable, run)
        tables, planted = k.make(d, rng, sd, forms)
        for name, df in tables.items():
            (out / name).write_text(df.to_csv(index=False, float_format="%.6g", lineterminator="\n"))
        truth.update(planted, observable=k.observable, decoy=k.decoy, description=k.description, effect_sd=sd)
    meta = json.loads((out / "metadata.json").read_text())
    meta["blind"] = {"generator": "wlppm.study.blind", "truth": "kept outside this folder, read only to score"}
    (out / "metadata.json").write_text(json.dumps(meta, indent=2) + "\n")
    Path(f"{out}.truth.json").write_text(json.dumps(truth, indent=2, default=float) + "\n")
    return out, truth


def read_truth(folder) -> dict:
    """The truth of a blind folder (``<folder>.truth.json``): to be read only after the trace, to score it."""
    return json.loads(Path(f"{Path(folder)}.truth.json").read_text())


# --------------------------------------------------------------------------------------------------------------
# scoring


def carries(candidate: str, terms) -> bool:
    """Whether a candidate's name carries every term of a truth's carrier (a transform or a product that
    names them counts: ``log(asphalt_thickness_mm)``, ``gauge=subgrade_vertical x chainage_m``)."""
    return bool(terms) and all(t in candidate for t in terms)


def _related(candidate: str, terms) -> bool:
    return any(t in candidate for t in terms)


def named_causes(reports: dict, level: float = LEVEL, column: str = "p_value") -> pd.DataFrame:
    """Every candidate selected with p < `level`, over every observable: observable, candidate, rank, p and the
    aliases the trace reports with it (comma-separated). ``column``: the p-value judged, each observable's own
    (``p_value``) or the correction over the observables traced (``p_value_all_observables``,
    `wlppm.study.residuals.family_wise`)."""
    rows = []
    for obs, rep in reports.items():
        if "skipped" in rep:
            continue
        t = rep["trace"]
        sel = t[t["selected"].astype(bool) & (t[column] < level)]
        rows += [{"observable": obs, "candidate": c, "rank": int(r["rank"]), "p_value": float(r[column]),
                  "aliases": str(r["aliases"]) if "aliases" in t.columns else ""} for c, r in sel.iterrows()]
    return pd.DataFrame(rows, columns=["observable", "candidate", "rank", "p_value", "aliases"])


def score(reports: dict, truth: dict, level: float = LEVEL, column: str = "p_value") -> dict:
    """Score traced `reports` (`residual_reports`) against the `truth` of their blind folder (see the module
    docstring), judging the p-values of `column` (`named_causes`). Returns hit, hit_or_alias (the first-ranked
    candidate or one of its aliases carries the effect), wrong_cause (and wrong_cause_strict, its aliases not
    counted), decoy_named, clean, success (hit and no wrong cause; success_strict: no strict wrong cause), and
    what was named."""
    named = named_causes(reports, level, column)
    terms = truth.get("carrier") or []
    obs = truth.get("observable")
    first, first_p, aliases = None, np.nan, ""
    if obs and "skipped" not in reports.get(obs, {"skipped": ""}):
        t = reports[obs]["trace"]
        first, first_p = str(t.index[0]), float(t[column].iloc[0])
        aliases = str(t["aliases"].iloc[0]) if "aliases" in t.columns else ""
    first_named = first is not None and bool(((named.observable == obs) & (named.candidate == first)).any())
    hit = first_named and carries(first, terms)
    split = lambda a: [x.strip() for x in a.split(",") if x.strip()]
    alias_hit = first_named and (hit or any(carries(a, terms) for a in split(aliases)))
    same_file = lambda o: o == obs or (obs in OBSERVABLE_FILES and OBSERVABLE_FILES.get(o) == OBSERVABLE_FILES[obs])
    explained = lambda o, names: same_file(o) and any(_related(x, terms) for x in names)
    strict = [o for o, c in zip(named.observable, named.candidate) if not explained(o, [c])]
    wrong = [o for o, c, a in zip(named.observable, named.candidate, named.aliases) if not explained(o, [c, *split(a)])]
    return {"hit": hit, "hit_or_alias": alias_hit, "wrong_cause": bool(wrong), "wrong_cause_strict": bool(strict),
            "decoy_named": bool(truth.get("decoy")) and len(named) > 0, "clean": len(named) == 0,
            "success": hit and not wrong, "success_strict": hit and not strict, "first_candidate": first,
            "first_p": first_p,
            "named": "; ".join(f"{o}: {c} (p = {p:.2g})" for o, c, p in
                               zip(named.observable, named.candidate, named.p_value))}


#: Monte Carlo draws of `oracle_trace`: one draw, 1/20 000, is a twentieth of 0.01 / 8 (a full folder's
#: eight observables), so the yardstick is resolved where the correction over the observables judges it
ORACLE_PERMUTATIONS = 19999


def planted_effect(d, truth: dict, run=None, measured: pd.Series | None = None) -> pd.Series:
    """The effect planted in blind folder `d`, on the rows of its truth's observable: the observable on `d`
    (`measured`, if already built) less the observable on its no-effect base (``truth["base"]``), both under the
    base's nominal run (or `run`)."""
    d0, run0 = base_run(truth["base"])
    run = run0 if run is None else run
    build = observable_builder(truth["observable"])
    measured = build(d, run)[0] if measured is None else measured
    return (measured - build(d0, run)[0]).reindex(measured.index)


def oracle_trace(d, truth: dict, run=None, *, seed: int = 0, n_permutations: int = ORACLE_PERMUTATIONS) -> dict:
    """What a trace told the truth would reach on blind folder `d` (a yardstick for the tracer, not a method: it
    reads the truth): the truth's observable traced under its documented null, like `residual_reports`, on

    - **planted**: the planted effect itself as the only candidate, its carrier and its form known, so the
      only limit is the information in the rows (the effect is the observable on `d` less the observable on its
      no-effect base, ``truth["base"]``, under the same nominal run `run`);
    - **carrier**: only the systematic candidates that carry the truth's carrier (`carries`), the carrier
      known but not the form (what the shapes of a carrier lose to a form they do not hold, and to their
      number).

    Returns ``p_planted``, ``r2_planted`` (its partial R² over the rows traced), ``p_carrier`` (NaN if no
    candidate carries the carrier), ``n_carrier`` candidates and ``first_carrier``. For a decoy or a no-effect
    folder (no carrier) every field is NaN or empty."""
    out = {"p_planted": np.nan, "r2_planted": np.nan, "p_carrier": np.nan, "n_carrier": 0, "first_carrier": ""}
    obs = truth.get("observable")
    if not obs or truth.get("decoy") or not truth.get("carrier"):
        return out
    run = base_run(truth["base"])[1] if run is None else run
    measured, predicted, basic = observable_builder(obs)(d, run)
    planted = planted_effect(d, truth, run, measured)
    residual = measured - predicted
    kw = dict(seed=int(seed), n_permutations=int(n_permutations), alpha=LEVEL, influence=False)
    t, _, _ = tracing_plan.trace_observable(residual, pd.DataFrame({"planted effect": planted}), obs,
                                            systematic=False, **kw)
    out.update(p_planted=float(t["p_value"].iloc[0]), r2_planted=float(t["partial_r2"].iloc[0]))
    cand = tracing_plan.systematic_candidates(basic, obs)
    keep = [c for c in cand.columns if carries(c, truth["carrier"])]
    if keep:
        sub = cand[keep]
        t, _, _ = tracing_plan.trace_observable(residual, sub, obs, systematic=False, **kw)
        out.update(p_carrier=float(t["p_value"].iloc[0]), n_carrier=len(keep), first_carrier=str(t.index[0]))
    return out


#: the held-out cut of `residuals --close` that issue 10 asks for on folders with an effect
CLOSE_CUT = 0.30


def expected_planted_cut(snr: float) -> float:
    """The cut of removing an effect of standard deviation `snr` σ from noise σ independent of it, on average:
    √(1 + snr²) σ of error becomes σ, a cut of 1 − 1/√(1 + snr²): 29 % at snr 1, and `CLOSE_CUT` needs
    snr > 1.02. On a blind folder only about so: `noise_sd` is taken over all the observable's rows, the cut about
    the trace's base model (the wheel paths' means) and without the rows a trace leaves out."""
    return 1.0 - 1.0 / float(np.sqrt(1.0 + snr**2))


def close_score(d, truth: dict, reports: dict, run, *, seed: int = 0) -> dict:
    """`residuals --close` on the observable of blind folder `d`'s truth, as the command closes it (the causes
    significant over the observables of `reports`, at `LEVEL`): the held-out RMSE before and after
    (``close_before``, ``close_after``, about the trace's base model), the cut 1 − after/before
    (``close_cut``), and beside it the cut that removing the planted effect itself would give on the same rows
    about the same base, on the rows the correction used (``close_cut_planted``: a reference read from the truth,
    not a ceiling, since a correction may also explain some of the model's own error; on average about
    `expected_planted_cut`). Empty for a folder without a traced truth observable."""
    obs = truth.get("observable")
    if not obs or "skipped" in reports.get(obs, {"skipped": ""}):
        return {}
    rep = reports[obs]
    rec, cor, _ = close_traced_correction(d, obs, run, report=rep, alpha=LEVEL, seed=seed)
    y = about_base(rep["traced"]["residual"], rep)
    planted = about_base(planted_effect(d, truth, run), rep)
    rows = y.notna() & planted.notna()
    if cor is not None:  # the correction leaves out rows where one of its candidates is missing
        rows &= rep["traced"][list(cor.candidates)].notna().all(axis=1)
    rms = lambda v: float(np.sqrt(np.mean(np.square(v[rows].to_numpy(float)))))
    return {"close_before": rec.before, "close_after": rec.after, "close_cut": 1.0 - rec.after / rec.before,
            "close_cut_planted": 1.0 - rms(y - planted) / rms(y),
            "close_family": "none" if cor is None else cor.family}


def blind_trial(seed: int, kind: str, *, base_seed: int | None = None, snr: float = 1.0,
                n_permutations: int = 999, workdir=None, cache_dir=None, observables=None,
                none_tier: str = "strains", tier: str | None = None, oracle: bool = False,
                close: bool = False, forms=FORMS) -> dict:
    """One blind trial: a blind folder of `kind` drawn by `seed` (its no-effect folder made with `base_seed`,
    default `seed`), traced by `residual_reports` (every observable the folder has, unless `observables`;
    ``n_permutations``: 999 by default, so p-values near 0.01 are resolved: with 199 draws p < 0.01 needs the
    observed statistic above every draw, which a true p of 0.005 passes in (1 − 0.005)^199 = 37 % of folders;
    an observable with p ≤ 0.01 is traced again with more draws, the second stage of `residual_reports`),
    then scored against the truth, read only now.
    ``none_tier``: the tier (`TIERS`) of a ``"none"`` trial's folder (the observables it counts over);
    ``tier``: the tier of an effect folder (default the kind's own, the fewest files it needs; ``"damage"``: a
    full folder, every observable traced, as ``synthesize --effect none`` writes it).
    ``oracle``: also the yardsticks of `oracle_trace`, as ``oracle_<field>``, and whether each would pass the
    correction over the observables (``oracle_planted_hit``, ``oracle_carrier_hit``: m p < `LEVEL`).
    ``close``: also `close_score` (``residuals --close`` on the truth's observable, beside the planted cut).
    ``forms``: the functional forms the effect is drawn from (`FORMS`; `FURTHER_FORMS` for forms the rates
    were not measured on).
    Returns the truth's kind, observable, carrier and form, the `score` fields judged on each observable's own
    p-values, and the same fields suffixed ``_over_observables`` judged on the correction over the observables
    traced (`SCORES`)."""
    tier = none_tier if kind == "none" else (tier or KINDS[kind].tier)
    if tier not in TIERS or (kind != "none" and not set(TIERS[KINDS[kind].tier]) <= set(TIERS[tier])):
        raise ValueError(f"tier {tier!r} for a {kind!r} folder: expected one of {', '.join(TIERS)} with the files "
                         f"of tier {KINDS[kind].tier if kind != 'none' else none_tier!r}")
    base = base_folder(seed if base_seed is None else base_seed, tier, cache_dir)
    d0, run = base_run(base)
    work = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="wlppm-blind-"))
    folder, _ = write_blind(work / f"{kind}-{seed}", kind, seed, base, snr=snr, run=run, forms=forms)
    d = data.load(folder)
    reports = residual_reports(d, run, observables=observables, seed=int(seed), n_permutations=n_permutations,
                               alpha=LEVEL)
    truth = read_truth(folder)  # only after the trace
    out = {"seed": int(seed), "kind": kind, "snr": snr, "observable": truth["observable"], "decoy": truth["decoy"],
           "carrier": " × ".join(truth["carrier"]) or "–", "form": truth["form"],
           "n_observables": sum("skipped" not in r for r in reports.values())}
    out.update(score(reports, truth))
    over = score(reports, truth, column="p_value_all_observables")
    out.update({f"{k}_over_observables": over[k] for k in SCORES})
    if oracle:
        told = oracle_trace(d, truth, run, seed=int(seed))
        out.update({f"oracle_{k}": v for k, v in told.items()})
        for k in ("planted", "carrier"):
            out[f"oracle_{k}_hit"] = bool(out["n_observables"] * told[f"p_{k}"] < LEVEL)
    if close:
        out.update(close_score(d, truth, reports, run, seed=int(seed)))
    if workdir is None:
        shutil.rmtree(work, ignore_errors=True)
    return out


# --------------------------------------------------------------------------------------------------------------
# rates


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact binomial interval of a rate k/n (Clopper & Pearson 1934)."""
    a = (1 - confidence) / 2
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - a, k + 1, n - k))
    return lo, hi


def _counted(key: str, hits, confidence: float) -> dict:
    """How many of `hits` (booleans) are true, as ``key``, with its rate and exact binomial interval
    (``key_rate``, ``key_low``, ``key_high``)."""
    k, n = int(np.sum(hits)), len(hits)
    lo, hi = clopper_pearson(k, n, confidence)
    return {key: k, f"{key}_rate": k / n, f"{key}_low": lo, f"{key}_high": hi}


def share_text(counts, totals, lows, highs) -> list[str]:
    """Each count with its interval (given as fractions) as the chapter and the benchmarks write it:
    "k/n (lo% to hi%)" (a page's table typesets the per cent signs, `report.typeset`)."""
    return [f"{k}/{n} ({lo:.0%} to {hi:.0%})" for k, n, lo, hi in zip(counts, totals, lows, highs)]


def blind_trials(seeds, kinds=QUICK_KINDS, *, none_seeds=None, bases=None, **kwargs) -> pd.DataFrame:
    """`blind_trial` for every seed and kind, and ``"none"`` for every seed of `none_seeds` (default `seeds`).
    ``bases``: if given, the effect and decoy trials of seed s use the no-effect folder of seed s mod `bases`
    (an int), or of ``bases[s mod len(bases)]`` (a list of base seeds): fewer folders to write and run; the
    no-effect trials always use their own. Keywords go to `blind_trial`."""
    pick = (lambda s: None) if bases is None else (lambda s: s % bases) if isinstance(bases, int) \
        else (lambda s: list(bases)[s % len(bases)])
    rows = [blind_trial(s, k, base_seed=pick(s), **kwargs) for s in seeds for k in kinds]
    rows += [blind_trial(s, "none", **kwargs) for s in (seeds if none_seeds is None else none_seeds)]
    return pd.DataFrame(rows)


def oracle_table(trials: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """Per kind of effect and over all, the hit rate judged over the observables (`SCORES`' success) beside the
    two yardsticks of `oracle_trace` (trials of `blind_trials` with ``oracle=True``): the rate at which a trace
    told the carrier (``carrier``), or the planted effect itself (``planted``), passes the correction over the
    observables. What the trace loses to the planted rate is the price of not knowing the form and the carrier;
    what the planted rate misses is not in the rows at this signal-to-noise ratio (a rate, not a bound folder by
    folder: a carrier's shapes can fit the noise along with the effect and pass where the exact effect does not).
    The prices counted folder by folder: ``price_form``, passed when told the planted effect but not when told
    the carrier; ``price_carrier``, passed when told the carrier but not by the trace."""
    effect = trials[(trials.kind != "none") & ~trials.decoy.astype(bool)]
    cols = {"method": "success_over_observables", "carrier": "oracle_carrier_hit", "planted": "oracle_planted_hit"}
    rows = []
    for kind, sub in [*effect.groupby("kind"), ("all", effect)]:
        hits = {key: sub[col].astype(bool) for key, col in cols.items()}
        row = {"kind": kind, "folders": len(sub)}
        for key, h in hits.items():
            row.update(_counted(key, h, confidence))
        row["price_form"] = int((hits["planted"] & ~hits["carrier"]).sum())
        row["price_carrier"] = int((hits["carrier"] & ~hits["method"]).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def close_table(trials: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """Per kind of effect and over all (trials of `blind_trials` with ``close=True``; decoys apart, under
    ``"decoys"``): the median held-out cut of ``residuals --close`` and of removing the planted effect
    (`close_score`), and how many folders reach issue 10's `CLOSE_CUT`, with the exact binomial interval of
    the method's rate, beside how many the planted effect itself would bring there."""
    if "close_cut" not in trials.columns:
        raise ValueError("close_table: expected the trials of blind_trials(..., close=True) (no close_cut column)")
    with_cut = trials[trials.close_cut.notna()]
    effect = with_cut[~with_cut.decoy.astype(bool)]
    rows = []
    for kind, sub in [*effect.groupby("kind"), ("all", effect), ("decoys", with_cut[with_cut.decoy.astype(bool)])]:
        if not len(sub):
            continue
        rows.append({"kind": kind, "folders": len(sub), "median_cut": float(sub.close_cut.median()),
                     "median_cut_planted": float(sub.close_cut_planted.median()),
                     **_counted("reach", (sub.close_cut >= CLOSE_CUT).to_numpy(), confidence),
                     "reach_planted": int((sub.close_cut_planted >= CLOSE_CUT).sum()),
                     "corrected": int((sub.close_family != "none").sum())})
    return pd.DataFrame(rows)


def rate_table(trials: pd.DataFrame, confidence: float = 0.95, by_kind: bool = False,
               over_observables: bool = False) -> pd.DataFrame:
    """The rates of issue 10 over `trials` (`blind_trials`), with exact binomial intervals and the
    requirement: hit (and success: hit without a wrong cause), wrong cause, over effect folders; decoy named over
    decoy folders; clean over no-effect folders. ``by_kind``: the hit and decoy rates per kind too.
    ``over_observables``: judged on the correction over the observables traced (`SCORES`) instead of on each
    observable's own p-values."""
    if over_observables:
        trials = trials.drop(columns=list(SCORES)).rename(columns={f"{k}_over_observables": k for k in SCORES})
    effect = trials[(trials.kind != "none") & ~trials.decoy.astype(bool)]
    decoy = trials[trials.decoy.astype(bool)]
    none = trials[trials.kind == "none"]
    spec = [("hit", "carrier ranked first, p < 0.01, no wrong cause", effect, "success", "hit"),
            ("hit_first", "carrier ranked first, p < 0.01", effect, "hit", None),
            ("hit_or_alias", "carrier or an alias ranked first, p < 0.01", effect, "hit_or_alias", None),
            ("hit_strict", "the same, a named candidate's aliases not counted", effect, "success_strict", None),
            ("wrong_cause", "a wrong cause named, p < 0.01", effect, "wrong_cause", None),
            ("wrong_cause_strict", "a wrong cause, its aliases not counted", effect, "wrong_cause_strict", None),
            ("decoy_named", "hidden decoy: a cause named, p < 0.01", decoy, "decoy_named", "decoy_named"),
            ("clean", "no effect: nothing named in any observable", none, "clean", "clean")]
    if by_kind:
        for k in sorted(set(trials.kind) - {"none"}):
            sub = trials[trials.kind == k]
            dec = bool(sub.decoy.iloc[0])
            spec.append((f"{k}", f"{k}: {'a cause named' if dec else 'hit without a wrong cause'}", sub,
                         "decoy_named" if dec else "success", None))
    rows = []
    for key, what, sub, col, req in spec:
        n, k = len(sub), int(sub[col].sum()) if len(sub) else 0
        lo, hi = clopper_pearson(k, n, confidence) if n else (np.nan, np.nan)
        need, direction = THRESHOLDS.get(req, (np.nan, "")) if req else (np.nan, "")
        meets = (k / n >= need if direction == "at least" else k / n <= need) if (n and req) else None
        rows.append({"rate": key, "what": what, "folders": n, "count": k, "value": k / n if n else np.nan,
                     "low": lo, "high": hi, "required": f"{direction} {need:.0%}" if req else "–",
                     "meets": meets})
    return pd.DataFrame(rows)
