"""How a chapter shows its results: readable tables, before/after records, and sections that say what they need.

Conventions of every page (enforced by ``tests/test_book_browser.py``):

- tables come from `table`: numbers rounded to `digits` significant figures, columns named in words with units,
  no index column, missing cells shown as a dash, a caption (the book numbers it: `wlppm.study.sphinx_tables`),
  cells that break between words only;
- numbers are written by `number`; text formatted elsewhere (a format spec, a name) is written the same way by
  `typeset`, which the tables apply to their cells and the book to its text (`wlppm.study.sphinx_numbers`);
- a loop record is shown by `before_after`, never printed as a dict;
- a section that needs something the folder may lack starts with `section(d, SECTION)`: it returns True when the
  folder has what the section needs, otherwise it shows an admonition naming what is missing and what the section
  would show, and returns False; the section's prose that carries numbers is then written by `say`, so a skipped
  section leaves no dangling glue key.

A `Section` is declared once, in the chapter's study module (``SECTIONS``); ``python -m wlppm check`` reads the
same declarations (`wlppm.study.registry`).
"""

from __future__ import annotations

import hashlib
import html
import math
import re
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np
import pandas as pd

#: what a missing cell shows
MISSING = "–"
#: a power of ten's exponent as the page writes it (10⁻⁴), the same in a table, in glued text and in a caption
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
#: the thousands separator: a narrow space at which a line does not break (SI), so a number stays on one line, as
#: the no-break spaces around the × of a power of ten keep it
_THOUSANDS = "\u202f"


# ------------------------------------------------------------------------------------------------- numbers
def _times_power_of_ten(mantissa: str, exp: int) -> str:
    """`mantissa` × 10^`exp` as a page writes it, on one line: 3.3 × 10⁻⁴, and 10⁻⁸ for a mantissa of 1."""
    power = f"10{str(exp).translate(_SUPERSCRIPT)}"
    return power if mantissa == "1" else f"{mantissa}\u00a0×\u00a0{power}"


def number(x, digits: int = 3) -> str:
    """`x` rounded to `digits` significant figures for a page: thousands separated by a narrow space, integers
    (by type) in full, very large or small values in powers of ten (3.3 × 10⁻⁴), NaN and None as a dash."""
    if x is None or isinstance(x, str):
        return MISSING if x is None else x
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)) and abs(x) < 10**7:
        return f"{int(x):,}".replace(",", _THOUSANDS).replace("-", "−")
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return MISSING if math.isnan(v) else ("∞" if v > 0 else "−∞")
    if v == 0:
        return "0"
    # the exponent of the value as rounded, so that 0.000999 to 2 figures is 0.0010, not 10 × 10⁻⁴
    rounded = float(f"{v:.{max(digits - 1, 0)}e}")
    exp = math.floor(math.log10(abs(rounded)))
    if exp >= 7 or exp <= -4:
        return _times_power_of_ten(f"{rounded / 10 ** exp:.{max(digits - 1, 0)}f}".replace("-", "−"), exp)
    decimals = max(digits - 1 - exp, 0)
    text = f"{round(v, decimals):,.{decimals}f}".replace(",", _THOUSANDS)
    return text.replace("-", "−")


def table(df: pd.DataFrame, columns: dict | None = None, *, digits: int | dict = 3, index: str | None = None,
          caption: str | None = None):
    """A DataFrame as a page shows it (a pandas Styler).

    ``columns``: ``{column: "name in words (unit)"}``; only these columns are shown, in this order (default: all,
    names with underscores replaced). ``index``: if given, the index is kept as a first column of that name
    (default: dropped). ``digits``: significant figures, one number or ``{column: digits}``. A table with a
    ``caption`` is numbered in the book (`wlppm.study.sphinx_tables`).
    """
    df = df.copy()
    if index is not None:
        df = df.reset_index(names=[index] if df.index.nlevels == 1 else None)
        if df.index.nlevels == 1 and index not in (columns or {index: index}):
            columns = {index: index, **(columns or {c: c for c in df.columns if c != index})}
    if columns is None:
        columns = {c: str(c).replace("_", " ") for c in df.columns}
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise KeyError(f"table: no column {missing} (columns: {list(df.columns)})")
    columns = {src: typeset(str(name)) for src, name in columns.items()}
    shown = df[list(columns)].rename(columns=columns).reset_index(drop=True)
    per_col = digits if isinstance(digits, dict) else {}
    fmt = {}
    for src, name in columns.items():
        d = per_col.get(src, digits if isinstance(digits, int) else 3)
        fmt[name] = lambda x, d=d: _breakable(x) if isinstance(x, str) else number(x, d)
    styler = shown.style.format(fmt).hide(axis="index")
    # the element ids are made from the content instead of pandas' random ones, so two builds give the same page
    styler = styler.set_uuid(hashlib.sha1(f"{caption}\n{shown.to_csv()}".encode()).hexdigest()[:10])
    if caption:  # escaped: the caption is text ("p < 0.01", "a<b" or "&" must not be read as markup)
        styler = styler.set_caption(html.escape(typeset(caption), quote=False))
    return styler


