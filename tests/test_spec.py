"""Problem files: shipped files validate, bad files give one line naming the key, exit code 2."""
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import ValidationError

from tslip_opt.cli import main
from tslip_opt.spec import Problem, load_problem, parse_problem

ROOT = Path(__file__).resolve().parents[1]
GOOD = "gait: {speed: 4.0}\n"

# (file text, text the one-line message must contain)
BAD_FILES = [
    ("gait: {speed: -4}\n", "gait.speed"),
    ("gait: {speed: 0}\n", "gait.speed"),
    ("gait: {speed: .nan}\n", "gait.speed"),
    ("gait: {speed: '4'}\n", "gait.speed"),
    ("gait: {}\n", "gait.speed"),
    ("model: {mass: -80}\n" + GOOD, "model.mass"),
    ("model: {inertia: 0}\n" + GOOD, "model.inertia"),
    ("model: {masss: 80}\n" + GOOD, "model.masss"),
    ("model: {preset: emu}\n" + GOOD, "model.preset"),
    ("model: {damper: quadratic}\n" + GOOD, "model.damper"),
    ("model: {hip_to_com: 1.5}\n" + GOOD, "hip_to_com"),
    ("gait: {speed: 4, duty_factor: {target: 1.2}}\n", "gait.duty_factor.target"),
    ("gait: {speed: 4, duty_factor: {target: 0}}\n", "gait.duty_factor.target"),
    ("gait: {speed: 4, duty_factor: {min: 0.6, max: 0.4}}\n", "gait.duty_factor"),
    ("gait: {speed: 4, touchdown_angle_deg: 120}\n", "gait.touchdown_angle_deg"),
    ("vp: {frame: bdy}\n" + GOOD, "vp.frame"),
    ("vp: {mode: sloppy}\n" + GOOD, "vp.mode"),
    ("vp: {radius: .inf}\n" + GOOD, "vp.radius"),
    ("free: {damping: {min: 10, max: 1}}\n" + GOOD, "free.damping"),
    ("free: {mass: {min: 10, max: 100}}\n" + GOOD, "free.mass"),
    ("free: {damping: {min: 0, max: 100}}\n" + GOOD, "free.damping"),  # initial value outside
    ("objective: [{name: speediness}]\n" + GOOD, "objective.0.name"),
    ("objective: [{name: damper_work, weight: -1}]\n" + GOOD, "objective.0.weight"),
    ("objective: [{name: target_least_squares}]\n" + GOOD, "objective.0"),
    ("transcription: {nodes: {compression: 1}}\n" + GOOD, "transcription.nodes.compression"),
    ("transcription: {substeps: 2.5}\n" + GOOD, "transcription.substeps"),
    ("transcription: {integrator: magic}\n" + GOOD, "transcription.integrator"),
    ("solver: {takeoff: never}\n" + GOOD, "solver.takeoff"),
    ("analysis: {stability: 1}\n" + GOOD, "analysis.stability"),
    ("solver: {tolerance: -1}\n" + GOOD, "solver.tolerance"),
    ("outputs: {directory: x}\n" + GOOD, "outputs"),
    ("gait: {speed: 4}\ngait: {speed: 5}\n", "duplicate key `gait`"),
    ("gait: {speed: [4\n", "invalid YAML"),
    ("- 1\n- 2\n", "mapping"),
]


def test_shipped_problems_validate():
    files = sorted((ROOT / "problems").glob("ostrich_*.yaml"))
    assert {f.name for f in files} >= {"ostrich_vpa.yaml", "ostrich_vpb.yaml"}
    vpa = load_problem(ROOT / "problems/ostrich_vpa.yaml")
    assert (vpa.vp.radius, vpa.vp.frame, vpa.gait.speed) == (0.4, "body", 4.0)
    vpb = load_problem(ROOT / "problems/ostrich_vpb.yaml")
    assert (vpb.vp.radius, vpb.vp.frame, vpb.gait.speed) == (-0.4, "world", 6.0)


@pytest.mark.parametrize("text,key", BAD_FILES)
def test_bad_file_gives_one_line_naming_the_key(text, key, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and "Traceback" not in err


def test_non_utf8_file(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_bytes(b"gait: {speed: 4}\n# \xff\xfe\n")
    assert main(["check", str(path)]) == 2
    assert "UTF-8" in capsys.readouterr().err


def test_defaults_are_filled_and_visible():
    problem = parse_problem({"gait": {"speed": 10.0}})
    resolved = problem.resolved()
    assert resolved["model"]["mass"] == 80.0 and resolved["model"]["damping"] == 1200.0
    assert resolved["gait"]["touchdown_angle_deg"] == 40.0
    assert resolved["free"]["damping"] == {"min": 0.0, "max": 20000.0}
    override = parse_problem({"gait": {"speed": 4.0}, "model": {"mass": 70.0}})
    assert override.model.mass == 70.0 and override.model.inertia == 10.0


def test_problem_is_frozen():
    problem = parse_problem({"gait": {"speed": 4.0}})
    with pytest.raises(ValidationError, match="frozen"):
        problem.gait.speed = 5.0  # type: ignore[misc]


def test_schema_lists_every_section(capsys):
    assert main(["schema"]) == 0
    out = capsys.readouterr().out
    for section in Problem.model_fields:
        assert f'"{section}"' in out


def test_cli_runs_as_module_without_traceback(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("vp: {frame: bdy}\n" + GOOD)
    run = subprocess.run([sys.executable, "-m", "tslip_opt", "check", str(path)],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "vp.frame" in run.stderr and "Traceback" not in run.stderr
