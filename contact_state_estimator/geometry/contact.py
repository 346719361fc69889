"""A basic contact and its domain of reaction wrenches (paper section 4.1).

The reaction force of a basic contact has a direction in
``[normal - atan(friction) - normal_uncertainty,
normal + atan(friction) + normal_uncertainty]`` and a line of action through
some point of the contact region V.  Its wrenches are ``(f, r x f)`` with
``r`` in V, so for a fixed direction ``u`` the torque per unit force ranges
over ``[min_k p_k x u, max_k p_k x u]`` (``p_k`` the vertices of V).

That set is not convex (V' is not), but it is a union of convex cones:
split the direction range where the extreme vertices change (at directions
parallel to an edge of V).  On each sub-range with extreme vertices ``a``
and ``b`` the set is ``{(f, tau): f in the sub-cone,
p_a x f <= tau <= p_b x f}``, a convex cone with four generating rays.  In
the dual plane these are the convex parts of G' = V' n cone(a'b').
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from .cones import ConvexCone, FloatArray


def cross2(points: FloatArray, direction: FloatArray) -> FloatArray:
    """Torque ``r x u`` about O of a unit force ``u`` through each point ``r``."""
    return np.asarray(points[..., 0] * direction[..., 1] - points[..., 1] * direction[..., 0])


def unit(angle: float) -> FloatArray:
    """Unit vector at ``angle`` radians from +x."""
    return np.array([math.cos(angle), math.sin(angle)])


@dataclass(frozen=True)
class BasicContact:
    """One basic contact: where its force may act and in which directions."""

    name: str
    region: FloatArray          #: ``(m, 2)``: a point, a segment or a convex polygon
    normal: float               #: nominal direction of the force on the moving part
    friction: float = 0.0       #: Coulomb coefficient
    normal_uncertainty: float = 0.0  #: eps_psi, radians
    pieces: tuple[ConvexCone, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        region = np.array(self.region, dtype=np.float64).reshape(-1, 2)
        object.__setattr__(self, 'region', region)
        if not 0 <= self.half_width < math.pi / 2:
            raise ValueError(f'{self.name}: force cone of width {2 * self.half_width} rad is not < pi')
        object.__setattr__(self, 'pieces', tuple(_convex_pieces(self)))

    @property
    def piece_count(self) -> int:
        """Number of convex pieces of the contact's domain."""
        return len(self.pieces)

    @property
    def half_width(self) -> float:
        """Half the opening of the force cone: atan(mu) + eps_psi."""
        return math.atan(self.friction) + self.normal_uncertainty

    @property
    def direction_range(self) -> tuple[float, float]:
        """``(phi_l, phi_u)`` of the paper."""
        return self.normal - self.half_width, self.normal + self.half_width

    def wrench(self, point: FloatArray, angle: float, magnitude: float) -> FloatArray:
        """The wrench of a force of ``magnitude`` at ``angle`` through ``point``."""
        f = magnitude * unit(angle)
        return np.array([f[0], f[1], float(cross2(np.asarray(point), f))])


def _split_angles(contact: BasicContact) -> list[float]:
    lo, hi = contact.direction_range
    cuts = {lo, hi}
    pts = contact.region
    if len(pts) >= 2 and hi > lo:
        edges = np.roll(pts, -1, axis=0) - pts if len(pts) > 2 else pts[1:] - pts[:1]
        for dx, dy in edges:
            base = math.atan2(dy, dx)
            k = math.ceil((lo - base) / math.pi)
            while base + k * math.pi < hi:
                angle = base + k * math.pi
                if lo < angle:
                    cuts.add(angle)
                k += 1
    return sorted(cuts)


def _convex_pieces(contact: BasicContact) -> list[ConvexCone]:
    pts = contact.region
    cuts = _split_angles(contact)
    if len(cuts) == 1:  # zero-width cone: one planar wedge (or a ray)
        u = unit(cuts[0])
        torques = cross2(pts, u)
        gens = [[u[0], u[1], torques.min()], [u[0], u[1], torques.max()]]
        return [ConvexCone.from_generators(np.array(gens))]
    pieces = []
    for start, stop in zip(cuts[:-1], cuts[1:]):
        torques = cross2(pts, unit(0.5 * (start + stop)))
        extreme = pts[[int(np.argmin(torques)), int(np.argmax(torques))]]
        gens = []
        for angle in (start, stop):
            u = unit(angle)
            gens += [[u[0], u[1], float(t)] for t in cross2(extreme, u)]
        pieces.append(ConvexCone.from_generators(np.array(gens)))
    return pieces
