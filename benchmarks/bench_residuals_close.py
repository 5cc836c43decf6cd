"""Time of the full ``python -m wlppm residuals DIR --close`` (every observable: systematic candidates, the
documented nulls, the correction over observables, a correction fitted and scored on held-out rows per
significant cause) on the bundled folder. Target of issue 10: the full command under 30 s on this machine.

1. The command itself, as a user runs it (a subprocess: CPU = user + system time of the process and its
   threads, wall = elapsed), with this code and with the code of a baseline commit (``--baseline``, default
   the commit before the speed-ups; extracted with ``git archive`` into a temporary folder, no worktree),
   back to back in the same conditions, each in its own default BLAS threading. Their ``--json`` outputs are
   compared: the observables whose ranked candidates or p-values differ are named (the null of rut_increment
   changed on purpose after the baseline; nothing else should).
2. Where the time goes, in this process on one model run: the nominal model run (the whole-life loop, made
   once, shared by every variant), the trace on the builders' columns only (``--candidates basic``), the
   plain trace (the command without ``--close``) and the trace with the closing step.

    PYTHONPATH=$PWD python benchmarks/bench_residuals_close.py [DATA_DIR] [--permutations 1999]
        [--baseline COMMIT] [--no-stages]
"""

from __future__ import annotations

import os

# the command's own thread settings (wlppm/__main__.py), before numpy is imported, so the stages below run as
# the command does
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
#: the code before the speed-ups of the closing step, the observables and the BLAS threads
BASELINE = "89c43be"
TARGET_S = 30.0
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def timed(fn):
    t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - t0[0], time.perf_counter() - t0[1]


def run_command(code_dir: Path, data_dir: str, permutations: int) -> tuple[float, float, dict]:
    """(CPU s, wall s, JSON document) of ``python -m wlppm residuals DATA --close --json`` with the package
    in `code_dir`, in a fresh process whose environment has no thread settings of ours (each code's own
    defaults)."""
    env = {k: v for k, v in os.environ.items() if k not in _THREAD_VARS and k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(code_dir)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "wlppm", "residuals", str(Path(data_dir).resolve()), "--close",
                          "--json", "--permutations", str(permutations)], env=env, cwd=code_dir, check=True,
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall, json.loads(out.stdout)


def differing(a: dict, b: dict) -> list[str]:
    """Observables whose selected candidates (in order) or any candidate's p-value differ between two
    ``--json`` documents. The rank order of candidates tied in share is not compared: exactly collinear
    candidates (rut_depth_mm = the sum of the layers' ruts) tie, and rounding, e.g. of another BLAS threading,
    orders them either way."""
    out = []
    for name, rep in a.items():
        if not isinstance(rep, dict) or "trace" not in rep:
            continue
        other = b.get(name, {}).get("trace", [])
        selected = lambda t: [row["candidate"] for row in t if row["selected"]]
        p_values = lambda t: {row["candidate"]: row["p_value"] for row in t}
        if selected(rep["trace"]) != selected(other) or p_values(rep["trace"]) != p_values(other):
            out.append(name)
    return out


def command_times(data_dir: str, permutations: int, baseline: str) -> None:
    with tempfile.TemporaryDirectory(prefix="wlppm-bench-") as tmp:
        base_dir = Path(tmp) / "baseline"
        base_dir.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", baseline], check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", str(base_dir)], input=archive.stdout, check=True)
        cpu_b, wall_b, doc_b = run_command(base_dir, data_dir, permutations)
        cpu_n, wall_n, doc_n = run_command(REPO, data_dir, permutations)
    print(f"full command `python -m wlppm residuals {data_dir} --close --json`, {permutations} permutations, "
          "back to back; CPU s (wall s)")
    print(f"  baseline {baseline}:  {cpu_b:7.1f} ({wall_b:.1f})")
    print(f"  this code:          {cpu_n:7.1f} ({wall_n:.1f})")
    print(f"  ratio this / baseline: {cpu_n / cpu_b:.2f} (CPU), {wall_n / wall_b:.2f} (wall)")
    verdict = "met" if cpu_n < TARGET_S else "NOT met"
    print(f"  target < {TARGET_S:.0f} s: {verdict} ({cpu_n:.1f} s CPU; wall {wall_n:.1f} s on a machine shared "
          f"with other jobs)")
    diff = differing(doc_b, doc_n)
    print("  ranked candidates and p-values differing from the baseline: " + (", ".join(diff) or "none"))


def stage_times(data_dir: str, permutations: int) -> None:
    from wlppm import data
    from wlppm.study import observables, residuals

    d = data.load(data_dir)
    run = observables.nominal_run(d)

    def model_tables():
        for name in ("stations", "suspension", "strains", "rutting", "profiles", "station_response",
                     "granular_candidate"):
            try:
                getattr(run, name)
            except ValueError:
                pass
    _, cpu_model, wall_model = timed(model_tables)

    def reports(candidates="systematic"):
        return residuals.residual_reports(d, run, n_permutations=permutations, candidates=candidates)

    def close():
        out = reports()
        return [residuals.close_traced(d, k, run, report=r) for k, r in out.items() if "skipped" not in r]

    _, cpu_basic, wall_basic = timed(lambda: reports("basic"))
    _, cpu_trace, wall_trace = timed(reports)
    recs, cpu_close, wall_close = timed(close)
    print(f"stages in this process (folder {data_dir}, {permutations} permutations); CPU s (wall s)")
    print(f"  nominal model run (shared, once):        {cpu_model:7.1f} ({wall_model:.1f})")
    print(f"  trace, builders' columns only (basic):   {cpu_basic:7.1f} ({wall_basic:.1f})")
    print(f"  trace, systematic candidates (baseline): {cpu_trace:7.1f} ({wall_trace:.1f})")
    print(f"  trace + close (residuals --close):       {cpu_close:7.1f} ({wall_close:.1f})")
    print(f"  ratio close / plain trace: {cpu_close / cpu_trace:.2f} (CPU), {wall_close / wall_trace:.2f} (wall)")
    print(f"  ratio systematic / basic:  {cpu_trace / cpu_basic:.2f} (CPU)")
    print(f"  model run + trace + close: {cpu_model + cpu_close:.1f} s CPU (the command adds imports and loading)")
    for r in recs:
        print(f"  {r.observable:22s} held-out rmse {r.before:.4g} -> {r.after:.4g} {r.unit}: {r.effect}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data_dir", nargs="?", default="data/captif")
    ap.add_argument("--permutations", type=int, default=1999)
    ap.add_argument("--baseline", default=BASELINE, help=f"commit to compare with (default {BASELINE})")
    ap.add_argument("--no-stages", action="store_true", help="only the full command, not the stages")
    args = ap.parse_args(argv)
    command_times(args.data_dir, args.permutations, args.baseline)
    if not args.no_stages:
        stage_times(args.data_dir, args.permutations)


if __name__ == "__main__":
    main()
