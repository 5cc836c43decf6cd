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


#: the longest files first (about 2-4 min each on this machine), so that pytest-xdist's workers, which take files
#: in this order, do not end with one of them running alone (./run.sh test runs one file per worker)
LONGEST_FIRST = ("book/inservice.ipynb", "tests/test_variant_book.py", "book/closing_the_loop.ipynb",
                 "book/damage.ipynb", "tests/test_blind_trace.py", "tests/test_undeclared_effects.py",
                 "tests/test_residual_nulls.py", "book/strains.ipynb", "book/wheel_forces.ipynb")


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


@pytest.fixture(scope="session")
def synthetic_folder(tmp_path_factory):
    """Factory: write_dataset into a temporary folder (cached per (seed, effects))."""
    cache = {}

    def make(seed=7, effects=None):
        key = (seed, repr(effects))
        if key not in cache:
            cache[key] = synthetic.write_dataset(tmp_path_factory.mktemp("synthetic"), seed=seed, effects=effects)
        return cache[key]

    return make


@pytest.fixture(scope="session")
def variant_folders(tmp_path_factory):
    """The variant folders of `tests/variants.py` (required files only, one wheel path, a short track, ...),
    written once: ``{name: path}``."""
    import variants

    return variants.build_all(tmp_path_factory.mktemp("variants"))
