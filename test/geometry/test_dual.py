import math

import numpy as np
import pytest

from contact_state_estimator.geometry.dual import dual_point, wrench_direction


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


def test_clip_square_by_half_planes():
    from contact_state_estimator.geometry.dual import clip_square
    # x >= 0 and y >= 0 within |x|, |y| <= 2: the square [0, 2]^2.
    poly = clip_square(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), 2.0)
    assert sorted(map(tuple, np.round(poly, 9))) == [(0, 0), (0, 2), (2, 0), (2, 2)]
    assert len(clip_square(np.array([[1.0, 0.0, -5.0]]), 2.0)) == 0


def test_sheet_polygon_of_a_cone_around_a_direction():
    from contact_state_estimator.geometry.cones import ConvexCone
    from contact_state_estimator.geometry.dual import sheet_points, sheet_polygon
    # Directions near (0, 1, 2) (a vertical force through x = 2): dual point (-0.5, 0) on sheet +1.
    gens = np.array([[0.1, 1, 2], [-0.1, 1, 2], [0, 1, 2.2], [0, 1, 1.8]], float)
    cone = ConvexCone.from_generators(gens)
    poly = sheet_polygon(cone.normals, +1, 10.0)
    assert len(poly) >= 3
    from shapely.geometry import Point, Polygon
    assert Polygon(poly).contains(Point(-0.5, 0.0))
    assert len(sheet_polygon(cone.normals, -1, 10.0)) == 0      # nothing with tau < 0
    assert sheet_points(gens, -1).shape == (0, 2)
