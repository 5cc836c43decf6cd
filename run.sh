#!/usr/bin/env bash
# The two commands of the README:
#   ./run.sh book   set up .venv and build the whole book from the data folder ($WLPPM_DATA or data/captif)
#   ./run.sh test   set up .venv and run every test: unit tests, every notebook under nbval, the browser check
#                   (./run.sh test ARGS runs pytest ARGS instead)
set -euo pipefail
cd "$(dirname "$0")"
# one BLAS thread per process (as `python -m wlppm` does): OpenBLAS threads spin on the small products of the
# model, and pytest-xdist's workers and the in-service chapter's dask workers already take every core
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}

setup() {
    local py=${PYTHON:-}
    if [ -z "$py" ]; then py=$(command -v python3.11 || command -v python3); fi
    if [ ! -x .venv/bin/python ]; then
        "$py" -m venv .venv
    fi
    # reinstall only when the pins or the package metadata changed
    if [ ! -f .venv/.installed ] || [ requirements.txt -nt .venv/.installed ] || [ pyproject.toml -nt .venv/.installed ]; then
        .venv/bin/python -m pip install --quiet --upgrade pip
        .venv/bin/python -m pip install --quiet -r requirements.txt
        .venv/bin/python -m pip install --quiet --no-deps -e .
        touch .venv/.installed
    fi
}

book() {
    # from a clean _build: an incremental build re-reads nothing and reports no warnings
    rm -rf _build
    .venv/bin/jupyter-book build --all -W -n --keep-going .
    echo "book: $(pwd)/_build/html/index.html (data: ${WLPPM_DATA:-data/captif})"
}

case "${1:-}" in
    book) setup; book ;;
    test) setup; shift
        if [ $# -gt 0 ]; then .venv/bin/python -m pytest "$@"; exit; fi
        # every test and every notebook under nbval on every core (pytest-xdist, one file per worker); then the
        # browser check, which builds the book from the outputs nbval recorded in $WLPPM_NBCACHE (tests/nbcache.py)
        rc=0
        WLPPM_NBCACHE=$(mktemp -d)
        export WLPPM_NBCACHE
        .venv/bin/python -m pytest -n auto --dist loadfile tests book --ignore=tests/test_book_browser.py || rc=$?
        .venv/bin/python -m pytest tests/test_book_browser.py || rc=$?
        rm -rf "$WLPPM_NBCACHE"
        exit $rc ;;
    *) echo "usage: ./run.sh book | test [pytest options]" >&2; exit 2 ;;
esac
