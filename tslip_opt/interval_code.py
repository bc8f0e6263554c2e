"""The compiled path of an NLP: C code for the small shooting-interval function alone (one
interval of the stance and its first and second directional derivatives), assembled with the
rest of the NLP into one CasADi graph that calls it.

The interval function is where an NLP evaluation spends its time (a DOP853 step is hundreds of
operations, and its derivatives more), and it depends only on the model structure, the
integrator, the VP mode and the objectives' stance integrals: one small library serves every NLP
structure that shares it (all take-off strategies, guards and node counts alike), and compiles
in seconds where the whole NLP's C (about 6 MB) took minutes. The rest of the NLP (guards,
flight, objective: a few hundred scalar operations) is expanded to one SX function, whose
derivatives CasADi's virtual machine evaluates quickly.

CasADi evaluates an external function's derivatives in batches of a power of two directions
(the largest it finds in the library, ``MAX_DIRECTIONS``): the library holds the forward
derivatives for 1, 2, ... ``MAX_DIRECTIONS`` directions, the adjoint, and the forward
derivatives of the adjoint (the Hessian of the Lagrangian), each its own translation unit so
that they compile in parallel.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca

from .transcription import Key, build_nlp_with, interval_of

#: directions per call of a derivative (1, 2, 4, ...: the library holds every power of two up to
#: it): 2 and 4 evaluate alike on the paper sweep, and 2 compiles in less than half the time
MAX_DIRECTIONS = 2

#: directions per call of a derivative of the rest of the NLP (its SX function): one, so that
#: building its derivatives (at every new structure in every process) takes a third of the
#: time of CasADi's default batches (up to 64), which evaluate no faster on the paper sweep
REST_DIRECTIONS = 1


def function_name(library_name: str, part: str) -> str:
    """The exported name of one of a library's functions (``part``: "" the interval function,
    ``fwdN``, ``adj1`` or ``fwdN_adj1``), in CasADi's naming of derivatives."""
    return f"{part}_{library_name}" if part else library_name


def parts() -> tuple:
    """The library's functions, largest first (compiled in this order for load balance)."""
    fwd = [f"fwd{2**i}" for i in range(MAX_DIRECTIONS.bit_length())]
    return tuple(f"{d}_adj1" for d in reversed(fwd)) + tuple(reversed(fwd)) + ("adj1", "")


def functions(key: Key, library_name: str) -> dict:
    """The CasADi functions of ``key``'s interval library by part (``parts``), named as the
    library exports them."""
    base = interval_of(key)
    interval = ca.Function(
        library_name,
        base.sx_in(),
        base(*base.sx_in()),
        base.name_in(),
        base.name_out(),
        {"is_diff_in": [True] * 5 + [False]},
    )
    adjoint = interval.reverse(1)
    out = {"": interval, "adj1": adjoint}
    for part in parts():
        if part.startswith("fwd"):
            n = int(part[3:].split("_")[0])
            out[part] = (adjoint if part.endswith("_adj1") else interval).forward(n)
    return out


def generate(key: Key, library_name: str, directory: Path) -> list[Path]:
    """Write the C code of ``key``'s interval library into ``directory``: one file per function
    (``parts`` order), so that they compile in parallel; the files written."""
    files, by_part = [], functions(key, library_name)
    for i, part in enumerate(parts()):
        path = directory / f"{library_name}_{i}.c"
        generator = ca.CodeGenerator(path.name, {"with_header": False})
        generator.add(by_part[part])
        generator.generate(str(directory) + "/")
        files.append(path)
    return files


@dataclass
class _Recorder:
    """Stands in for the interval map while the NLP is built: records the intervals' inputs
    and returns symbols for their outputs (``build_nlp_with``)."""

    shapes: tuple  # (rows, columns) of each output of one interval
    inputs: tuple = ()
    outputs: tuple = ()
    count: int = 0

    def __call__(self, n: int):
        def evaluate(*inputs):
            self.inputs, self.count = inputs, n
            self.outputs = tuple(
                ca.MX.sym(f"interval_out{i}", rows, columns * n)
                for i, (rows, columns) in enumerate(self.shapes)
            )
            return self.outputs

        return evaluate


@lru_cache(maxsize=64)
def problem(key: Key, library: str) -> dict:
    """The NLP of ``key`` ({"x", "p", "f", "g"}, as ``build_nlp``'s) with its shooting intervals
    evaluated by the compiled ``library`` (one call each, so that CasADi batches their
    derivatives) and the rest of the NLP expanded to SX."""
    name = Path(library).stem
    interval = ca.external(name, library, {"max_num_dir": MAX_DIRECTIONS})
    recorder = _Recorder(tuple(interval.size_out(i) for i in range(interval.n_out())))
    nlp = build_nlp_with(key, recorder).problem
    x, p = nlp["x"], nlp["p"]
    rest = ca.Function("rest", [x, p, *recorder.outputs], [nlp["f"], nlp["g"]])
    rest = rest.expand("rest", {"max_num_dir": REST_DIRECTIONS})
    calls = [interval(*[value[:, k] for value in recorder.inputs]) for k in range(recorder.count)]
    values = [ca.horzcat(*[call[i] for call in calls]) for i in range(len(recorder.outputs))]
    f, g = rest(x, p, *values)
    return {"x": x, "p": p, "f": f, "g": g}
