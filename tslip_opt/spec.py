"""Problem files: YAML -> validated, frozen, fully resolved problem objects.

Units (SI unless the name says otherwise): mass kg, inertia kg m^2, leg_stiffness N/m,
lengths m, damping N s/m^2 (bilinear damper) or N s/m (linear), speed m/s, gravity m/s^2,
angles in the paper's degrees (see ``conventions``). Defaults are filled in here, so that
``tslip-opt check`` shows the whole problem that will be solved.
"""
from __future__ import annotations

import difflib
import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)

from . import design_parameters as dp
from . import objectives
from .errors import SpecError

PRESETS: dict[str, dict[str, Any]] = {
    # Drama & Badri-Sproewitz, table 1: an 80 kg ostrich with a pronograde trunk.
    "ostrich": dict(mass=80.0, inertia=10.0, leg_stiffness=9000.0, leg_rest_length=1.0,
                    hip_to_com=0.2, trunk_angle_deg=100.0, damper="bilinear", gravity=9.81),
    # An upright human runner with the usual TSLIP values (Maus et al. 2010, J. Theor. Biol.;
    # Sharbafi et al. 2013, Bioinspir. Biomim.; Drama & Badri-Sproewitz 2019/2020): 80 kg,
    # trunk inertia about 5 kg m^2 about the CoM, hip 0.1 m below the CoM, leg 1 m, and a leg
    # stiffness of about 20 kN/m (Blickhan 1989, J. Biomech.); trunk leaning 5 deg forward.
    "human": dict(mass=80.0, inertia=5.0, leg_stiffness=20000.0, leg_rest_length=1.0,
                  hip_to_com=0.1, trunk_angle_deg=5.0, damper="bilinear", gravity=9.81),
}

#: Objective names (the registry in ``objectives``).
OBJECTIVES = objectives.NAMES
#: Design parameters that ``free`` may release to the optimiser (``design_parameters``).
DESIGN_PARAMETERS = dp.NAMES
TAKEOFF_STRATEGIES = ("auto", "mpcc", "leg_length", "apex", "grf")

# Numbers are strict: "4" (a string) or true (a bool) is a wrong type, not silently converted.
def _num(**limits):
    """A strict, finite float within ``limits`` (pydantic ``Field`` keywords)."""
    return Annotated[float, Field(allow_inf_nan=False, strict=True, **limits)]


def _int(**limits):
    """A strict integer within ``limits``."""
    return Annotated[int, Field(strict=True, **limits)]


Positive = _num(gt=0)
NonNegative = _num(ge=0)
Finite = _num()
Fraction = _num(gt=0, lt=1)


