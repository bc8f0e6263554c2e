"""Structure of the transcription: labelled blocks cover every constraint row exactly once."""
import itertools

import pytest

from tslip_opt.model import Structure
from tslip_opt.spec import OBJECTIVES
from tslip_opt.transcription import INTEGRATORS, Key, build_nlp


@pytest.mark.parametrize("mode,takeoff,frame", list(itertools.product(
    ("exact", "constraint", "relaxed", "free"), ("mpcc", "leg_length", "apex", "grf"), ("body", "world"))))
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


def test_integrator_registry():
    assert set(INTEGRATORS) == {"rk4", "rk2", "euler"}
