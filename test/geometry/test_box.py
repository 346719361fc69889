import numpy as np

from contact_state_estimator.geometry.box import EDGES, VERTEX_SIGNS, contains_origin, rays_hit, vertices


def test_box_has_8_vertices_and_12_edges_along_one_axis():
    assert VERTEX_SIGNS.shape == (8, 3)
    assert EDGES.shape == (12, 2)
    for a, b in EDGES:
        assert np.count_nonzero(VERTEX_SIGNS[a] != VERTEX_SIGNS[b]) == 1


def test_vertices_are_centre_plus_minus_eps():
    v = vertices(np.array([[1.0, 2.0, 3.0]]), np.array([0.1, 0.2, 0.3]))
    assert v.shape == (1, 8, 3)
    assert np.allclose(v.min(axis=1), [0.9, 1.8, 2.7]) and np.allclose(v.max(axis=1), [1.1, 2.2, 3.3])


def test_contains_origin_is_inclusive():
    eps = np.array([1.0, 1.0, 1.0])
    c = np.array([[1.0, -1.0, 0.5], [1.0000001, 0.0, 0.0]])
    assert contains_origin(c, eps).tolist() == [True, False]


def test_rays_hit_box_including_axis_parallel_rays_and_tau_zero():
    eps = np.array([0.1, 0.1, 0.1])
    centres = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0], [1.0, 1.0, 0.05]])
    assert rays_hit(np.array([[1.0, 0.0, 0.0]]), centres, eps).tolist() == [True, False, False]
    assert rays_hit(np.array([[0.0, 0.0, 1.0]]), centres, eps).tolist() == [False, True, False]
    assert rays_hit(np.array([[1.0, 1.0, 0.0]]), centres, eps).tolist() == [False, False, True]
    assert rays_hit(np.array([[-1.0, 0.0, 0.0]]), centres, eps).tolist() == [False, False, False]
