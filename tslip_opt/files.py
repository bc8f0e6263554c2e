"""Atomic file writes (a temporary file renamed over the target: a reader or a killed run never
sees a truncated file), JSON with NaN written as null (json's C encoder, the top levels one entry
a line) and ``.npz`` bytes. Every result file goes through here; kept free of the solver stack
so that a sweep's parent process writes summaries without it."""
from __future__ import annotations

import io
import itertools
import json
import math
import os
import threading
from contextlib import contextmanager
from json.encoder import encode_basestring_ascii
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


_TEMPORARY = itertools.count()  # numbers the temporary files of this process


def _temporary(path: Path) -> tuple[int, Path]:
    """A new temporary file beside ``path`` (``.<name>.<pid>.<n>``) open for writing, with the
    permissions of a new file (0666 less the umask, applied by the kernel: no ``os.umask``
    call, which is process-wide and would race with other threads)."""
    while True:
        tmp = path.parent / f".{path.name}.{os.getpid()}.{next(_TEMPORARY)}"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), tmp
        except FileExistsError:  # left by a killed process that had this pid
            continue


def atomic_write(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and rename: never a truncated file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _temporary(path)
    try:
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
    """Atomically write a JSON document (NaN written as null; layout: ``json_text``)."""
    atomic_write(path, json_text(obj).encode())


#: JSON levels laid out one entry a line (``json_text``): a document's sections and their keys
LAYOUT_LEVELS = 2


def json_text(obj) -> str:
    """The JSON text of ``obj`` with NaN and inf as null and NumPy scalars and arrays as numbers
    and lists: objects (and lists of objects) in the top ``LAYOUT_LEVELS`` levels one entry a
    line, indented by two spaces a level, everything deeper on one line. Encoded by json's C
    encoder (``indent`` would select its pure-Python one, several times slower)."""
    try:
        return _layout(obj, LAYOUT_LEVELS)
    except ValueError:  # a NaN or inf: the document made JSON-safe first (rare)
        return _layout(jsonable(obj), LAYOUT_LEVELS)


def _numpy_value(obj):
    """A NumPy array or scalar as the Python value json encodes (``JSONEncoder.default``)."""
    if isinstance(obj, (np.ndarray, np.generic)):
        return obj.tolist()
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


_ENCODE = json.JSONEncoder(allow_nan=False, default=_numpy_value).encode


def _encode(obj) -> str:
    """JSON of ``obj`` on one line: strings and floats directly (as json's C encoder writes
    them), anything else by the C encoder."""
    if isinstance(obj, str):
        return encode_basestring_ascii(obj)
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"Out of range float values are not JSON compliant: {obj!r}")
        return float.__repr__(obj)
    return _ENCODE(obj)


def _layout(obj, levels: int, pad: str = "\n") -> str:
    """``json_text`` of ``obj`` with ``levels`` levels laid out, starting at indent ``pad``."""
    inner = pad + "  "
    value = _encode if levels == 1 else lambda v: _layout(v, levels - 1, inner)
    if levels and isinstance(obj, dict) and obj and all(isinstance(k, str) for k in obj):
        items = [f"{inner}{encode_basestring_ascii(k)}: {value(v)}" for k, v in obj.items()]
        return "{" + ",".join(items) + pad + "}"
    if levels and isinstance(obj, (list, tuple)) and obj and all(isinstance(v, dict) for v in obj):
        return "[" + ",".join([inner + value(v) for v in obj]) + pad + "]"
    return _encode(obj)


def jsonable(obj):
    """``obj`` as its JSON file holds it: NumPy scalars and arrays as Python numbers and lists,
    NaN and inf as None (so a document in memory equals the one read back)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    return obj


def npz_bytes(arrays: dict) -> bytes:
    """The bytes of ``np.savez(file, **arrays)`` (an uncompressed zip of one ``.npy`` a key), for
    ``atomic_write``."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()
