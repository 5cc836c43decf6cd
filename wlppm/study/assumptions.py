"""The book's assumptions (book/assumptions.ipynb): every constant of the model that is not a CAPTIF measurement,
with its value, unit, where it is used and its source — or "assumption" where no source could be read.

Each entry reads its value from the code that uses it (so the table cannot drift from the model); `table()`
renders them. Add an entry with `Assumption(...)` to `ASSUMPTIONS`: ``status`` is one of `STATUSES`:

* ``"assumption"``: no source was read; the value is memory or judgement;
* ``"source"``: read in the cited source itself (or its publisher's abstract, for a statement made there);
* ``"secondary"``: read in a secondary source that quotes or implements it (named);
* ``"derived"``: derived from a read source by algebra (the derivation in the ``source`` text).

The source checks behind the statuses are those of the project's source check for issues 11 and 13
(bibliography of each entry in ``source``); nothing is upgraded beyond what was read.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, Callable

import pandas as pd

from wlppm import defaults, environment
from wlppm.damage import AsphaltViscousFlow, BottomUpFatigue, GranularTsengLytton, SubgradePowerLaw
from wlppm.damage import fatigue
from wlppm.damage.granular import tseng_lytton_constants
from wlppm.model import WholeLifeModel
from wlppm.study.damage import DESIGN_LIFE_CYCLES, DIVINE_CONCENTRATION_RATIO, DIVINE_WEAR_RATIO

STATUSES = ("assumption", "source", "secondary", "derived")
#: each status in words, for the captions of the page's tables
STATUS_WORDS = {"assumption": "assumed (no source read)", "source": "read in their source",
                "secondary": "read in a secondary source", "derived": "derived from a read source"}


@dataclass(frozen=True)
class Assumption:
    """One constant: ``value`` is the value or a callable returning it (read from the code). The texts are
    shown in a table's cells, so a power that Unicode has no superscript for is written ``<sup>``."""

    constant: str
    value: Any
    unit: str
    used_in: str
    source: str
    status: str

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status of {self.constant!r} must be one of {STATUSES}, got {self.status!r}")

    def resolved(self):
        return self.value() if callable(self.value) else self.value


def _default(cls: type, name: str) -> Callable:
    return lambda: getattr(cls(), name)


def _arg_default(func: Callable, name: str) -> Callable:
    return lambda: inspect.signature(func).parameters[name].default


