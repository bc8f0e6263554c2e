"""A sweep's columnar table (``DIR/table.npz``): one array per summary column, one entry per
case, readable with ``numpy.load`` alone; written and read back as the summary rows (dicts).
Numbers are float arrays with NaN where a case has no value, flags int8 (-1: none), text
unicode arrays; a column that mixes kinds holds each value as JSON text. NumPy only."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .errors import SpecError
from .files import atomic_write

TABLE_NAME = "table.npz"
KINDS_KEY = "__columns__"  # JSON: [[column, kind], ...] in column order


def _kind(values: list) -> str:
    """How a column is stored: ``float``, ``int``, ``bool``, ``str`` or ``json`` (mixed)."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return "int"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return "float"
    return "str" if all(isinstance(v, str) for v in present) else "json"


def _encode(values: list, kind: str) -> np.ndarray:
    if kind in ("float", "int"):
        return np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    if kind == "bool":
        return np.array([-1 if v is None else int(v) for v in values], dtype=np.int8)
    if kind == "str":
        return np.array(["" if v is None else v for v in values], dtype=str)
    return np.array([json.dumps(v) for v in values], dtype=str)


def _decode(array: np.ndarray, kind: str) -> list:
    """A column's values, None where a case has none."""
    if kind == "float":
        return [None if np.isnan(v) else float(v) for v in array]
    if kind == "int":
        return [None if np.isnan(v) else int(v) for v in array]
    if kind == "bool":
        return [None if v < 0 else bool(v) for v in array]
    if kind == "str":
        return [str(v) or None for v in array]
    return [json.loads(str(v)) for v in array]


def table_bytes(rows: list[dict]) -> bytes:
    """The ``.npz`` bytes of summary rows (every column of any row; missing values empty)."""
    columns = list(dict.fromkeys(k for row in rows for k in row))
    kinds = {c: _kind([row.get(c) for row in rows]) for c in columns}
    arrays = {c: _encode([row.get(c) for row in rows], kinds[c]) for c in columns}
    arrays[KINDS_KEY] = np.array(json.dumps([[c, kinds[c]] for c in columns]))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def write_table(path: str | Path, rows: list[dict]) -> None:
    """Atomically write the table of ``rows`` to ``path``."""
    atomic_write(path, table_bytes(rows))


def read_table(path: str | Path) -> list[dict]:
    """The rows of a table file (a case's missing values left out of its row); a missing or
    foreign file is a one-line ``SpecError``."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            kinds = json.loads(str(f[KINDS_KEY]))
            columns = {c: _decode(f[c], kind) for c, kind in kinds}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SpecError(f"{path}: not a tslip-opt sweep table ({exc})") from None
    n = len(next(iter(columns.values()), []))
    return [{c: v[i] for c, v in columns.items() if v[i] is not None} for i in range(n)]
