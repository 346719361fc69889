"""The current contact situation over time: a hidden Markov model over the task's situations.

The state is the situation the parts are in; the filter is the forward pass
of the model, one step per sample.  docs/tracking.md derives each part.

- **Likelihood**, from a model of the measurement.  A situation explains a
  sample when the sample's fused set (force and pose) holds it.  Each
  contact's force magnitude is exponential with scale ``force_scale`` (N).
  A contact that the sample does not need must carry less than the force
  that the resolution box hides along its line (its *hidden force* ``h``,
  :func:`hidden_force`), which it does with probability
  ``rho = 1 - exp(-h / force_scale)``, about ``h / force_scale``.  So a fused
  situation ``s`` explains the sample with the factor
  ``max over the minimal fused t inside s of prod(rho_c, c in s but not t)``:
  1 for a minimal fused situation, about ``rho`` for each extra contact.
  ``outlier_rate`` of the samples are outliers (glitches), as likely under
  every situation, and a glitch looks like the sample of any one of the
  ``S`` situations as often as of another: a sample is a glitch that looks
  like a given situation's with the chance ``q = outlier_rate / S``
  (:attr:`Tracker.outlier_floor`), and the likelihood is
  ``(1 - q) * factor + q``; a situation that is not fused gets ``q``.  An
  uninformative sample (free is fused) favours free by about ``1 / rho``
  per contact.
- **Evidence per sample.**  Forces change on the robot's time scale, not
  the sensor's: at kHz rates, consecutive samples are not independent
  evidence.  A sample ``dt`` after the last counts as the share
  ``min(1, dt / correlation_time)`` of an independent one (its likelihood
  raised to that power), so the evidence per second is the same at any
  rate above ``1 / correlation_time``.
- **Transitions.**  A situation lasts on between samples ``dt`` apart with
  probability ``exp(-dt / dwell)`` (its ``dwell`` from the task file, else
  ``mean_dwell``).  When it ends, the parts go to a situation that breaks
  some of its contacts or makes some (any number at once); a move that
  changes ``k`` contacts has the weight ``EACH_MORE ** (k - 1)``
  (:data:`EACH_MORE`), and one that both breaks and makes contacts
  :data:`SIDEWAYS` times that.  A task file's ``transitions:`` map gives
  the only successors of the situations it lists.
- **Estimate.**  The most probable situation (a tie within rounding,
  :data:`TIE`, goes to the situation listed first); the current estimate
  stays while it is in the fused set and at least :data:`HOLD` probable
  (a change of estimate has a cost).
  If the estimate has been outside the samples' fused sets for more than
  :data:`OUTLIER_RUN` samples in a row, it is the most probable fused
  situation, or :data:`NONE` when nothing is compatible.  So the estimate
  is in the sample's fused set except during a run of at most
  ``OUTLIER_RUN`` samples.

Every likelihood is at least ``outlier_rate / S`` and at most 1, and the belief
is normalised at every step: nothing underflows, whatever the parameters.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np

from .. import compiled
from ..geometry.cones import BoolArray, FloatArray
from ..geometry.contact import BasicContact, cross2
from ..tasks.task import Task

#: Longest time step (s): a gap in the input counts as at most this long.
MAX_STEP = 1.0
#: A posterior summing to this or less restarts from the prior (a guard: with outlier_rate > 0 it cannot).
UNDERFLOW = 1e-300
#: Posteriors within this relative difference of the largest tie, and a tie goes to the situation listed
#: first: situations that no sample has told apart (two symmetric contacts, say) have equal posteriors up to
#: rounding, and rounding must not choose between them (nor make the estimate flicker between them).
TIE = 1e-9
#: Samples in a row that the estimate may spend outside the samples' fused sets (a run of outliers).
OUTLIER_RUN = 2
#: The weight of a move that both breaks and makes contacts, against one that only breaks or only makes.
SIDEWAYS = 0.1
#: The weight of a move for each contact it changes beyond one: changing k at once is EACH_MORE ** (k - 1)
#: as likely as changing one (lifting a block off a face breaks two at once, but less often than one).
EACH_MORE = 0.2
#: The estimate once nothing has been compatible for more than OUTLIER_RUN samples in a row.
NONE = -1
#: The current estimate stays while it is fused and at least this probable (a change of estimate has a cost).
HOLD = 0.01
#: The shortest time a sample's evidence counts for (s): samples with the same stamp still count this much.
MIN_EVIDENCE_STEP = 1e-4
#: The resolution box the node's defaults give (N, N, N*m): the TrackingSettings default.
DEFAULT_EPS = (0.0625, 0.0625, 0.001)


@dataclass(frozen=True)
class TrackingSettings:
    """The model's parameters: the node's ``tracking.*``, and the sensor's box and pose."""

    mean_dwell: float = 0.2        #: s, expected time in one situation (a task file's ``dwell`` overrides it)
    force_scale: float = 1.0       #: N, the scale of a loaded contact's force magnitude
    outlier_rate: float = 0.01     #: the share of samples that say nothing about the situation
    correlation_time: float = 0.002   #: s, samples closer than this are not independent evidence
    eps: tuple[float, float, float] = DEFAULT_EPS   #: the resolution box's half-widths, sensor axes
    sensor_pose: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))   #: (x, y, yaw) in the task frame


