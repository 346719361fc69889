"""Small helpers shared by the tests."""

import numpy as np


def nearly(c, points):
    """Membership up to rounding: lower-dimensional cones have measure zero."""
    points = np.asarray(points, dtype=float)
    scale = np.linalg.norm(points, axis=1)
    return np.all(points @ c.normals.T >= -1e-12 * scale[:, None], axis=1).tolist()