#: where an identifier in a cell may break: after "*", "=" or ",", after "_" that ends a word (not a symbol's
#: subscript: S_mix, σ_s), after a "." between names (not a decimal point), before the "(" of a long name
_JOINS = re.compile(r"(?<=[*=,])(?=\S)|(?<=\w\w_)(?=\w)|(?<=[A-Za-z_)\]]\.)(?=[A-Za-z_])|(?<=\w{4})(?=\()")
#: a hyphen-minus that is a minus sign: before a number, not inside a word, a code (1-37A), a range or a path
MINUS = re.compile(r"(?<![\w.\-−/])-(?=\.?\d)")
#: a number in e-notation, as Python's format specs write it (6.85e-05)
E_NOTATION = re.compile(r"(?<![\w.])(\d+(?:\.\d+)?)[eE]([+-]?\d+)\b")
#: a number and its per cent sign
PERCENT = re.compile(r"(?<=\d) ?%")
#: the × of a power of ten typed with spaces that a line may break at (3.3 × 10⁻⁴)
TIMES_TEN = re.compile(r"(?<=\d) × (?=10)")
#: an integer power written with a caret (kg m^2, n^-2), for which Unicode has superscripts
CARET_POWER = re.compile(r"(?<=[\w)])\^(-?\d+)\b(?![.\d])")


def _from_e_notation(m: re.Match) -> str:
    exp = int(m.group(2))
    return _times_power_of_ten(m.group(1), exp) if exp else m.group(1)


def typeset(text: str) -> str:
    """`text` with its numbers written as `number` writes them, wherever they were formatted (Python's format
    specs, a glued value, a unit, a name): a minus sign (−) for a hyphen-minus before a number, powers of ten for
    e-notation (6.85e-05 → 6.85 × 10⁻⁵, 1e-8 → 10⁻⁸) with no-break spaces around the ×, superscripts for an
    integer power (kg m^2 → kg m²), and a narrow no-break space before a per cent sign (95 %).
    The values are not changed. The book's text runs through it (`wlppm.study.sphinx_numbers`), as do the
    tables' cells, headers and captions."""
    text = CARET_POWER.sub(lambda m: m.group(1).translate(_SUPERSCRIPT), E_NOTATION.sub(_from_e_notation, text))
    text = TIMES_TEN.sub("\u00a0×\u00a0", MINUS.sub("−", text))
    return PERCENT.sub(f"{_THOUSANDS}%", text)


def _breakable(text: str) -> str:
    """`text` for a table cell, `typeset`: a line break is allowed inside identifiers
    (``wheel_path=inner*hinge(...)``, ``wlppm.environment.MixStiffness``) by ``<wbr>``, since the page's cells
    break between words only, so that a number or a word is never split across lines."""
    parts = re.split(r"(<[^>]*>)", text)  # markup that a cell carries is left as it is
    return "".join(p if p.startswith("<") else _JOINS.sub("<wbr>", typeset(p)) for p in parts)


def before_after(records: Iterable, *, digits: int = 3):
    """`LoopClosure` records (or one) as a table: observable, the model before and after, the error of each and
    the ratio."""
    if hasattr(records, "before"):
        records = [records]
    rows = [{"observable": r.observable.replace("_", " "), "model before": r.model_before,
             "model after": r.model_after, "metric": f"{r.metric} ({r.unit})", "before": r.before,
             "after": r.after, "error ratio after/before": r.after / r.before if r.before else np.nan}
            for r in records]
    return table(pd.DataFrame(rows), digits=digits)


def say(markdown: str):
    """Show `markdown` as prose of the page (MyST-NB renders ``text/markdown`` outputs as MyST). For prose whose
    numbers exist only when the section ran; elsewhere use ``{glue:text}`` in a markdown cell."""
    from IPython.display import Markdown, display

    display(Markdown(markdown))