def most_probable(posterior: FloatArray) -> int:
    """The index of the first posterior within :data:`TIE` of the largest."""
    return int(np.argmax(posterior >= posterior.max() * (1.0 - TIE)))


def contains(task: Task) -> BoolArray:
    """``(S, S)``: ``[s, t]`` True when every contact of situation t is one of situation s (t = s too)."""
    sets = [frozenset(s.contacts) for s in task.situations]
    return np.array([[b <= a for b in sets] for a in sets], dtype=bool).reshape(len(sets), len(sets))


def proper_subsets(task: Task) -> BoolArray:
    """``(S, S)``: ``[t, u]`` True when u's contacts are a proper subset of t's."""
    inside = contains(task)
    return np.asarray(inside & ~np.eye(len(inside), dtype=bool))


def to_sensor(sensor_pose: Sequence[float]) -> FloatArray:
    """The 3x3 map of a planar wrench from the task frame to a sensor at ``(x, y, yaw)`` (torque about it)."""
    x, y, yaw = (float(v) for v in sensor_pose)
    c, s = math.cos(yaw), math.sin(yaw)
    to_task = np.array([[c, -s, 0.0], [s, c, 0.0], [x * s - y * c, x * c + y * s, 1.0]])
    return np.asarray(np.linalg.inv(to_task))


def hidden_force(contact: BasicContact, eps: Sequence[float], sensor_pose: Sequence[float] = (0.0, 0.0, 0.0),
                 ) -> float:
    """The largest force along the contact's nominal line that the resolution box hides (N).

    The unit force along the nominal normal through the region's centroid,
    seen in the sensor's axes, is the wrench ``u``; a force ``f`` on that
    line stays inside the box while ``f |u_k| <= eps_k`` on every axis.
    """
    direction = np.array([math.cos(contact.normal), math.sin(contact.normal)])
    centre = contact.region.mean(axis=0)
    u = to_sensor(sensor_pose) @ np.array([direction[0], direction[1], float(cross2(centre, direction))])
    return float(min(e / abs(v) for e, v in zip(eps, u) if abs(v) > 0.0))


def unloaded(task: Task, settings: TrackingSettings) -> FloatArray:
    """``(C,)``: each contact's chance of carrying less than its hidden force, ``1 - exp(-h / force_scale)``."""
    return np.array([-math.expm1(-hidden_force(c, settings.eps, settings.sensor_pose) / settings.force_scale)
                     for c in task.contacts])


def explained(task: Task, settings: TrackingSettings) -> FloatArray:
    """``(S, S)``: ``[s, t]`` the likelihood factor of s on a sample that t, inside s, explains alone.

    ``prod(rho_c, c in s but not t)``: every contact that s has and t lacks
    carries no visible force.  0 where t is not inside s; 1 on the diagonal.
    """
    rho = dict(zip((c.name for c in task.contacts), unloaded(task, settings).tolist()))
    inside = contains(task)
    out = np.zeros(inside.shape)
    for i, s in enumerate(task.situations):
        for j, t in enumerate(task.situations):
            if inside[i, j]:
                out[i, j] = math.prod(rho[c] for c in set(s.contacts) - set(t.contacts))
    return out


def successors(task: Task) -> BoolArray:
    """``(S, S)``: ``[i, j]`` True when situation j may follow situation i (any other situation, by default)."""
    n = len(task.situations)
    out = ~np.eye(n, dtype=bool)
    names = task.situation_names
    for name, allowed in task.transitions.items():
        row = names.index(name)
        out[row] = False
        out[row, [names.index(m) for m in allowed]] = True
    return np.asarray(out)


