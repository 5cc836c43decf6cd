"""``python -m wlppm``: the command line (`wlppm.cli`).

One BLAS thread unless the environment sets one (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``,
``MKL_NUM_THREADS``; read by numpy once, when it is first imported, so set here before anything imports it).
The commands' matrix products are small (a few thousand rows by about a hundred columns, or a few hundred
Hankel nodes), where OpenBLAS's worker threads mostly spin while waiting for work: on the 2-core machine of
the benchmarks, shared with other jobs, the nominal whole-life run of data/captif took 19.4 s CPU (30 s wall)
with the default threads and 6.3 s CPU (9 s wall) with one (benchmarks/bench_residuals_close.py).
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from wlppm.cli import main  # noqa: E402  (after the thread settings)

# guarded: dask worker processes (spawned) import the main module again
if __name__ == "__main__":
    raise SystemExit(main())
