"""The single-sample path's two inner loops, written for numba to compile.

Each is the same arithmetic as its numpy counterpart, as plain loops over
arrays, so that one call does what takes the numpy path a handful of calls
(each of which costs more than its arithmetic, and more again when the CPU's
caches are cold, as they are between two samples at 1 kHz).  They run as
plain Python too (slowly), which is how the tests step through them when
numba is missing.

- :func:`separating_axis_flags`: :meth:`SeparatingAxisKernel.evaluate_xyz`'s
  test.  An axis separates the box from a piece when ``a.g + |a|.e < 0``; a
  piece is missed when one of its axes separates; a target is compatible
  when a piece below it is not missed.
- :func:`tracker_step`: :meth:`Tracker.step`'s prediction, update and estimate.
- :func:`sample_step`: both for one sample, with the pose's flags between
  them: what the node does per message when it tracks, in one call.
"""

from __future__ import annotations

import math

import numpy as np


def separating_axis_flags(augmented: np.ndarray, piece_start: np.ndarray, piece_axes: np.ndarray,
                          target_start: np.ndarray, target_pieces: np.ndarray,
                          x: float, y: float, z: float) -> np.ndarray:
    """``(targets,)`` booleans for the sample ``(x, y, z)``.

    ``augmented`` is ``[axes | |axes|.e]`` (axes, 4).  Piece ``p``'s axes are
    ``piece_axes[piece_start[p]:piece_start[p + 1]]``, and target ``t``'s
    pieces ``target_pieces[target_start[t]:target_start[t + 1]]`` (both CSR).
    """
    separates = np.empty(augmented.shape[0], dtype=np.bool_)
    for a in range(augmented.shape[0]):
        separates[a] = augmented[a, 0] * x + augmented[a, 1] * y + augmented[a, 2] * z + augmented[a, 3] < 0.0
    pieces = len(piece_start) - 1
    missed = np.zeros(pieces, dtype=np.bool_)
    for p in range(pieces):
        for k in range(piece_start[p], piece_start[p + 1]):
            if separates[piece_axes[k]]:
                missed[p] = True
                break
    targets = len(target_start) - 1
    out = np.zeros(targets, dtype=np.bool_)
    for t in range(targets):
        for k in range(target_start[t], target_start[t + 1]):
            if not missed[target_pieces[k]]:
                out[t] = True
                break
    return out


def tracker_step(belief: np.ndarray, move: np.ndarray, explain: np.ndarray, proper: np.ndarray,
                 rate: np.ndarray, prior: np.ndarray, fused: np.ndarray, dt: float, weight: float, outlier: float,
                 underflow: float, tie: float, outside: int, run: int, current: int,
                 hold: float) -> tuple[int, np.ndarray, int]:
    """(estimate, posterior, samples outside the fused set in a row) after one sample ``dt`` s after the last.

    :meth:`.Tracker.step`'s arithmetic (:func:`..estimation.tracking.step_numpy`
    and :func:`..estimation.tracking.choose`) as loops: the prediction
    ``stay * belief + ((1 - stay) * belief) @ move`` with ``stay = exp(-dt * rate)``;
    the likelihood ``(1 - outlier) * best + outlier``, ``best`` the largest
    ``explain[s, t]`` over the minimal fused ``t`` (0 where ``s`` is not
    fused), scaled to a largest of 1 and raised to ``weight``; the estimate
    the most probable (ties within ``tie`` to the first), unless the
    ``current`` one is fused and still at least ``hold`` probable, or
    after more than ``run`` samples outside the fused set the most probable
    fused situation (-1 if none).
    """
    n = belief.shape[0]
    predicted = np.empty(n)
    leaving = np.empty(n)
    for i in range(n):
        stay = math.exp(-dt * rate[i])
        predicted[i] = stay * belief[i]
        leaving[i] = (1.0 - stay) * belief[i]
    for i in range(n):
        out = leaving[i]
        if out != 0.0:
            for j in range(n):
                predicted[j] += out * move[i, j]
    minimal = np.zeros(n, dtype=np.bool_)
    for t in range(n):
        if fused[t]:
            keep = True
            for u in range(n):
                if fused[u] and proper[t, u]:
                    keep = False
                    break
            minimal[t] = keep
    posterior = np.empty(n)
    likelihood = np.empty(n)
    scale = 0.0
    for s in range(n):
        best = 0.0
        if fused[s]:
            for t in range(n):
                if minimal[t] and explain[s, t] > best:
                    best = explain[s, t]
        likelihood[s] = (1.0 - outlier) * best + outlier
        scale = max(scale, likelihood[s])
    total = 0.0
    for s in range(n):   # scaled so that the largest is 1 (the posterior is the same; nothing underflows)
        likelihood[s] = (likelihood[s] / scale) ** weight
        posterior[s] = likelihood[s] * predicted[s]
        total += posterior[s]
    if not total > underflow:
        total = 0.0
        for s in range(n):
            posterior[s] = prior[s] * likelihood[s]
            total += posterior[s]
    largest = 0.0
    for s in range(n):
        posterior[s] /= total
        largest = max(largest, posterior[s])
    estimate = 0
    for s in range(n):
        if posterior[s] >= largest * (1.0 - tie):
            estimate = s
            break
    if current >= 0 and current != estimate and fused[current] and posterior[current] >= hold:
        estimate = current   # the current estimate is fused and not yet improbable: it stays
    if fused[estimate]:
        return estimate, posterior, 0
    outside += 1
    if outside <= run:
        return estimate, posterior, outside
    largest = -1.0
    for s in range(n):
        if fused[s] and posterior[s] > largest:
            largest = posterior[s]
    if largest < 0.0:
        return -1, posterior, outside
    for s in range(n):
        if fused[s] and posterior[s] >= largest * (1.0 - tie):
            return s, posterior, outside
    return -1, posterior, outside   # (not reached)


