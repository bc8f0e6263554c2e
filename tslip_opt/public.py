"""The Python API's own functions (the rest of ``tslip_opt``'s face is re-exported from the
stages): a problem from a file or a mapping, and a sweep run in one call. CasADi is imported
only when something is solved."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .errors import SpecError
from .results import SweepResult
from .spec import Problem, parse_problem
from .spec import load_problem as load_problem_file


def load_problem(source: str | Path | Mapping) -> Problem:
    """A validated problem from a YAML file or from a mapping of its sections (as in the file);
    bad input raises the one-line ``SpecError`` of the command line."""
    if isinstance(source, Mapping):
        return parse_problem(dict(source))
    return load_problem_file(source)


def run_sweep(source, output: str | Path | None = None, jobs: int = 1,
              progress: bool = False) -> SweepResult:
    """Run a sweep file (or a ``sweep_spec.Sweep`` already loaded) into ``output`` (default: the
    file's ``output.directory``) with ``jobs`` local processes; resumes like the CLI."""
    from .sweep_run import run_sweep as run
    from .sweep_spec import Sweep, load_sweep
    from .sweep_summary import summary_rows

    if jobs < 1:
        raise SpecError(f"`jobs` = {jobs}: must be at least 1")
    sweep = source if isinstance(source, Sweep) else load_sweep(source)
    directory = Path(output) if output is not None else sweep.output_directory()
    run(sweep, directory, jobs=jobs, progress=progress)
    return SweepResult(directory, tuple(summary_rows(sweep, directory)))