class Frozen(BaseModel):
    """Base of every spec object: unknown keys rejected, immutable, NaN/inf rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True,
                              allow_inf_nan=False)


class ModelSpec(Frozen):
    """Morphology and passive leg; a preset fills what is not given."""

    preset: Literal["ostrich", "human"] | None = "ostrich"
    mass: Positive = Field(description="trunk mass, kg")
    inertia: Positive = Field(description="trunk pitch inertia about the CoM, kg m^2")
    leg_stiffness: Positive = Field(description="leg spring stiffness, N/m")
    leg_rest_length: Positive = Field(description="leg rest length, m")
    hip_to_com: NonNegative = Field(description="hip to CoM distance along the trunk axis, m")
    trunk_angle_deg: _num(ge=-90, le=180) = Field(
        description="nominal trunk angle, deg from the upward vertical towards the running "
        "direction"
    )
    damper: Literal["bilinear", "linear"] = "bilinear"
    damping: NonNegative | None = Field(
        None, description="leg damping, N s/m^2 (bilinear) or N s/m (linear); default from speed")
    gravity: Positive = 9.81

    @model_validator(mode="before")
    @classmethod
    def _fill_preset(cls, data):
        if isinstance(data, dict):
            preset = data.get("preset", "ostrich")
            if preset in PRESETS:
                data = {**PRESETS[preset], **data}
        return data

    @model_validator(mode="after")
    def _check_geometry(self):
        if self.hip_to_com >= self.leg_rest_length:
            raise ValueError(f"hip_to_com ({self.hip_to_com} m) must be smaller than "
                             f"leg_rest_length ({self.leg_rest_length} m)")
        return self


class DutyFactor(Frozen):
    """Duty factor (stance time / step time): an equality ``target`` or a ``min``/``max`` range."""

    target: Fraction | None = None
    min: Fraction | None = None
    max: Fraction | None = None

    @model_validator(mode="after")
    def _one_kind(self):
        if self.target is not None and (self.min is not None or self.max is not None):
            raise ValueError("give either `target` or `min`/`max`, not both")
        if self.target is None and self.min is None and self.max is None:
            raise ValueError("give `target` or `min`/`max`")
        if self.min is not None and self.max is not None and self.min >= self.max:
            raise ValueError(f"`min` ({self.min}) must be below `max` ({self.max})")
        return self

    @property
    def bounds(self) -> tuple[float, float]:
        """(lower, upper) bounds of the duty factor."""
        if self.target is not None:
            return (self.target, self.target)
        return (
            self.min if self.min is not None else 0.01,
            self.max if self.max is not None else 0.99,
        )


class GaitSpec(Frozen):
    """Target gait: speed, duty factor, touch-down angle and optional trunk-angle target."""

    speed: _num(gt=0, le=30) = Field(description="average speed, m/s")
    duty_factor: DutyFactor | None = DutyFactor(target=0.5)
    touchdown_angle_deg: _num(gt=5, lt=90) | None = Field(
        None, description="leg angle at touch-down, deg (fixed, or the initial guess when free); "
                          "default from the paper's speed trend")
    trunk_angle_deg: _num(ge=-90, le=180) | None = Field(
        None, description="optional target on the mean trunk angle over the step, deg")


class VPSpec(Frozen):
    """Virtual point: radius (m, > 0 above the CoM), frame, angle and how focus is imposed."""

    radius: _num(ge=-2, le=2) = 0.0
    frame: Literal["body", "world"] = "body"
    angle_deg: _num(gt=-90, lt=90) = 0.0
    mode: Literal["exact", "constraint", "relaxed", "free"] = "exact"
    tolerance: _num(gt=0, lt=1) = Field(
        0.01, description="relaxed mode: bound on |sin| of the angle between foot->VP and the "
                          "GRF (the force regularised by 0.1 m g)")


class Bounds(Frozen):
    """Closed interval for a freed design parameter (units of that parameter)."""

    min: Finite
    max: Finite

    @model_validator(mode="after")
    def _ordered(self):
        if self.min >= self.max:
            raise ValueError(f"`min` ({self.min}) must be below `max` ({self.max})")
        return self


def _unit_text(p: dp.DesignParameter) -> str:
    """The file unit of a design parameter, with the linear damper's where it differs."""
    return p.unit + (f" ({p.linear_unit} with the linear damper)" if p.linear_unit else "")


#: one field per entry of ``design_parameters.DESIGN``
FreeSpec = create_model(
    "FreeSpec",
    __base__=Frozen,
    __doc__="Design parameters the optimiser may change, with bounds; absent ones stay fixed.",
    **{p.name: (Bounds | None, Field(None, description=f"bounds of `{p.path}`, {_unit_text(p)}"))
       for p in dp.DESIGN},
)


DEFAULT_FREE = {p.name: {"min": p.default_bounds[0], "max": p.default_bounds[1]}
                for p in dp.DESIGN if p.default_bounds is not None}


class Targets(Frozen):
    """Targets of the least-squares objective (each optional)."""

    duty_factor: Fraction | None = None
    touchdown_angle_deg: _num(gt=5, lt=90) | None = None
    mean_trunk_angle_deg: _num(ge=-90, le=180) | None = None
    peak_vertical_grf_bw: Positive | None = None


class ObjectiveTerm(Frozen):
    """One weighted objective term from the registry."""

    name: Literal[OBJECTIVES]  # type: ignore[valid-type]
    weight: _num(gt=0) = 1.0
    targets: Targets | None = None

    @model_validator(mode="after")
    def _targets_only_for_lsq(self):
        if (self.name == "target_least_squares") != (self.targets is not None):
            raise ValueError("`targets` is required by target_least_squares and only by it")
        return self


