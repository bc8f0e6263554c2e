"""tslip-opt: periodic running gaits of the trunk-SLIP model by trajectory optimisation.

Stages, each importing only stages before it: ``spec`` (YAML -> frozen problem) -> ``model``
(CasADi) -> ``transcription`` (multiple-shooting NLP) -> ``solve`` (IPOPT) -> ``solution``
(writing results) -> ``verify`` (re-simulation certificate) -> ``analysis`` -> ``results``
(reading them back) -> ``compare``, ``report``, ``export`` -> ``cli``. ``spec``, ``results``,
``compare``, ``report`` and ``export`` import no CasADi: saved results are shown, compared,
reported and exported without the solver.

The Python API, loaded on first use (``import tslip_opt`` itself imports neither CasADi nor
matplotlib): ``load_problem(path_or_mapping)``, ``solve(problem)``, ``load(directory)``,
``sweep(path, output=None, jobs=1)``, ``compare(paths, objective, by=None)``, and the types
``Problem``, ``Solution``, ``SavedSolution``, ``SweepResult``, ``SpecError``, ``TslipError``.
"""
import importlib
import sys
import types

__version__ = "0.1.0"

#: public name -> (module, attribute) it is loaded from on first use
_EXPORTS = {"load_problem": ("public", "load_problem"), "load": ("results", "load"),
            "Problem": ("spec", "Problem"), "Solution": ("solution", "Solution"),
            "SavedSolution": ("results", "SavedSolution"), "SweepResult": ("public", "SweepResult"),
            "SpecError": ("errors", "SpecError"), "TslipError": ("errors", "TslipError"),
            "continue_branch": ("continuation", "continue_branch")}
#: public functions named like a module of the package: the module is made callable as them
_CALLABLE_MODULES = {"solve": ("api", "solve"), "sweep": ("public", "run_sweep"),
                     "compare": ("compare", "compare")}
__all__ = sorted([*_EXPORTS, *_CALLABLE_MODULES])


def _load(module: str, name: str):
    return getattr(importlib.import_module(f".{module}", __name__), name)


class _CallableModule(types.ModuleType):
    """A module of the package that is also a public function of the same name
    (``tslip_opt.solve(problem)`` while ``from tslip_opt import solve as sv`` stays the module)."""

    def __call__(self, *args, **kwargs):
        return _load(*_CALLABLE_MODULES[self.__name__.rpartition(".")[2]])(*args, **kwargs)


class _Package(types.ModuleType):
    """The package: binding one of ``_CALLABLE_MODULES`` (the import system does so when it
    loads the submodule) makes that module callable."""

    def __setattr__(self, name, value):
        if name in _CALLABLE_MODULES and type(value) is types.ModuleType:
            value.__class__ = _CallableModule
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name: str):
    if name in _EXPORTS:
        return _load(*_EXPORTS[name])
    if name in _CALLABLE_MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *__all__])
