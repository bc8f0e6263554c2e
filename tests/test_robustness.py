"""Robustness: mutated input files always give exit 2 with one line naming the key and write
nothing; time limits are honoured; killed sweeps resume without losing or corrupting results."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tslip_opt.api import solve
from tslip_opt.cli import main
from tslip_opt.spec import load_problem, parse_problem

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("ostrich_*.yaml"))
POSITIVE = [
    "model.mass",
    "model.inertia",
    "model.leg_stiffness",
    "model.leg_rest_length",
    "model.gravity",
    "gait.speed",
    "solver.tolerance",
    "solver.max_wall_time_s",
]
SETTINGS = settings(
    max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def resolved(path):
    return load_problem(path).resolved()


def leaves(data, prefix=""):
    """Dotted paths of the numeric leaves of a nested mapping."""
    out = []
    for key, value in data.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out += leaves(value, path + ".")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out.append(path)
    return out


def mappings(data, prefix=""):
    out = [prefix.rstrip(".")]
    for key, value in data.items():
        if isinstance(value, dict):
            out += mappings(value, f"{prefix}{key}.")
    return out


def set_path(data, dotted, value):
    node = data
    keys = dotted.split(".") if dotted else []
    for k in keys[:-1]:
        node = node[k]
    if keys:
        node[keys[-1]] = value
    return data


def get_node(data, dotted):
    node = data
    for k in dotted.split(".") if dotted else []:
        node = node[k]
    return node


@st.composite
def mutated_problem(draw):
    """(YAML text, key path the error must name) for an always-invalid mutation of a shipped
    file."""
    data = resolved(draw(st.sampled_from(PROBLEMS)))
    kind = draw(
        st.sampled_from(["wrong_type", "non_finite", "non_positive", "unknown_key", "missing"])
    )
    if kind == "wrong_type":
        path = draw(st.sampled_from(leaves(data)))
        set_path(data, path, draw(st.sampled_from(["abc", [1, 2], {"x": 1}, True])))
    elif kind == "non_finite":
        path = draw(
            st.sampled_from(
                [
                    p
                    for p in leaves(data)
                    if not isinstance(get_node(data, p), int)
                    or p.startswith(("model", "gait", "vp"))
                ]
            )
        )
        set_path(data, path, draw(st.sampled_from([float("nan"), float("inf"), float("-inf")])))
    elif kind == "non_positive":
        path = draw(st.sampled_from(POSITIVE))
        set_path(data, path, draw(st.sampled_from([0.0, -1.0, -1e6])))
    elif kind == "unknown_key":
        parent = draw(
            st.sampled_from([m for m in mappings(data) if not m.startswith("solver.ipopt")])
        )
        name = draw(st.from_regex(r"[a-z]{3,8}_x", fullmatch=True))
        get_node(data, parent)[name] = 1
        path = f"{parent}.{name}" if parent else name
    else:
        del data["gait"]["speed"]
        path = "gait.speed"
    return yaml.safe_dump(data), path


@SETTINGS
@given(case=mutated_problem())
def test_mutated_problem_files(case, tmp_path_factory, capsys):
    text, path = case
    folder = tmp_path_factory.mktemp("p")
    f = folder / "p.yaml"
    f.write_text(text)
    for command in (["check", str(f)], ["solve", str(f), "-o", str(folder / "out")]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert path in err, (path, err)
    assert sorted(p.name for p in folder.iterdir()) == ["p.yaml"]  # nothing written


@st.composite
def mutated_sweep(draw):
    data = yaml.safe_load((ROOT / "problems" / "paper_sweep.yaml").read_text())
    kind = draw(st.sampled_from(["empty", "huge", "wrong_value", "unknown", "bad_zip", "bad_base"]))
    if kind == "empty":
        key = draw(st.sampled_from(["gait.speed", "vp.radius"]))
        data["grid"]["product"][key] = []
        return yaml.safe_dump(data), key
    if kind == "huge":
        data["grid"]["product"] = {
            "gait.speed": list(range(1, 101)),
            "vp.radius": [0.01 * i for i in range(100)],
        }
        return yaml.safe_dump(data), "grid"
    if kind == "wrong_value":
        key = draw(st.sampled_from(["gait.speed", "vp.radius"]))
        data["grid"]["product"][key] = [1.0, draw(st.sampled_from(["fast", -3.0, float("nan")]))]
        return yaml.safe_dump(data), key
    if kind == "unknown":
        data[draw(st.sampled_from(["grids", "cases", "base_problem"]))] = 1
        return yaml.safe_dump(data), "unknown key"
    if kind == "bad_zip":
        data["grid"]["zip"] = {"model.mass": [70.0, 80.0], "model.inertia": [10.0]}
        return yaml.safe_dump(data), "zip"
    data["base"]["model"]["mass"] = draw(st.sampled_from([-80, "heavy", None]))
    return yaml.safe_dump(data), "model.mass"


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(case=mutated_sweep())
def test_mutated_sweep_files(case, tmp_path_factory, capsys):
    text, key = case
    folder = tmp_path_factory.mktemp("s")
    f = folder / "s.yaml"
    f.write_text(text)
    assert main(["sweep", str(f), "-o", str(folder / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and key in err, err
    assert sorted(p.name for p in folder.iterdir()) == ["s.yaml"]


@pytest.mark.parametrize("content,message", [
    (b"gait: {speed: 4}\n\xff\xfe", "UTF-8"),
    (b"gait: {speed: 4\n", "invalid YAML"),
    (b"gait: {speed: 4}\ngait: {speed: 5}\n", "duplicate key"),
    (b"\t- [", "invalid YAML"),
])
@pytest.mark.parametrize("command", ["check", "solve", "sweep"])
def test_unreadable_files(tmp_path, capsys, content, message, command):
    f = tmp_path / "f.yaml"
    f.write_bytes(content)
    args = [command, str(f)] + (["-o", str(tmp_path / "o")] if command != "check" else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_unreadable_path(tmp_path, capsys):
    assert main(["check", str(tmp_path / "missing.yaml")]) == 2
    assert main(["show", str(tmp_path)]) == 2
    assert "cannot read" in capsys.readouterr().err


@pytest.mark.parametrize(
    "content",
    [
        b"",
        b"{}",
        b"[1, 2]",
        b'{"schema_version": 1}',
        b"\x00\xff garbage",
        b'{"schema_version": 1, "nlp": {"X": [[1]], "T": [], "D": [], "nc": 0}}',
    ],
)
def test_corrupt_or_foreign_solution_files(tmp_path, capsys, content):
    (tmp_path / "solution.json").write_bytes(content)
    problem = tmp_path / "p.yaml"
    problem.write_text(
        f"gait: {{speed: 4.0}}\ninitial_guess: {{from: {tmp_path / 'solution.json'}}}\n"
    )
    for args in (
        ["show", str(tmp_path)],
        ["report", str(tmp_path)],
        ["solve", str(problem), "-o", str(tmp_path / "o")],
    ):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert "solution" in err and err.count("\n") == 1 and "Traceback" not in err


IMPOSSIBLE_DUTY = {"gait": {"speed": 10.0, "duty_factor": {"target": 0.95}}, "vp": {"radius": 0.4}}


def test_wall_time_limit_is_honoured():
    # the MPCC needs ~1000 iterations (about 10 s) to find this problem infeasible
    problem = parse_problem(
        {**IMPOSSIBLE_DUTY, "solver": {"max_wall_time_s": 1.0, "takeoff": "mpcc"}}
    )
    t0 = time.perf_counter()
    sol = solve(problem)
    elapsed = time.perf_counter() - t0
    assert sol.status == "timeout", sol.message
    assert "max_wall_time_s" in sol.message
    assert elapsed < 4.0  # the limit plus one certificate / bookkeeping


def test_mpcc_is_skipped_when_every_guard_is_infeasible():
    sol = solve(parse_problem(IMPOSSIBLE_DUTY))
    assert sol.status == "not_converged"
    assert [a[0] for a in sol.attempts] == ["leg_length", "grf", "apex"]
    assert all(a[1] == "Infeasible_Problem_Detected" for a in sol.attempts)
    assert "the MPCC was not run" in sol.message and "solver.takeoff: mpcc" in sol.message


def test_sweep_survives_repeated_kills(tmp_path):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"""
base: {ROOT / "problems" / "ostrich_vpa.yaml"}
grid:
  product:
    gait.speed: [4.0, 5.0]
    vp.radius: [0.2, 0.3, 0.4]
