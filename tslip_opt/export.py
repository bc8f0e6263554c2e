"""Export saved results for other tools (``tslip-opt export``): CSV with units in the header,
MATLAB ``.mat`` (scipy.io) and labelled ``.npz``, of one solution or of a whole sweep (its
summary table and every case's trajectory). Reads through ``results``: no CasADi."""
from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

import numpy as np

from .errors import SpecError
from .files import atomic_write, npz_bytes
from .results import (
    PHASE_NAMES,
    TRAJECTORY_COLUMNS,
    case_directory,
    is_sweep,
    load,
    read_sweep_rows,
    trajectory_labels,
)
from .solution import Solution
from .sweep_summary import rows_to_csv, solution_row

FORMATS = ("csv", "mat", "npz")
_UNIT_SUFFIX = {"-": "", "m/s": "_m_s", "rad/s": "_rad_s", "deg/s": "_deg_s", "N m": "_N_m"}


def csv_header(column: str, unit: str) -> str:
    """A CSV column name with its unit: ``t_s``, ``vx_m_s``, ``hip_torque_N_m``, ``phase``."""
    return column + _UNIT_SUFFIX.get(unit, f"_{unit}")


def trajectory_csv(trajectory: dict) -> str:
    """One row per sample, one column per quantity (units in the header); ``phase_name`` spells
    out ``phase``. Floats are written exactly (shortest round-trip form)."""
    header, columns = [], []
    for key, labels in TRAJECTORY_COLUMNS.items():
        if key not in trajectory:
            continue
        values = np.asarray(trajectory[key]).reshape(len(trajectory["t"]), -1)
        header += [csv_header(column, unit) for column, unit in labels]
        columns += [values[:, j].tolist() for j in range(len(labels))]
        if key == "phase":
            header.append("phase_name")
            columns.append([PHASE_NAMES[int(p)] for p in values[:, 0]])
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(zip(*columns))
    return buffer.getvalue()


def _mat_name(key: str) -> str:
    """A MATLAB identifier for a summary column or case id (``gait.speed`` -> ``gait_speed``)."""
    name = re.sub(r"\W", "_", key)
    return name if name[:1].isalpha() else f"c_{name}"


def _mat_column(values: list):
    """A summary column for MATLAB: numbers (NaN where missing) or a cell array of text."""
    if all(v is None or isinstance(v, (int, float)) for v in values):
        return np.array([np.nan if v is None else float(v) for v in values])
    return np.array(["" if v is None else str(v) for v in values], dtype=object)


def _mat_summary(rows: list[dict]) -> dict:
    columns = list(dict.fromkeys(k for row in rows for k in row))
    return {_mat_name(k): _mat_column([row.get(k) for row in rows]) for k in columns}


def _mat_bytes(arrays: dict) -> bytes:
    from scipy.io import savemat

    buffer = io.BytesIO()
    savemat(buffer, arrays, long_field_names=True, oned_as="column")
    return buffer.getvalue()


def _mat_labels(trajectory: dict) -> dict:
    """The trajectory labels with text lists as MATLAB cell arrays."""
    labels = trajectory_labels(trajectory)
    return {k: v.astype(object) if v.ndim else str(v) for k, v in labels.items()}


def _trajectory_of(saved: Solution) -> dict:
    if not saved.trajectory:
        raise SpecError(f"{saved.directory}: no trajectory to export (the gait was not "
                        "re-simulated)")
    return saved.trajectory


def export_solution(directory: str | Path, fmt: str, out: Path) -> list[Path]:
    """Write one solution's trajectory (and, in ``.mat``, its summary row) to ``out``."""
    saved = load(directory)
    trajectory = _trajectory_of(saved)
    if fmt == "csv":
        data = trajectory_csv(trajectory).encode()
    elif fmt == "npz":
        data = npz_bytes({**trajectory, **trajectory_labels(trajectory)})
    else:
        data = _mat_bytes({**trajectory, **_mat_labels(trajectory),
                           "summary": _mat_summary([solution_row(saved.data)])})
    atomic_write(out, data)
    return [out]


def _sweep_cases(directory: Path, rows: list[dict]) -> dict:
    """case id -> trajectory of every case that has one."""
    cases = {}
    for row in rows:
        folder = case_directory(directory, row["case_id"])
        if (folder / "trajectory.npz").exists():
            cases[row["case_id"]] = load(folder).trajectory
    return cases


def export_sweep(directory: str | Path, fmt: str, out: Path) -> list[Path]:
    """Write a sweep's summary table and every case's trajectory: ``csv`` into the directory
    ``out`` (``summary.csv``, ``cases/<case id>.csv``), ``mat``/``npz`` into the file ``out``."""
    directory = Path(directory)
    rows = read_sweep_rows(directory)
    cases = _sweep_cases(directory, rows)
    if fmt == "csv":
        files = {out / "summary.csv": rows_to_csv(rows).encode()}
        files.update({out / "cases" / f"{case_id}.csv": trajectory_csv(trajectory).encode()
                      for case_id, trajectory in cases.items()})
    elif fmt == "npz":
        arrays = {f"{case_id}/{key}": values for case_id, trajectory in cases.items()
                  for key, values in trajectory.items()}
        labels = trajectory_labels(next(iter(cases.values()), {}))
        files = {out: npz_bytes({**arrays, **labels, "summary": np.array(json.dumps(rows)),
                                  "case_ids": np.array(list(cases), dtype=str)})}
    else:
        structs = np.empty(len(cases), dtype=object)
        structs[:] = [{"case_id": case_id, **trajectory} for case_id, trajectory in cases.items()]
        labels = _mat_labels(next(iter(cases.values()), {}))
        files = {out: _mat_bytes({"summary": _mat_summary(rows), "cases": structs, **labels})}
    for path, data in files.items():
        atomic_write(path, data)
    return list(files)


def export(directory: str | Path, fmt: str, out: str | Path | None = None) -> list[Path]:
    """Export a solution or a sweep directory as ``fmt`` (default ``out``: ``DIR/export/``
    ``trajectory.<fmt>`` or ``sweep.<fmt>``, a sweep's CSV files in ``DIR/export/csv``);
    returns the files written."""
    if fmt not in FORMATS:
        raise SpecError(f"`--format` = {fmt!r}: must be one of {', '.join(FORMATS)}")
    directory = Path(directory)
    sweep = is_sweep(directory)
    if out is None:
        name = "csv" if sweep and fmt == "csv" else f"{'sweep' if sweep else 'trajectory'}.{fmt}"
        out = directory / "export" / name
    return (export_sweep if sweep else export_solution)(directory, fmt, Path(out))
