"""Errors a newcomer meets (issue 18): misspelt keys with a suggestion, the wrong kind of file
or directory for a command, a missing warm-start file caught by `check`, `Problem.replace`."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tslip_opt.cli import main
from tslip_opt.errors import SpecError
from tslip_opt.spec import SWEEP_KEYS, parse_problem
from tslip_opt.sweep_spec import SweepSpec

ROOT = Path(__file__).resolve().parents[1]
VPA = ROOT / "problems" / "ostrich_vpa.yaml"


def run(args, capsys):
    """(exit code, stdout, stderr) of the CLI."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(args, capsys) -> str:
    """The CLI's exit code must be 2 with one line on stderr and no traceback; that line."""
    code, _, err = run(args, capsys)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("text,message", [
    # a misspelt required key: the unknown key is named (not "gait.speed: required key is missing")
    ("gait: {sped: 4}\n", "unknown key `gait.sped`; did you mean `speed`?"),
    ("gait: {speed: 4}\nmodel: {mas: 80}\n", "unknown key `model.mas`; did you mean `mass`?"),
    ("gait: {speed: 4}\nobjective: [{nam: damper_work}]\n",
     "unknown key `objective.0.nam`; did you mean `name`?"),
    ("gait: {speed: 4}\ninitial_guess: {frm: x.json}\n",
     "unknown key `initial_guess.frm`; did you mean `from`?"),
    ("gati: {speed: 4}\n", "unknown key `gati`; did you mean `gait`?"),
    # nothing close: the allowed keys are listed
    ("gait: {speed: 4}\nmodel: {xyzzy: 1}\n",
     "unknown key `model.xyzzy`; allowed here: preset, mass"),
])
def test_unknown_key_comes_first_with_the_closest_name(tmp_path, capsys, text, message):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    for args in (["check", path], ["solve", path, "-o", tmp_path / "o"]):
        assert message in one_line_error(args, capsys)
    assert not (tmp_path / "o").exists()


SWEEP = "base: {base}\ngrid:\n  product: {{gait.speed: [4.0, 6.0]}}\n"


@pytest.mark.parametrize("extra,message", [
    ("", None),
    ("grids: {}\n", "unknown key `grids`; did you mean `grid`?"),
    ("overrides:\n  - when: {vp.raduis: 0.4}\n    set: {vp.frame: world}\n",
     "`overrides.0.when`: unknown key `vp.raduis`; did you mean `radius`?"),
    ("overrides:\n  - when: {gait.speed: 4.0}\n    set: {vp.fram: world}\n",
     "`overrides.0.set`: unknown key `vp.fram`; did you mean `frame`?"),
    ("overrides:\n  - when: {gait.speed: 4.0}\n    set: {solver.ipopt.mu_init: 0.1}\n", None),
])
def test_sweep_keys_are_checked_with_the_closest_name(tmp_path, capsys, extra, message):
    path = tmp_path / "s.yaml"
    path.write_text(SWEEP.format(base=VPA) + extra)
    if message is None:  # valid: a free mapping (solver.ipopt) takes any key
        from tslip_opt.sweep_spec import load_sweep
        assert len(load_sweep(path).cases) == 2
        return
    assert message in one_line_error(["sweep", path, "-o", tmp_path / "o", "--quiet"], capsys)
    assert not (tmp_path / "o").exists()


def test_misspelt_grid_key_is_named_before_any_case_is_built(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SWEEP.format(base=VPA).replace("gait.speed", "gait.sped"))
    err = one_line_error(["sweep", path, "-o", tmp_path / "o", "--quiet"], capsys)
    assert "`grid.product`: unknown key `gait.sped`; did you mean `speed`?" in err
    assert "case" not in err


def test_sweep_file_given_to_solve_or_check(tmp_path, capsys):
    for path in (ROOT / "problems" / "paper_sweep.yaml", tmp_path / "s.yaml"):
        if path.parent == tmp_path:  # a sweep whose base is a file
            path.write_text(SWEEP.format(base=VPA))
        for command in (["check", path], ["solve", path, "-o", tmp_path / "o"], ["simulate", path]):
            err = one_line_error(command, capsys)
            assert "this is a sweep file (it has `base` and `grid`)" in err
            assert f"run `tslip-opt sweep {path}`" in err
    assert not (tmp_path / "o").exists()


def test_problem_file_given_to_sweep(tmp_path, capsys):
    err = one_line_error(["sweep", VPA, "-o", tmp_path / "o", "--quiet"], capsys)
    assert "this is a problem file (it has `gait`)" in err and f"run `tslip-opt solve {VPA}`" in err
    assert not (tmp_path / "o").exists()