ASSUMPTIONS: list[Assumption] = [
    # ------------------------------------------------------------------------------------------ loading
    Assumption("tyre contact pressure", defaults.DEFAULT_CONTACT_PRESSURE_MPA, "MPa",
               "contact radius of the wheel load (response, loading time)", "assumption (wide-base single tyre)",
               "assumption"),
    Assumption("wheel loading time", "contact diameter / speed", "s", "asphalt stiffness of each path",
               "assumption (wlppm.defaults.wheel_loading_time_s)", "assumption"),
    Assumption("influence half length", _arg_default(WholeLifeModel.__init__, "influence_half_length_m"), "m",
               "wheel offsets of the influence lines; the asphalt flow's net deviator impulse depends on it",
               "assumption", "assumption"),
    Assumption("Poisson's ratios (asphalt, basecourse, subgrade)", defaults.DEFAULT_POISSON, "-",
               "layered elastic and Odemark responses", "assumption (typical back-calculation values)",
               "assumption"),
    # ---------------------------------------------------------------------------------- asphalt stiffness
    Assumption("FWD loading time (anchor of the stiffness curve)", environment.FWD_LOADING_TIME_S, "s",
               "wlppm.environment.MixStiffness", "assumption (FWD pulses of about 25–30 ms)", "assumption"),
    Assumption("anchor temperature", "asphalt temperature at the first epoch", "°C",
               "wlppm.environment.MixStiffness", "assumption (the FWD survey after construction)", "assumption"),
    Assumption("back-calculated mean asphalt modulus ≈ 1000 MPa", 1000.0, "MPa",
               "the anchor of the stiffness curve (stations.csv)",
               "Steven et al. (1999) §4.4, from Kenis & Wang (1997a)", "source"),
    Assumption("A–VTS viscosity constants (A, VTS)", (environment.ASPHALT["viscosity_A"],
                                                     environment.ASPHALT["viscosity_VTS"]), "-",
               "bitumen viscosity → asphalt flow", "MEPDG typical AC-20, as recalled (not read)", "assumption"),
    Assumption("Ullidtz bitumen stiffness 1.157 × 10⁻⁷ t<sup>−0.368</sup> e<sup>−PI</sup> (T_R&B − T)⁵",
               1.157e-7, "MPa",
               "shape of the stiffness curve", "Ullidtz (1979) as recalled (not read)", "assumption"),
    Assumption("Nottingham mix stiffness (257.5 − 2.5 VMA, n = 0.83 log(4 × 10⁴/S_b))", (257.5, 2.5, 0.83), "-",
               "shape of the stiffness curve", "Brown & Brunton (1984) as recalled (not read)", "assumption"),
    Assumption("bitumen softening point", environment.ASPHALT["softening_point_C"], "°C",
               "stiffness curve", "assumption (an 80/100 bitumen)", "assumption"),
    Assumption("bitumen penetration index", environment.ASPHALT["penetration_index"], "-", "stiffness curve",
               "assumption", "assumption"),
    Assumption("voids in the mineral aggregate", environment.ASPHALT["vma_percent"], "%", "stiffness curve",
               "assumption (a dense asphaltic concrete)", "assumption"),
    # ------------------------------------------------------------------------------------------- fatigue
    Assumption("Shell fatigue law ε = (0.856 V_B + 1.08) S_mix<sup>−0.36</sup> N<sup>−0.2</sup>, S_mix in Pa",
               (0.856, 1.08, -0.36, -0.2), "-", "bottom-up and top-down fatigue",
               "Shell (1978) as quoted by Collop & Cebon; the Austroads form 6918 (0.856 V_B + 1.08)/"
               "(S<sup>0.36</sup> µε) in public design codes; S_mix in Pa from 6918 = 10<sup>6 − 6·0.36</sup>",
               "secondary"),
    Assumption("Shell law is a laboratory law", "lab", "-", "fatigue shift factor default 1",
               "Austroads news release, 16 March 2023", "source"),
    Assumption("lab-to-field shift factor", _default(BottomUpFatigue, "shift_factor"), "-", "bottom-up fatigue",
               f"default the laboratory law; cited range {fatigue.SHIFT_FACTOR_RANGE[0]:g}–"
               f"{fatigue.SHIFT_FACTOR_RANGE[1]:g}, at least 5 for thin asphalt on granular bases "
               "(Chakrabarti, Emery & Ellis 2015, abstract)", "source"),
    Assumption("binder volume V_B", _default(BottomUpFatigue, "binder_volume_percent"), "%", "Shell law",
               "assumption (no CAPTIF mix data found)", "assumption"),
    Assumption("stiffness loss exponential in D", "E0 r_f<sup>D</sup>", "-", "modulus update",
               "Collop & Cebon (1996), abstract", "source"),
    Assumption("stiffness ratio at failure r_f", _arg_default(fatigue.stiffness_ratio, "ratio_at_failure"), "-",
               "modulus update",
               "assumption (half the initial stiffness, the laboratory failure definition)", "assumption"),
    Assumption("crack transfer function C1, C2", lambda: (_arg_default(fatigue.crack_fraction, "c1")(),
                                                          _arg_default(fatigue.crack_fraction, "c2")()),
               "-", "cracked length from Miner's sum",
               "MEPDG (NCHRP 1-37A) as recalled (not read)", "assumption"),
    # ------------------------------------------------------------------------------- permanent deformation
    Assumption("asphalt-flow stiffening R (λ_mix = 3 R η_bit)", _default(AsphaltViscousFlow, "stiffening"), "-",
               "asphalt viscous flow", "assumption (hand-set; the damage chapter fits it on named data); the "
               "form 3Rη of Collop, Cebon & Hardy (1995) not read", "assumption"),
    Assumption("Li & Selig constants for a CL soil (a, m, b)",
               lambda: (SubgradePowerLaw().a, SubgradePowerLaw().m, SubgradePowerLaw().b), "-",
               "subgrade power law", "Li & Selig (1996) as implemented in PlatypusBytes/ROSE "
               "(rose/model/accumulation_model.py)", "secondary"),
    Assumption("subgrade strength σ_s", _default(SubgradePowerLaw, "strength_MPa"), "MPa", "subgrade power law",
               "assumption (hand-set; the damage chapter fits it on named data)", "assumption"),
    Assumption("subgrade effective depth", _default(SubgradePowerLaw, "effective_depth_mm"), "mm",
               "subgrade power law", "assumption", "assumption"),
    Assumption("Tseng–Lytton (MEPDG) granular constants (ε0/ε_r, ρ, β at W_c = 5 %)",
               lambda: tuple(round(v, 4) for v in tseng_lytton_constants()), "-", "granular basecourse law",
               "NCHRP 1-37A as recalled (not read); β_s1 and ρ fitted in the damage chapter", "assumption"),
    Assumption("Tseng–Lytton k1", _default(GranularTsengLytton, "k1"), "-", "granular basecourse law",
               "NCHRP 1-37A as recalled (not read)", "assumption"),
    # ------------------------------------------------------------------------------------------ findings
    Assumption("DIVINE: steel wear at least 15 % faster than air", DIVINE_WEAR_RATIO, "-",
               "damage chapter, wear comparison",
               "OECD (1998) DIVINE technical report, abstract", "source"),
    Assumption("DIVINE: air's concentration of dynamic loads about half of steel's", DIVINE_CONCENTRATION_RATIO, "-",
               "damage chapter, wear comparison", "OECD (1998) DIVINE technical report, abstract", "source"),
    Assumption("design life of the CAPTIF pavement", DESIGN_LIFE_CYCLES, "cycles", "fatigue verdict",
               "Steven et al. (1999) §3", "source"),
    Assumption("fourth-power aggregate force as a wear measure", "(F/F_static)⁴", "-",
               "damage chapter, wear comparison",
               "after Cole & Cebon (attribution from a secondary source; the primary not read)", "assumption"),
]


