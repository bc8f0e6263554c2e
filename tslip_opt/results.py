"""Saved results: reading ``solution.json`` and ``trajectory.npz`` back from a result directory.

NumPy only (no CasADi, no NLP code), so that results can be shown, compared, reported and
exported where the solver is not installed. ``solution`` writes what this module reads.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design_parameters import DESIGN
from .errors import SpecError
from .iterate import Iterate
from .statuses import Status

SCHEMA_VERSION = 1

PHASE_NAMES = ("compression", "decompression", "flight")  # the values 0, 1, 2 of ``phase``


def _xy(name: str, unit: str) -> tuple:
    return ((f"{name}_x", unit), (f"{name}_y", unit))


#: (column, unit) of every ``trajectory.npz`` array, one row per sample (``verify``); ``state``
#: is the internal state: pitch counter-clockwise from +x (see ``conventions``), not the trunk
#: angle, which is its own array in degrees; positions with the stance foot at the origin
TRAJECTORY_COLUMNS = {
    "t": (("t", "s"),), "phase": (("phase", "-"),),
    "state": (("x", "m"), ("y", "m"), ("pitch", "rad"), ("vx", "m/s"), ("vy", "m/s"),
              ("pitch_rate", "rad/s")),
    "trunk_angle_deg": (("trunk_angle", "deg"),), "trunk_rate_deg_s": (("trunk_rate", "deg/s"),),
    "hip": _xy("hip", "m"), "vp": _xy("vp", "m"), "leg": _xy("leg", "m"),
    "hip_torque": (("hip_torque", "N m"),), "grf": _xy("grf", "N"),
    "grf_spring": _xy("grf_spring", "N"), "grf_damper": _xy("grf_damper", "N"),
    "grf_hip": _xy("grf_hip", "N"), "spring_force": (("spring_force", "N"),),
    "damper_force": (("damper_force", "N"),), "leg_length": (("leg_length", "m"),),
    "leg_angle_deg": (("leg_angle", "deg"),), "spring_power": (("spring_power", "W"),),
    "damper_power": (("damper_power", "W"),), "hip_power": (("hip_power", "W"),)}
#: the arrays that label a trajectory file (written beside the data, see ``trajectory_labels``)
LABEL_KEYS = ("columns", "state_columns", "state_units", "phase_names")


def trajectory_labels(trajectory: dict) -> dict:
    """Label arrays of a trajectory's file: ``columns`` (a JSON object: array name -> its
    [column, unit] pairs), ``state_columns``, ``state_units`` and ``phase_names``."""
    columns = {key: TRAJECTORY_COLUMNS[key] for key in trajectory if key in TRAJECTORY_COLUMNS}
    state = TRAJECTORY_COLUMNS["state"]
    return {"columns": np.array(json.dumps(columns)),
            "state_columns": np.array([c for c, _ in state]),
            "state_units": np.array([u for _, u in state]), "phase_names": np.array(PHASE_NAMES)}
REQUIRED_SECTIONS = {"status": str, "message": str, "model": dict, "vp": dict, "touchdown": dict,
                     "phases": dict, "gait": dict, "solver": dict, "verification": dict,
                     "problem": dict, "nlp": dict}


def read_solution_json(path: str | Path) -> dict:
    """Read a solution.json; a missing, corrupt or foreign file is a one-line ``SpecError``."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpecError(f"{path}: cannot read solution file ({exc.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SpecError(f"{path}: not a valid solution.json ({exc})") from None
    if not isinstance(data, dict) or data.get("schema_version") != SCHEMA_VERSION:
        raise SpecError(f"{path}: not a tslip-opt solution.json (schema_version {SCHEMA_VERSION})")
    missing = [k for k, kind in REQUIRED_SECTIONS.items() if not isinstance(data.get(k), kind)]
    if missing:
        raise SpecError(f"{path}: corrupt solution.json "
                        f"(missing or malformed: {', '.join(missing)})")
    return data


def iterate_from_file(path: str | Path) -> Iterate:
    """Warm-start iterate stored in a solution.json."""
    return iterate_from_solution(read_solution_json(path), path)


def initial_guess(problem, source: str | Path | None = None) -> Iterate | None:
    """The iterate of the problem's ``initial_guess.from`` file (None when it names none); a
    missing, corrupt or foreign file is a one-line ``SpecError`` naming the problem file and
    the key (``check`` and ``solve`` read it through here)."""
    from .spec import initial_guess_path
    path = initial_guess_path(problem, source)
    if path is None:
        return None
    try:
        return iterate_from_file(path)
    except SpecError as exc:
        raise SpecError(f"{source or 'problem'}: `initial_guess.from` = "
                        f"{problem.initial_guess.from_!r}: {exc}") from None


def iterate_from_solution(data: dict, path: str | Path) -> Iterate:
    """Warm-start iterate of a solution.json document already read from ``path``."""
    nlp = data["nlp"]
    try:
        X = np.asarray(nlp["X"], dtype=float)
        U = None if nlp.get("U") is None else np.asarray(nlp["U"], dtype=float)
        it = Iterate(X=X, T=np.asarray(nlp["T"], dtype=float), D=np.asarray(nlp["D"], dtype=float),
                     nc=int(nlp["nc"]), U=U, takeoff=nlp.get("takeoff"))
    except (KeyError, TypeError, ValueError) as exc:
        raise SpecError(f"{path}: corrupt `nlp` section ({exc})") from None
    shapes_ok = (X.ndim == 2 and X.shape[1] == 6 and it.T.shape == (3,)
                 and it.D.shape == (len(DESIGN),))
    if not shapes_ok or not 1 <= it.nc < len(X) - 1:
        raise SpecError(f"{path}: corrupt `nlp` section (unexpected shapes)")
    return it


def load(directory: str | Path):
    """The ``solution.Solution`` of a result directory (or its solution.json): the document,
    ``trajectory.npz``'s arrays when present, the problem and the NLP iterate; the same type as
    ``api.solve`` returns."""
    from .solution import read_back

    directory = Path(directory)
    path = directory / "solution.json" if directory.is_dir() else directory
    data = read_solution_json(path)
    npz = path.parent / "trajectory.npz"
    trajectory = {}
    if npz.exists():
        try:
            with np.load(npz) as f:
                trajectory = {k: f[k] for k in f.files if k not in LABEL_KEYS}
        except (OSError, ValueError) as exc:
            raise SpecError(f"{npz}: corrupt trajectory file ({exc})") from None
    return read_back(data, path, trajectory)


def number(row: dict, key: str) -> float:
    """A summary row's value as a float, NaN when it is missing or not a number."""
    try:
        return float(row.get(key))
    except (TypeError, ValueError):
        return np.nan


@dataclass(frozen=True)
class SweepResult:
    """A sweep's results: where its files are (``directory``, each case's under
    ``case_directory``) and one summary row per case (as summary.json: status, design, every
    scalar result; speeds m/s, radii m)."""

    directory: Path
    rows: tuple

    @property
    def certified(self) -> tuple:
        """The rows of the cases with a certified gait."""
        return tuple(r for r in self.rows if r.get("status") == Status.SUCCESS)

    @property
    def failed(self) -> tuple:
        """The rows of the cases without one (also those skipped by inference, not solved)."""
        return tuple(r for r in self.rows if r.get("status") != Status.SUCCESS)

    @property
    def skipped(self) -> tuple:
        """The rows of the cases skipped by inference (``sweep_skips``): not solved."""
        return tuple(r for r in self.rows if r.get("status") == Status.SKIPPED)

    @property
    def speeds(self) -> list:
        """The sweep's speeds (m/s), as solved or as the grid set them."""
        return sorted({number(r, "grid.gait.speed") if "grid.gait.speed" in r
                       else number(r, "gait.speed") for r in self.rows})

    @property
    def radii(self) -> list:
        """The sweep's VP radii (m, ``radius_of``)."""
        return sorted({v for v in map(self.radius_of, self.rows) if np.isfinite(v)})

    @staticmethod
    def speed_of(r) -> float:
        """A case's speed (m/s)."""
        speed = number(r, "gait.speed")
        return speed if np.isfinite(speed) else number(r, "grid.gait.speed")

    @staticmethod
    def radius_of(r) -> float:
        """The case's VP radius (m), to the micrometre (optimised radii at a bound agree)."""
        value = number(r, "vp.radius")
        return round(value if np.isfinite(value) else number(r, "grid.vp.radius"), 6)


def is_sweep(directory: str | Path) -> bool:
    """Is ``directory`` a sweep's (it has a ``summary.json`` or a ``table.npz``)?"""
    from .table_file import TABLE_NAME
    return any((Path(directory) / name).exists() for name in ("summary.json", TABLE_NAME))


def read_sweep_rows(directory: str | Path) -> list[dict]:
    """The summary rows of a sweep directory, one per case (from its ``table.npz`` when it has
    one); a foreign file is a ``SpecError``."""
    from .table_file import TABLE_NAME, read_table
    if (Path(directory) / TABLE_NAME).exists():
        return read_table(Path(directory) / TABLE_NAME)
    summary = Path(directory) / "summary.json"
    try:
        return list(json.loads(summary.read_text(encoding="utf-8"))["cases"])
    except (OSError, ValueError, KeyError, TypeError):
        raise SpecError(f"{summary}: not a tslip-opt sweep summary") from None


def case_directory(directory: str | Path, case_id: str) -> Path:
    """Where a sweep keeps a case's results."""
    return Path(directory) / "cases" / str(case_id)


def read_robustness(directory: str | Path) -> dict | None:
    """A sweep's ``robustness.json`` (written by ``tslip-opt perturb SWEEP_DIR --largest-step``),
    or None without one; a corrupt file is a one-line ``SpecError``."""
    path = Path(directory) / "robustness.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or not isinstance(data.get("cases"), list):
            raise ValueError("no list of cases")
    except (OSError, ValueError) as exc:
        raise SpecError(f"{path}: not a valid robustness.json ({exc})") from None
    return data