class Nodes(Frozen):
    """Shooting intervals per stance phase and clearance samples in flight."""

    compression: _int(ge=2, le=500) = 6
    decompression: _int(ge=2, le=500) = 6
    flight: _int(ge=1, le=200) = 5


class TranscriptionSpec(Frozen):
    """Multiple-shooting discretisation."""

    nodes: Nodes = Nodes()
    integrator: Literal["rk8", "rk4", "rk2", "euler"] = "rk8"  # rk8: Dormand-Prince 8th order
    substeps: _int(ge=1, le=50) = 1


class SolverSpec(Frozen):
    """IPOPT settings and the take-off strategy."""

    tolerance: _num(gt=0, lt=1) = 1e-10
    max_iterations: _int(ge=1, le=100000) = 1000
    max_wall_time_s: _num(gt=0) = 300.0
    takeoff: Literal[TAKEOFF_STRATEGIES] = "auto"  # type: ignore[valid-type]
    # auto: IPOPT's limited-memory mode when the NLP is square (nothing left to optimise), else
    # exact
    hessian: Literal["auto", "exact", "limited-memory"] = "auto"
    # newton: a square NLP started from a solved neighbour is solved by Newton's method on its
    # constraints (IPOPT if Newton does not converge inside the bounds); ipopt: always IPOPT
    square: Literal["newton", "ipopt"] = "newton"
    print_level: _int(ge=0, le=12) = 0
    ipopt: dict[str, float | int | str] = Field(default_factory=dict)


class InitialGuessSpec(Frozen):
    """Where the first iterate comes from: a previous solution file, or the built-in guess."""

    model_config = ConfigDict(populate_by_name=True)
    from_: str | None = Field(None, alias="from", description="path to a solution.json")


class AnalysisSpec(Frozen):
    """Post-processing of a certified gait beyond work and energy."""

    stability: Annotated[bool, Field(strict=True)] = Field(
        True,
        description="Floquet analysis of the return map (a return-map Jacobian per gait; off for "
        "big sweeps)",
    )


#: the problem keys a branch can be continued in (``gait_system.PARAMETERS`` poses each)
CONTINUATION_PARAMETERS = ("gait.speed", "gait.duty_factor.target", "gait.touchdown_angle_deg",
                           "model.damping", "model.leg_stiffness", "model.hip_to_com",
                           "vp.radius", "vp.angle_deg")


class ContinuationSpec(Frozen):
    """``tslip-opt continue`` of this problem, as its flags say it (a flag given overrides the
    key): the key continued in, where to stop, the first step in the key's units, the points
    per direction, the directions and a ``solution.json`` to start from."""

    model_config = ConfigDict(populate_by_name=True)
    parameter: Literal[CONTINUATION_PARAMETERS]  # type: ignore[valid-type]
    to: Finite | None = Field(None, description="continue towards this value only, ending there")
    step: Positive | None = Field(None, description="first step, in the parameter's units")
    max_points: _int(ge=1, le=100000) = Field(50, description="points per direction, -")
    directions: Literal["both", "up", "down"] = "both"
    from_: str | None = Field(None, alias="from", description="a solution.json to start from "
                              "(re-solved and certified at this problem); default: solve it")
    switch_branches: bool = Field(False, description="at a branch point and a period doubling, "
                                  "walk the branches leaving it too")


#: A touch-down-law gain: a number, ``free`` (designed by ``tslip-opt stabilize`` within
#: ``CONTROL_GAIN_BOUNDS``) or ``{min, max}`` (designed within these bounds).
Gain = Finite | Literal["free"] | Bounds
#: Default design bounds of a ``free`` gain, in its units.
CONTROL_GAIN_BOUNDS = {"k_speed": (-40.0, 40.0), "k_height": (-200.0, 200.0),
                       "k_trunk": (-4.0, 4.0)}


