import math

from helpers import nearly
import numpy as np
import pytest

from contact_state_estimator import BasicContact
from contact_state_estimator.tasks.synthetic import sample_point


def test_direction_range_is_normal_plus_minus_friction_and_uncertainty():
    c = BasicContact('c', [[0, 0]], 1.0, friction=0.5, normal_uncertainty=0.1)
    lo, hi = c.direction_range
    assert lo == pytest.approx(1.0 - math.atan(0.5) - 0.1)
    assert hi == pytest.approx(1.0 + math.atan(0.5) + 0.1)


def test_point_contact_is_one_planar_wedge():
    c = BasicContact('c', [[0.0, -1.0]], math.pi / 2, friction=0.2)
    assert len(c.pieces) == 1
    # Force straight up through (0, -1): tau = x fy - y fx = 0; with a torque it is not.
    assert nearly(c.pieces[0], [[0.0, 1.0, 0.0], [0.0, 1.0, 0.1]]) == [True, False]


def test_frictionless_point_is_a_ray():
    c = BasicContact('c', [[2.0, 0.0]], math.pi / 2)
    (piece,) = c.pieces
    assert nearly(piece, [[0.0, 3.0, 6.0], [0.0, -3.0, -6.0], [0.0, 3.0, 5.0]]) == [True, False, False]


def test_zero_width_cone_on_segment_is_one_wedge_of_torques():
    c = BasicContact('c', [[1.0, 0.0], [3.0, 0.0]], math.pi / 2)
    (piece,) = c.pieces
    assert nearly(piece, [[0.0, 1.0, 2.0], [0.0, 1.0, 3.5], [0.0, 1.0, 0.5]]) == [True, False, False]


def test_cone_is_split_where_the_extreme_vertex_changes():
    # A vertical segment and a cone [60deg, 120deg] containing its direction (90deg):
    # the vertex giving the largest torque swaps there, so there are two pieces.
    c = BasicContact('c', [[0.0, 0.0], [0.0, 1.0]], math.pi / 2, friction=math.tan(math.pi / 6))
    assert len(c.pieces) == 2


@pytest.mark.parametrize('seed', range(5))
def test_pieces_cover_exactly_the_model(seed):
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * math.pi, 5))
    region = np.c_[np.cos(angles), np.sin(angles)] * 0.3 + rng.uniform(-1, 1, 2)
    c = BasicContact('c', region, rng.uniform(-3, 3), friction=0.6, normal_uncertainty=0.1)
    lo, hi = c.direction_range
    # Every model wrench is in some piece.
    for _ in range(300):
        w = c.wrench(sample_point(rng, region), rng.uniform(lo, hi), rng.uniform(0.1, 3))
        assert any(nearly(p, [w])[0] for p in c.pieces)
    # A force whose line misses the region is in no piece.
    u = np.array([math.cos(c.normal), math.sin(c.normal)])
    far = np.max(region[:, 0] * u[1] - region[:, 1] * u[0]) + 0.01
    assert not any(p.contains(np.array([[u[0], u[1], far]]))[0] for p in c.pieces)
    # A direction outside the cone is in no piece.
    out = c.wrench(region[0], hi + 0.01, 1.0)
    assert not any(p.contains(out[None, :])[0] for p in c.pieces)


def test_cone_of_pi_or_wider_is_rejected():
    with pytest.raises(ValueError, match='not < pi'):
        BasicContact('c', [[0, 0]], 0.0, friction=1e6, normal_uncertainty=0.1)
