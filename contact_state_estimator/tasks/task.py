"""A contact-estimation task: basic contacts, situations and their domains."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from itertools import combinations
import math
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..engines.paper import Kernel
from ..engines.separating_axis import SeparatingAxisKernel
from ..errors import TaskError, shown
from ..geometry.cones import BoolArray, FloatArray
from ..geometry.contact import BasicContact
from ..geometry.domains import Domain, Key, build_domains
from .geometric import TaskGeometry
from .validation import MAX_CONES

#: The per-piece test: the paper's conditions (8)-(16), or the separating-axis test.
ENGINES = ('separating_axis', 'paper')
DEFAULT_ENGINE = 'separating_axis'


@dataclass(frozen=True)
class Situation:
    """A named contact situation: the basic contacts that hold in it."""

    name: str
    contacts: tuple[str, ...]




def check_work(contacts: Sequence[BasicContact], targets: Sequence[Key]) -> None:
    """Refuse, before any of it is done, a task whose domains would need more than MAX_CONES cones.

    A situation of n contacts has domains for all its subsets of up to 3 contacts, and each of
    those is a product of its contacts' pieces: the work grows as C(n, 3) times pieces cubed.
    """
    pieces = [c.piece_count for c in contacts]
    seen: set[Key] = set()
    total = 0
    for target in targets:
        members = sorted(target)
        for size in range(1, min(len(members), 3) + 1):
            for subset in combinations(members, size):
                key = frozenset(subset)
                if key in seen:
                    continue
                seen.add(key)
                total += math.prod(pieces[i] for i in subset)
                if total > MAX_CONES:
                    raise TaskError(f'the domains would need more than {MAX_CONES} convex cones (a situation of n '
                                    'contacts needs all their triples, each a product of the contacts\' pieces); '
                                    'use fewer contacts per situation or simpler regions')


def validate_epsilon(eps: ArrayLike, what: str = 'epsilon') -> FloatArray:
    """Return ``eps`` as a float array of 3 finite values >= 0, or raise TaskError."""
    if isinstance(eps, np.ndarray) and eps.shape == (3,) and eps.dtype == np.float64:   # the common case
        a, b, c = eps.tolist()
        if a >= 0 and b >= 0 and c >= 0 and math.isfinite(a + b + c):
            return eps
    try:
        values = np.array(eps, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise TaskError(f'{what}: expected 3 numbers (ex, ey, et), got {shown(eps)}') from None
    if values.shape != (3,):
        raise TaskError(f'{what}: expected 3 numbers (ex, ey, et), got {shown(eps)}')
    for axis, value in zip(('ex', 'ey', 'et'), values):
        if not math.isfinite(value) or value < 0:
            raise TaskError(f'{what}: {axis} must be finite and >= 0, got {shown(value)}')
    return values


def _wrench_array(wrenches: ArrayLike) -> FloatArray:
    array = np.asarray(wrenches, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f'wrenches: expected an (N, 3) array, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(array), axis=1))[0])
        raise ValueError(f'wrenches: row {bad} is not finite: {array[bad].tolist()}')
    return array


class Task:
    """Situations of a task and the exact test of a wrench against each."""

    def __init__(
        self,
        name: str,
        contacts: Sequence[BasicContact],
        situations: Sequence[Situation],
        frame_id: str = '',
        source: str = '',
        situation_contacts: Mapping[str, Sequence[BasicContact]] | None = None,
        geometry: TaskGeometry | None = None,
        transitions: Mapping[str, Sequence[str]] | None = None,
        dwell: Mapping[str, float] | None = None,
    ) -> None:
        """A task; raises TaskError.

        ``situation_contacts``: for some situations, their contacts derived over their own poses
        (same names as ``contacts``): their domains are built from those instead of the shared ones.
        ``geometry``: the parts, for a task from a geometric file (the configuration test needs them).
        ``transitions``: for some situations, the only situations that may follow them (the tracker's
        default is every other situation).  ``dwell``: for some situations, the expected time in them (s;
        the tracker's ``mean_dwell`` for the others).
        """
        self.geometry = geometry
        self.transitions = {k: tuple(v) for k, v in (transitions or {}).items()}
        self.dwell = {k: float(v) for k, v in (dwell or {}).items()}
        self.name = name
        self.frame_id = frame_id
        self.source = source
        self.contacts = tuple(contacts)
        self.situations = tuple(situations)
        index = {c.name: i for i, c in enumerate(self.contacts)}
        if len(index) != len(self.contacts):
            raise TaskError(f'{name}: duplicate basic contact names')
        own = dict(situation_contacts or {})
        everything = list(self.contacts)   # the shared contacts, then each situation's own ones
        targets: list[Key] = []
        self._own: dict[int, tuple[BasicContact, ...]] = {}
        try:
            for j, s in enumerate(self.situations):
                if s.name in own:
                    mine = {c.name: c for c in own[s.name]}
                    if set(mine) != set(s.contacts):
                        raise TaskError(f'{name}: situation {s.name!r}: its own contacts {sorted(mine)} are '
                                        f'not its contacts {sorted(s.contacts)}')
                    first = len(everything)
                    everything += [mine[c] for c in s.contacts]
                    targets.append(frozenset(range(first, len(everything))))
                    self._own[j] = tuple(mine[c] for c in s.contacts)
                else:
                    targets.append(frozenset(index[c] for c in s.contacts))
        except KeyError as exc:
            raise TaskError(f'{name}: situation names unknown contact {exc.args[0]!r}') from None
        self._targets: tuple[Key, ...] = tuple(targets)
        self._all_contacts = tuple(everything)
        check_work(self._all_contacts, self._targets)
        self.domains: dict[Key, Domain] = build_domains(self._all_contacts, self._targets)
        self._kernels: dict[str, Kernel | SeparatingAxisKernel] = {}
        self._subsets: BoolArray | None = None
        self._names = [s.name for s in self.situations]

    def contacts_of(self, situation: int) -> tuple[BasicContact, ...]:
        """The contacts of situation ``situation`` (index) as its domain uses them."""
        if situation in self._own:
            return self._own[situation]
        by_name = {c.name: c for c in self.contacts}
        return tuple(by_name[c] for c in self.situations[situation].contacts)

    @property
    def situation_contacts(self) -> dict[str, tuple[BasicContact, ...]]:
        """The situations that have contacts of their own (derived over their own poses)."""
        return {self.situations[j].name: c for j, c in self._own.items()}

    def prepare(self, engine: str | None = None) -> None:
        """Build the engine's kernel now (it is otherwise built on first use)."""
        self._kernel(engine)

    @property
    def proper_subsets(self) -> BoolArray:
        """``(S, S)``: entry ``[s, t]`` is True when situation t's contacts are a proper subset of s's."""
        if self._subsets is None:
            sets = [frozenset(s.contacts) for s in self.situations]   # by name: own contacts are the same
            self._subsets = np.array([[b < a for b in sets] for a in sets], dtype=bool).reshape(
                len(sets), len(sets))
        return self._subsets

    def minimal_flags(self, flags: BoolArray) -> BoolArray:
        """``(N, S)``: compatible situations with no compatible proper sub-situation."""
        flags = np.asarray(flags, dtype=bool)
        below = (flags.astype(np.float32) @ self.proper_subsets.T.astype(np.float32)) > 0
        return np.asarray(flags & ~below)

    def minimal(self, compatible: Sequence[str]) -> list[str]:
        """The minimal ones among the names of compatible situations, in task order."""
        chosen = set(compatible)
        flags = np.array([[name in chosen for name in self.situation_names]])
        return [n for n, ok in zip(self.situation_names, self.minimal_flags(flags)[0]) if ok]

    def _kernel(self, engine: str | None) -> Kernel | SeparatingAxisKernel:
        name = engine or DEFAULT_ENGINE
        if name not in self._kernels:
            if name == 'paper':
                self._kernels[name] = Kernel(self.domains, self._targets)
            elif name == 'separating_axis':
                self._kernels[name] = SeparatingAxisKernel(self.domains, self._targets)
            else:
                raise ValueError(f'engine must be one of {ENGINES}, got {engine!r}')
        return self._kernels[name]

    @property
    def situation_names(self) -> list[str]:
        """Situation names in file order."""
        return [s.name for s in self.situations]

    def classify(self, wrench: ArrayLike, eps: ArrayLike, engine: str | None = None) -> list[str]:
        """Names of the situations compatible with ``wrench`` measured to ``eps``.

        ``engine``: 'separating_axis' (default) or 'paper' (conditions (8)-(16));
        both are exact and give the same answer.
        """
        g = np.asarray(wrench, dtype=np.float64)
        if g.shape != (3,) or not all(math.isfinite(v) for v in g.tolist()):
            g = _wrench_array(np.reshape(g, (1, -1)))[0]   # raises the ValueError that says why
        kernel = self._kernel(engine)
        checked = validate_epsilon(eps)
        if isinstance(kernel, SeparatingAxisKernel):
            flags = kernel.evaluate_one(g, checked)
        else:
            flags = kernel.evaluate(g.reshape(1, 3), checked)[0]
        return [name for name, ok in zip(self._names, flags.tolist()) if ok]

    def flags_one(self, g: FloatArray, eps: FloatArray) -> BoolArray:
        """``flags`` of one checked sample ``g`` (3,): the fast path of the default engine."""
        x, y, z = g.tolist()
        return self.flags_xyz(x, y, z, eps)

    def flags_xyz(self, x: float, y: float, z: float, eps: FloatArray) -> BoolArray:
        """``flags_one`` of a finite sample given as three floats (the node's per-message path)."""
        kernel = self._kernel(None)
        assert isinstance(kernel, SeparatingAxisKernel)
        return kernel.evaluate_xyz(x, y, z, eps)

    def compiled_arrays(self, eps: FloatArray) -> tuple[np.ndarray, ...] | None:
        """The compiled single-sample test's arrays for ``eps`` (:meth:`SeparatingAxisKernel.compiled_arrays`)."""
        kernel = self._kernel(None)
        assert isinstance(kernel, SeparatingAxisKernel)
        return kernel.compiled_arrays(eps)

    def flags(self, rows: FloatArray, eps: FloatArray) -> BoolArray:
        """``classify_batch`` without input checks, for callers that validated already.

        ``rows`` must be a finite ``(N, 3)`` float array and ``eps`` a checked epsilon.
        """
        return self._kernel(None).evaluate(rows, eps)

    def classify_batch(self, wrenches: ArrayLike, eps: ArrayLike, engine: str | None = None) -> BoolArray:
        """``(N, S)`` booleans: row i, column j is situation j for wrench i."""
        array = _wrench_array(wrenches)
        return self._kernel(engine).evaluate(array, validate_epsilon(eps))

    def seen_from(self, to_task: ArrayLike) -> Task:
        """The same task for wrenches measured in another frame.

        ``to_task`` is the 3x3 matrix that maps a planar wrench ``(fx, fy, tau)``
        measured in that frame to the task frame: ``w_task = to_task @ w``
        (for a sensor at ``(x, y, yaw)``, :attr:`SensorModel.to_task`: the force
        turned by yaw, the torque moved to the task origin).  The returned task
        classifies wrenches *in that frame*: its domains are mapped by the
        inverse, so a box that is axis-aligned in that frame is classified
        exactly (no bounding box).  Raises TaskError for a matrix that is not
        3x3, not finite, or not invertible.
        """
        try:
            matrix = np.asarray(to_task, dtype=np.float64)
        except (TypeError, ValueError):
            raise TaskError(f'seen_from: expected a 3x3 matrix of numbers, got {shown(to_task)}') from None
        if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
            raise TaskError(f'seen_from: expected a finite 3x3 matrix, got {shown(matrix)}')
        if not float(np.linalg.cond(matrix)) < 1e12:   # inf for a singular matrix
            raise TaskError(f'seen_from: the matrix is singular (no inverse), got {shown(matrix)}')
        view = copy.copy(self)
        inverse = np.asarray(np.linalg.inv(matrix), dtype=np.float64)
        view.domains = {key: domain.mapped(inverse) for key, domain in self.domains.items()}
        view._kernels = {}
        return view

    @property
    def targets(self) -> tuple[Key, ...]:
        """Each situation's set of basic-contact indices, in file order."""
        return self._targets

    def __repr__(self) -> str:
        return f'Task({self.name!r}, {len(self.contacts)} contacts, {len(self.situations)} situations)'
