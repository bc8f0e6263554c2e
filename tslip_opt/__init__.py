"""tslip-opt: periodic running gaits of the trunk-SLIP model by trajectory optimisation.

Stages, each importing only stages before it: ``spec`` (YAML -> frozen problem) -> ``model``
(CasADi) -> ``transcription`` (multiple-shooting NLP) -> ``solver`` (IPOPT) -> ``solution``
(writing results) -> ``verify`` (re-simulation certificate) -> ``analysis`` -> ``results``
(reading them back) -> ``ranking``, ``report``, ``export`` -> ``cli``. ``spec``, ``results``,
``ranking``, ``report`` and ``export`` import no CasADi: saved results are shown, compared,
reported and exported without the solver.

The Python API, loaded on first use (``import tslip_opt`` itself imports neither CasADi nor
matplotlib): ``load_problem(path_or_mapping)``, ``solve(problem)``, ``load(directory)``,
``sweep(path, output=None, jobs=1)``, ``compare(paths, objective, by=None)``, the closed loop
of a saved gait (``stabilize(dir)``, ``stabilize_sweep(dir)``, ``perturb_gait(dir, kind, size)``,
``largest_ground_steps(dir)``; docs/guide/closed-loop.md), and the types
``Problem``, ``Solution`` (what ``solve`` and ``load`` both return; ``SavedSolution`` is
another name for it), ``SweepResult``, ``SpecError``, ``TslipError``.
"""
import importlib

__version__ = "0.1.0"

#: public name -> (module, attribute) it is loaded from on first use
_EXPORTS = {"load_problem": ("public", "load_problem"), "load": ("results", "load"),
            "solve": ("api", "solve"), "sweep": ("public", "run_sweep"),
            "compare": ("ranking", "compare"),
            "Problem": ("spec", "Problem"), "Solution": ("solution", "Solution"),
            "SavedSolution": ("solution", "Solution"), "SweepResult": ("results", "SweepResult"),
            "SpecError": ("errors", "SpecError"), "TslipError": ("errors", "TslipError"),
            "continue_branch": ("continuation", "continue_branch"),
            "stabilize": ("perturb", "stabilize"),
            "stabilize_sweep": ("perturb", "stabilize_sweep"),
            "perturb_gait": ("perturb", "perturb"),
            "largest_ground_steps": ("perturb", "robustness")}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        module, attribute = _EXPORTS[name]
        return getattr(importlib.import_module(f".{module}", __name__), attribute)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *__all__])
