import os
import shutil
from pathlib import Path

import pytest

from wlppm import data, synthetic

REPO = Path(__file__).resolve().parent.parent


def pytest_configure(config):
    """nbval's notebook executions are recorded for the browser test's book build (`tests/nbcache.py`)."""
    import nbcache

    nbcache.register(config)


#: the longest files first (CPU seconds measured in a full run, about: in-service 200 with its two dask workers,
#: undeclared effects 350, variant book 200, blind trace 170, damage on the bundled folder 130, ...), so that
#: pytest-xdist's two workers (one file each at a time, `pytest_xdist_make_scheduler`) end together. The closing
#: chapter comes before the variant-book test, whose last chapter it is: the variants reuse what it keeps
#: (`wlppm.study.closing_the_loop.cached_reports`).
LONGEST_FIRST = ("book/inservice.ipynb", "tests/test_undeclared_effects.py", "book/closing_the_loop.ipynb",
                 "tests/test_variant_book.py", "tests/test_blind_trace.py", "tests/test_study_damage_captif.py",
                 "tests/test_synthetic_response.py", "tests/test_synthetic.py", "tests/test_synthetic_damage.py",
                 "tests/test_variants.py", "tests/test_study_damage.py", "tests/test_residual_nulls.py",
                 "tests/test_tracing.py", "tests/test_study_thickness.py", "tests/test_layered.py",
                 "book/damage.ipynb", "tests/test_study_wheel_forces.py", "tests/test_exercises_closing_the_loop.py",
                 "tests/test_model.py", "book/strains.ipynb")


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(Path(item.path).relative_to(REPO).as_posix(), len(rank)))


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """``--dist loadfile`` in collection order (`LONGEST_FIRST` first): pytest-xdist 3.6 hands out the files with
    the most tests first, which put a notebook of many quick cells before a test file of a few long tests."""
    if config.getoption("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    class InCollectionOrder(LoadFileScheduling):
        def _assign_work_unit(self, node):
            if not getattr(self, "_ordered", False):  # the first call: the queue is complete, nothing sent yet
                first = {}
                for i, nodeid in enumerate(self.collection):
                    first.setdefault(self._split_scope(nodeid), i)
                for scope in sorted(self.workqueue, key=first.__getitem__):
                    self.workqueue.move_to_end(scope)
                self._ordered = True
            super()._assign_work_unit(node)

    return InCollectionOrder(config, log)


@pytest.fixture(autouse=True, scope="session")
def _bundled_data_by_default():
    """Tests read the bundled reconstruction unless they pass a folder; a user's $WLPPM_DATA must not leak in."""
    old = os.environ.pop(data.DATA_ENV, None)
    yield
    if old is not None:
        os.environ[data.DATA_ENV] = old


@pytest.fixture(scope="session")
def captif():
    """The bundled data set, loaded once."""
    return data.load(REPO / "data" / "captif")


@pytest.fixture
def folder(tmp_path):
    """A fresh copy of the bundled data set that a test may break."""
    dst = tmp_path / "captif"
    shutil.copytree(REPO / "data" / "captif", dst)
    return dst


def shared_folder(tmp_path_factory, kind: str, key, write) -> Path:
    """Folder of `kind` for `key` (e.g. seed and effects) written once per test session by ``write(path)``,
    whichever pytest-xdist worker asks first (the others wait for it): a synthetic folder several test files read
    is synthesised once, not once per worker. It lives in the session's base temporary folder (the parent of the
    workers' own); tests only read it."""
    import fcntl
    import hashlib

    name = f"{kind}-{hashlib.sha256(repr(key).encode()).hexdigest()[:12]}"
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    root.mkdir(exist_ok=True)
    path = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (root / f"{name}.done").exists():
            shutil.rmtree(path, ignore_errors=True)  # a worker stopped while writing it
            write(path)
            (root / f"{name}.done").touch()
    return path


@pytest.fixture(scope="session")
def synthetic_folder(tmp_path_factory):
    """Factory: write_dataset into a temporary folder (one per (seed, effects) and session, `shared_folder`)."""
    def make(seed=7, effects=None):
        return shared_folder(tmp_path_factory, "synthetic", (seed, effects),
                             lambda path: synthetic.write_dataset(path, seed=seed, effects=effects))

    return make


@pytest.fixture(scope="session")
def variant_folders(tmp_path_factory):
    """The variant folders of `tests/variants.py` (required files only, one wheel path, a short track, ...),
    written once: ``{name: path}``."""
    import variants

    return variants.build_all(tmp_path_factory.mktemp("variants"))
