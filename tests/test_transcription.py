"""Structure of the transcription: labelled blocks cover every constraint row exactly once."""
import dataclasses
import itertools
import json

import numpy as np
import pytest

from tslip_opt.model import Structure
from tslip_opt.spec import OBJECTIVES
from tslip_opt.transcription import INTEGRATORS, Key, ProblemBound, build_nlp

from .transcription_cases import LAYOUT_CASES, LAYOUT_FILE, layout, problem_and_key


@pytest.mark.parametrize(
    "mode,takeoff,frame",
    list(
        itertools.product(
            ("exact", "constraint", "relaxed", "free"),
            ("mpcc", "leg_length", "apex", "grf"),
            ("body", "world"),
        )
    ),
)
def test_blocks_tile_the_constraint_vector(mode, takeoff, frame):
    key = Key(Structure(frame), mode, 4, 5, 3, "rk4", 2, takeoff, neutral_pitch=frame == "world",
              trunk_target=mode == "free", objectives=OBJECTIVES, duty=True)
    nlp = build_nlp(key)
    assert nlp.blocks[0].start == 0
    for a, b in zip(nlp.blocks, nlp.blocks[1:]):
        assert a.stop == b.start
    assert nlp.blocks[-1].stop == nlp.problem["g"].numel()
    labels = [nlp.row_label(r) for r in range(nlp.blocks[-1].stop)]
    assert len(set(labels)) == len(labels)  # every row has its own physical label
    assert nlp.problem["x"].numel() == nlp.layout.size == len(nlp.scale)


@pytest.mark.parametrize("case", LAYOUT_CASES)
def test_block_layout_is_unchanged(case):
    """Names, phases, nodes, components and rows of every constraint block, as stored (by
    ``python tests/transcription_cases.py layout``) before the builder was split: a change that
    reorders, drops or adds rows fails here (regenerate the file only for an intended change)."""
    expected = json.loads(LAYOUT_FILE.read_text())[case]
    assert layout(case) == expected


@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_integrator_orders(name):
    """Each tableau is consistent and shows its order on dz/dt = z (global error ~ h^order)."""
    method = INTEGRATORS[name]
    np.testing.assert_allclose(sum(method.b), 1.0, atol=1e-14)
    np.testing.assert_allclose([sum(row) for row in method.a], method.c, atol=1e-14)

    def error(n):
        z = 1.0
        for _ in range(n):
            z = method.step(lambda z, s: z, z, 0.0, 1.0 / n, 1.0 / n)
        return abs(z - np.e)

    n = 2 if method.order > 4 else 8
    observed = np.log2(error(n) / error(2 * n))
    assert abs(observed - method.order) < 0.6



def test_problem_bounds_are_resolved_per_case():
    """The duty factor's and the relaxed VP focus's bounds are the problem's own numbers."""
    problem, key = problem_and_key("duty_range")
    problem = problem.replace({"vp.mode": "relaxed", "vp.tolerance": 0.03})
    blocks = {b.name: b for b in build_nlp(dataclasses.replace(key, vp_mode="relaxed")).blocks}
    assert blocks["duty_factor"].bounds(problem) == (0.4, 0.6)
    assert blocks["vp_focus"].bounds(problem) == (-0.03, 0.03)
    with pytest.raises(ValueError, match="duty_min"):
        ProblemBound("duty_minimum")
