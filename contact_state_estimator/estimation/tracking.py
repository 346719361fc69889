"""The current contact situation over time: a discrete Bayes filter over the task's situations.

The state is the situation the parts are in; the filter is the forward pass
of a hidden Markov model, one step per sample.

- **Transitions.**  Between two samples ``dt`` apart the state stays with
  probability ``exp(-dt / mean_dwell)``.  Otherwise it moves to one of its
  *successors*: by default the situations reached by making contacts (a
  superset of its contacts) or by breaking them (a subset), not both at
  once; a task file's ``transitions:`` map replaces the successors of the
  situations it lists.  The moving probability goes to each successor in
  proportion to its prior, with one normaliser for all situations, so the
  chain's stationary law is the prior.
- **Likelihood.**  1 for a situation in the sample's fused compatible set,
  ``leak`` for the others (one outlier lowers the true state by ``leak``
  but does not remove it), times the contact weight below.
- **Prior.**  ``contact_penalty ** n`` for a situation of ``n`` contacts
  (normalised).  It is the initial belief (and the belief after a reset),
  and it weights where the state goes when it moves.  It also enters every
  update, as ``contact_penalty ** (n dt / 1 ms)``: the modelling choice.
  Force can never rule out a superset (any contact may carry no force), so
  between a situation and its supersets the data alone cannot decide, and a
  superset that an outlier once favoured would never be corrected.  A
  situation with more contacts spreads its wrenches over a larger set, so a
  sample that fits both is a little more likely under the simpler one: ties
  drift to the simpler explanation, at a rate set per millisecond so that it
  is the same at any input rate.  A superset wins as soon as samples fit it
  and not the simpler one.

The estimate is the most probable situation (a tie within rounding, :data:`TIE`, goes to the
situation listed first); its probability is that situation's posterior.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from .. import compiled
from ..geometry.cones import BoolArray, FloatArray
from ..tasks.task import Task

#: The time over which ``contact_penalty`` applies once in the likelihood (s): the weight per sample is
#: ``contact_penalty ** (contacts * dt / PENALTY_STEP)``, the same per second at any input rate.
PENALTY_STEP = 1e-3
#: Longest time step (s): a gap in the input counts as at most this long.
MAX_STEP = 1.0
#: A posterior summing below this (every situation ruled out many times) restarts from the prior.
UNDERFLOW = 1e-200
#: Posteriors within this relative difference of the largest tie, and a tie goes to the situation listed
#: first: situations that no sample has told apart (two symmetric contacts, say) have equal posteriors up to
#: rounding, and rounding must not choose between them (nor make the estimate flicker between them).
TIE = 1e-9


def most_probable(posterior: FloatArray) -> int:
    """The index of the estimate: the first posterior within :data:`TIE` of the largest."""
    return int(np.argmax(posterior >= posterior.max() * (1.0 - TIE)))


@dataclass(frozen=True)
class TrackingSettings:
    """The filter's parameters (the node's ``tracking.*``)."""

    mean_dwell: float = 0.5         #: s, expected time in one situation
    leak: float = 0.01              #: likelihood of a situation that is not compatible
    contact_penalty: float = 0.99   #: prior factor per contact (and per contact and ms in the likelihood)


def successors(task: Task) -> BoolArray:
    """``(S, S)``: ``[i, j]`` True when situation j may follow situation i."""
    sets = [frozenset(s.contacts) for s in task.situations]
    out = np.array([[a != b and (a < b or b < a) for b in sets] for a in sets], dtype=bool).reshape(
        len(sets), len(sets))
    names = task.situation_names
    for name, allowed in task.transitions.items():
        row = names.index(name)
        out[row] = False
        out[row, [names.index(n) for n in allowed]] = True
    return out


def prior(task: Task, contact_penalty: float) -> FloatArray:
    """``(S,)``: ``contact_penalty ** contacts``, normalised."""
    weights = np.array([contact_penalty ** len(s.contacts) for s in task.situations], dtype=np.float64)
    return np.asarray(weights / weights.sum())


class Tracker:
    """The forward filter: feed it each sample's fused compatible flags and stamp."""

    def __init__(self, task: Task, settings: TrackingSettings) -> None:
        self.settings = settings
        self.names = task.situation_names
        self.prior = prior(task, settings.contact_penalty)
        # The likelihood of a sample: the prior's weight where compatible (a situation with more contacts
        # spreads its wrenches wider, so a sample that fits both is more likely under the simpler one),
        # leak times that where not.  Kept as the weight over one second, raised to each step's dt.
        contacts = np.array([len(s.contacts) for s in task.situations], dtype=np.float64)
        self._per_second: FloatArray = np.power(settings.contact_penalty, contacts / PENALTY_STEP)
        allowed = successors(task)
        # Moving from i to j has weight prior[j] / Z with one Z for every i (the largest row sum): the
        # chain is then reversible with the prior as its stationary law (prior[i] P[i, j] is symmetric
        # where the successor relation is), so a long stretch of ambiguous samples drifts towards the
        # prior among the compatible situations, not towards the best-connected ones.  What a row
        # does not move, stays.
        weights = allowed * self.prior[None, :]
        z = float(weights.sum(axis=1).max()) or 1.0
        self._move = weights / z
        self._move[np.diag_indices_from(self._move)] += 1.0 - self._move.sum(axis=1)
        #: The compiled step (:mod:`..compiled`), or None: numpy.
        self.loops: compiled.Loops | None = compiled.loops()
        self.reset()

    def reset(self) -> None:
        """Back to the prior, with no time since a change."""
        self.belief: FloatArray = self.prior.copy()
        self.estimate = most_probable(self.belief)
        self.changed_at: float | None = None
        self.last_stamp: float | None = None

    def step(self, fused: BoolArray | Sequence[bool], stamp: float) -> int:
        """One sample: its fused compatible flags ``(S,)`` and its stamp (s). Returns the estimate's index."""
        belief = self.belief
        dt, stay = self.advance(stamp)
        if self.loops is not None:   # the same arithmetic in one compiled call
            estimate, posterior = self.loops.tracker_step(
                belief, self._move, self._per_second, self.prior, np.ascontiguousarray(fused, dtype=np.bool_), dt,
                stay, self.settings.leak, UNDERFLOW, TIE)
            return self.settle(int(estimate), posterior, stamp)
        if dt > 0.0:
            predicted = belief @ self._move
            predicted *= 1.0 - stay
            predicted += stay * belief
        else:
            predicted = belief
        weight = self._per_second ** dt   # contact_penalty ** (contacts * dt / PENALTY_STEP)
        likelihood = np.where(fused, weight, weight * self.settings.leak)
        posterior = likelihood * predicted
        total = float(posterior.sum())
        if not total > UNDERFLOW:
            posterior = self.prior * likelihood
            total = float(posterior.sum())
        posterior /= total
        return self.settle(most_probable(posterior), posterior, stamp)

    def advance(self, stamp: float) -> tuple[float, float]:
        """Start the step to ``stamp``: (dt, the weight of staying), the stamp kept.

        Steps carry dt forward: ``stay * belief + (1 - stay) * belief @ move``,
        with no matrix per step length (sensor stamps jitter, so step lengths
        rarely repeat).  The first step only updates (dt 0).
        """
        if self.last_stamp is None:
            self.changed_at = stamp
            dt = 0.0
        else:
            dt = min(max(stamp - self.last_stamp, 0.0), MAX_STEP)
        self.last_stamp = stamp
        return dt, math.exp(-dt / self.settings.mean_dwell)

    def settle(self, estimate: int, posterior: FloatArray, stamp: float) -> int:
        """End the step begun by :meth:`advance` with its ``posterior`` and ``estimate``; return the estimate."""
        self.belief = posterior
        if estimate != self.estimate:
            self.estimate = estimate
            self.changed_at = stamp
        return estimate

    @property
    def model(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(move, per_second, prior): the arrays :func:`compiled.inner_loops.tracker_step` takes."""
        return self._move, self._per_second, self.prior

    @property
    def probability(self) -> float:
        """The estimate's posterior probability."""
        return float(self.belief[self.estimate])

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
        self.estimate, self.changed_at, self.last_stamp = other.estimate, other.changed_at, other.last_stamp