class ControlSpec(Frozen):
    """Touch-down leg-angle law applied at each flight apex (Raibert's foot placement and the
    paper's trunk term, Sec. 3.2): theta_TD = theta* + k_speed (vx_apex - vx*) + k_height
    (y_apex - y*) + k_trunk (trunk angle at apex - its gait value), the starred values the
    gait's own, so that the gait stays a fixed point; ``none``: the open loop."""

    k_speed: Gain = Field(0.0, description="deg of leg angle per m/s of apex speed error")
    k_height: Gain = Field(0.0, description="deg of leg angle per m of apex height error "
                                            "(height above the local ground)")
    k_trunk: Gain = Field(0.0, description="deg of leg angle per deg of apex trunk-angle error")

    @field_validator("k_speed", "k_height", "k_trunk", mode="before")
    @classmethod
    def _gain_kind(cls, value):
        """Say what a gain may be (the union's first member's "not a number" would not)."""
        if isinstance(value, dict):
            try:
                return Bounds.model_validate(value)
            except ValidationError as exc:
                err = exc.errors()[0]
                where = "".join(f"`{part}`: " for part in err["loc"])
                msg = where + err["msg"].removeprefix("Value error, ")
                raise ValueError(f"design bounds {{min, max}}: {msg}") from None
        if value == "free" or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            return value
        raise ValueError("a gain is a number, `free`, or design bounds {min, max}")

    @property
    def free_gains(self) -> dict[str, tuple[float, float]]:
        """The gains left to design, with their bounds."""
        out = {}
        for name, default in CONTROL_GAIN_BOUNDS.items():
            value = getattr(self, name)
            if value == "free":
                out[name] = default
            elif isinstance(value, Bounds):
                out[name] = (value.min, value.max)
        return out


class OutputSpec(Frozen):
    """Where results are written."""

    directory: str | None = Field(None, description="default: results/<problem file stem>")


class Problem(Frozen):
    """A complete, resolved gait problem."""

    model: ModelSpec = ModelSpec()
    gait: GaitSpec
    vp: VPSpec = VPSpec()
    free: FreeSpec = FreeSpec(**DEFAULT_FREE)
    objective: tuple[ObjectiveTerm, ...] = (ObjectiveTerm(name="positive_hip_work"),)
    transcription: TranscriptionSpec = TranscriptionSpec()
    solver: SolverSpec = SolverSpec()
    initial_guess: InitialGuessSpec = InitialGuessSpec()
    analysis: AnalysisSpec = AnalysisSpec()
    output: OutputSpec = OutputSpec()
    continuation: ContinuationSpec | None = None
    control: ControlSpec | None = Field(None, description="touch-down-angle feedback; "
                                        "none (default): open loop")

    @field_validator("control", mode="before")
    @classmethod
    def _control_none(cls, value):
        """``control: none`` is the open loop, as an absent section."""
        if value is None or value == "none":
            return None
        if not isinstance(value, (dict, ControlSpec)):
            raise ValueError("`none` or a mapping of gains (k_speed, k_height, k_trunk)")
        return value

    @model_validator(mode="before")
    @classmethod
    def _speed_defaults(cls, data):
        """Fill touch-down angle and damping from the paper's speed trends when not given."""
        if not isinstance(data, dict) or not isinstance(data.get("gait"), dict):
            return data
        speed = data["gait"].get("speed")
        if (
            not isinstance(speed, (int, float))
            or isinstance(speed, bool)
            or not math.isfinite(speed)
        ):
            return data
        frac = min(max((speed - 4.0) / 6.0, 0.0), 1.0)
        gait = dict(data["gait"])
        gait.setdefault("touchdown_angle_deg", round(60.0 - 20.0 * frac, 3))
        data = {**data, "gait": gait}
        model = data.get("model", {})
        if isinstance(model, dict) and model.get("damping") is None:
            damping = (
                2400.0 - 1200.0 * frac if model.get("damper", "bilinear") == "bilinear" else 600.0
            )
            data["model"] = {**model, "damping": round(damping, 3)}
        return data

    @model_validator(mode="after")
    def _free_values_inside_bounds(self):
        for name in DESIGN_PARAMETERS:
            b = getattr(self.free, name)
            value = self.design_value(name)
            if b is not None and not (b.min <= value <= b.max):
                raise ValueError(f"`free.{name}` = [{b.min}, {b.max}] does not contain the "
                                 f"initial value {value} (set it, or widen the bounds)")
        return self

    def design_value(self, name: str) -> float:
        """Current (fixed or initial) value of a design parameter (a name of ``free``)."""
        return dp.BY_NAME[name].value(self)

    def resolved(self) -> dict:
        """The fully resolved problem as plain data (what ``check`` prints); without a control
        law the key is left out, so that open-loop problems keep their digests."""
        return self.model_dump(
            mode="json", by_alias=True, exclude={"control"} if self.control is None else None
        )

    def digest(self) -> str:
        """Stable hash of the resolved problem (sweeps skip cases with an identical hash); the
        ``continuation`` section is left out: it says how to walk a branch, not which gait."""
        gait = {k: v for k, v in self.resolved().items() if k != "continuation"}
        text = json.dumps(gait, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, changes: dict[str, Any]) -> Problem:
        """A new problem with the dotted keys of ``changes`` set (``{"gait.speed": 6.0}``),
        validated like a problem file: an unknown key or a bad value is the same one-line
        ``SpecError``. The changes apply to the resolved problem, so defaults already filled in
        stay as they are: the touch-down angle and damping derived from the old speed are kept
        for a new speed (set them in ``changes`` too to change them)."""
        source = "Problem.replace"
        data = self.resolved()
        for key, value in changes.items():
            check_dotted_key(key, source)
            try:
                set_path(data, key, value)
            except SpecError as exc:
                raise SpecError(f"{source}: {exc}") from None
        return parse_problem(data, source)


