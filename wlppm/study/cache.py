"""Results kept between builds: a computation stored under a key of its inputs and of the package's source,
so changed data or changed code recomputes it. The chapters' slow parts (the in-service Monte Carlo runs, the
closing chapter's traces and blind trials) use it; each keeps its results in its own folder under
``$WLPPM_CACHE`` (default ``.cache`` in the repository)."""

from __future__ import annotations

import hashlib
import os
from dataclasses import fields, is_dataclass
from pathlib import Path

import numpy as np
import pandas as pd

#: environment variable naming the folder the chapters keep their results in (default `.cache` in the repository)
CACHE_ENV = "WLPPM_CACHE"


def cache_dir(part: str) -> Path:
    """The folder of one chapter's kept results: ``$WLPPM_CACHE/<part>``, else ``.cache/<part>``."""
    return Path(os.environ.get(CACHE_ENV) or Path(__file__).resolve().parents[2] / ".cache") / part


def canonical(x) -> str:
    """A text that identifies `x` exactly: dataclasses field by field, arrays by dtype, shape and bytes."""
    if is_dataclass(x):
        return f"{type(x).__name__}(" + ",".join(f"{f.name}={canonical(getattr(x, f.name))}" for f in fields(x)) + ")"
    if isinstance(x, np.ndarray):
        return f"array({x.dtype},{x.shape},{hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()})"
    if isinstance(x, (list, tuple)):
        return "[" + ",".join(canonical(i) for i in x) + "]"
    if isinstance(x, float):
        return repr(float(x))
    return repr(x)


def source_digest() -> str:
    """sha256 of every source file of the package: a kept result is stale as soon as any code changes."""
    h = hashlib.sha256()
    for f in sorted(Path(__file__).resolve().parents[1].rglob("*.py")):
        h.update(f.as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def folder_digest(path) -> str:
    """sha256 of a folder's files (names and bytes): what a computation on the folder depends on."""
    h = hashlib.sha256()
    for f in sorted(p for p in Path(path).iterdir() if p.is_file()):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def cached(name: str, parts, compute, directory):
    """`compute()` (a DataFrame, or any object pandas can pickle), stored in `directory` (False: no cache)
    under a key of `name`, `parts` (`canonical`) and the package's source (`source_digest`): the same inputs
    and code give the stored result, anything else recomputes. A broken or unwritable cache only costs the
    recomputation."""
    if directory is False:
        return compute()
    key = hashlib.sha256(f"{name}|{canonical(parts)}|{source_digest()}".encode()).hexdigest()[:32]
    path = Path(directory) / f"{name}-{key}.pkl"
    try:
        return pd.read_pickle(path)
    except Exception:  # absent or unreadable: recompute
        pass
    out = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        pd.to_pickle(out, tmp)
        tmp.replace(path)
    except Exception:  # unwritable, or an object that does not pickle: not kept
        pass
    return out
