"""Blind rates of the residual tracer (issue 10): folders with one effect the package does not know
(`wlppm.study.blind`), traced by `residual_reports`, scored against the truth kept outside the folder.
Prints the rate table (hit without a wrong cause, wrong cause, decoy named, no-effect clean) with 95 %
Clopper-Pearson intervals against the issue's thresholds, the rates per kind, and the wall time.

    PYTHONPATH=. python benchmarks/blind_rates.py [--seeds 40] [--bases 8] [--none-seeds 40]
                                                  [--damage-seeds 0] [--permutations 999] [--csv out.csv]
                                                  [--oracle] [--close] [--snr 1] [--kinds a,b]
                                                  [--forms further]

``--bases B``: the effect and decoy folders of seed s are made from the no-effect folder of seed s mod B (each
no-effect folder with strain gauges costs a back-calculation); 0 = every seed its own. The no-effect trials
always use their own folder (``--none-tier``, default strains: thickness, suspension and strains observables).
``--damage-seeds K``: also the rut and profile kinds on K full folders (the damage part runs a whole-life model
for each: about a minute each). ``--tier damage``: the quick kinds' effects too are written into full folders
(every observable traced, as on a ``synthesize --effect none`` folder), and the no-effect folders are full.
The table is printed twice: judged on each observable's own p-values, and on the correction over the
observables traced (Bonferroni, the trace's ``p_value_all_observables``). ``--oracle``: each effect folder is also
traced by a trace told the truth (`blind.oracle_trace`: the planted effect as its only candidate, or only the
candidates carrying the carrier), and the hits of the trace are printed per kind beside those of the two told traces.
``--close``: each effect and decoy folder is also closed as ``residuals --close`` closes it (`blind.close_score`), and
the held-out cut is printed per kind beside the cut that removing the planted effect itself gives (on average
about `blind.expected_planted_cut`: 29 % at a signal-to-noise ratio of 1, so the 30 % asked for needs more than
1.02). The folders are closed as ``residuals DIR --close --alpha 0.01`` closes them (at ``--permutations``).
``--forms further``: the effects take the forms of `blind.FURTHER_FORMS` (a bump, a V, a ramp, a logarithm)
instead of `blind.FORMS`, forms the tracer's rates above were not measured on (or a comma-separated list).
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from wlppm.study import blind


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--bases", type=int, default=8)
    ap.add_argument("--none-seeds", type=int, default=40)
    ap.add_argument("--none-tier", default=None, choices=list(blind.TIERS),
                    help="tier of the no-effect folders (default: --tier if given, else strains)")
    ap.add_argument("--tier", default=None, choices=list(blind.TIERS),
                    help="tier of the quick kinds' effect folders (default: each kind's own)")
    ap.add_argument("--damage-seeds", type=int, default=0)
    ap.add_argument("--permutations", type=int, default=999)
    ap.add_argument("--snr", type=float, default=1.0)
    ap.add_argument("--kinds", default=",".join(blind.QUICK_KINDS),
                    help="comma-separated quick kinds (default all; at SNR 3 a thickness effect can take a layer "
                         "below the contract's 20 mm, and the folder is refused on loading)")
    ap.add_argument("--csv", default=None, help="write every trial to this CSV")
    ap.add_argument("--oracle", action="store_true", help="also the hits of a trace told the truth")
    ap.add_argument("--close", action="store_true", help="also the held-out cut of residuals --close")
    ap.add_argument("--forms", default="default",
                    help="forms of the effects: default (blind.FORMS), further (blind.FURTHER_FORMS) or a "
                         "comma-separated list")
    args = ap.parse_args()

    t0 = time.perf_counter()
    forms = {"default": blind.FORMS, "further": blind.FURTHER_FORMS}.get(args.forms, tuple(args.forms.split(",")))
    unknown = sorted(set(forms) - set(blind.FORMS + blind.FURTHER_FORMS))
    if unknown:
        ap.error(f"--forms: {', '.join(unknown)} not among {', '.join(blind.FORMS + blind.FURTHER_FORMS)}")
    kw = dict(n_permutations=args.permutations, snr=args.snr, oracle=args.oracle, close=args.close, forms=forms)
    none_tier = args.none_tier or args.tier or "strains"
    kinds = tuple(args.kinds.split(","))
    unknown = sorted(set(kinds) - set(blind.QUICK_KINDS))
    if unknown:
        ap.error(f"--kinds: {', '.join(unknown)} not among the quick kinds {', '.join(blind.QUICK_KINDS)}")
    trials = [blind.blind_trials(range(args.seeds), kinds, none_seeds=[], bases=args.bases or None,
                                 tier=args.tier, **kw),
              blind.blind_trials([], none_seeds=range(1000, 1000 + args.none_seeds), none_tier=none_tier, **kw)]
    if args.damage_seeds:
        damage = tuple(k for k in blind.KINDS if k not in blind.QUICK_KINDS)
        trials.append(blind.blind_trials(range(2000, 2000 + args.damage_seeds), damage, none_seeds=[], **kw))
        trials.append(blind.blind_trials([], none_seeds=range(2000, 2000 + args.damage_seeds), none_tier="damage",
                                         **kw))
    t = pd.concat(trials, ignore_index=True)
    elapsed = time.perf_counter() - t0
    if args.csv:
        t.to_csv(args.csv, index=False)
    with pd.option_context("display.width", 160, "display.max_colwidth", 60):
        print(f"blind trials: {len(t)} folders, snr {args.snr}, {args.permutations} permutations, "
              f"{args.seeds} seeds x {len(kinds)} quick kinds (bases {args.bases or 'own'}, tier "
              f"{args.tier or 'own'}), {args.none_seeds} no-effect folders ({none_tier}), {args.damage_seeds} "
              f"damage seeds; forms {', '.join(forms)}")
        for over, title in ((False, "each observable's own p-values"),
                            (True, "the correction over the observables traced (Bonferroni)")):
            rates = blind.rate_table(t, by_kind=True, over_observables=over)
            rates["95% interval"] = [f"[{lo:.2f}, {hi:.2f}]" for lo, hi in zip(rates.low, rates.high)]
            print(f"\njudged on {title}:")
            print(rates[["rate", "what", "folders", "count", "value", "95% interval", "required", "meets"]]
                  .to_string(index=False, float_format=lambda v: f"{v:.3f}"))
        if args.oracle:
            b = blind.oracle_table(t)
            for key in ("method", "carrier", "planted"):
                b[key] = blind.share_text(b[key], b.folders, b[f"{key}_low"], b[f"{key}_high"])
            print("\nhits over the observables: the trace, and a trace told the carrier or the planted effect:")
            print(b[["kind", "folders", "method", "carrier", "planted"]].to_string(index=False))
        if args.close:
            c = blind.close_table(t)
            c["reach"] = blind.share_text(c.reach, c.folders, c.reach_low, c.reach_high)
            print(f"\nresiduals --close on the truth's observable: median held-out cut, folders cut by at least "
                  f"{blind.CLOSE_CUT:.0%}, and the same for removing the planted effect itself:")
            print(c[["kind", "folders", "corrected", "median_cut", "reach", "median_cut_planted", "reach_planted"]]
                  .to_string(index=False, float_format=lambda v: f"{v:.3f}"))
        missed = t[(t.kind != "none") & ~t.decoy & ~t.success]
        print("\nmisses (first-ranked candidate, its p, what was named):")
        print(missed[["kind", "carrier", "form", "first_candidate", "first_p", "named"]].to_string(index=False))
    print(f"\nwall time {elapsed:.1f} s")


if __name__ == "__main__":
    main()
