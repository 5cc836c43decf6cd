"""A systematic candidate set for `trace`, built by rule from tables of the rows' properties rather than by
effect: the properties, the model terms, each model term times each covariate (centred), each group indicator
times each property (centred within the group), simple transforms of positive columns, the shapes of chosen
properties (hinges, steps, bends: `shape_columns`) and their pairwise products, with exact and near duplicates
dropped. The family-wise correction of `trace` pays for every candidate, so the count is reported.

Generic: the caller supplies the tables (which columns are properties, terms, covariates and indicators is
the caller's knowledge, not this module's)."""

from __future__ import annotations

import numpy as np
import pandas as pd

#: transforms by name: (function, needs a positive column, name pattern)
TRANSFORMS = {
    "log": (np.log, True, "log({})"),
    "inverse": (lambda v: 1.0 / v, True, "1/{}"),
    "sqrt": (np.sqrt, True, "sqrt({})"),
    "square": (np.square, False, "{}^2"),
}

#: |r| above which a candidate is a near duplicate of one built before it
DUPLICATE_R = 0.999


def _frame(table, what: str, index) -> pd.DataFrame:
    if table is None:
        return pd.DataFrame(index=index)
    if isinstance(table, pd.Series):
        table = table.to_frame()
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"{what}: expected a DataFrame (one column per {what[:-1]}), got {type(table).__name__}")
    if index is not None and not table.index.equals(index):
        raise ValueError(f"{what}: its index differs from the first table's; pass every table on the same rows")
    return table


def _indicator_columns(indicators: pd.DataFrame) -> dict:
    """0/1 indicator columns: boolean and 0/1 columns as they are, label columns one indicator per level."""
    out = {}
    for col in indicators.columns:
        s = indicators[col]
        values = set(pd.unique(s.dropna()))
        if pd.api.types.is_bool_dtype(s) or (pd.api.types.is_numeric_dtype(s) and values <= {0, 1}):
            out[str(col)] = s.astype(float).where(s.notna())
            continue
        for level in sorted(values, key=str):
            out[f"{col}={level}"] = (s == level).astype(float).where(s.notna())
    return out


def _interactions(ind: dict, tables: dict, which, add) -> None:
    """The indicators, then each indicator times each column of the tables named in `which`, less that
    column's mean over the indicator's rows."""
    for name, v in ind.items():
        add(name, v, "indicator", [name])
    for name, v in ind.items():
        for w in which:
            if w not in tables:
                raise ValueError(f"indicator_interactions: {w!r} is not one of {', '.join(tables)}")
            for c in tables[w].columns:
                x = tables[w][c].astype(float)
                add(f"{name}*{c}", v * (x - x[v == 1].mean()), f"indicator x {w}", [name, str(c)])


def _transform(name: str, values: pd.Series, hint: str):
    """(new name, values) of transform `hint` of a column, or (None, reason) when it does not apply."""
    if hint.startswith("power:"):
        p = float(hint.split(":", 1)[1])
        if (values.dropna() <= 0).any():
            return None, "not positive"
        return f"{name}^{p:g}", values**p
    if hint not in TRANSFORMS:
        raise ValueError(f"transform {hint!r} of {name}: expected one of {', '.join(TRANSFORMS)} or 'power:P'")
    fn, positive, pattern = TRANSFORMS[hint]
    if positive and (values.dropna() <= 0).any():
        return None, "not positive"
    return pattern.format(name), fn(values)


#: quantiles of a column at which `shape_columns` puts its breaks (hinges and steps)
SHAPE_QUANTILES = (0.25, 0.5, 0.75)


def shape_columns(name: str, x: pd.Series, quantiles=SHAPE_QUANTILES) -> dict:
    """A small dictionary of shapes of one carrier x, so that a trace finds an effect of x whatever its form
    (the residual of a missing effect is seldom linear in its carrier): hinges max(0, x − x_q) and
    max(0, x_q − x) and steps 1[x > x_q] at the quantiles x_q (a threshold, a change of slope), and the
    Hermite polynomials He₂(z) = z² − 1 and He₃(z) = z³ − 3z of the standardised z (a bend, an S or a wave
    over x's range; orthogonal to 1 and z for a normal x). Together with x itself they span piecewise-linear
    and cubic forms; a monotone power or exponential of x is close to one of them. Names carry x's name."""
    v = x.astype(float)
    ok = v.dropna()
    out = {}
    if ok.nunique() < 4:
        return out
    z = (v - ok.mean()) / ok.std(ddof=0)
    out[f"{name}^2 (Hermite)"] = z**2 - 1
    out[f"{name}^3 (Hermite)"] = z**3 - 3 * z
    for q in quantiles:
        at = float(np.quantile(ok, q))
        if not ok.min() < at < ok.max():
            continue
        out[f"hinge({name} > {at:.4g})"] = np.maximum(0.0, v - at).where(v.notna())
        out[f"hinge({name} < {at:.4g})"] = np.maximum(0.0, at - v).where(v.notna())
        out[f"step({name} > {at:.4g})"] = (v > at).astype(float).where(v.notna())
    return out


