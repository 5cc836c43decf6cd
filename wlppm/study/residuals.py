"""The residuals study and the ``residuals`` command: the error of a model run on every observable of a data
folder (`wlppm.study.observables`) and the candidate explanations of each residual ranked by `wlppm.validation.trace`.

    python -m wlppm residuals DATA_DIR [--observable NAME] [--json] [--close]

With ``--close`` each observable's significant causes get the best-supported correction (`close_traced`) and
its error before and after on held-out rows is printed.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from wlppm import data
from wlppm.study import tracing_plan as plan
from wlppm.study.observables import (NULLS, OBSERVABLE_FILES, OBSERVABLE_NULL, OBSERVABLE_UNITS, OBSERVABLES,
                                     nominal_run, observable_builder, rows_used)
from wlppm.study.report import typeset
from wlppm.study.tracing_plan import NULL_SCHEMES
from wlppm.validation import TRACE_COLUMNS, LoopClosure, error_table, fit_correction, trace
from wlppm.validation.correction import FAMILIES


#: the sign conventions of the error table and of the residual `trace` explains
SIGN_CONVENTION = ("bias = mean(prediction - data), so bias < 0 is an under-prediction; "
                   "residual = data - prediction (what the candidates explain)")


def residual_report(d, observable: str, run=None, *, seed: int = 0, n_permutations: int = 1999,
                    alpha: float = 0.05, null: str | None = None, candidates: str = "systematic",
                    influence: bool = True) -> dict:
    """Error table of the run against the folder's data and the traced candidates of `observable`'s residual.

    ``null``: None (default) for the observable's documented null (`tracing_plan.NULL_SCHEMES`: rotation round
    a lap, blocks in time, the panel null, studentised rows), or one of the older `NULLS` (lap, wheel_path,
    exchangeable). ``candidates``: "systematic" (default: the candidate set built by rule,
    `tracing_plan.systematic_candidates`) or "basic" (the builder's columns only).
    Returns ``{"observable", "unit", "null", "series" (the file and its provenance status), "scheme" (the
    documented scheme as a dict, or None), "errors": DataFrame, "trace": DataFrame, "summary": str, "frame":
    DataFrame, "rows": str, "n_candidates", "catalogue", "traced": DataFrame}`` (frame: data, predicted,
    residual and the builder's candidates, row by row; traced: the residual that was traced, as ``residual``,
    beside the candidate set it was traced on; rows: which rows are compared, `rows_used`; catalogue: what each
    systematic candidate was built from, `build_candidates`).
    """
    if candidates not in ("systematic", "basic"):
        raise ValueError(f"candidates={candidates!r}: expected 'systematic' or 'basic'")
    if null is not None and null not in NULLS:
        raise ValueError(f"null={null!r}: expected None (the documented scheme) or one of {', '.join(NULLS)}")
    run = nominal_run(d) if run is None else run
    values, predicted, cand = observable_builder(observable)(d, run)
    residual = values - predicted
    errors = error_table(values, nominal=predicted)
    scheme = NULL_SCHEMES.get(observable) if null is None else None
    if scheme is None:
        null = OBSERVABLE_NULL.get(observable, "exchangeable") if null is None else null
        traced_cand = plan.systematic_candidates(cand, observable) if candidates == "systematic" else cand
        groups = None if null == "exchangeable" else pd.Series(cand.index.get_level_values("wheel_path"), index=cand.index)
        traced_res = residual
        traced = trace(traced_res, traced_cand, seed=seed, n_permutations=n_permutations, alpha=alpha,
                       influence=influence, groups=groups, cyclic=null == "lap")
    else:
        null = scheme.scheme
        traced, traced_res, traced_cand = plan.trace_observable(
            residual, cand, observable, systematic=candidates == "systematic", seed=seed,
            n_permutations=n_permutations, alpha=alpha, influence=influence)
    frame = pd.DataFrame({"data": values, "predicted": predicted, "residual": residual}).join(cand)
    file = OBSERVABLE_FILES[observable]
    return {"observable": observable, "unit": OBSERVABLE_UNITS[observable], "null": null,
            "series": f"{file} ({d.label(file)})", "scheme": None if scheme is None else scheme.as_dict(),
            "errors": errors, "trace": traced,
            "summary": traced.attrs["summary"], "frame": frame, "rows": rows_used(d, observable, traced.attrs["n"]),
            "n_candidates": int(traced.attrs["n_candidates"]), "catalogue": traced_cand.attrs.get("catalogue"),
            "traced": traced_cand.assign(residual=traced_res)}


#: the second stage draws enough arrangements that one draw, 1/(draws + 1), is this fraction of the corrected
#: level alpha/m: at a true p of half that level a Monte Carlo p-value is then below it in ~97 % of runs
SECOND_STAGE_RESOLUTION = 10


def residual_reports(d, run=None, observables=None, second_stage: bool = True, **kwargs) -> dict:
    """`residual_report` for every observable (default: all of `OBSERVABLES`); one whose data or sub-model is
    missing gets ``{"skipped": reason}``. Keyword arguments go to `residual_report`.

    The family-wise correction across observables: each trace's p-values hold the error rate of its own
    observable (a max-statistic over its candidates); over the m observables traced, Bonferroni,
    ``p_all_observables = min(1, m p)`` (column of each trace; ``significant_all_observables`` at alpha), keeps
    the chance of any false report over every candidate of every observable ≤ alpha under any dependence
    between them. Each report gets ``family = {"method", "n_observables", "n_candidates", "second_stage"}``, the
    candidates counted over all observables.

    ``second_stage``: Monte Carlo p-values cannot go below 1/(draws + 1), and the correction asks for alpha/m
    (999 draws, m = 8, alpha = 0.01: only an observed statistic above every draw passes). So an observable
    whose smallest p-value is at most alpha after the first stage is traced again with fresh draws (another
    seed), `SECOND_STAGE_RESOLUTION` m / alpha − 1 of them, and reports that trace (`second_stage_trace`)."""
    run = nominal_run(d) if run is None else run
    out = {}
    for name in observables or OBSERVABLES:
        try:
            out[name] = residual_report(d, name, run, **kwargs)
        except ValueError as err:
            out[name] = {"observable": name, "skipped": str(err)}
    alpha = kwargs.get("alpha", 0.05)
    staged = None
    if second_stage:
        retrace = lambda name, **again: residual_report(d, name, run, **{**kwargs, **again})
        staged = second_stage_trace(out, retrace, alpha=alpha, n_permutations=kwargs.get("n_permutations", 1999),
                                    seed=kwargs.get("seed", 0))
    family_wise(out, alpha)["second_stage"] = staged
    return out


def second_stage_trace(reports: dict, retrace, *, alpha: float, n_permutations: int, seed: int = 0) -> dict | None:
    """The second stage of `residual_reports`, in place: each traced observable of `reports` whose smallest
    Monte Carlo p-value is at most `alpha` (after `n_permutations` draws with `seed`) is replaced by
    ``retrace(name, seed=, n_permutations=)`` with `SECOND_STAGE_RESOLUTION` m / alpha − 1 fresh draws (m the
    observables traced; nothing is done when the first stage drew that many). The new report keeps the first
    stage as ``first_stage = {"n_permutations", "seed", "p_value"}``.

    The reported p-value is p₂ if p₁ ≤ alpha, else p₁, with independent draws in the two stages, so under the
    null, for a level t ≤ alpha, P(p ≤ t) = P(p₁ ≤ alpha, p₂ ≤ t) ≤ P(p₂ ≤ t) ≤ t, and for t > alpha,
    P(p ≤ t) ≤ P(p₁ ≤ alpha) + P(alpha < p₁ ≤ t) = P(p₁ ≤ t) ≤ t: a valid p-value at every level, so the
    Bonferroni correction over the observables keeps its level. Returns ``{"n_permutations", "seed",
    "observables"}`` (those traced again), or None when no second stage was needed."""
    done = {k: r for k, r in reports.items() if "skipped" not in r}
    need = int(np.ceil(SECOND_STAGE_RESOLUTION * len(done) / alpha)) - 1
    if not done or need <= n_permutations:
        return None
    seed2 = int(np.random.SeedSequence([int(seed), 2]).generate_state(1)[0])
    staged = []
    for name, r in done.items():
        t = r["trace"]
        if t.attrs["exact"] or not t["p_value"].min() <= alpha:
            continue
        reports[name] = retrace(name, seed=seed2, n_permutations=need)
        reports[name]["first_stage"] = {"n_permutations": int(n_permutations), "seed": int(seed),
                                        "p_value": float(t["p_value"].min())}
        staged.append(name)
    return {"n_permutations": need, "seed": seed2, "observables": staged}


def family_wise(reports: dict, alpha: float) -> dict:
    """Add the correction over every observable of `reports` (see `residual_reports`) in place; returns the
    family: method, number of observables traced, candidates counted over all of them."""
    done = [r for r in reports.values() if "skipped" not in r]
    m = len(done)
    family = {"method": f"Bonferroni over {m} observables of each observable's family-wise p-value",
              "n_observables": m, "n_candidates": int(sum(r["n_candidates"] for r in done)), "alpha": alpha}
    for r in done:
        t = r["trace"]
        t["p_value_all_observables"] = np.minimum(1.0, m * t["p_value"])
        t["significant_all_observables"] = t["significant"] & (t["p_value_all_observables"] <= alpha)
        r["family"] = family
    return family


def named_over_observables(reports: dict) -> dict:
    """What `reports` (`residual_reports`) name over every observable traced: each candidate significant after
    the correction over the observables (`family_wise`), with its own and its corrected p-value, and the
    smallest corrected p-value of all (the first-ranked candidate of some observable), named or not.
    Returns ``{"method", "n_observables", "alpha", "named": [{observable, candidate, p_value,
    p_value_all_observables}], "smallest": {...} or None}``."""
    done = {k: r for k, r in reports.items() if "skipped" not in r}
    family = next((r["family"] for r in done.values() if "family" in r), None)
    if family is None:
        raise ValueError("named_over_observables needs the reports of residual_reports (with their family)")
    row = lambda o, c, t: {"observable": o, "candidate": str(c), "p_value": float(t.at[c, "p_value"]),
                           "p_value_all_observables": float(t.at[c, "p_value_all_observables"])}
    named = [row(o, c, r["trace"]) for o, r in done.items()
             for c in r["trace"].index[r["trace"]["significant_all_observables"].astype(bool)]]
    firsts = [row(o, r["trace"].index[0], r["trace"]) for o, r in done.items() if len(r["trace"])]
    smallest = min(firsts, key=lambda x: x["p_value_all_observables"]) if firsts else None
    return {"method": family["method"], "n_observables": family["n_observables"], "alpha": family["alpha"],
            "named": named, "smallest": smallest}


def format_over_observables(summary: dict) -> str:
    """`named_over_observables` as text: the causes named over every observable, or the smallest p if none."""
    m, alpha = summary["n_observables"], summary["alpha"]
    head = f"== over every observable traced ({summary['method']}, alpha {alpha:g})"
    fmt = lambda x: (f"{x['observable']}: {x['candidate']} (p = {x['p_value']:.3g} in its observable, "
                     f"{x['p_value_all_observables']:.3g} over the {m})")
    if summary["named"]:
        return "\n".join([head] + ["named: " + fmt(x) for x in summary["named"]]) + "\n"
    low = summary["smallest"]
    return (f"{head}\nnothing named over the {m} observables at alpha {alpha:g}"
            + (f"; the smallest: {fmt(low)}" if low else "") + "\n")


def close_traced(d, observable: str, run=None, candidates=None, *, report: dict | None = None,
                 alpha: float = 0.05, seed: int = 0, n_folds: int = 5, n_boot: int = 200,
                 families=None, **report_kwargs) -> LoopClosure:
    """The generic "add the effect" step: a correction for `observable` fitted on the traced candidates and
    scored on held-out rows (`wlppm.validation.fit_correction`: family linear, power, step, hinge or monotone
    spline, or none, by grouped cross-validation; the rows held out in whole groups of
    `tracing_plan.NULL_SCHEMES[observable].holdout`, segments of a lap, epochs or stations).

    The residual corrected is the one `trace` explained (about the base model: each wheel path's mean, and
    for a panel each wheel path's mean at each epoch), so the error before and after measures the traced
    part, not a bias. ``candidates``: names of candidates (columns of the report's ``traced`` table);
    default: the significant ones of the trace (the selected member of an alias set), none → the record says
    so and after = before. ``report``: a `residual_report` already made (else one is made with
    `report_kwargs`). Returns a `LoopClosure` with the fitted ``form`` and its ``uncertainty``
    (`close_traced_correction` returns the `Correction` too)."""
    return close_traced_correction(d, observable, run, candidates, report=report, alpha=alpha, seed=seed,
                                   n_folds=n_folds, n_boot=n_boot, families=families, **report_kwargs)[0]


def close_traced_correction(d, observable: str, run=None, candidates=None, *, report: dict | None = None,
                            alpha: float = 0.05, seed: int = 0, n_folds: int = 5, n_boot: int = 200,
                            families=None, **report_kwargs):
    """`close_traced` returning (LoopClosure, Correction or None when there is nothing to add, the report)."""
    rep = report if report is not None else residual_report(d, observable, run, alpha=alpha, seed=seed, **report_kwargs)
    if "skipped" in rep:
        raise ValueError(f"observable {observable!r}: {rep['skipped']}")
    t, traced = rep["trace"], rep["traced"]
    if candidates is None:
        sig = "significant_all_observables" if "significant_all_observables" in t.columns else "significant"
        candidates = list(t.index[t[sig]])
    elif isinstance(candidates, str):
        candidates = [candidates]
    missing = [c for c in candidates if c not in traced.columns]
    if missing:
        raise ValueError(f"close_traced: {missing} are not candidates of {observable!r}")
    scheme = NULL_SCHEMES.get(observable)
    y = about_base(traced["residual"], rep)
    groups = plan.holdout_groups(scheme, traced.index) if scheme is not None else np.arange(len(y))
    rmse = float(np.sqrt(np.nanmean(y.to_numpy() ** 2)))
    unit = rep["unit"]
    if not candidates:
        rec = LoopClosure("residuals", observable, "rmse (held-out)", unit, rmse, rmse,
                          "nothing traced at alpha: no correction added", "nominal", "nominal",
                          form="none (no significant cause)", uncertainty="")
        return rec, None, rep
    fam = tuple(f for f in (families or FAMILIES) if f != "constant")  # the base model already has the means
    cor = fit_correction(y, traced[candidates], groups, families=fam, n_folds=n_folds, n_boot=n_boot, seed=seed)
    return cor.as_loop_closure("residuals", observable, unit), cor, rep


def about_base(values: pd.Series, report: dict) -> pd.Series:
    """`values` on the rows of `report`'s trace, about the base model that trace used, which `close_traced`
    corrects from: centred in the cells its documented scheme centres in (a two-way panel), else less each wheel
    path's mean (less the mean under the exchangeable null): the part of the residual a correction is fitted to,
    or of an effect it could remove. A panel traced under one of the older `NULLS` was not centred, so it is
    taken about its wheel paths' means as that trace's base model was."""
    levels = (report.get("scheme") or {}).get("demean")
    v = values.reindex(report["traced"].index)
    if levels:
        return plan.demean(v, levels)  # idempotent: the traced residual was centred so already
    if report["null"] != "exchangeable":
        return v - v.groupby(level="wheel_path").transform("mean")
    return v - v.mean()


def overview(reports: dict) -> pd.DataFrame:
    """One row per observable of `residual_reports`: error of the nominal model, the first-ranked candidate,
    its share of the residual variance and family-wise p-value, and the number of significant candidates."""
    rows = []
    for name, rep in reports.items():
        if "skipped" in rep:
            rows.append({"observable": name, "status": "skipped: " + rep["skipped"]})
            continue
        e, t = rep["errors"].iloc[0], rep["trace"]
        rows.append({"observable": name, "unit": rep["unit"], "n": int(e["n"]), "rmse": e["rmse"], "bias": e["bias"],
                     "first_candidate": t.index[0], "share": t["share"].iloc[0], "p_value": t["p_value"].iloc[0],
                     "n_significant": t.attrs["n_significant"], "null": rep["null"], "status": "ok"})
    return pd.DataFrame(rows).set_index("observable")


def plot_trace(d, report: dict, candidate: str | None = None, ax=None):
    """Residual of an observable against a candidate (default: the first-ranked), per wheel path, with the
    line of the traced coefficient. The legend carries the provenance label of the data."""
    name = report["observable"]
    t = report["trace"]
    candidate = t.index[0] if candidate is None else candidate
    frame = report["traced"]  # the residual as traced beside every candidate of the set (shapes, products too)
    if ax is None:
        import matplotlib.pyplot as plt  # here, not at the top: the command never plots (1-2 s of imports)

        _, ax = plt.subplots(figsize=(6.4, 4.0))
    label = d.label(OBSERVABLE_FILES[name])
    paths = frame.index.get_level_values("wheel_path")
    binary = frame[candidate].nunique() <= 2  # an indicator: spread the points sideways to show them all
    for k, wp in enumerate(pd.unique(paths)):
        f = frame[paths == wp]
        x = f[candidate] + ((k - 0.5) * 0.1 if binary else 0.0)
        ax.plot(x, f["residual"], "o", ms=4, alpha=0.7, label=f"{wp} wheel path ({label})")
    x = np.linspace(frame[candidate].min(), frame[candidate].max(), 50)
    coef = t.at[candidate, "coefficient"]
    xm, ym = frame[candidate].mean(), frame["residual"].mean()
    ax.plot(x, ym + coef * (x - xm), "k-", lw=1.5,
            label=typeset(f"traced: {coef:.3g} {report['unit']} per unit, {t.at[candidate, 'share']:.0%} of the "
                          "variance"))
    ax.set_xlabel(candidate)
    ax.set_ylabel(f"residual, data − nominal model ({report['unit']})")
    ax.legend(fontsize=8)
    return ax


def add_arguments(parser) -> None:
    parser.add_argument("data_dir", help="data folder in the CAPTIF contract (see data/captif/README.md)")
    parser.add_argument("--observable", choices=list(OBSERVABLES), action="append",
                        help="observable to analyse (repeatable; default: every one the data and the model have)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of tables")
    parser.add_argument("--seed", type=int, default=0, help="seed of the permutations (default 0)")
    parser.add_argument("--permutations", type=int, default=1999, help="number of permutations (default 1999)")
    parser.add_argument("--alpha", type=float, default=0.05, help="family-wise significance level (default 0.05)")
    parser.add_argument("--wide", action="store_true",
                        help="every column of the ranked candidates (coefficients, aliases, notes)")
    parser.add_argument("--null", choices=NULLS, default=None,
                        help="override the documented null of each observable (wlppm.study.tracing_plan."
                             "NULL_SCHEMES, shown in --json): lap = random rotations round each wheel path, "
                             "wheel_path = permutations within a path, exchangeable = plain permutations")
    parser.add_argument("--candidates", choices=("systematic", "basic"), default="systematic",
                        help="candidate set: systematic (built by rule, default) or basic (the builders' columns)")
    parser.add_argument("--close", action="store_true",
                        help="add the best-supported correction for the significant causes of each observable "
                             "(family by grouped cross-validation) and print its error before and after on "
                             "held-out rows")


def run_cli(args) -> int:
    d = data.load(args.data_dir)
    out = residual_reports(d, observables=args.observable, seed=args.seed, n_permutations=args.permutations,
                           alpha=args.alpha, null=args.null, candidates=getattr(args, "candidates", "systematic"))
    failed = [f"{name}: {rep['skipped']}" for name, rep in out.items() if "skipped" in rep]
    if args.observable and failed:  # asked for explicitly: an error, not a silent skip
        raise SystemExit("error: " + "; ".join(failed))
    closed = {}
    if getattr(args, "close", False):
        closed = {name: close_traced_correction(d, name, report=rep, alpha=args.alpha, seed=args.seed)[:2]
                  for name, rep in out.items() if "skipped" not in rep}
    if args.json:
        doc = {"data_dir": str(d.path), "alpha": args.alpha, "n_permutations": args.permutations, "seed": args.seed,
               "family": next((r["family"] for r in out.values() if "family" in r), None)}
        if doc["family"] is not None:
            doc["over_observables"] = named_over_observables(out)
        for name, rep in out.items():
            if "skipped" in rep:
                doc[name] = rep
                continue
            t = rep["trace"].reset_index()
            if rep.get("catalogue") is not None:  # what each candidate is built from (the rule's sources)
                t.insert(1, "built_from", t["candidate"].map(rep["catalogue"]["sources"]).fillna(t["candidate"]))
            doc[name] = {"unit": rep["unit"], "null": rep["null"], "null_scheme": rep["scheme"],
                         "null_description": rep["trace"].attrs["null_description"],
                         "n_candidates": rep["n_candidates"], "summary": rep["summary"], "n": rep["trace"].attrs["n"],
                         "rows": rep["rows"], "series": rep["series"], "sign_convention": SIGN_CONVENTION,
                         "without_influential": _jsonable(rep["trace"].attrs["without_influential"]),
                         "first_stage": rep.get("first_stage"),
                         "errors": json.loads(rep["errors"].reset_index().to_json(orient="records")),
                         "trace": json.loads(t.to_json(orient="records"))}
            if name in closed:
                rec, cor = closed[name]
                doc[name]["close"] = {**rec.as_dict(), "correction": None if cor is None else _jsonable(cor.as_dict())}
        print(json.dumps(doc, indent=2))
        return 0
    for name, rep in out.items():
        print(f"== {name}")
        print(f"skipped: {rep['skipped']}\n" if "skipped" in rep else format_report(rep, wide=args.wide))
        if name in closed:
            print(format_closure(*closed[name]))
    if any("skipped" not in r for r in out.values()):
        print(format_over_observables(named_over_observables(out)))
    return 0


def _jsonable(obj):
    """`obj` with numpy scalars, tuples and NaN made JSON-friendly."""
    return json.loads(pd.Series([obj]).to_json(orient="values", default_handler=str))[0]


def format_closure(rec: LoopClosure, cor) -> str:
    """One closing of the loop as text: the error before and after on held-out rows, the form and its
    uncertainty."""
    lines = [f"close: {rec.effect}", f"  held-out rmse ({rec.unit}) before {rec.before:.4g}, after {rec.after:.4g} "
             f"({(1 - rec.after / rec.before) if rec.before else 0:.0%} less)", f"  form: {rec.form}"]
    if rec.uncertainty:
        lines.append(f"  uncertainty: {rec.uncertainty}")
    if cor is not None:
        lines.append(f"  families chosen on the held-out folds: {', '.join(cor.held_out_families)}; "
                     f"change within noise: {cor.within_noise}")
    return "\n".join(lines) + "\n"


def format_report(rep: dict, wide: bool = False) -> str:
    """`residual_report` as text: rows used, sign convention, error table, ranked candidates (compact: share,
    p-value; `wide`: every column), a line on excluded candidates and the aliases of the significant ones."""
    t = rep["trace"]
    used, excluded = t[t["share"].notna()], t[t["share"].isna()]
    cols = list(TRACE_COLUMNS[1:]) if wide else ["share", "marginal_share", "std_coefficient", "p_value", "significant"]
    cols += [c for c in ("p_value_all_observables",) if c in t.columns]
    if not wide:
        used = used.head(15)
    family = rep.get("family")
    lines = [f"rows: {rep['rows']}", f"data: {rep['series']}", f"sign: {SIGN_CONVENTION}",
             f"\nerror of the nominal model ({rep['unit']}):",
             rep["errors"].to_string(float_format=lambda v: f"{v:.4g}"),
             f"\nnull: {t.attrs['null_description']}" + (f" ({rep['scheme']['why']})" if rep.get("scheme") else ""),
             f"candidates: {rep.get('n_candidates', t.attrs['n_candidates'])} in this observable's family"
             + (f"; {family['n_candidates']} over the {family['n_observables']} observables traced "
                f"(p_value_all_observables: {family['method']})" if family else ""),
             f"\ncandidates ranked ({t.attrs['n_permutations']} draws, null: {rep['null']}"
             + ("" if wide else ", first 15") + "):"]
    if rep.get("first_stage"):
        fs = rep["first_stage"]
        lines.insert(-1, f"second stage: p = {fs['p_value']:.3g} after {fs['n_permutations']} draws, so traced "
                         f"again with {t.attrs['n_permutations']} fresh draws (seed {t.attrs['seed']})")
    with pd.option_context("display.width", 250 if wide else 100, "display.max_columns", 20, "display.max_colwidth", 80):
        lines.append((t if wide else used)[cols].to_string(float_format=lambda v: f"{v:.3g}"))
    if not wide:
        if len(excluded):
            lines.append("excluded: " + "; ".join(f"{c} ({str(why).removeprefix('excluded: ')})"
                                                  for c, why in excluded["note"].items()))
        if t.attrs.get("grouped"):
            lines.append(f"between wheel paths (the base model, not tested): "
                         f"{t.attrs['between_group_share']:.3g} of the residual variance")
        aliased = used[used["significant"] & (used["aliases"] != "")]
        lines += [f"aliases of {c}: {a}" for c, a in aliased["aliases"].items()]
    lines.append(f"\n{rep['summary']}\n")
    return "\n".join(lines)