def transitions(task: Task) -> FloatArray:
    """``(S, S)``: where a situation goes when it ends; each row sums to 1 (0: it has no successor).

    Among the :func:`successors`, one that changes ``k`` contacts has the
    weight ``EACH_MORE ** (k - 1)`` if it only breaks or only makes them,
    :data:`SIDEWAYS` times that if it does both; a task file's
    ``transitions:`` list gives its successors weight 1 each.
    """
    sets = [frozenset(s.contacts) for s in task.situations]
    allowed = successors(task)
    listed = {task.situation_names.index(name) for name in task.transitions}
    weights = np.zeros(allowed.shape)
    for i, a in enumerate(sets):
        for j, b in enumerate(sets):
            if allowed[i, j]:
                if i in listed:
                    weights[i, j] = 1.0
                else:
                    weights[i, j] = EACH_MORE ** (len(a ^ b) - 1) * (1.0 if a < b or b < a else SIDEWAYS)
    totals = weights.sum(axis=1, keepdims=True)
    return np.asarray(np.divide(weights, totals, out=np.zeros_like(weights), where=totals > 0))


def end_rates(task: Task, mean_dwell: float) -> FloatArray:
    """``(S,)``: how often each situation ends, 1 / dwell (per second): the task file's dwell, else mean_dwell."""
    return np.array([1.0 / task.dwell.get(s.name, mean_dwell) for s in task.situations])


def evidence_weight(dt: float, first: bool, correlation_time: float) -> float:
    """The share of an independent sample that a sample ``dt`` after the last counts for (1 for the first)."""
    if first or correlation_time <= 0.0:
        return 1.0
    return min(1.0, max(dt, MIN_EVIDENCE_STEP) / correlation_time)


def posterior_after(belief: FloatArray, move: FloatArray, explain: FloatArray, proper: BoolArray,
                    rate: FloatArray, prior: FloatArray, fused: BoolArray, dt: float, weight: float,
                    outlier: float) -> FloatArray:
    """The posterior one sample on: the numpy twin of :func:`..compiled.inner_loops.tracker_step`'s."""
    stay = np.exp(-dt * rate)
    predicted = stay * belief + ((1.0 - stay) * belief) @ move
    minimal = fused & ~(proper & fused[None, :]).any(axis=1)
    best = (explain * minimal[None, :]).max(axis=1) if minimal.any() else np.zeros(len(belief))
    likelihood = (1.0 - outlier) * np.where(fused, best, 0.0) + outlier
    # scaled so that the largest is 1 (the posterior is the same, and nothing underflows), then weighted
    likelihood = (likelihood / likelihood.max()) ** weight
    posterior = likelihood * predicted
    total = float(posterior.sum())
    if not total > UNDERFLOW:
        posterior = prior * likelihood
        total = float(posterior.sum())
    return np.asarray(posterior / total)


def choose(posterior: FloatArray, fused: BoolArray, outside: int, current: int) -> tuple[int, int]:
    """(the estimate, the samples in a row it has been outside the fused sets, this one included)."""
    best = most_probable(posterior)
    if 0 <= current != best and fused[current] and posterior[current] >= HOLD:
        best = current   # the current estimate is fused and not yet improbable: it stays
    if fused[best]:
        return best, 0
    outside += 1
    if outside <= OUTLIER_RUN:
        return best, outside
    if not fused.any():
        return NONE, outside
    return most_probable(np.where(fused, posterior, -1.0)), outside