def _pairwise_r(V: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Correlation of every pair of columns of V over the rows where both are finite (`ok`), by sums over
    those rows (matrix products: one pass for all pairs); NaN where a pair has < 3 rows or no spread."""
    Vz, M = np.where(ok, V, 0.0), ok.astype(float)
    n = M.T @ M
    sx = Vz.T @ M                      # sx[j, k]: sum of column j over the rows where j and k are finite
    sxx = (Vz**2).T @ M
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = Vz.T @ Vz - sx * sx.T / n
        var = sxx - sx**2 / n
        r = cov / np.sqrt(var * var.T)
    r[(n < 3) | ~(var > 1e-12 * np.maximum(sxx, 1e-300)) | ~(var.T > 1e-12 * np.maximum(sxx.T, 1e-300))] = np.nan
    return r


def _drop_duplicates(built: dict, catalogue: dict, threshold: float) -> list:
    """Names kept in build order: a column constant over its finite rows, or correlating above `threshold` in
    absolute value with a column kept before it (over the rows where both are finite), is dropped with a note
    in the catalogue."""
    names = list(built)
    if not names:
        return []
    V = np.column_stack([built[k].to_numpy(dtype=float) for k in names])
    ok = np.isfinite(V)
    r = _pairwise_r(V, ok)
    kept = np.zeros(len(names), bool)
    for j, name in enumerate(names):
        x = V[ok[:, j], j]
        if x.size < 2 or np.ptp(x) <= 1e-12 * max(1.0, np.abs(x).max()):
            catalogue[name]["note"] = "dropped: constant"
            continue
        close = kept & (np.abs(np.nan_to_num(r[j])) > threshold)
        if close.any():
            k = int(np.argmax(close))
            catalogue[name]["note"] = f"dropped: near duplicate of {names[k]} (r = {r[j, k]:.4f})"
        else:
            kept[j] = True
    return [n for n, k in zip(names, kept) if k]


def build_candidates(properties=None, terms=None, covariates=None, indicators=None, *, transforms=None,
                     default_transforms=(), indicator_interactions=("properties",), shapes=(), products=(),
                     indicator_shapes=None, property_covariates=(), duplicate_r: float = DUPLICATE_R) -> pd.DataFrame:
    """Candidate explanations of a residual, built by rule from tables on the same rows.

    Parameters
    ----------
    properties : per-row properties (e.g. of the station and of the epoch): candidates as they are.
    terms : the model's own terms for the observable (e.g. each layer's increment): candidates as they are.
    covariates : environmental or load covariates: candidates as they are, and each model term times each
        covariate less its mean (the term's sensitivity to the covariate's departure, the form of a
        multiplicative correction term × (1 + b (c − c̄))), named ``term*covariate``.
    indicators : group indicators (0/1 or boolean columns, or label columns: one indicator per level):
        candidates as they are, and each indicator times each column of `indicator_interactions`
        ("properties", "terms", "covariates") less its mean over the indicator's rows (an effect in one group
        only), named ``indicator*column``.
    transforms : per-column hints, {column: ["log", "inverse", "sqrt", "square", "power:P"]}, applied to that
        column where it applies (log, inverse, square root and non-integer powers need a positive column; a
        hint that does not apply is noted, not an error). `default_transforms` apply to every property.
    shapes : property or covariate columns that get the shape dictionary of `shape_columns` (hinges, steps,
        bends).
    property_covariates : covariates (columns of `covariates`) that vary over the rows of one unit, e.g. the
        epoch's temperature or cycles in a station x epoch panel: each property times each of them less its
        mean (a property of the station x the season or the traffic), named ``property*covariate``.
    indicator_shapes : {indicator (named as built: ``column=level``): columns of `shapes`}: the indicator
        times each shape of those columns, less its mean over the indicator's rows: a threshold or bend in one
        group only (``indicator*shape``).
    products : property columns whose pairwise products (of the standardised columns) are candidates, named
        ``a*b``: an interaction of two properties, orthogonal to each on its own for symmetric columns.
    duplicate_r : candidates correlating above this |r| with one built before them are dropped (their
        information is already there, but each would still cost the family-wise correction).

    Returns
    -------
    DataFrame, one column per kept candidate, on the rows' index. ``attrs``: ``n_candidates``;
    ``catalogue`` (DataFrame indexed by every column built, with ``kind``, ``sources`` and a ``note`` for the
    dropped ones); ``notes`` (one line per dropped column or transform that did not apply).
    """
    tables = [t for t in (properties, terms, covariates, indicators) if t is not None]
    if not tables:
        raise ValueError("build_candidates needs at least one table (properties, terms, covariates or indicators)")
    index = tables[0].index
    props, terms_, covs, inds = (_frame(t, w, index) for t, w in ((properties, "properties"), (terms, "terms"),
                                                                  (covariates, "covariates"), (indicators, "indicators")))
    built, catalogue, notes = {}, {}, []

    def add(name, values, kind, sources):
        if name not in built:
            built[name] = pd.Series(np.asarray(values, float), index=index)
            catalogue[name] = {"kind": kind, "sources": ", ".join(sources), "note": ""}

    for kind, table in (("property", props), ("term", terms_), ("covariate", covs)):
        for c in table.columns:
            add(str(c), pd.to_numeric(table[c], errors="raise"), kind, [str(c)])
    for c in property_covariates:
        if c not in covs.columns:
            raise ValueError(f"property_covariates: {c!r} is not a column of covariates")
    for kind, table, with_covs in (("term", terms_, covs.columns), ("property", props, property_covariates)):
        for t in table.columns:
            for c in with_covs:
                cv = covs[c].astype(float)
                add(f"{t}*{c}", table[t].astype(float) * (cv - cv.mean()), f"{kind} x covariate", [str(t), str(c)])
    ind_cols = _indicator_columns(inds)
    _interactions(ind_cols, {"properties": props, "terms": terms_, "covariates": covs}, indicator_interactions, add)
    indicator_shapes = dict(indicator_shapes or {})
    for name, cols in indicator_shapes.items():
        if name not in ind_cols:
            raise ValueError(f"indicator_shapes: {name!r} is not one of the indicators ({', '.join(ind_cols)})")
        if set(cols) - set(shapes):
            raise ValueError(f"indicator_shapes: {sorted(set(cols) - set(shapes))} of {name!r} are not in shapes")
    for c in shapes:
        if c not in props.columns and c not in covs.columns:
            raise ValueError(f"shapes: {c!r} is not a column of properties or covariates")
        for name, v in shape_columns(str(c), (props if c in props.columns else covs)[c]).items():
            add(name, v, "shape", [str(c)])
            for g, cols in indicator_shapes.items():
                if c in cols:
                    ind = ind_cols[g]
                    add(f"{g}*{name}", ind * (v - v[ind == 1].mean()), "indicator x shape", [g, str(c)])
    for i, a in enumerate(products):
        for b in products[i + 1:]:
            za, zb = ((props[c].astype(float) - props[c].mean()) / props[c].std(ddof=0) for c in (a, b))
            add(f"{a}*{b}", za * zb, "product", [str(a), str(b)])
    sources = {str(c): t[c].astype(float) for t in (props, terms_, covs) for c in t.columns}
    hints = {str(c): list(default_transforms) for c in props.columns}
    for c, h in (transforms or {}).items():
        hints.setdefault(str(c), []).extend([h] if isinstance(h, str) else list(h))
    for c, hs in hints.items():
        if c not in sources:
            raise ValueError(f"transforms: {c!r} is not a column of properties, terms or covariates")
        for h in dict.fromkeys(hs):
            name, values = _transform(c, sources[c], h)
            if name is None:
                notes.append(f"{h} of {c}: not applied ({values})")
            else:
                add(name, values, "transform", [c, h])
    kept = _drop_duplicates(built, catalogue, duplicate_r)
    notes += [f"{k}: {v['note']}" for k, v in catalogue.items() if v["note"]]
    out = pd.DataFrame({k: built[k] for k in kept}, index=index)
    out.attrs.update(n_candidates=len(kept), notes=notes,
                     catalogue=pd.DataFrame.from_dict(catalogue, orient="index").rename_axis("candidate"))
    return out
