"""Sweep files: a base problem and a grid over any problem keys, expanded into validated cases,
and their continuation order (each case warm-starts from a solved grid neighbour; running them
is ``sweep_run``'s job, their summaries ``sweep_summary``'s).

Sweep file::

    base: ostrich_vpa.yaml           # a problem file (relative to the sweep file) or a mapping
    grid:
      product: {gait.speed: [4, 6], vp.radius: [-0.4, 0.4]}   # every combination
      zip: {}                        # lists of equal length, varied together (one grid axis)
    overrides:                       # per-case changes, applied in order where `when` matches
      - when: {vp.radius: {max: -0.001}}      # a value, or {min: .., max: ..}
        set: {vp.frame: world}
    output: {directory: results/my_sweep}
    skips: {infer: auto, audit_fraction: 0.1, seed: 0}  # inferred skips (``sweep_skips``)

Results: ``DIR/cases/<case-id>/solution.json`` (+ ``trajectory.npz``), ``DIR/summary.csv``
and ``DIR/summary.json``, one row per case.
"""
from __future__ import annotations

import copy
import re
from collections import deque
from dataclasses import dataclass
from itertools import product as iproduct
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from .errors import SpecError
from .spec import (
    SWEEP_KEYS,
    Frozen,
    Problem,
    check_dotted_key,
    format_validation_error,
    parse_problem,
    quoted,
    read_yaml,
    set_path,
)

MAX_CASES = 5000


class GridSpec(Frozen):
    """Grid axes: each ``product`` key is an axis; all ``zip`` keys together form one axis."""

    product: dict[str, list[Any]] = Field(default_factory=dict)
    zip: dict[str, list[Any]] = Field(default_factory=dict)

    @field_validator("product", "zip")
    @classmethod
    def _non_empty_lists(cls, value):
        for key, values in value.items():
            if not values:
                raise ValueError(f"grid key `{key}` has an empty list of values")
        return value


class Override(Frozen):
    """Set some keys for the cases whose values match ``when`` (value or {min, max})."""

    when: dict[str, Any]
    set: dict[str, Any]


class SweepOutput(Frozen):
    """Where a sweep writes, and what: ``table: npz`` writes one columnar table of every case
    (``DIR/table.npz``, ``sweep_table``) in place of summary.csv/json; ``case_files:
    certified`` keeps per-case files for the certified gaits only (a failed case is its row)."""

    directory: str | None = None
    table: Literal["npz"] | None = None
    case_files: Literal["all", "certified"] = "all"

    @model_validator(mode="after")
    def _rows_somewhere(self):
        if self.case_files == "certified" and self.table is None:
            raise ValueError("`output.case_files: certified` needs `output.table: npz` "
                             "(the failed cases' rows are kept in the table only)")
        return self


#: ``skips.infer: auto`` infers skips in sweeps of at least this many cases (an atlas; not the
#: paper grid's 28, where every infeasible case is solved)
INFER_SKIPS_FROM = 200


class SkipSpec(Frozen):
    """Inferred skips of infeasible regions (``sweep_skips``): ``infer`` (``auto``, the default:
    for sweeps of at least ``INFER_SKIPS_FROM`` cases), and the fraction of the skipped cases
    fully solved as an audit, drawn with ``seed``. On the whole atlas with every would-be skip
    audited, each of the 113 had no gait (benchmarks/README.md)."""

    infer: Literal["auto"] | bool = "auto"
    audit_fraction: float = Field(0.1, ge=0.0, le=1.0)
    seed: int = 0


class SweepSpec(Frozen):
    """A sweep: base problem, grid, per-case overrides, output directory, inferred skips."""

    base: str | dict[str, Any]
    grid: GridSpec
    overrides: tuple[Override, ...] = ()
    output: SweepOutput = SweepOutput()
    skips: SkipSpec = SkipSpec()


@dataclass(frozen=True)
class Case:
    """One grid point: its id, grid index (per axis), grid values (dotted key -> value), problem."""

    case_id: str
    index: tuple
    values: dict
    problem: Problem

    @property
    def digest(self) -> str:
        return self.problem.digest()


@dataclass(frozen=True)
class Sweep:
    spec: SweepSpec
    cases: tuple
    axes: tuple  # ((key, ...), ...) per axis
    source: str

    @property
    def infer_skips(self) -> bool:
        """Are skips inferred (``skips.infer``, ``auto``: a sweep of ``INFER_SKIPS_FROM`` cases)?"""
        infer = self.spec.skips.infer
        return len(self.cases) >= INFER_SKIPS_FROM if infer == "auto" else infer

    def auto_skips_note(self) -> str:
        """For the sweep's summary line: that ``skips.infer: auto`` switched skips on, and how
        to switch them off ("" when it did not)."""
        if self.spec.skips.infer != "auto" or not self.infer_skips:
            return ""
        return (f" (skips.infer: auto, >= {INFER_SKIPS_FROM} cases; `skips: {{infer: false}}` "
                f"solves every case)")

    def output_directory(self) -> Path:
        if self.spec.output.directory:
            return Path(self.spec.output.directory)
        return Path("results") / Path(self.source).stem


def _matches(condition, value) -> bool:
    if isinstance(condition, dict) and set(condition) <= {"min", "max"}:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return False  # a non-number never matches a range; validation names it later
        return ((condition.get("min") is None or value >= condition["min"]) and
                (condition.get("max") is None or value <= condition["max"]))
    return value == condition