def table(assumptions=None) -> pd.DataFrame:
    """The assumptions as a table: constant, value, unit, used_in, source, status."""
    rows = [{"constant": a.constant, "value": a.resolved(), "unit": a.unit, "used_in": a.used_in,
             "source": a.source, "status": a.status} for a in (ASSUMPTIONS if assumptions is None else assumptions)]
    return pd.DataFrame(rows)


def value_text(value, unit: str = "-") -> str:
    """A value of the table as the page shows it: numbers rounded (`report.number`), tuples item by item, the
    unit appended unless it is "-"."""
    from wlppm.study.report import number

    numeric = True
    if isinstance(value, (tuple, list)):
        text = ", ".join(value_text(v) for v in value)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        text = number(value, 4)
        if "." in text and "×" not in text:
            text = text.rstrip("0").rstrip(".")
    else:
        text, numeric = str(value), False
    if unit in ("-", "", None):
        return text
    return f"{text} {unit}" if numeric else f"{text} ({unit})"


def view(status: str, assumptions=None):
    """The entries of one `status` as a page table (`report.table`): constant, value with its unit, where it is
    used, source."""
    from wlppm.study.report import table as page_table

    t = table(assumptions)
    t = t[t.status == status].copy()
    t["value"] = [value_text(v, u) for v, u in zip(t.value, t.unit)]
    return page_table(t, {"constant": "constant", "value": "value", "used_in": "used in", "source": "source"},
                      caption=f"The constants {STATUS_WORDS[status]}: value, where the model uses it, and source")


def fitted_in_the_damage_chapter(assumptions=None) -> list[str]:
    """The constants whose entry says the damage chapter fits them."""
    return [a.constant for a in (ASSUMPTIONS if assumptions is None else assumptions)
            if "fit" in a.source and "damage chapter" in a.source]


def show(status: str, assumptions=None):
    """Display the `view` of one status, or a sentence when no entry has it."""
    from IPython.display import display

    from wlppm.study.report import say

    if (table(assumptions).status == status).any():
        display(view(status, assumptions))
    else:
        say(f"No entry has the status *{status}* at present.")


def exercise_shell_constant(strain_microstrain=200.0, modulus_MPa=1000.0, binder_volume_percent=11.0) -> dict:
    """The exercise on the Shell law's units: the constant 10^(6 − 6·0.36) that turns the law with S_mix in Pa and
    the strain as a strain into the design-code form with S_mix in MPa and microstrain, and the package's life at
    one strain and modulus (`wlppm.damage.fatigue.shell_cycles_to_failure`)."""
    import numpy as np

    life = fatigue.shell_cycles_to_failure(np.array([strain_microstrain * 1e-6]), np.array([modulus_MPa]),
                                           binder_volume_percent)
    return {"constant": 10 ** (6 - 6 * 0.36), "life": float(life[0])}


def glance_rows(assumptions=None) -> list[dict]:
    """The page's row of the results at a glance (`wlppm.study.report.glance`): how many constants were read in a
    source, in a secondary source, derived, or assumed."""
    counts = table(assumptions).status.value_counts()
    n = {s: int(counts.get(s, 0)) for s in STATUSES}
    return [{"paper figure or section": "–", "quantity": "constants of the model by source check",
             "paper": "–", "book": f"{n['source']} source, {n['secondary']} secondary, {n['derived']} derived, "
                                   f"{n['assumption']} assumed", "verdict": f"{n['assumption']} still assumptions",
             "series": "–", "planted by the generator": "–", "recovered against the truth": "–"}]


#: what this page reads instead of $WLPPM_DATA (wlppm.study.registry)
DATA = "the constants of the model (no data folder)"
