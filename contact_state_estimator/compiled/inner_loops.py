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
- :func:`tracker_step`: :meth:`Tracker.step`'s prediction and update.
- :func:`sample_step`: both for one sample, with the pose's flags between
  them: what the node does per message when it tracks, in one call.
"""

from __future__ import annotations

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


def tracker_step(belief: np.ndarray, move: np.ndarray, per_second: np.ndarray, prior: np.ndarray,
                 fused: np.ndarray, dt: float, stay: float, leak: float,
                 underflow: float, tie: float) -> tuple[int, np.ndarray]:
    """(estimate, posterior) after one sample ``dt`` seconds after the last.

    The prediction is ``stay * belief + (1 - stay) * belief @ move``; the
    likelihood ``per_second ** dt``, times ``leak`` where ``fused`` is False.
    A posterior summing to ``underflow`` or less restarts from ``prior``.
    The estimate is the first index whose posterior is at least ``1 - tie``
    times the largest (ties within rounding go to the first).
    """
    n = belief.shape[0]
    predicted = np.zeros(n)
    for i in range(n):
        b = belief[i]
        for j in range(n):
            predicted[j] += b * move[i, j]
    likelihood = np.empty(n)
    posterior = np.empty(n)
    total = 0.0
    for j in range(n):
        weight = per_second[j] ** dt
        likelihood[j] = weight if fused[j] else weight * leak
        posterior[j] = likelihood[j] * (predicted[j] * (1.0 - stay) + stay * belief[j])
        total += posterior[j]
    if not total > underflow:
        total = 0.0
        for j in range(n):
            posterior[j] = prior[j] * likelihood[j]
            total += posterior[j]
    largest = 0.0
    for j in range(n):
        posterior[j] /= total
        largest = max(largest, posterior[j])
    for j in range(n):
        if posterior[j] >= largest * (1.0 - tie):
            return j, posterior
    return 0, posterior   # (not reached: the largest itself qualifies)


def sample_step(augmented: np.ndarray, piece_start: np.ndarray, piece_axes: np.ndarray,
                target_start: np.ndarray, target_pieces: np.ndarray, x: float, y: float, z: float,
                everything: bool, pose: np.ndarray, use_pose: bool,
                belief: np.ndarray, move: np.ndarray, per_second: np.ndarray, prior: np.ndarray,
                dt: float, stay: float, leak: float, underflow: float,
                tie: float) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """(compatible, fused, estimate, posterior) of the sample ``(x, y, z)``.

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
    estimate, posterior = tracker_step(belief, move, per_second, prior, fused, dt, stay, leak, underflow, tie)
    return compatible, fused, estimate, posterior