class Tracker:
    """The forward filter: feed it each sample's fused compatible flags and stamp."""

    def __init__(self, task: Task, settings: TrackingSettings) -> None:
        self.settings = settings
        self.names = task.situation_names
        n = len(self.names)
        #: The initial belief (and the belief after a reset): every situation alike.
        self.prior: FloatArray = np.full(n, 1.0 / n)
        self._move = np.ascontiguousarray(transitions(task))
        self._explain = np.ascontiguousarray(explained(task, settings))
        self._proper = np.ascontiguousarray(proper_subsets(task))
        self._rate = np.ascontiguousarray(end_rates(task, settings.mean_dwell))
        #: The likelihood of a situation that the sample rules out: ``outlier_rate / S`` (a glitch looks like
        #: any one situation's sample as often as another's), at least the smallest positive float, so that a
        #: sample nothing is compatible with has a likelihood, however small the rate.
        self.outlier_floor = max(settings.outlier_rate / n, math.ulp(0.0))
        #: The compiled step (:mod:`..compiled`), or None: numpy.
        self.loops: compiled.Loops | None = compiled.loops()
        self.reset()

    def reset(self) -> None:
        """Back to the prior, with no time since a change."""
        self.belief: FloatArray = self.prior.copy()
        self.estimate = most_probable(self.belief)
        self.outside = 0   #: samples in a row the estimate has been outside the fused sets
        self.changed_at: float | None = None
        self.last_stamp: float | None = None

    def step(self, fused: BoolArray | Sequence[bool], stamp: float) -> int:
        """One sample: its fused compatible flags ``(S,)`` and its stamp (s). Returns the estimate (or NONE)."""
        flags = np.ascontiguousarray(fused, dtype=np.bool_)
        dt, weight = self.advance(stamp)
        if self.loops is not None:   # the same arithmetic in one compiled call
            estimate, posterior, outside = self.loops.tracker_step(
                self.belief, self._move, self._explain, self._proper, self._rate, self.prior, flags, dt, weight,
                self.outlier_floor, UNDERFLOW, TIE, self.outside, OUTLIER_RUN, self.estimate, HOLD)
            return self.settle(int(estimate), posterior, int(outside), stamp)
        posterior = posterior_after(self.belief, self._move, self._explain, self._proper, self._rate, self.prior,
                                    flags, dt, weight, self.outlier_floor)
        estimate, outside = choose(posterior, flags, self.outside, self.estimate)
        return self.settle(estimate, posterior, outside, stamp)

    def advance(self, stamp: float) -> tuple[float, float]:
        """Start the step to ``stamp``: (dt, the sample's evidence weight); the stamp kept.

        dt is 0 for the first sample and at most :data:`MAX_STEP`; the weight
        is :func:`evidence_weight`'s.
        """
        first = self.last_stamp is None
        if first:
            self.changed_at = stamp
            dt = 0.0
        else:
            dt = min(max(stamp - self.last_stamp, 0.0), MAX_STEP)   # type: ignore[operator]
        self.last_stamp = stamp
        return dt, evidence_weight(dt, first, self.settings.correlation_time)

    def settle(self, estimate: int, posterior: FloatArray, outside: int, stamp: float) -> int:
        """End the step begun by :meth:`advance`; return the estimate."""
        self.belief = posterior
        self.outside = outside
        if estimate != self.estimate:
            self.estimate = estimate
            self.changed_at = stamp
        return estimate

    @property
    def model(self) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray, FloatArray]:
        """(move, explain, proper, rate, prior): the arrays :func:`compiled.inner_loops.tracker_step` takes."""
        return self._move, self._explain, self._proper, self._rate, self.prior

    @property
    def probability(self) -> float:
        """The estimate's posterior probability (0 for NONE)."""
        return float(self.belief[self.estimate]) if self.estimate >= 0 else 0.0

    @property
    def estimate_name(self) -> str:
        """The estimate's situation name ('' for NONE)."""
        return self.names[self.estimate] if self.estimate >= 0 else ''

    def time_in_estimate(self, stamp: float) -> float:
        """Seconds from the last change of the estimate to ``stamp``."""
        return 0.0 if self.changed_at is None else max(stamp - self.changed_at, 0.0)

    def run(self, fused: BoolArray, stamps: FloatArray) -> tuple[np.ndarray, FloatArray, FloatArray]:
        """Every sample of a batch in order: (estimates (N,), posteriors (N, S), time in estimate (N,))."""
        n = len(stamps)
        estimates = np.empty(n, dtype=np.int64)
        posteriors = np.empty((n, len(self.prior)))
        times = np.empty(n)
        for k in range(n):
            stamp = float(stamps[k])
            estimates[k] = self.step(fused[k], stamp)
            posteriors[k] = self.belief
            times[k] = self.time_in_estimate(stamp)
        return estimates, posteriors, times

    def rehearsal(self) -> Tracker:
        """A copy to run made-up samples through (to warm the code path): its own state, the same model."""
        twin = copy.copy(self)
        twin.reset()
        return twin

    def carry_from(self, other: Tracker) -> None:
        """Continue from ``other``'s state (same situations; new parameters, or the same)."""
        self.belief = other.belief.copy()
        self.estimate, self.outside = other.estimate, other.outside
        self.changed_at, self.last_stamp = other.changed_at, other.last_stamp


def probability_of(estimate: int, posterior: FloatArray) -> float:
    """The published probability of an estimate: its posterior, 0 for NONE."""
    return float(posterior[estimate]) if estimate >= 0 else 0.0
