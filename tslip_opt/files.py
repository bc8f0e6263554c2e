"""Atomic file writes (a temporary file renamed over the target: a reader or a killed run never
sees a truncated file) and JSON with NaN written as null. Every result file goes through here;
kept free of the solver stack so that a sweep's parent process writes summaries without it."""
from __future__ import annotations

import json
import os
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np

_UNSYNCED = threading.local()


@contextmanager
def unsynced():
    """Within (this thread): files are renamed into place without an fsync first, still atomic
    for readers and for a killed process; only a power cut may lose or truncate them. For a
    sweep's per-case files (two a case, where the two fsyncs cost more than the rest of the
    writing): a solution.json that does not read is solved again when the sweep resumes."""
    previous = getattr(_UNSYNCED, "on", False)
    _UNSYNCED.on = True
    try:
        yield
    finally:
        _UNSYNCED.on = previous


def atomic_write(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and rename: never a truncated file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if not getattr(_UNSYNCED, "on", False):
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: str | Path, obj: dict) -> None:
    """Atomically write a JSON document (NaN written as null)."""
    text = json.dumps(_jsonable(obj), indent=2, allow_nan=False)
    atomic_write(path, text.encode())


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    return obj