def test_sweep_keys_are_the_sweep_files_required_keys():
    """The problem loader recognises a sweep file by these keys: the sweep spec's required ones."""
    required = {name for name, f in SweepSpec.model_fields.items() if f.is_required()}
    assert set(SWEEP_KEYS) == required


def test_show_of_a_sweep_directory_names_the_commands(tmp_path, capsys):
    sweep_dir = tmp_path / "sweep"
    (sweep_dir / "cases" / "speed=4").mkdir(parents=True)
    (sweep_dir / "summary.json").write_text(json.dumps({"sweep": "s.yaml", "cases": []}))
    err = one_line_error(["show", sweep_dir], capsys)
    assert "this is a sweep directory" in err and f"tslip-opt report {sweep_dir}" in err
    assert f"tslip-opt show {sweep_dir / 'cases' / '<case-id>'}" in err
    assert "cannot read" in one_line_error(["show", tmp_path / "nothing"], capsys)


@pytest.mark.parametrize("command", ["check", "solve", "simulate"])
def test_missing_initial_guess_file_is_rejected_naming_the_problem_file(tmp_path, capsys, command):
    path = tmp_path / "p.yaml"
    path.write_text("gait: {speed: 4.0}\ninitial_guess: {from: nowhere/solution.json}\n")
    args = [command, path] + (["-o", tmp_path / "o"] if command == "solve" else [])
    err = one_line_error(args, capsys)
    assert f"{path}: `initial_guess.from` = 'nowhere/solution.json': no such file" in err
    assert str(tmp_path / "nowhere" / "solution.json") in err  # where it was looked for
    assert not (tmp_path / "o").exists()


def test_check_rejects_a_foreign_initial_guess_file(tmp_path, capsys):
    (tmp_path / "solution.json").write_text('{"schema_version": 1}')
    path = tmp_path / "p.yaml"
    path.write_text("gait: {speed: 4.0}\ninitial_guess: {from: solution.json}\n")  # beside p.yaml
    for command in ("check", "solve"):  # named alike by both, the problem file first
        err = one_line_error([command, path], capsys)
        assert err.startswith(f"tslip-opt: error: {path}: `initial_guess.from` = 'solution.json': ")
        assert f"{tmp_path / 'solution.json'}: corrupt solution.json" in err


def test_check_accepts_an_initial_guess_beside_the_problem_file(tmp_path, capsys):
    code, _, _ = run(["solve", VPA, "-o", tmp_path / "first"], capsys)
    assert code == 0
    path = tmp_path / "p.yaml"
    path.write_text("gait: {speed: 4.0}\ninitial_guess: {from: first/solution.json}\n")
    code, out, err = run(["check", path], capsys)
    assert code == 0 and "first/solution.json" in out and "is valid" in err


BASE = parse_problem({"gait": {"speed": 4.0}, "vp": {"radius": 0.4}})


def test_replace_returns_a_new_validated_problem():
    changed = BASE.replace({"gait.speed": 6.0, "vp.radius": -0.2, "solver.ipopt.mu_init": 0.1})
    assert (changed.gait.speed, changed.vp.radius) == (6.0, -0.2)
    assert changed.solver.ipopt == {"mu_init": 0.1}
    assert (BASE.gait.speed, BASE.vp.radius) == (4.0, 0.4)  # the original is unchanged
    # values resolved from the old speed stay as they were (documented), unless set too
    assert changed.gait.touchdown_angle_deg == BASE.gait.touchdown_angle_deg == 60.0
    assert changed.model.damping == BASE.model.damping
    assert BASE.replace({}).digest() == BASE.digest()
    assert BASE.replace({"gait.speed": 6.0}) == parse_problem(
        {"gait": {"speed": 6.0, "touchdown_angle_deg": 60.0}, "vp": {"radius": 0.4},
         "model": {"damping": BASE.model.damping}})


@pytest.mark.parametrize("changes,message", [
    ({"gait.speed": -4.0}, "Problem.replace: `gait.speed` = -4.0: Input should be greater than 0"),
    ({"gait.speed": "6"}, "Problem.replace: `gait.speed` = \"6\": Input should be a valid number"),
    ({"vp.radius": float("nan")}, "`vp.radius`"),
    ({"vp.frame": "bdy"}, "`vp.frame` = \"bdy\""),
    ({"free.damping": {"min": 0, "max": 100}}, "does not contain the initial value"),
    ({"gait.sped": 6.0}, "Problem.replace: unknown key `gait.sped`; did you mean `speed`?"),
    ({"gaits.speed": 6.0}, "unknown key `gaits`; did you mean `gait`?"),
    ({"gait.speed.x": 6.0}, "`gait.speed.x`: `speed` is not a section"),
])
def test_replace_rejects_bad_values_and_unknown_keys_like_a_file(changes, message):
    with pytest.raises(SpecError) as info:
        BASE.replace(changes)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_replace_gives_the_message_of_the_same_change_in_a_file(tmp_path, capsys):
    path = tmp_path / "p.yaml"
    path.write_text("gait: {speed: -4.0}\nvp: {radius: 0.4}\n")
    from_file = one_line_error(["check", path], capsys).removeprefix(f"tslip-opt: error: {path}: ")
    with pytest.raises(SpecError) as info:
        BASE.replace({"gait.speed": -4.0})
    assert str(info.value) == f"Problem.replace: {from_file.strip()}"


