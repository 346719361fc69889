import math

import numpy as np
import pytest

from contact_state_estimator.dual import dual_point, wrench_direction


def test_dual_point_is_at_inverse_distance_on_the_normal():
    # A vertical force fy = 1 through x = 2: line x = 2, distance 2 from O, tau = 2.
    x, y, sheet = dual_point(np.array([0.0, 1.0, 2.0]))
    assert sheet == 1
    assert math.hypot(x, y) == pytest.approx(0.5)
    assert (x, y) == pytest.approx((-0.5, 0.0))


def test_negative_torque_sheet_and_infinity():
    assert dual_point(np.array([0.0, 1.0, -2.0]))[2] == -1
    assert dual_point(np.array([3.0, 0.0, 0.0])) == pytest.approx((0.0, 1.0, 0))
    with pytest.raises(ValueError):
        dual_point(np.zeros(3))


def test_round_trip():
    w = np.array([0.3, -1.2, 0.7])
    x, y, sheet = dual_point(w)
    back = wrench_direction(np.array(x), np.array(y), sheet)
    assert np.allclose(back / np.linalg.norm(back), w / np.linalg.norm(w))
