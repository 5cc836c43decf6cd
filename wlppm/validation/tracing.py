"""Tracing a residual to candidate explanations: forward stepwise selection with family-wise permutation
p-values (Westfall & Young 1993; Freedman & Lane 1983) under nulls that respect the dependence between rows
(`wlppm.validation.nulls`), with influence diagnostics and aliases."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from wlppm.validation.errors import _align, _as_series, _numeric
from wlppm.validation.nulls import SCHEMES, Null, make_null, rearranged

# --------------------------------------------------------------------------------------------------------------

#: Columns of `trace`'s table, one row per candidate in rank order (selected ones in order of selection, then
#: the rest by statistic, the excluded last): ``selected``/``step``; ``share`` of the residual's variance (at
#: entry for selected candidates, beyond all selected ones for the others); ``partial_r2`` (of the residual left
#: at that step); ``statistic`` (what the p-value is of: the partial R², or with `classes` the likelihood ratio);
#: ``marginal_share`` (r² on its own); ``coefficient`` (residual unit per candidate unit, in the model of the
#: selected candidates plus itself); ``std_coefficient``; ``sign``; ``p_value`` (family-wise);
#: ``significant``; ``aliases`` (|r| ≥ alias_threshold); ``note`` (why excluded); ``partial_r`` (with the
#: residual given the selected candidates); ``alias_of`` / ``separable``; ``p_without_influential``.
#: ``attrs``: alpha, n, n_permutations, seed, n_significant, summary, messages, residual_mean, residual_sd,
#: between_group_share, grouped, cyclic, null, null_description, exact, min_p_value, n_candidates (the
#: family the correction pays for), weighting, statistic, alias_sets, influence, without_influential.
TRACE_COLUMNS = (
    "rank", "selected", "step", "share", "partial_r2", "statistic", "marginal_share", "coefficient",
    "std_coefficient", "sign", "p_value", "significant", "aliases", "note", "partial_r", "alias_of", "separable",
    "p_without_influential",
)

#: rows per chunk of permuted residuals (b × n values held at once)
_CHUNK_VALUES = 2_000_000


@dataclass
class _Rows:
    """The rows `trace` uses, laid out for the null (by group, then along the line or by unit and time):
    labels, residual `y`, candidate matrix `X` (columns `names`), base-model group `codes`, √weights `s`."""

    labels: pd.Index
    y: np.ndarray
    X: np.ndarray
    names: list
    codes: np.ndarray
    s: np.ndarray
    notes: dict
    messages: list
    panel: tuple | None = None
    aligned: dict = field(default_factory=dict)
    n_finite: int = 0
    clusters: np.ndarray | None = None


def _encode_candidates(candidates: pd.DataFrame, rows: np.ndarray, max_missing: float):
    """Numeric candidate matrix on `rows` (the rows with a finite residual) and a note per excluded column."""
    encoded, notes = {}, {}
    n = int(rows.sum())
    for col in candidates.columns:
        s = candidates[col]
        name = str(col)
        if pd.api.types.is_bool_dtype(s):
            s = s.astype(float)
        elif not pd.api.types.is_numeric_dtype(s):
            levels = sorted(pd.unique(s.dropna()).tolist(), key=str)
            if len(levels) == 2:
                name = f"{col}={levels[1]}"
                s = (s == levels[1]).astype(float).where(s.notna())
            else:
                notes[name] = f"excluded: not numeric ({len(levels)} levels); pass one indicator column per level"
                continue
        v = s.to_numpy(dtype=float)[rows]
        finite = np.isfinite(v)
        if not finite.any():
            notes[name] = "excluded: no finite value where the residual is finite"
        elif (~finite).mean() > max_missing:
            notes[name] = (f"excluded: missing in {int((~finite).sum())} of {n} rows "
                           f"(more than max_missing={max_missing:.0%})")
        else:
            encoded[name] = v
    X = pd.DataFrame(encoded)
    keep = np.isfinite(X.to_numpy()).all(axis=1) if len(X.columns) else np.ones(n, bool)
    for name in list(X.columns):
        v = X[name].to_numpy()[keep]
        if v.size == 0 or np.ptp(v) <= 1e-12 * max(1.0, np.abs(v).max()):
            notes[name] = "excluded: constant over the rows used"
            X = X.drop(columns=name)
    return X, keep, notes


def _aux(value, what: str, candidates: pd.DataFrame) -> pd.Series | None:
    """A per-row argument (a column name of `candidates`, a Series on its index or an array) as a Series."""
    if value is None:
        return None
    if isinstance(value, str):
        if value not in candidates.columns:
            raise ValueError(f"{what}={value!r} is not a column of candidates ({list(candidates.columns)})")
        return candidates[value]
    ref = pd.Series(np.nan, index=candidates.index)
    return _align(ref, _as_series(value, what, candidates.index), what)


def _scheme(null, groups, cyclic: bool) -> str:
    """The null scheme: `null` when given, else the old keywords (`cyclic` → rotation, `groups` → within)."""
    if null is None:
        return "rotation" if cyclic else ("within" if groups is not None else "exchangeable")
    if null not in SCHEMES:
        raise ValueError(f"null={null!r}: expected one of {', '.join(SCHEMES)}")
    if cyclic and null != "rotation":
        raise ValueError(f"cyclic=True asks for the rotation null, but null={null!r}; pass one of the two")
    if null == "within" and groups is None:
        raise ValueError("null='within' needs groups (labels, a column name or an array)")
    return null


def _prepare(residual, candidates, max_missing: float, aux: dict) -> _Rows:
    """Step 1: align the residual and the per-row arguments on the candidates' index, keep the rows where the
    residual, every usable candidate and every per-row argument are finite, and encode the candidates."""
    if not isinstance(candidates, pd.DataFrame):
        raise ValueError(f"candidates: expected a DataFrame with one column per candidate, got {type(candidates).__name__}")
    if candidates.index.has_duplicates:
        raise ValueError("candidates: the index has duplicate labels; trace needs one row per observation")
    ref = pd.Series(np.nan, index=candidates.index)
    y_s = _numeric(_align(ref, _as_series(residual, "residual", candidates.index), "residual"), "residual")
    aligned = {k: _aux(v, k, candidates) for k, v in aux.items()}
    rows = np.isfinite(y_s.to_numpy())
    if rows.sum() < 4:
        raise ValueError(f"residual: only {int(rows.sum())} finite value(s); trace needs at least 4")
    X, keep, notes = _encode_candidates(candidates, rows, max_missing)
    labels = candidates.index[rows][keep]
    for k, s in aligned.items():
        if s is not None and s.loc[labels].isna().any():
            raise ValueError(f"{k}: missing values on rows that are used, e.g. {s.loc[labels][s.loc[labels].isna()].index[:3].tolist()}")
    if aligned.get("weights") is not None:
        w = _numeric(aligned["weights"], "weights").loc[labels].to_numpy()
        if not (np.isfinite(w).all() and (w > 0).all()):
            raise ValueError("weights: expected finite positive numbers (inverse variances) on every row used")
    messages = [f"{name}: {why}" for name, why in notes.items()]
    return _Rows(labels, y_s.to_numpy()[rows][keep], X.to_numpy()[keep], list(X.columns), np.zeros(len(labels), int),
                 np.ones(len(labels)), notes, messages, aligned=aligned, n_finite=int(rows.sum()))


def _balance_panel(units: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, str]:
    """Rows to keep for a balanced unit × time panel: drop the incomplete units or the incomplete epochs,
    whichever keeps more rows."""
    u, u_labels = pd.factorize(units)
    t, t_labels = pd.factorize(times)
    count = np.bincount(u * len(t_labels) + t, minlength=len(u_labels) * len(t_labels)).reshape(len(u_labels), -1)
    if (count > 1).any():
        i, j = np.argwhere(count > 1)[0]
        raise ValueError(f"panel: unit {u_labels[i]!r} has more than one row at time {t_labels[j]!r}")
    full = count == 1
    if full.all():
        return np.ones(units.size, bool), ""
    unit_ok, time_ok = full.all(axis=1), full.all(axis=0)
    if unit_ok.sum() * full.shape[1] >= time_ok.sum() * full.shape[0]:
        return unit_ok[u], f"panel: {int((~unit_ok).sum())} unit(s) without every epoch left out"
    return time_ok[t], f"panel: {int((~time_ok).sum())} epoch(s) missing at some unit left out"


def _layout(r: _Rows, scheme: str) -> _Rows:
    """Step 2: order the rows as the null needs them: by group, then along `order` (rotation, block); for a
    panel by group, unit (along `order`) and time, balanced."""
    a = {k: (None if s is None else s.loc[r.labels].to_numpy()) for k, s in r.aligned.items()}
    if a["groups"] is not None:
        r.codes = pd.factorize(a["groups"], sort=True)[0]
    pos = np.arange(len(r.labels)) if a["order"] is None else pd.factorize(a["order"], sort=True)[0]
    if scheme == "cluster":
        if a["units"] is None:
            raise ValueError("null='cluster' needs units= (the cluster of each row, e.g. its station)")
        unit = pd.factorize(a["units"], sort=True)[0]
        groups_of = pd.Series(r.codes).groupby(unit).nunique()
        if (groups_of > 1).any():
            raise ValueError("cluster: every cluster must lie in one group (a cluster's rows carry more than one "
                             "group label)")
        sort = np.lexsort((pos, unit, r.codes))
        r = _subset(r, sort)
        r.clusters = pd.factorize(unit[sort])[0]
        return r
    if scheme != "panel":
        sort = np.lexsort((pos, r.codes))
        return _subset(r, sort)
    if a["units"] is None or a["time"] is None:
        raise ValueError("null='panel' needs units= (e.g. the station of each row) and time= (e.g. its epoch)")
    keep, why = _balance_panel(a["units"], a["time"])
    if why:
        r.messages.append(why)
        r = _subset(r, np.flatnonzero(keep))
        a = {k: (None if v is None else v[keep]) for k, v in a.items()}
        pos = pos[keep]
        r.codes = pd.factorize(r.codes, sort=True)[0]
    unit = pd.factorize(a["units"])[0]
    lo, hi, first = (np.full(unit.max() + 1, v) for v in (r.codes.max(), 0, pos.max()))
    np.minimum.at(lo, unit, r.codes)
    np.maximum.at(hi, unit, r.codes)
    np.minimum.at(first, unit, pos)
    if (lo != hi).any():
        raise ValueError("panel: every unit must lie in one group (a unit's rows carry more than one group label)")
    unit_pos = first[unit]
    time = pd.factorize(a["time"], sort=True)[0]
    sort = np.lexsort((time, unit, unit_pos, r.codes))
    r = _subset(r, sort)
    n_times = int(time.max()) + 1
    r.panel = (r.codes[::n_times].copy(), n_times)
    return r


def _subset(r: _Rows, idx: np.ndarray) -> _Rows:
    return _Rows(r.labels[idx], r.y[idx], r.X[idx], r.names, r.codes[idx], r.s[idx], r.notes, r.messages,
                 r.panel, r.aligned, r.n_finite)


_UNIT = {"groups": "group", "classes": "class"}


def _weights(r: _Rows, studentize) -> str:
    """Step 3: √weights of the rows (weighted least squares = OLS on rows scaled by √w): given weights
    (inverse variances), or per-group or per-class studentisation (w = 1 / the variance of the residual about
    its group's or class's mean, so a noisy group does not dominate; the scale is invariant under within-group
    rearrangements)."""
    classes = r.aligned.get("classes")
    if r.aligned.get("weights") is not None:
        if studentize:
            raise ValueError("pass weights or studentize, not both")
        r.s = np.sqrt(r.aligned["weights"].loc[r.labels].to_numpy(dtype=float))
        return "weights given"
    if not studentize:
        if classes is not None:
            raise ValueError("classes: give weights (the classes' inverse variances) or studentize='classes': "
                             "rows of unequal spread are not exchangeable across classes, which the null needs")
        return "unweighted"
    if studentize == "classes" and classes is not None:
        codes = _class_codes(r)[0]
    elif studentize == "groups" and r.aligned.get("groups") is not None:
        codes = r.codes
    else:
        raise ValueError(f"studentize={studentize!r}: expected 'groups' (with groups given) or 'classes' (with "
                         "classes given)")
    dev = r.y - pd.Series(r.y).groupby(codes).transform("mean").to_numpy()
    var = pd.Series(dev**2).groupby(codes).transform("mean").to_numpy()
    if (var <= 0).any():
        raise ValueError(f"studentize: the residual is constant within a {_UNIT[studentize]}")
    r.s = 1.0 / np.sqrt(var)
    return f"studentized by {_UNIT[studentize]}"


@dataclass
class _Base:
    """The base model: orthonormal basis Q, residual e = (I − QQᵀ) √w y, sums of squares about it and about
    the mean, the weighted candidates Xs and Xw = (I − QQᵀ) Xs of the candidates that vary within groups."""

    Q: np.ndarray
    e: np.ndarray
    ss_tot: float
    ss_total: float
    Xs: np.ndarray
    Xw: np.ndarray
    names: list


def _base_model(r: _Rows) -> _Base:
    """Step 4: the base model, one mean per group (the intercept without groups), weighted; candidates left
    with no variance within groups are excluded with a note."""
    counts = np.bincount(r.codes)
    Q = np.zeros((r.y.size, counts.size))
    Q[np.arange(r.y.size), r.codes] = r.s
    Q /= np.linalg.norm(Q, axis=0)[None, :]
    ys, Xs = r.s * r.y, r.s[:, None] * r.X
    e = ys - Q @ (Q.T @ ys)
    ss_tot = float(e @ e)
    if ss_tot <= 1e-24 * max(1.0, float(np.max(np.abs(ys)))) ** 2:
        raise ValueError("residual: it is constant over the rows used"
                         + (" within each group" if counts.size > 1 else "") + ", there is no variance to explain")
    u = r.s / np.linalg.norm(r.s)
    ss_total = float(ys @ ys - (u @ ys) ** 2)
    Xw = Xs - Q @ (Q.T @ Xs)
    flat = np.sum(Xw**2, axis=0) <= 1e-20 * np.maximum(1.0, np.sum(Xs**2, axis=0))
    for j in np.flatnonzero(flat):
        r.notes[r.names[j]] = "excluded: constant within each group (a group difference is not tested within groups)"
        r.messages.append(f"{r.names[j]}: {r.notes[r.names[j]]}")
    names = [c for c, f in zip(r.names, flat) if not f]
    return _Base(Q, e, ss_tot, ss_total, Xs[:, ~flat], Xw[:, ~flat], names)


def _null_chunks(null: Null, seed: int, n_permutations: int, n: int):
    """The null's arrangements in chunks: all of them when the scheme can list at most `n_permutations`
    (exact p-values), else `n_permutations` seeded random draws. Returns (list of chunks or a generator
    factory, exact)."""
    every = null.enumerate(n_permutations)
    if every is not None:
        return (lambda: iter([every])), True
    b_chunk = max(1, min(n_permutations, _CHUNK_VALUES // max(n, 1)))
    def chunks():
        rng = np.random.default_rng(seed)
        done = 0
        while done < n_permutations:
            b = min(b_chunk, n_permutations - done)
            yield null.draws(rng, b)
            done += b
    if n_permutations * n <= 4 * _CHUNK_VALUES:
        cached = list(chunks())
        return (lambda: iter(cached)), False
    return chunks, False


def _class_lr(e: np.ndarray, Z: np.ndarray, classes: list, beta: np.ndarray) -> np.ndarray:
    """Σ_c n_c log(RSS0_c / RSS1_c) of residuals `e` (b, n) (already free of the model so far) on each unit
    column of `Z`, fitted with coefficients `beta` (b, p): twice the log likelihood ratio when each class of rows
    (`classes`, a list of row-index arrays) has its own variance, at the weighted fit rather than the maximum
    (so slightly negative for a candidate that explains nothing)."""
    t = np.zeros(beta.shape)
    for idx in classes:
        ec, zc = e[:, idx], Z[idx]
        a = np.maximum(np.sum(ec**2, axis=1), 1e-300)[:, None]
        drop = (2 * beta * (ec @ zc) - beta**2 * np.sum(zc**2, axis=0)[None, :]) / a  # RSS0 − RSS1, relative
        t -= idx.size * np.log1p(-np.minimum(drop, 1 - 1e-12))  # log1p: exact where the drop is tiny
    return t


def _step(e: np.ndarray, Z: np.ndarray, Q: np.ndarray, arrangements, exact: bool, n_draws: int,
          classes: list | None = None):
    """One selection step: the statistic of the current residual `e` on each orthonormalised candidate (the
    columns of Z: its partial R², or with `classes` the class likelihood ratio `_class_lr`), and its family-wise
    p-value from the null distribution of the largest statistic over Z (Westfall & Young's max-statistic;
    Freedman & Lane: the current residual is rearranged, and the part of a rearranged residual in the span of
    the model so far is removed)."""
    ee = float(e @ e)
    proj = e @ Z
    t_obs = proj**2 / ee if classes is None else _class_lr(e[None, :], Z, classes, proj[None, :])[0]
    exceed = np.zeros(Z.shape[1])
    total = 0
    for idx in arrangements():
        E = rearranged(e, idx)
        EQ = E @ Q
        if classes is None:
            den = ee - np.sum(EQ**2, axis=1)  # every arrangement is orthogonal (a permutation): ΣE² = eᵀe
            t_max = np.max((E @ Z) ** 2, axis=1) / np.maximum(den, 1e-300)
        else:
            t_max = np.max(_class_lr(E - EQ @ Q.T, Z, classes, E @ Z), axis=1)
        exceed += np.sum(t_max[:, None] >= t_obs[None, :] - 1e-10 * np.abs(t_obs[None, :]), axis=0)
        total += idx.shape[0]
    p = exceed / total if exact else (1.0 + exceed) / (1.0 + n_draws)
    return t_obs, proj, p


def _select(Xw: np.ndarray, scale: np.ndarray, Q: np.ndarray, e: np.ndarray, arrangements, exact: bool,
            n_draws: int, alpha: float, max_steps: int | None, names: list, classes: list | None = None):
    """Step 5: forward selection. Each step tests the remaining candidates (orthogonalised against the base
    model and the candidates selected so far); the best enters if its p-value ≤ alpha. p-values are made
    monotone over the steps (step-down). Returns per-candidate arrays, the selected ones, notes on collinear
    candidates and the basis of the final model."""
    p = Xw.shape[1]
    out = {k: np.full(p, np.nan) for k in ("p_value", "step", "share", "partial_r2", "statistic")}
    remaining, selected, collinear = list(range(p)), [], {}
    ss_tot, p_floor = float(e @ e), 0.0
    steps = p if max_steps is None else int(max_steps)
    n = e.size
    while remaining:
        Z = Xw[:, remaining] - Q @ (Q.T @ Xw[:, remaining])
        norm2 = np.sum(Z**2, axis=0)
        usable = norm2 > 1e-10 * scale[remaining]
        for j, ok in zip(remaining, usable):
            if not ok and j not in collinear:
                collinear[j] = "collinear with " + ", ".join(names[k] for k in selected)
        Z = np.where(usable, Z / np.sqrt(np.where(usable, norm2, 1.0)), 0.0)
        t_obs, proj, p_step = _step(e, Z, Q, arrangements, exact, n_draws, classes)
        r2 = proj**2 / float(e @ e)
        p_step = np.maximum(p_step, p_floor)
        best = int(np.argmax(np.where(usable, t_obs, -np.inf)))
        if not usable[best] or p_step[best] > alpha or len(selected) >= steps or n - Q.shape[1] < 3:
            for k, jj in enumerate(remaining):
                out["p_value"][jj] = p_step[k] if usable[k] else 1.0
                out["share"][jj] = proj[k] ** 2 / ss_tot
                out["partial_r2"][jj], out["statistic"][jj] = r2[k], t_obs[k]
            break
        j = remaining[best]
        out["p_value"][j], out["share"][j], out["partial_r2"][j] = p_step[best], proj[best] ** 2 / ss_tot, r2[best]
        out["statistic"][j] = t_obs[best]
        out["step"][j] = len(selected) + 1
        p_floor = p_step[best]
        Q = np.column_stack([Q, Z[:, best]])
        e = e - proj[best] * Z[:, best]
        selected.append(j)
        remaining.remove(j)
    return out, selected, collinear, Q


def _residualise(V: np.ndarray, A: np.ndarray, orthonormal: int = 0) -> np.ndarray:
    """V less its least-squares projection on the columns of A (rank-deficient A allowed). The first
    `orthonormal` columns of A are orthonormal (the base model's group columns): they are projected out by a
    product and only the rest goes through the SVD, which keeps hundreds of groups cheap."""
    if A.shape[1] == 0:
        return V
    Q, B = A[:, :orthonormal], A[:, orthonormal:]
    if orthonormal:
        V = V - Q @ (Q.T @ V)
        scale = max(1.0, float(np.linalg.norm(B, axis=0).max())) if B.shape[1] else 1.0
        B = B - Q @ (Q.T @ B)
    if B.shape[1] == 0:
        return V
    U, sv, _ = np.linalg.svd(B, full_matrices=False)
    U = U[:, sv > 1e-10 * (scale if orthonormal else sv.max())]
    return V - U @ (U.T @ V)


def _cos(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    den = np.linalg.norm(a, axis=0) * np.linalg.norm(b, axis=0)
    return np.where(den > 0, np.sum(a * b, axis=0) / np.where(den > 0, den, 1.0), np.nan)


def _coefficients(Q0: np.ndarray, Xs: np.ndarray, ys: np.ndarray, selected: list):
    """Step 6: coefficient of each candidate in the model of the base, the selected candidates and (when not
    selected) itself, by Frisch-Waugh-Lovell: β_j = (M x_j · y) / (M x_j · x_j), M the annihilator of the
    others; and its partial correlation with the residual given the same others."""
    p = Xs.shape[1]
    coef, partial_r = np.full(p, np.nan), np.full(p, np.nan)
    A = np.column_stack([Q0, Xs[:, selected]])
    k0 = Q0.shape[1]
    R, ey = _residualise(Xs, A, k0), _residualise(ys[:, None], A, k0)[:, 0]
    rest = [j for j in range(p) if j not in selected]
    with np.errstate(invalid="ignore", divide="ignore"):
        coef[rest] = (R[:, rest].T @ ys) / np.sum(R[:, rest] ** 2, axis=0)
        partial_r[rest] = _cos(R[:, rest], ey[:, None])
        for j in selected:
            Aj = np.column_stack([Q0, Xs[:, [k for k in selected if k != j]]])
            rj, yj = _residualise(Xs[:, [j]], Aj, k0)[:, 0], _residualise(ys[:, None], Aj, k0)[:, 0]
            coef[j] = (rj @ ys) / (rj @ rj)
            partial_r[j] = _cos(rj[:, None], yj[:, None])[0]
    return coef, partial_r


def _alias_sets(corr: np.ndarray, Q0, Xs, ys, selected: list, significant: list, names: list, threshold: float):
    """Step 7: each significant candidate with the candidates it correlates with above |r| = threshold (after
    the base model): the data cannot tell them apart. For each member, the partial correlation with the
    residual given the base model, the other selected candidates and the other members."""
    sets = []
    for j in significant:
        members = [j] + [k for k in np.flatnonzero(np.abs(corr[j]) > threshold) if k != j]
        if len(members) == 1:
            continue
        others = [k for k in selected if k not in members]
        pr = {}
        for m in members:
            A = np.column_stack([Q0, Xs[:, others + [k for k in members if k != m]]])
            k0 = Q0.shape[1]
            pr[names[m]] = float(_cos(_residualise(Xs[:, [m]], A, k0), _residualise(ys[:, None], A, k0))[0])
        sets.append({"selected": names[j], "members": [names[m] for m in members],
                     "r": {names[m]: float(corr[j, m]) for m in members if m != j}, "partial_r": pr})
    return sets


def _influence(Q: np.ndarray, e: np.ndarray, labels: pd.Index, threshold: float | None, by=None) -> pd.DataFrame:
    """Step 8: leverage h_i (the diagonal of the hat matrix, Σ_k Q_ik² for the orthonormal basis Q of the
    model) and Cook's distance D_i = e_i² h_i / (k s² (1 − h_i)²), s² = eᵀe / (n − k) (Cook 1977; Cook &
    Weisberg 1982, §3.5), of the model of the base and the selected candidates (weighted rows). Influential:
    D above `threshold` (default 4/n, Bollen & Jackman 1990).

    With `by` (a label per row, e.g. the epoch) whole groups G are deleted together: D_G = e_Gᵀ (I − H_GG)⁻¹
    H_GG (I − H_GG)⁻¹ e_G / (k s²) (Cook & Weisberg 1982, §3.5.2), leverage = trace H_GG, default threshold
    4 / (number of groups). Single-row deletion misses rows that mask one another (two paths' identical
    first intervals each hold the fit up when the other is deleted); group deletion does not."""
    n, k = Q.shape
    s2 = float(e @ e) / max(n - k, 1)
    if by is None:
        h = np.minimum(np.sum(Q**2, axis=1), 1 - 1e-12)
        cook = e**2 * h / (k * s2 * (1 - h) ** 2) if s2 > 0 else np.zeros(n)
        out = pd.DataFrame({"leverage": h, "cooks_distance": cook}, index=labels)
    else:
        codes, uniques = pd.factorize(np.asarray(by), sort=True)
        rows = []
        for g in range(len(uniques)):
            m = codes == g
            H = Q[m] @ Q[m].T
            v = np.linalg.solve(np.eye(m.sum()) - H + 1e-12 * np.eye(m.sum()), e[m])
            rows.append((float(np.trace(H)), float(v @ H @ v) / (k * s2) if s2 > 0 else 0.0, labels[m].tolist()))
        out = pd.DataFrame(rows, columns=["leverage", "cooks_distance", "rows"], index=pd.Index(uniques, name="group"))
    threshold = 4.0 / len(out) if threshold is None else float(threshold)
    out["influential"] = out["cooks_distance"] > threshold
    out.attrs["threshold"] = threshold
    return out


def _table(names, out, selected, collinear, coef, partial_r, marginal, std_coef, corr, alias_sets, notes,
           alpha: float, threshold: float) -> pd.DataFrame:
    """Step 9: the ranked table (selected candidates in order of selection, then the rest by statistic), with
    the excluded candidates last."""
    p, n_x = len(names), len(notes)
    alias_of = [""] * p
    set_of = {s["selected"] for s in alias_sets}
    for s in alias_sets:
        for m in s["members"][1:]:
            alias_of[names.index(m)] = alias_of[names.index(m)] or s["selected"]
    stat = np.where(np.isnan(out["statistic"]), -np.inf, out["statistic"])
    order = list(selected) + [j for j in np.argsort(-stat, kind="stable") if j not in selected]
    pad = lambda v, fill: np.concatenate([np.asarray(v, dtype=float)[order], np.full(n_x, fill)])
    text = lambda v: [v[j] for j in order] + [""] * n_x
    close = np.abs(corr) >= threshold
    table = pd.DataFrame({
        "rank": np.arange(1, p + n_x + 1),
        "selected": np.r_[[j in selected for j in order], np.zeros(n_x, bool)].astype(bool),
        "step": pad(out["step"], np.nan), "share": pad(out["share"], np.nan),
        "partial_r2": pad(out["partial_r2"], np.nan), "statistic": pad(out["statistic"], np.nan),
        "marginal_share": pad(marginal, np.nan),
        "coefficient": pad(coef, np.nan), "std_coefficient": pad(std_coef, np.nan), "sign": pad(np.sign(coef), np.nan),
        "p_value": pad(out["p_value"], np.nan), "significant": False,
        "aliases": text([", ".join(names[k] for k in np.flatnonzero(close[j]) if k != j) for j in range(p)]),
        "note": [collinear.get(j, "") for j in order] + list(notes.values()),
        "partial_r": pad(partial_r, np.nan), "alias_of": text(alias_of),
        "separable": [names[j] not in set_of and not alias_of[j] for j in order] + [True] * n_x,
        "p_without_influential": np.nan,
    }, index=pd.Index([names[j] for j in order] + list(notes), name="candidate"))
    table["significant"] = table["p_value"].le(alpha) & table["selected"]
    return table
def _cause_text(table: pd.DataFrame, c: str, alias_sets: list) -> str:
    """One significant cause in words; an alias set is named as a set, "not separable in this data"."""
    s = next((a for a in alias_sets if a["selected"] == c), None)
    stats = f"{table.at[c, 'share']:.0%} of the variance, p = {table.at[c, 'p_value']:.3g}"
    if s is None:
        return f"{c} ({stats})"
    rs = ", ".join(f"{m} {r:+.2f}" for m, r in s["r"].items())
    prs = ", ".join(f"{m} {r:+.2f}" for m, r in s["partial_r"].items())
    return (f"{' or '.join(s['members'])}: not separable in this data (r with {c}: {rs}; partial r with the "
            f"residual given the others: {prs}) ({stats})")


def _summary(table: pd.DataFrame, alpha: float, alias_sets: list, messages: list, p: int) -> str:
    n_sig = int(table["significant"].sum())
    if n_sig:
        parts = [_cause_text(table, c, alias_sets) for c in table.index[table["significant"]]]
        return f"{n_sig} significant candidate(s) at alpha = {alpha:g}: " + "; ".join(parts)
    if p:
        top = table.index[0]
        return (f"nothing significant at alpha = {alpha:g}: the best candidate, {top}, explains "
                f"{table.at[top, 'share']:.1%} of the residual variance (family-wise p = {table.at[top, 'p_value']:.3g})")
    return "nothing significant: no usable candidate (" + "; ".join(messages) + ")"


def _without_influential(table, infl: pd.DataFrame, residual, candidates, kwargs: dict) -> None:
    """Step 10: the same trace without the influential rows; its first candidate, p-value and count of
    significant candidates go into ``attrs['without_influential']``, its p-values into the column
    ``p_without_influential`` and one sentence onto the summary."""
    flagged = infl.index[infl["influential"]]
    drop = pd.Index([x for rows in infl.loc[flagged, "rows"] for x in rows]) if "rows" in infl else flagged
    info = {"n_dropped": int(drop.size), "dropped": flagged.tolist(), "threshold": infl.attrs["threshold"],
            "first": None, "p_value": np.nan, "n_significant": 0, "summary": ""}
    table.attrs["without_influential"] = info
    if not drop.size:
        return
    keep = candidates.index.difference(drop, sort=False)
    sub = {k: (v.loc[keep] if isinstance(v, pd.Series) else v) for k, v in kwargs.items()}
    res = residual.loc[keep]
    try:
        second = trace(res, candidates.loc[keep], influence=False, **sub)
    except ValueError as err:
        info["summary"] = f"without the {drop.size} influential row(s): not computed ({err})"
        table.attrs["summary"] += " " + info["summary"][0].upper() + info["summary"][1:] + "."
        return
    first = second.index[0]
    info.update(first=first, p_value=float(second["p_value"].iloc[0]), n_significant=second.attrs["n_significant"],
                summary=second.attrs["summary"])
    table["p_without_influential"] = second["p_value"].reindex(table.index).to_numpy()
    same = "the same first candidate" if first == table.index[0] else f"first candidate {first}"
    what = f"{drop.size} row(s) of {flagged.size} influential group(s)" if "rows" in infl else f"{drop.size} influential row(s)"
    table.attrs["summary"] += (f" Without the {what} (Cook's distance > "
                               f"{info['threshold']:.3g}): {same}, p = {info['p_value']:.3g}, "
                               f"{info['n_significant']} significant.")


def trace(residual, candidates: pd.DataFrame, seed: int = 0, n_permutations: int = 1999, alpha: float = 0.05,
          groups=None, cyclic: bool = False, alias_threshold: float = 0.7, max_missing: float = 0.25,
          max_steps: int | None = None, *, null: str | None = None, order=None, units=None, time=None,
          unit_scheme: str = "exchangeable", time_scheme: str = "block", block_length=None, weights=None,
          studentize: str | None = None, influence: bool = True, cook_threshold: float | None = None,
          influence_by=None, classes=None) -> pd.DataFrame:
    """Rank candidate explanations of a residual by the share of its variance each explains (by a likelihood
    ratio where rows of several classes have their own variances), with family-wise permutation p-values under
    a null that respects the dependence between rows.

    Method: forward stepwise selection, each step a max-statistic permutation test (Westfall & Young 1993) on
    the residual of the model so far (Freedman & Lane 1983): every remaining candidate is orthogonalised
    against the base model and the selected ones, its statistic is the partial R² of the current residual on
    it, and the null distribution of the *largest* statistic comes from rearranging the current residual by
    the `null` scheme; the best candidate enters if its p-value ≤ `alpha`. With `classes` (rows of a few kinds,
    each with its own variance: the gauge types), the statistic is twice the log likelihood ratio of the normal
    model with one variance per class, Σ_c n_c log(RSS0_c / RSS1_c), at the weighted fit: an effect in one class
    inflates that class's variance, so on rows studentised by class its partial R² stays near or below the
    class's share of the rows (at most that share where the base model holds the class means), while the ratio
    (about −n_c log(1 − R²_c) for a candidate on class c alone) grows with the share R²_c it explains within the
    class. With one class the two are monotone in each other (the same ranks and p-values). p-values are
    monotone over the steps, and the first step is a level-`alpha` test of "no candidate explains anything" (exact for
    exchangeable rows and rotations, approximate for blocks). A near-copy of a selected candidate is credited
    only with what is left beyond it.

    Nulls (`null`; by default from the old keywords: ``cyclic`` → rotation, `groups` → within, else
    exchangeable; `wlppm.validation.nulls` has the rules):
      - ``exchangeable`` / ``within``: uniform permutations (within `groups`): independent rows;
      - ``rotation``: each group a closed lap in `order` (stations, profile points), rotated at random: a
        smooth hidden field along the lap;
      - ``phase``: each group a closed lap in `order`: random phases of its Fourier coefficients (its
        periodogram kept): a smooth Gaussian field along the lap, without the rotation's floor of 1/rows;
      - ``block``: each group an ordered open line in `order` (epochs, intervals, distance): circular block
        permutations, blocks from the residual's autocorrelation (`nulls.block_length`) or `block_length`:
        a smooth hidden series in time, an AR process along a line;
      - ``spectral``: each group an ordered open line in `order`: random sign flips of its DCT coefficients
        (the line's own power spectrum kept, no block length; short lines reach small p-values);
      - ``panel``: `units` × `time` rows (station × epoch): whole units moved (`unit_scheme` exchangeable,
        rotation or block, in `order`, within `groups`) and the epochs by one circular block permutation for
        all units (`time_scheme` "block") or one set of DCT sign flips for all units ("spectral"): a hidden
        field over the units and a hidden series in time at once;
      - ``cluster``: rows in clusters `units` (the gauges of a station) sharing a hidden value: whole clusters
        permuted within `groups` among clusters of equal size, rows shuffled within clusters (a candidate
        constant within clusters is tested against the clusters, one varying within them against the
        within-cluster shuffles).
    A scheme with at most `n_permutations` arrangements is enumerated: exact p-values.

    Parameters (per-row ones: a Series on the candidates' index, a column name of `candidates` or an array)
    ----------
    residual : data − model (any unit). candidates : DataFrame, one column per candidate (booleans and
        two-level labels become 0/1 indicators). groups : the base model is one mean per group (a difference
        between groups is not tested: ``attrs['between_group_share']``); schemes act within groups.
    order, units, time : position along the line or lap, unit label, time, as the scheme needs.
    weights : inverse variance per row (weighted least squares; the studentised residual is rearranged);
        ``studentize='groups'`` (or ``'classes'``) weights each group (class) by 1 / its residual variance
        instead.
    classes : per-row class with its own variance (the class likelihood-ratio statistic above), with `weights`
        (the classes' inverse variances) or ``studentize='classes'``; each class needs at least 3 rows.
    influence : leverage and Cook's distance of the selected model (of the base and the first-ranked
        candidate when nothing is selected), per row or per `influence_by` group (``attrs['influence']``);
        rows above `cook_threshold` (default 4/n, or 4/groups) are dropped for a second trace
        (``attrs['without_influential']``, column ``p_without_influential``, a sentence in the summary).
    alias_threshold : a significant candidate correlating above this |r| with others (after the base model)
        is reported with them as not separable in this data (``attrs['alias_sets']``).
    max_missing : candidates missing in more than this share of the rows are excluded; the other rows with a
        missing candidate are left out (``attrs['n']`` rows are used).

    Returns the table of `TRACE_COLUMNS` indexed by candidate, in rank order (see there), with ``attrs``.
    """
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if int(n_permutations) < 1:
        raise ValueError(f"n_permutations must be a positive integer, got {n_permutations}")
    scheme = _scheme(null, groups, cyclic)
    per_row = {"groups": groups, "order": order, "units": units, "time": time, "weights": weights,
               "influence_by": influence_by, "classes": classes}
    r, weighting = _setup(residual, candidates, scheme, max_missing, studentize, per_row)
    base = _base_model(r)
    nul = make_null(scheme, r.codes, base.e, length=block_length, panel=r.panel, unit_scheme=unit_scheme,
                    time_scheme=time_scheme, clusters=r.clusters)
    table = _rank(r, base, nul, int(seed), int(n_permutations), alpha, max_steps, alias_threshold, cook_threshold)
    table.attrs.update(grouped=groups is not None, cyclic=scheme == "rotation", null=scheme, weighting=weighting)
    if influence:
        kwargs = dict(seed=seed, n_permutations=n_permutations, alpha=alpha, alias_threshold=alias_threshold,
                      max_missing=max_missing, max_steps=max_steps, null=scheme, unit_scheme=unit_scheme,
                      time_scheme=time_scheme, block_length=block_length, studentize=studentize,
                      cook_threshold=cook_threshold,
                      **{k: r.aligned[k] for k in per_row})
        _without_influential(table, table.attrs["influence"], _as_series(residual, "residual", candidates.index),
                             candidates, kwargs)
    return table


def _setup(residual, candidates, scheme: str, max_missing: float, studentize, per_row: dict):
    """Steps 1-3: the rows used, laid out for the null, with their weights."""
    r = _layout(_prepare(residual, candidates, max_missing, per_row), scheme)
    weighting = _weights(r, studentize)
    n = len(r.labels)
    if n < 4:
        raise ValueError(f"only {n} row(s) have a finite residual and every usable candidate; trace needs at least 4")
    if scheme in ("rotation", "phase", "block", "spectral", "panel") and n < r.n_finite:
        r.messages.append(f"{scheme}: {r.n_finite - n} row(s) with a finite residual left out, so the lines are "
                          "rearranged without them")
    if scheme in ("rotation", "phase") and np.bincount(r.codes).min() < 4:
        raise ValueError("cyclic: every group needs at least 4 rows round its lap")
    return r, weighting


def _class_codes(r: _Rows):
    """Codes and levels of `classes` on the rows used."""
    return pd.factorize(r.aligned["classes"].loc[r.labels].to_numpy())


def _classes(r: _Rows) -> list | None:
    """Row indices of each class of `classes` on the rows used (None without classes)."""
    if r.aligned.get("classes") is None:
        return None
    codes, levels = _class_codes(r)
    counts = np.bincount(codes, minlength=len(levels))
    if counts.min() < 3:
        raise ValueError(f"classes: every class needs at least 3 rows used; {levels[counts.argmin()]!r} has "
                         f"{counts.min()}")
    return [np.flatnonzero(codes == k) for k in range(len(levels))]


def _rank(r: _Rows, base: _Base, nul: Null, seed: int, n_permutations: int, alpha: float, max_steps,
          alias_threshold: float, cook_threshold) -> pd.DataFrame:
    """Steps 5-9: selection under the null, coefficients, aliases, influence, the ranked table and its attrs."""
    n, names = len(r.labels), base.names
    arrangements, exact = _null_chunks(nul, seed, n_permutations, n)
    scale = np.sum(base.Xw**2, axis=0)
    cls = _classes(r)
    out, selected, collinear, Q = _select(base.Xw, scale, base.Q, base.e, arrangements, exact, n_permutations,
                                             alpha, max_steps, names, cls)
    ys = r.s * r.y
    coef, partial_r = _coefficients(base.Q, base.Xs, ys, selected)
    Xn = base.Xw / np.sqrt(scale)[None, :]
    corr = Xn.T @ Xn  # correlations after the base model (cosines of the centred, weighted columns)
    marginal = _cos(base.Xw, base.e[:, None]) ** 2 if names else np.array([])
    std_coef = coef * np.sqrt(scale / n) / np.sqrt(base.ss_tot / n)
    significant = [j for j in selected if out["p_value"][j] <= alpha]
    sets = _alias_sets(corr, base.Q, base.Xs, ys, selected, significant, names, alias_threshold)
    table = _table(names, out, selected, collinear, coef, partial_r, marginal, std_coef, corr, sets, r.notes,
                   alpha, alias_threshold)
    k0 = Q.shape[1]  # the columns of the selected model are orthonormal (`_select`)
    if not selected and names:  # influence of the model with the first-ranked candidate
        Q = np.column_stack([base.Q, Xn[:, names.index(table.index[0])]])
        k0 = base.Q.shape[1]
    by = None if r.aligned.get("influence_by") is None else r.aligned["influence_by"].loc[r.labels].to_numpy()
    infl = _influence(Q, _residualise(ys[:, None], Q, k0)[:, 0], r.labels, cook_threshold, by)
    size = 10.0 ** -nul.log10_size
    table.attrs.update(
        alpha=alpha, n=n, n_permutations=n_permutations, seed=seed, n_significant=int(table["significant"].sum()),
        summary=_summary(table, alpha, sets, r.messages, len(names)), messages=r.messages,
        residual_mean=float(np.average(r.y, weights=r.s**2)), residual_sd=float(np.sqrt(base.ss_tot / np.sum(r.s**2))),
        between_group_share=1.0 - base.ss_tot / base.ss_total if base.ss_total > 0 else 0.0,
        null_description=nul.description, exact=exact,
        statistic="partial R²" if cls is None else "class likelihood ratio",
        min_p_value=size if exact else max(1.0 / (1 + n_permutations), size),
        n_candidates=len(names), alias_sets=sets, influence=infl,
    )
    return table


def holm(p_values) -> pd.Series:
    """Holm (1979) step-down adjusted p-values across several traces (e.g. one per observable of a data set):
    sorted ascending, p̃_(i) = max_{j ≤ i} min(1, (m − j + 1) p_(j)). Rejecting where p̃ ≤ alpha keeps the
    chance of any false report over all m traces ≤ alpha under any dependence between them, which each
    trace's own family-wise p-value (one observable) does not. `p_values`: a mapping or Series, NaN left out."""
    p = pd.Series(p_values, dtype=float)
    ok = p.dropna().sort_values(kind="stable")
    m = len(ok)
    adj = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * ok.to_numpy())) if m else np.array([])
    return pd.Series(adj, index=ok.index).reindex(p.index)