def _value_text(value) -> str:
    """Short text of a grid value for case ids (objective lists by their names)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value:g}"
    if isinstance(value, list) and all(isinstance(v, dict) and "name" in v for v in value):
        return "+".join(str(v["name"]) for v in value)
    return str(value)


def _case_id(values: dict) -> str:
    parts = []
    for key, value in values.items():
        short = key.split(".")[-1]
        text = _value_text(value)
        parts.append(f"{short}={text}")
    return re.sub(r"[^A-Za-z0-9=._+-]", "-", "_".join(parts)) or "case"


def lookup(data: dict, dotted: str):
    """The value at a dotted key of nested mappings, None where a key is missing."""
    node = data
    for k in dotted.split("."):
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file and every case's problem; one-line ``SpecError`` on bad
    input."""
    path = Path(path)
    raw = read_yaml(path)
    if not isinstance(raw, dict):
        raise SpecError(f"{path}: a sweep file is a mapping with {quoted(SWEEP_KEYS)}")
    if "gait" in raw and not any(k in raw for k in SWEEP_KEYS):
        raise SpecError(f"{path}: this is a problem file (it has `gait`), not a sweep: "
                        f"run `tslip-opt solve {path}`")
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, SweepSpec, str(path))) from None
    _check_keys(spec, path)
    if isinstance(spec.base, str):
        base_path = Path(spec.base) if Path(spec.base).is_absolute() else path.parent / spec.base
        base = read_yaml(base_path)
        if not isinstance(base, dict):
            raise SpecError(f"{base_path}: the base problem must be a mapping")
    else:
        base = dict(spec.base)
    axes = [(key,) for key in spec.grid.product]
    values = [[(v,) for v in spec.grid.product[key]] for key in spec.grid.product]
    if spec.grid.zip:
        lengths = {len(v) for v in spec.grid.zip.values()}
        if len(lengths) != 1:
            raise SpecError(
                f"{path}: `grid.zip` lists must have equal lengths, got {sorted(lengths)}"
            )
        axes.append(tuple(spec.grid.zip))
        values.append(list(zip(*spec.grid.zip.values())))
    if not axes:
        raise SpecError(f"{path}: `grid` needs at least one key under `product` or `zip`")
    n_cases = 1
    for v in values:
        n_cases *= len(v)
    if n_cases > MAX_CASES:
        raise SpecError(f"{path}: `grid` has {n_cases} cases; at most {MAX_CASES} are allowed")
    cases, seen = [], set()
    for index in iproduct(*[range(len(v)) for v in values]):
        case_values = {}
        for axis, i in enumerate(index):
            case_values.update(zip(axes[axis], values[axis][i]))
        data = copy.deepcopy(base)
        for key, value in case_values.items():
            set_path(data, key, value)
        for ov in spec.overrides:
            if all(_matches(cond, lookup(data, key)) for key, cond in ov.when.items()):
                for key, value in ov.set.items():
                    set_path(data, key, value)
        case_id = _case_id(case_values)
        if case_id in seen:
            raise SpecError(f"{path}: two grid points share the id {case_id!r}")
        seen.add(case_id)
        problem = parse_problem(data, f"{path} (case {case_id})")
        cases.append(Case(case_id, tuple(index), case_values, problem))
    return Sweep(spec, tuple(cases), tuple(axes), str(path))


def _check_keys(spec: SweepSpec, path: Path) -> None:
    """Every dotted key of the grid and the overrides names a problem key (one-line
    ``SpecError`` with the closest name otherwise), before any case is built."""
    sections = {"grid.product": spec.grid.product, "grid.zip": spec.grid.zip}
    for i, ov in enumerate(spec.overrides):
        sections.update({f"overrides.{i}.when": ov.when, f"overrides.{i}.set": ov.set})
    for section, keys in sections.items():
        for key in keys:
            check_dotted_key(key, f"{path}: `{section}`")


def continuation_order(cases) -> list:
    """Breadth-first order over the grid from its centre: every case after the first has a grid
    neighbour earlier in the order, to warm-start from; the centre is the likeliest to exist."""
    if not cases:
        return []
    dims = [max(c.index[a] for c in cases) for a in range(len(cases[0].index))]
    centre = min(cases, key=lambda c: sum((i - d / 2) ** 2 for i, d in zip(c.index, dims)))
    around = neighbour_map(cases)
    order, seen, queue = [], {centre.case_id}, deque([centre])
    while queue:
        case = queue.popleft()
        order.append(case)
        for nb in around[case.case_id]:
            if nb.case_id not in seen:
                seen.add(nb.case_id)
                queue.append(nb)
    return order + [c for c in cases if c.case_id not in seen]


def neighbours(case, cases) -> list:
    """Cases one grid step away from ``case`` (along one axis), in the order of ``cases``."""
    return [c for c in cases if sum(abs(a - b) for a, b in zip(c.index, case.index)) == 1]


def neighbour_map(cases) -> dict[str, list]:
    """case id -> ``neighbours(case, cases)``, for every case at once by grid index: linear in
    the cases (``neighbours`` of each is quadratic: about 20 s for the 2000-case atlas)."""
    at = {c.index: (i, c) for i, c in enumerate(cases)}
    around = {}
    for c in cases:
        steps = [
            c.index[:axis] + (c.index[axis] + step,) + c.index[axis + 1 :]
            for axis in range(len(c.index))
            for step in (-1, 1)
        ]
        around[c.case_id] = [nb for _, nb in sorted(at[i] for i in steps if i in at)]
    return around
