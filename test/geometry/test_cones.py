from helpers import nearly
import numpy as np
import pytest

from contact_state_estimator.geometry.cones import ConvexCone, cone_sum


def cone(*gens):
    return ConvexCone.from_generators(np.array(gens, dtype=float))


def test_octant_has_three_facets_and_exact_membership():
    c = cone([1, 0, 0], [0, 1, 0], [0, 0, 1])
    assert len(c.normals) == 3
    pts = np.array([[1, 2, 3], [0, 0, 1], [-1e-12, 1, 1], [1, 1, -1]], dtype=float)
    assert c.contains(pts).tolist() == [True, True, False, False]


def test_ray_is_only_its_direction():
    c = cone([1, 1, 0])
    assert nearly(c, [[2.0, 2.0, 0.0], [-1.0, -1.0, 0.0], [1.0, 1.0, 1e-9]]) == [True, False, False]


def test_planar_wedge():
    c = cone([1, 0, 0], [0, 1, 0])
    assert nearly(c, [[1.0, 1.0, 0.0], [1.0, -0.1, 0.0], [1.0, 1.0, 0.1]]) == [True, False, False]


def test_line_from_opposed_generators():
    c = cone([0, 0, 1], [0, 0, -1])
    assert nearly(c, [[0.0, 0.0, -5.0], [0.0, 0.0, 5.0], [0.1, 0.0, 1.0]]) == [True, True, False]


def test_half_space_and_whole_space():
    half = cone([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1])
    assert half.contains(np.array([[5.0, -3.0, 0.0], [0.0, 0.0, -1.0]])).tolist() == [True, False]
    everything = cone([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1])
    assert everything.is_everything
    assert everything.contains(np.array([[3.0, -2.0, -7.0]])).tolist() == [True]


def test_wedge_times_line_keeps_both_directions_of_the_line_as_rays():
    c = cone([1, 1, 0], [-1, 1, 0], [0, 0, 1], [0, 0, -1])
    assert len(c.normals) == 2
    rays = np.round(c.rays, 9).tolist()
    assert [0.0, 0.0, 1.0] in rays and [0.0, 0.0, -1.0] in rays


def test_generators_that_positively_span_give_the_whole_space():
    assert cone([1, 1, 0], [-1, 1, 0], [0, -1, 1], [0, -1, -1]).is_everything


@pytest.mark.parametrize(('start', 'end', 'meets'), [
    ([-1, 1, 1], [1, 1, 1], True),     # crosses the octant
    ([-1, 1, 1], [-0.5, 1, 1], False),  # stays outside
    ([-1, 1, 1], [0, 1, 1], True),      # ends on the boundary
    ([1, 1, 1], [2, 2, 2], True),       # inside
])
def test_segment_clipping(start, end, meets):
    c = cone([1, 0, 0], [0, 1, 0], [0, 0, 1])
    assert bool(c.meets_segments(np.array([start], float), np.array([end], float))[0]) is meets


def test_segment_crossing_a_planar_wedge():
    c = cone([1, 0, 0], [0, 1, 0])
    start, end = np.array([[0.5, 0.5, -1.0], [3.0, -1.0, -1.0]]), np.array([[0.5, 0.5, 1.0], [3.0, -1.0, 1.0]])
    assert c.meets_segments(start, end).tolist() == [True, False]


def test_cone_sum_of_opposed_rays_is_a_line():
    s = cone_sum([cone([1, 0, 0.2]), cone([-1, 0, -0.2])])
    assert nearly(s, [[-2.0, 0.0, -0.4], [2.0, 0.0, 0.4], [2.0, 0.0, 0.5]]) == [True, True, False]


def test_zero_generator_rejected():
    with pytest.raises(ValueError, match='non-zero generator'):
        cone([0, 0, 0])


def test_pair_crosses_and_unique_rows_give_numpys_floats():
    """The vectorised helpers against the calls they replaced: np.cross pair by pair, np.unique on rounded rows
    (first occurrences, in order; -0.0 and 0.0 one key), bit for bit."""
    from itertools import combinations

    from contact_state_estimator.geometry.cones import _pair_crosses, _unique_rows
    rng = np.random.default_rng(4)
    for n in (0, 1, 2, 3, 7):
        rows = rng.normal(size=(n, 3))
        expected = np.array([np.cross(a, b) for a, b in combinations(rows, 2)]).reshape(-1, 3)
        assert _pair_crosses(rows).tobytes() == expected.tobytes()
    rows = rng.normal(size=(30, 3)).round(2)
    rows = np.vstack([rows, rows[::3], rows[:4] + 1e-12, [[0.0, -0.0, 1.0], [-0.0, 0.0, 1.0]]])
    _, index = np.unique(np.round(rows, 9), axis=0, return_index=True)
    assert _unique_rows(rows).tobytes() == rows[np.sort(index)].tobytes()
    assert _unique_rows(np.zeros((0, 3))).shape == (0, 3)
