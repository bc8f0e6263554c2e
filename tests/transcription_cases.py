"""Representative NLP structures for the transcription's regression checks.

``python tests/transcription_cases.py layout`` writes ``tests/transcription_layout.json`` (the
constraint-block layout of every case, which ``test_transcription`` compares against);
``python tests/transcription_cases.py digests OUT.json`` records every case's
``codegen.digest`` and its constraint bounds (lbg, ubg from ``posed.PosedProblem.bounds``) for
comparing a refactor of the builder on one machine (digests depend on the CPU and compiler:
they are not stored in the repository).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYOUT_FILE = Path(__file__).with_name("transcription_layout.json")

# the paper grid's base (problems/paper_sweep.yaml)
PAPER = {"model": {"preset": "ostrich"}, "gait": {"speed": 4.0, "duty_factor": {"target": 0.5}},
         "vp": {"radius": 0.4, "frame": "body", "mode": "exact"},
         "free": {"damping": {"min": 0, "max": 20000},
                  "touchdown_angle_deg": {"min": 20, "max": 85}},
         "objective": [{"name": "positive_hip_work", "weight": 1}]}
GUARDS = ("leg_length", "grf", "apex", "mpcc")
#: the cases whose block layout is stored in LAYOUT_FILE (each a different mix of blocks)
LAYOUT_CASES = ("paper_body_leg_length", "paper_world_mpcc", "mode_relaxed_mpcc",
                "mode_free_world_apex", "rk4_substeps2_constraint", "rk4_substeps2_free",
                "peak_hip_torque", "pure_slip", "duty_free", "trunk_angle_world",
                "vp_radius_free")


def _with(changes: dict) -> dict:
    """The paper base with dotted keys set."""
    data = json.loads(json.dumps(PAPER))
    for dotted, value in changes.items():
        *path, last = dotted.split(".")
        node = data
        for part in path:
            node = node.setdefault(part, {})
        node[last] = value
    return data


def cases() -> dict:
    """Name -> (problem data, take-off guard)."""
    out = {}
    for guard in GUARDS:  # the paper grid's 8 structures
        out[f"paper_body_{guard}"] = (_with({}), guard)
        out[f"paper_world_{guard}"] = (_with({"vp.radius": -0.4, "vp.frame": "world"}), guard)
    out["paper_world_r0_apex"] = (_with({"vp.radius": 0.0, "vp.frame": "world"}), "apex")
    for mode in ("constraint", "relaxed", "free"):
        for guard in ("leg_length", "mpcc"):
            out[f"mode_{mode}_{guard}"] = (_with({"vp.mode": mode}), guard)
    out["mode_free_world_apex"] = (_with({"vp.mode": "free", "vp.radius": -0.2,
                                          "vp.frame": "world"}), "apex")
    rk4 = {"transcription": {"integrator": "rk4", "substeps": 2}}
    out["rk4_substeps2_exact"] = (_with(rk4), "leg_length")
    out["rk4_substeps2_constraint"] = (_with({**rk4, "vp.mode": "constraint"}), "grf")
    out["rk4_substeps2_free"] = (_with({**rk4, "vp.mode": "free"}), "mpcc")
    out["peak_hip_torque"] = (_with({"objective": [{"name": "peak_hip_torque"}]}), "leg_length")
    out["peak_hip_torque_relaxed"] = (_with({"objective": [{"name": "peak_hip_torque"}],
                                             "vp.mode": "relaxed"}), "apex")
    lsq = {"name": "target_least_squares",
           "targets": {"duty_factor": 0.45, "peak_vertical_grf_bw": 2.5}}
    out["target_least_squares"] = (_with({"objective": [lsq, {"name": "damper_work",
                                                              "weight": 0.1}]}), "leg_length")
    out["all_objectives_free"] = (_with({"vp.mode": "free", "objective": [
        {"name": n} for n in ("positive_hip_work", "absolute_hip_work", "hip_cot_net",
                              "hip_torque_squared", "damper_work", "absolute_leg_work")]}), "grf")
    from tslip_opt.spec import read_yaml

    out["pure_slip"] = (read_yaml(ROOT / "problems" / "slip.yaml"), "leg_length")
    out["duty_free"] = (_with({"gait.duty_factor": None}), "leg_length")
    out["duty_range"] = (_with({"gait.duty_factor": {"min": 0.4, "max": 0.6}}), "apex")
    out["trunk_angle"] = (_with({"gait.trunk_angle_deg": 80.0}), "leg_length")
    out["trunk_angle_world"] = (_with({"gait.trunk_angle_deg": 80.0, "vp.radius": -0.4,
                                       "vp.frame": "world"}), "mpcc")
    out["vp_radius_free"] = (_with({"free.vp_radius": {"min": -0.6, "max": 0.6},
                                    "free.leg_stiffness": {"min": 5000, "max": 60000}}), "grf")
    return out


def problem_and_key(name: str):
    from tslip_opt.posed import structure_key
    from tslip_opt.spec import parse_problem

    data, guard = cases()[name]
    problem = parse_problem(data, name)
    return problem, structure_key(problem, guard)


def layout(name: str) -> list:
    """The constraint-block layout of a case, as plain data."""
    from tslip_opt.transcription import build_nlp

    _, key = problem_and_key(name)
    return [[b.name, b.phase, list(b.nodes), list(b.components), b.start, b.stop]
            for b in build_nlp(key).blocks]


def _plain(bound):
    if isinstance(bound, (int, float)):
        return float(bound)
    if isinstance(bound, tuple):
        return [float(v) for v in bound]
    return repr(bound)


def digests() -> dict:
    from tslip_opt import codegen
    from tslip_opt.posed import pose
    from tslip_opt.transcription import build_nlp

    out = {}
    for name in cases():
        problem, key = problem_and_key(name)
        nlp = build_nlp(key)
        _, _, lbg, ubg = pose(problem).bounds(nlp)
        out[name] = {"digest": codegen.digest(key), "lbg": lbg.tolist(), "ubg": ubg.tolist(),
                     "blocks": [[b.name, b.phase, list(b.nodes), list(b.components), b.start,
                                 b.stop, _plain(b.lower), _plain(b.upper)] for b in nlp.blocks]}
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    if sys.argv[1] == "layout":
        lines = [f'  "{name}": [\n' + ",\n".join(f"    {json.dumps(b)}" for b in layout(name))
                 + "\n  ]" for name in LAYOUT_CASES]
        LAYOUT_FILE.write_text("{\n" + ",\n".join(lines) + "\n}\n")
    else:
        Path(sys.argv[2]).write_text(json.dumps(digests(), indent=1))
