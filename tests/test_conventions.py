"""The one conversion between the paper's degrees and internal radians."""
import numpy as np
import pytest

from tslip_opt import conventions as cv


@pytest.mark.parametrize("deg", [-30.0, 0.0, 10.0, 100.0, 125.0])
def test_round_trips(deg):
    assert cv.pitch_to_trunk_deg(cv.trunk_deg_to_pitch(deg)) == pytest.approx(deg)
    assert cv.alpha_to_leg_deg(cv.leg_deg_to_alpha(deg)) == pytest.approx(deg)
    assert cv.pitch_rate_to_trunk_rate_deg(cv.trunk_rate_deg_to_pitch_rate(deg)) == pytest.approx(
        deg
    )


def test_meanings():
    phi = cv.trunk_deg_to_pitch(100.0)  # pronograde: CoM ahead of and slightly below the hip
    axis = np.array([np.cos(phi), np.sin(phi)])
    assert axis[0] > 0.95 and -0.2 < axis[1] < 0
    alpha = cv.leg_deg_to_alpha(60.0)  # touch-down: foot ahead of the hip
    leg = np.array([np.cos(alpha), np.sin(alpha)])  # foot -> hip
    assert leg[0] < 0 and leg[1] > 0
    beta = cv.vp_deg_to_beta(0.0)  # VP straight above the CoM
    assert np.allclose([np.cos(beta), np.sin(beta)], [0, 1])
    # pitching up (front end rising) is counter-clockwise, i.e. a decreasing trunk angle
    assert cv.pitch_rate_to_trunk_rate_deg(1.0) < 0
