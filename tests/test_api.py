"""The public Python API: ``import tslip_opt`` is cheap, its names load on first use."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

import tslip_opt
from tslip_opt.errors import SpecError

ROOT = Path(__file__).resolve().parents[1]


def test_import_is_cheap_and_names_load_lazily():
    code = ("import sys, tslip_opt\n"
            "heavy = ('tslip_opt.', 'casadi', 'matplotlib')\n"
            "before = {m for m in sys.modules if m.startswith(heavy)}\n"
            "tslip_opt.load_problem; tslip_opt.load; tslip_opt.compare\n"
            "after = {m for m in sys.modules if m.startswith(('casadi', 'matplotlib'))}\n"
            "print(sorted(before), sorted(after), callable(tslip_opt.compare))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[]", "[]", "True"]


def test_public_names():
    assert set(tslip_opt.__all__) <= set(dir(tslip_opt))
    for name in tslip_opt.__all__:
        assert callable(getattr(tslip_opt, name)), name
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        tslip_opt.nonexistent  # noqa: B018


def test_public_functions_stay_functions_after_every_module_is_imported():
    """No module of the package shadows a public function of the same name."""
    import importlib
    import pkgutil
    import types

    for module in pkgutil.iter_modules(tslip_opt.__path__):
        if module.name != "__main__":  # runs the command line
            importlib.import_module(f"tslip_opt.{module.name}")
    from tslip_opt.api import solve
    from tslip_opt.ranking import compare
    assert tslip_opt.solve is solve and tslip_opt.compare is compare
    for name in tslip_opt.__all__:
        assert not isinstance(getattr(tslip_opt, name), types.ModuleType), name


def test_load_problem_from_a_file_or_a_mapping():
    from_file = tslip_opt.load_problem(ROOT / "problems" / "ostrich_vpa.yaml")
    from_mapping = tslip_opt.load_problem({"gait": {"speed": 4.0, "duty_factor": {"target": 0.5}},
                                          "vp": {"radius": 0.4}})
    assert isinstance(from_file, tslip_opt.Problem) and from_mapping.vp.radius == 0.4
    with pytest.raises(SpecError, match="gait.speed"):
        tslip_opt.load_problem({"gait": {"speed": -1.0}})


def test_sweep_rejects_no_jobs(tmp_path):
    with pytest.raises(SpecError, match="`jobs` = 0"):
        tslip_opt.sweep(ROOT / "problems" / "paper_sweep.yaml", tmp_path, jobs=0)


def docs_python_example() -> str:
    """The code block of the docs page "Use it from Python" (docs/guide/python.md)."""
    page = (ROOT / "docs" / "guide" / "python.md").read_text()
    return page.split("```python\n", 1)[1].split("```", 1)[0]


def test_docs_python_example_runs(tmp_path):
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", docs_python_example()], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("success certified")
    assert [line.split()[:2] for line in lines[2:4]] == [["speed=4", "success"],
                                                         ["speed=5", "success"]]
    assert (tmp_path / "results" / "speeds" / "summary.csv").exists()
    assert lines[-1] == "{4.0: 'speed=4', 5.0: 'speed=5'}"


def test_two_threads_solve_at_once_with_the_serial_results():
    """The process's cached solvers are shared: solves from two threads take turns
    (``solver.SOLVER_LOCK``) and find exactly the gaits of serial solves."""
    from concurrent.futures import ThreadPoolExecutor

    base = tslip_opt.load_problem(ROOT / "problems" / "ostrich_vpa.yaml")
    problems = [base, base.replace({"gait.speed": 6.0, "gait.touchdown_angle_deg": 53.3})]
    serial = [tslip_opt.solve(p).raw.objective for p in problems]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(tslip_opt.solve, problems))
    assert [s.status for s in threaded] == ["success", "success"]
    assert [s.raw.objective for s in threaded] == pytest.approx(serial, rel=0, abs=1e-12)
    assert serial[0] != pytest.approx(serial[1])  # two different gaits