# --- loading -----------------------------------------------------------------------------------

class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys instead of keeping the last one."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                line = key_node.start_mark.line + 1
                raise SpecError(f"duplicate key `{key}` at line {line}")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str | Path) -> Any:
    """Read a YAML file strictly (UTF-8, no duplicate keys); errors are one-line ``SpecError``s."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SpecError(f"{path}: cannot read file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - SafeLoader subclass
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError(f"{path}: invalid YAML: {where}{problem}") from None


def _submodel(model_cls, name: str):
    """The spec class of field ``name`` of ``model_cls`` (also inside ``X | None`` or
    ``tuple[X, ...]``), or None for a plain value, a free mapping or an unknown field."""
    field = model_cls.model_fields.get(name)
    ann = field.annotation if field is not None else None
    args = getattr(ann, "__args__", ())
    for sub in (ann, *args, *[a for arg in args for a in getattr(arg, "__args__", ())]):
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            return sub
    return None


def _fields(model_cls) -> list[str]:
    """The keys a mapping of ``model_cls`` allows (aliases where a field has one)."""
    return [f.alias or name for name, f in model_cls.model_fields.items()]


def _allowed_keys(model_cls, loc) -> list[str]:
    """Field names allowed at the mapping that contains ``loc`` (list indices skipped)."""
    cls = model_cls
    for part in loc[:-1]:
        if not isinstance(part, int):
            cls = _submodel(cls, part)
            if cls is None:
                return []
    return _fields(cls)


def unknown_key_message(path: str, allowed: list[str]) -> str:
    """"unknown key `a.b`; did you mean `c`?" with the closest allowed name, else the list."""
    close = difflib.get_close_matches(path.rsplit(".", 1)[-1], allowed, n=1)
    if close:
        return f"unknown key `{path}`; did you mean `{close[0]}`?"
    return f"unknown key `{path}`; allowed here: {', '.join(allowed)}"


def check_dotted_key(dotted: str, where: str) -> None:
    """Reject a dotted problem key (``gait.speed``) that names no field: a ``SpecError``
    "<where>: unknown key ..." with the closest allowed name. Below a free mapping
    (``solver.ipopt``) any key is allowed."""
    cls = Problem
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        if part.isdigit():  # an index into a list (`objective.0`): the list is checked whole
            continue
        if part not in _fields(cls):
            path = ".".join(parts[:i + 1])
            raise SpecError(f"{where}: {unknown_key_message(path, _fields(cls))}")
        cls = _submodel(cls, part)
        if cls is None:
            return


def set_path(data: dict, dotted: str, value) -> None:
    """Set ``data[a][b] = value`` for ``dotted`` = "a.b", creating missing sections."""
    keys = dotted.split(".")
    node = data
    for k in keys[:-1]:
        child = node.get(k)
        if child is None:
            child = node[k] = {}
        if not isinstance(child, dict):
            raise SpecError(f"`{dotted}`: `{k}` is not a section")
        node = child
    node[keys[-1]] = value


_UNION_TAGS = {"float", "int", "str", "bool"}  # pydantic's names of union members in error paths


def format_validation_error(exc: ValidationError, model_cls, source: str) -> str:
    """One line: the key path, the bad value and what is allowed. One error only: the first
    unknown key if there is one (a misspelt key also shows up as a missing one), else the first."""
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and (
        "[" in p or p.startswith("function-") or p in _UNION_TAGS)))
    path = ".".join(str(p) for p in loc)
    value = err.get("input")
    if not path:  # a whole-problem check: its message names the keys itself
        return f"{source}: {err['msg'].removeprefix('Value error, ')}"
    if err["type"] == "extra_forbidden":
        return f"{source}: {unknown_key_message(path, _allowed_keys(model_cls, loc))}"
    if err["type"] == "missing":
        return f"{source}: `{path}`: required key is missing"
    msg = err["msg"].removeprefix("Value error, ")
    shown = (
        json.dumps(value)
        if isinstance(value, (int, float, str, bool)) or value is None
        else type(value).__name__
    )
    return f"{source}: `{path}` = {shown}: {msg}"


def parse_problem(data: Any, source: str = "problem") -> Problem:
    """Validate plain data (from YAML) into a ``Problem``; raises a one-line ``SpecError``."""
    if not isinstance(data, dict):
        raise SpecError(f"{source}: the file must be a mapping of sections "
                        f"(model, gait, vp, free, objective, ...), got {type(data).__name__}")
    try:
        return Problem.model_validate(data)
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, Problem, source)) from None


#: The required keys of a sweep file (``sweep_spec.SweepSpec``): a file with them is not a problem.
SWEEP_KEYS = ("base", "grid")


def quoted(keys) -> str:
    """`a`, `b` and `c`: keys for a message."""
    names = [f"`{k}`" for k in keys]
    return " and ".join(filter(None, [", ".join(names[:-1]), names[-1]]))


def load_problem(path: str | Path) -> Problem:
    """Load and validate a problem YAML file; a sweep file is recognised and sent to ``sweep``."""
    data = read_yaml(path)
    marks = [k for k in SWEEP_KEYS if k in data] if isinstance(data, dict) else []
    if marks and "gait" not in data:
        raise SpecError(f"{path}: this is a sweep file (it has {quoted(marks)}), not a problem: "
                        f"run `tslip-opt sweep {path}`")
    return parse_problem(data, str(path))


def initial_guess_path(problem: Problem, source: str | Path | None = None) -> Path | None:
    """The solution file ``initial_guess.from`` names, relative to the working directory or else
    to the problem file ``source``; None when there is none. A missing file is a ``SpecError``
    naming the problem file (``check`` and ``solve`` both reject it through here)."""
    name = problem.initial_guess.from_
    if name is None:
        return None
    candidates = [Path(name)] + ([Path(source).parent / name] if source else [])
    found = next((c for c in candidates if c.exists()), None)
    if found is None:
        where = " or ".join(str(c) for c in candidates)
        raise SpecError(f"{source or 'problem'}: `initial_guess.from` = {name!r}: no such file "
                        f"(looked for {where})")
    return found


def output_directory(problem: Problem, source: str | Path | None) -> Path:
    """Where a solve writes: ``output.directory`` or ``results/<problem file stem>``."""
    if problem.output.directory:
        return Path(problem.output.directory)
    stem = Path(source).stem if source else "problem"
    return Path("results") / stem