def test_version(capsys):
    from tslip_opt import __version__
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out == f"tslip-opt {__version__}\n"
    assert __version__ == "0.1.0"


def test_dask_without_the_extra_exits_2_with_the_install_command(tmp_path, capsys, monkeypatch):
    for name in ("distributed", "dask"):  # `import distributed` now raises ImportError
        monkeypatch.setitem(sys.modules, name, None)
    path = tmp_path / "s.yaml"
    path.write_text(SWEEP.format(base=VPA))
    for address in ("local:2", "tcp://127.0.0.1:8786"):
        err = one_line_error(["sweep", path, "-o", tmp_path / "o", "--dask", address], capsys)
        assert "pip install 'tslip-opt[dask]'" in err
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_an_impossible_problem_says_there_is_no_gait(tmp_path, capsys):
    """Duty factor 0.97 at 10 m/s: no gait, said first; the closest iterate's numbers are
    labelled as such; the hint names the duty factor although its row is met (the dynamics'
    rows carry the infeasibility)."""
    path = tmp_path / "p.yaml"
    path.write_text("gait: {speed: 10, duty_factor: {target: 0.97}}\n")
    code, out, _ = run(["solve", path, "-o", tmp_path / "o"], capsys)
    assert code == 1
    lines = out.splitlines()
    assert lines[0].startswith("NO GAIT: not_converged: IPOPT did not converge")
    assert "hint: duty factor 0.97 looks unreachable at 10 m/s" in lines[0]
    label = lines.index("closest iterate (not a gait):")
    assert lines[label + 1].startswith("  speed             10 m/s, duty factor 0.9700")
    assert not any(line.startswith(("speed", "take-off", "status")) for line in lines)
    saved = json.loads((tmp_path / "o" / "solution.json").read_text())
    assert "hint: duty factor 0.97 looks unreachable" in saved["message"]
    code, shown, _ = run(["show", tmp_path / "o"], capsys)
    assert code == 0 and shown.splitlines()[:label + 2] == lines[:label + 2]


def interrupted(args, ready, timeout=120):
    """Run the CLI in its own process group, press Ctrl-C (SIGINT to the group, the CLI and its
    workers) once ``ready(proc)`` holds; (exit code, stderr, seconds from the signal to exit)."""
    proc = subprocess.Popen([sys.executable, "-m", "tslip_opt", *map(str, args)], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            # a test runner started in the background ignores SIGINT: not the CLI
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.time() + timeout
        while not ready(proc) and proc.poll() is None and time.time() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        sent = time.time()
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err, time.time() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_ctrl_c_during_ipopt_exits_130_cleanly(tmp_path):
    """The MPCC takes about 10 s to find this problem infeasible: a Ctrl-C once IPOPT prints its
    iterations stops it at the next check, with one line and no CasADi warning."""
    path = tmp_path / "p.yaml"
    path.write_text("gait: {speed: 10, duty_factor: {target: 0.95}}\nvp: {radius: 0.4}\n"
                    "solver: {takeoff: mpcc, print_level: 5}\n")

    def iterating(proc):
        return "iter    objective" in proc.stdout.readline()

    code, err, seconds = interrupted(["solve", path, "-o", tmp_path / "o"], iterating)
    assert (code, err) == (130, "tslip-opt: interrupted\n")
    assert seconds < 5
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("jobs", [1, 2])
def test_ctrl_c_during_a_sweep_exits_130_cleanly(tmp_path, jobs):
    out = tmp_path / "out"

    def solving(proc):
        return any(out.glob("cases/*/solution.json"))

    args = ["sweep", ROOT / "problems" / "paper_sweep.yaml", "-o", out, "--jobs", jobs, "--quiet"]
    code, err, seconds = interrupted(args, solving)
    assert (code, err) == (130, "tslip-opt: interrupted\n")
    assert seconds < 5 and len(list(out.glob("cases/*/solution.json"))) < 28
    assert not (out / ".sweep.lock").exists() and (out / "summary.json").exists()