# ------------------------------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class Section:
    """What one section of a chapter needs from a data folder, and what it shows.

    ``files``: optional contract files it reads (the required ones are always there); ``wheel_paths``: the least
    number of wheel paths; ``suspensions``: suspensions that must each be on some path (e.g. ``("air", "steel")``);
    ``check``: a further test of the folder returning a reason it cannot run, or None.
    """

    key: str
    title: str
    shows: str
    files: tuple[str, ...] = ()
    wheel_paths: int = 1
    suspensions: tuple[str, ...] = ()
    check: Callable | None = field(default=None, compare=False)

    def missing(self, d) -> list[str]:
        """What folder `d` lacks for this section, in words (empty: it can run)."""
        out = [f"`{f}`" for f in self.files if f not in d.files]
        paths = d.wheel_paths
        if len(paths) < self.wheel_paths:
            out.append(f"{self.wheel_paths} wheel paths (the folder has {len(paths)})")
        have = {d.path_info(p).get("suspension") for p in paths}
        out += [f"a wheel path with the {s} suspension" for s in self.suspensions if s not in have]
        if not out and self.check is not None:
            reason = self.check(d)
            if reason:
                out.append(reason)
        return out


def section(d, sec: Section, *, show: bool = True) -> bool:
    """True if folder `d` has what section `sec` needs; otherwise show (if `show`) a note naming what is missing
    and what the section would show, and return False."""
    missing = sec.missing(d)
    if missing and show:
        say(f"```{{admonition}} Skipped: {sec.title}\n:class: note\nThis section needs {', '.join(missing)}, "
            f"which the data folder `{d.path.name}` does not have. With it, the section shows {sec.shows}.\n```")
    return not missing


def availability(d, sections: Iterable[Section]) -> pd.DataFrame:
    """One row per section: whether folder `d` can run it and, if not, what it lacks."""
    rows = []
    for s in sections:
        miss = s.missing(d)
        rows.append({"section": s.key, "title": s.title, "runs": not miss, "missing": "; ".join(miss)})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------------- at a glance
#: the columns of every chapter's "results at a glance" rows (`glance`), in this order
GLANCE_COLUMNS = ("paper figure or section", "quantity", "paper", "book", "verdict", "series",
                  "planted by the generator", "recovered against the truth")


class Tables:
    """Several tables shown one under the other (one HTML output, so one glue key pastes them all)."""

    def __init__(self, *tables):
        self.tables = tables

    def _repr_html_(self) -> str:
        return "\n".join(t.to_html() for t in self.tables)

    def __repr__(self) -> str:
        return "\n\n".join(t.data.to_string(index=False) for t in self.tables)


#: the glance columns split in two tables that each fit the text column (a reader follows a row by its label)
GLANCE_SPLIT = (GLANCE_COLUMNS[:5], (GLANCE_COLUMNS[0], *GLANCE_COLUMNS[5:]))
#: the captions of the two tables of `GLANCE_SPLIT` ({chapter}: the chapter's title)
GLANCE_CAPTIONS = ("{chapter} at a glance: each quantity, the seed paper's value, the book's value and the verdict",
                   "{chapter} at a glance: the series behind each result and, for a result the generator planted, "
                   "the recovered value against the truth")


def glance(rows: list[dict], chapter: str = "Results") -> Tables:
    """A chapter's rows of the book's results-at-a-glance table (the intro and the last page paste each chapter's
    ``glance`` key). Each row is a dict over `GLANCE_COLUMNS`: short labels, numbers already rounded to text with
    units in words; ``series`` is "measured" or "reconstructed"; for a result the generator planted, the planted
    value and the recovered value with its interval and whether it covers the truth; "–" where it does not apply.
    Shown as two tables (`GLANCE_SPLIT`): the result and its verdict, then the data behind it and its recovery,
    captioned with `chapter` (its title), so that the glance page, which pastes every chapter's, tells them apart.
    """
    bad = [sorted(set(r) - set(GLANCE_COLUMNS)) for r in rows if set(r) - set(GLANCE_COLUMNS)]
    if bad:
        raise KeyError(f"glance: unknown columns {bad}; expected {GLANCE_COLUMNS}")
    df = pd.DataFrame([{c: r.get(c, MISSING) for c in GLANCE_COLUMNS} for r in rows], columns=list(GLANCE_COLUMNS))
    df = df.fillna(MISSING)
    return Tables(*(table(df, {c: c for c in cols}, caption=caption)
                    for cols, caption in zip(GLANCE_SPLIT, (c.format(chapter=chapter) for c in GLANCE_CAPTIONS))))