def sample_step(augmented: np.ndarray, piece_start: np.ndarray, piece_axes: np.ndarray,
                target_start: np.ndarray, target_pieces: np.ndarray, x: float, y: float, z: float,
                everything: bool, pose: np.ndarray, use_pose: bool,
                belief: np.ndarray, move: np.ndarray, explain: np.ndarray, proper: np.ndarray, rate: np.ndarray,
                prior: np.ndarray, dt: float, weight: float, outlier: float, underflow: float, tie: float,
                outside: int, run: int, current: int,
                hold: float) -> tuple[np.ndarray, np.ndarray, int, np.ndarray, int]:
    """(compatible, fused, estimate, posterior, outside) of the sample ``(x, y, z)``.

    ``compatible`` is :func:`separating_axis_flags`, or all True when
    ``everything`` (the box holds the zero wrench); ``fused`` is that, and
    ``pose`` where ``use_pose``; then :func:`tracker_step` on ``fused``.
    """
    if everything:
        compatible = np.ones(len(target_start) - 1, dtype=np.bool_)
    else:
        compatible = separating_axis_flags(augmented, piece_start, piece_axes, target_start, target_pieces, x, y, z)
    fused = compatible.copy()
    if use_pose:
        for j in range(fused.shape[0]):
            fused[j] = compatible[j] and pose[j]
    estimate, posterior, outside = tracker_step(belief, move, explain, proper, rate, prior, fused, dt, weight,
                                                outlier, underflow, tie, outside, run, current, hold)
    return compatible, fused, estimate, posterior, outside


def clipped_area(clip: np.ndarray, a: np.ndarray, k: int, b: np.ndarray) -> tuple[float, float]:
    """(area, perimeter) of the convex polygon ``a[:k]`` clipped by the convex, counter-clockwise ``clip``.

    Sutherland-Hodgman, one half-plane per edge of ``clip``; ``a`` and ``b`` are scratch of at least
    ``k + len(clip) + 1`` rows (``a`` is overwritten).
    """
    n = clip.shape[0]
    for e in range(n):
        if k == 0:
            break
        px, py = clip[e, 0], clip[e, 1]
        qx, qy = clip[(e + 1) % n, 0], clip[(e + 1) % n, 1]
        ex, ey = qx - px, qy - py
        out = 0
        for j in range(k):
            sx, sy = a[j, 0], a[j, 1]
            tx, ty = a[(j + 1) % k, 0], a[(j + 1) % k, 1]
            ds = ex * (sy - py) - ey * (sx - px)   # >= 0: inside (left of the edge)
            dt = ex * (ty - py) - ey * (tx - px)
            if ds >= 0.0:
                b[out, 0] = sx
                b[out, 1] = sy
                out += 1
            if (ds >= 0.0) != (dt >= 0.0):
                f = ds / (ds - dt)
                b[out, 0] = sx + f * (tx - sx)
                b[out, 1] = sy + f * (ty - sy)
                out += 1
        for j in range(out):
            a[j, 0] = b[j, 0]
            a[j, 1] = b[j, 1]
        k = out
    if k < 3:
        return 0.0, 0.0
    twice = 0.0
    length = 0.0
    ox, oy = a[0, 0], a[0, 1]   # the shoelace about the first vertex: no cancellation of large products
    for j in range(k):
        x0, y0 = a[j, 0] - ox, a[j, 1] - oy
        x1, y1 = a[(j + 1) % k, 0] - ox, a[(j + 1) % k, 1] - oy
        twice += x0 * y1 - x1 * y0
        length += math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
    # (rounding can leave a degenerate sliver: no area exceeds what its perimeter can enclose)
    return min(abs(twice) * 0.5, length * length / (4.0 * math.pi)), length


def convex_overlap(clip: np.ndarray, subjects: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(areas, perimeters) of each convex ``subjects[i]`` ((m, 2)) clipped by the convex ``clip`` ((n, 2)).

    ``clip`` is counter-clockwise (:func:`clipped_area`).  The intersection of two convex polygons, as
    ``shapely.intersection``'s area and length give it (up to rounding):
    :meth:`..tasks.feasibility.Scene.overlaps` takes it where both parts are convex.
    """
    count, m = subjects.shape[0], subjects.shape[1]
    size = m + clip.shape[0] + 1
    areas = np.zeros(count)
    perimeters = np.zeros(count)
    a = np.empty((size, 2))
    b = np.empty((size, 2))
    for i in range(count):
        for j in range(m):
            a[j, 0] = subjects[i, j, 0]
            a[j, 1] = subjects[i, j, 1]
        areas[i], perimeters[i] = clipped_area(clip, a, m, b)
    return areas, perimeters