""")
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "tslip_opt",
        "sweep",
        str(sweep),
        "-o",
        str(out),
        "--jobs",
        "1",
        "--quiet",
    ]
    written = {}
    for wait_for_cases, extra_delay in ((1, 0.0), (3, 0.3), (4, 0.05)):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 120
        while (
            time.time() < deadline
            and len(list(out.glob("cases/*/solution.json"))) < wait_for_cases
            and proc.poll() is None
        ):
            time.sleep(0.02)
        time.sleep(extra_delay)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        for f in out.glob("cases/*/solution.json"):
            data = json.loads(f.read_text())  # never truncated
            if data["status"] == "success":
                stamp = f.stat().st_mtime_ns
                assert written.setdefault(f, stamp) == stamp  # certified once, never rewritten
    final = subprocess.run(cmd, capture_output=True, text=True)
    assert final.returncode == 0, final.stdout + final.stderr
    files = sorted(out.glob("cases/*/solution.json"))
    assert len(files) == 6
    for f in files:
        assert json.loads(f.read_text())["status"] == "success"
        if f in written:
            assert f.stat().st_mtime_ns == written[f]
    assert not [p for p in out.glob("cases/*/.*")]  # no partial writes left behind


def test_nan_in_the_model_evaluation_is_reported():
    from dataclasses import replace

    import numpy as np

    from tslip_opt import solver as sv
    problem = parse_problem({"gait": {"speed": 4.0}, "vp": {"radius": 0.4}})
    start = sv.default_iterate(problem)
    X = start.X.copy()
    X[5, 1] = np.nan
    sol = solve(problem, start=replace(start, X=X, takeoff="leg_length"), thorough=False)
    assert sol.status == "invalid_evaluation"
    assert "NaN" in sol.message


def test_a_deadline_already_past_gives_a_timeout_not_a_crash():
    problem = parse_problem({"gait": {"speed": 4.0}, "vp": {"radius": 0.4}})
    sol = solve(problem, deadline=time.perf_counter() - 1.0)
    assert sol.status == "timeout" and len(sol.attempts) == 1
