"""An independent physical model of a geometric task, for soundness and tightness checks.

It shares nothing with the package's feasibility code but the model itself:
joint poses are found by bounded least squares on the contact equations
(from random starts), overlaps are checked with shapely, and the reaction
wrenches are built from the actual contact points and normals at the pose,
with forces drawn in the actual friction cones.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares, nnls
from shapely.geometry import Polygon


def rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass
class Part:
    polygon: np.ndarray
    rho: float
    phi: float
    centre: np.ndarray
    group: str


@dataclass
class Contact:
    name: str
    kind: str              # 'vertex_edge' or 'edge_vertex'
    part: str
    point: np.ndarray      # moving vertex (vertex_edge) or static vertex (edge_vertex), drawn
    a: np.ndarray
    b: np.ndarray
    friction: float


def _ccw(poly: np.ndarray) -> bool:
    x, y = poly[:, 0], poly[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0


def outward(poly: np.ndarray, edge: int) -> float:
    a, b = poly[edge], poly[(edge + 1) % len(poly)]
    dx, dy = b - a
    n = (dy, -dx) if _ccw(poly) else (-dy, dx)
    return math.atan2(n[1], n[0])


class Model:
    """The parts, their uncertainty, and the declared basic contacts of a geometric task dict."""

    def __init__(self, data: dict) -> None:
        self.moving = np.array(data['moving']['polygon'], dtype=float)
        unc = data.get('uncertainty', {})
        self.parts: dict[str, Part] = {}
        for name, spec in data['static'].items():
            own = spec.get('uncertainty')
            u = own or unc
            self.parts[name] = Part(np.array(spec['polygon'], dtype=float), u.get('position', 0.0),
                                    u.get('orientation', 0.0), np.array(u.get('centre', [0.0, 0.0])),
                                    name if own else '')
        self.contacts: dict[str, Contact] = {}
        mu = data.get('friction', 0.0)
        for name, spec in data['basic_contacts'].items():
            (vp, vi), (ep, ei) = spec['vertex'], spec['edge']
            if vp == 'moving':
                poly = self.parts[ep].polygon
                self.contacts[name] = Contact(name, 'vertex_edge', ep, self.moving[vi], poly[ei],
                                              poly[(ei + 1) % len(poly)], spec.get('friction', mu))
            else:
                poly = self.parts[vp].polygon
                self.contacts[name] = Contact(name, 'edge_vertex', vp, poly[vi], self.moving[ei],
                                              self.moving[(ei + 1) % len(self.moving)], spec.get('friction', mu))

    def place(self, part: Part, theta: float, delta: np.ndarray, points: np.ndarray) -> np.ndarray:
        return part.centre + (np.asarray(points) - part.centre) @ rot(theta).T + delta

    def overlap_free(self, group: str, theta: float, delta: np.ndarray, tol: float = 1e-7) -> bool:
        block = Polygon(self.moving)
        for part in self.parts.values():
            if part.group != group:
                continue
            common = block.intersection(Polygon(self.place(part, theta, delta, part.polygon)))
            if 2 * common.area > tol * max(common.length, 1e-300):
                return False
        return True

    def poses(self, names: list[str], rng: np.random.Generator, attempts: int = 150,
              enough: int | None = None) -> list[tuple[float, np.ndarray]]:
        """Poses (one group's) at which all ``names`` hold, found from random starts (stopping at ``enough``)."""
        contacts = [self.contacts[n] for n in names]
        part = self.parts[contacts[0].part]
        group = part.group
        rho, phi = part.rho, part.phi

        def residual(x: np.ndarray) -> np.ndarray:
            theta, delta, ts = x[0], x[1:3], x[3:]
            out = []
            for c, t in zip(contacts, ts):
                p = self.parts[c.part]
                if c.kind == 'vertex_edge':
                    out.append(c.point - self.place(p, theta, delta, c.a + t * (c.b - c.a)))
                else:
                    out.append(self.place(p, theta, delta, c.point) - (c.a + t * (c.b - c.a)))
            return np.concatenate(out)

        def jacobian(x: np.ndarray) -> np.ndarray:
            """d residual / d (theta, delta, ts), exact (the place map is a rotation about the centre and a shift)."""
            theta, ts = x[0], x[3:]
            turn, d_turn = rot(theta), rot(theta + math.pi / 2)   # (d rot(theta) / d theta = rot(theta + pi/2))
            out = np.zeros((2 * len(contacts), len(x)))
            for i, (c, t) in enumerate(zip(contacts, ts)):
                rows, centre = slice(2 * i, 2 * i + 2), self.parts[c.part].centre
                if c.kind == 'vertex_edge':   # the static edge's point moves with the part
                    out[rows, 0] = -d_turn @ (c.a + t * (c.b - c.a) - centre)
                    out[rows, 1:3] = -np.eye(2)
                    out[rows, 3 + i] = -turn @ (c.b - c.a)
                else:                         # the static vertex moves; the moving edge's point does not
                    out[rows, 0] = d_turn @ (c.point - centre)
                    out[rows, 1:3] = np.eye(2)
                    out[rows, 3 + i] = -(c.b - c.a)
            return out

        def solved(intermediate_result: Any) -> None:   # (scipy passes the result under this name only)
            """Stop once the contacts hold to 1e-13 m (the acceptance below is 1e-7): on the many-solution
            (under-determined) systems the solver would otherwise go on to its step limit."""
            if intermediate_result.cost <= 0.5e-26:
                raise StopIteration

        lower = np.r_[-phi, -rho, -rho, np.zeros(len(contacts))] - 1e-15
        upper = np.r_[phi, rho, rho, np.ones(len(contacts))] + 1e-15
        found = []
        # Half the starts free; half with the angle held at a point of a fine grid (a situation's
        # overlap-free angles can be a sliver that free starts would seldom land in).
        held = np.linspace(-phi, phi, 2 * max(attempts // 4, 1) + 1) if phi > 0 else np.zeros(1)   # holds 0
        for k in range(attempts):
            x0 = rng.uniform(lower, upper)
            if phi == 0:
                x0[0] = 0.0
            if rho == 0:
                x0[1:3] = 0.0
            fixed = k % 2 == 1 or phi == 0
            theta = float(held[(k // 2) % len(held)]) if phi > 0 else 0.0
            if fixed:
                sol = least_squares(lambda y, th=theta: residual(np.r_[th, y]), x0[1:],
                                    jac=lambda y, th=theta: jacobian(np.r_[th, y])[:, 1:],
                                    bounds=(lower[1:], upper[1:]), method='dogbox', xtol=1e-15, ftol=1e-15,
                                    gtol=1e-15, callback=solved)
                x = np.r_[theta, sol.x]
            else:
                sol = least_squares(residual, x0, jac=jacobian, bounds=(lower, upper), method='dogbox', xtol=1e-15,
                                    ftol=1e-15, gtol=1e-15, callback=solved)
                x = sol.x
            if np.max(np.abs(sol.fun)) <= 1e-7 and self.overlap_free(group, x[0], x[1:3]):   # 0.1 um
                found.append((float(x[0]), x[1:3].copy(), x[3:].copy()))
                if enough is not None and len(found) >= enough:
                    break
        return [(th, d) for th, d, _ in found]

    def contact_frame(self, c: Contact, theta: float, delta: np.ndarray) -> tuple[np.ndarray, float]:
        """(the contact point in the task frame, the direction of the force on the moving part)."""
        p = self.parts[c.part]
        if c.kind == 'vertex_edge':
            edge = list(map(tuple, p.polygon)).index(tuple(c.a))
            return c.point, outward(p.polygon, edge) + theta
        point = self.place(p, theta, delta, c.point)
        edge = list(map(tuple, self.moving)).index(tuple(c.a))
        return point, outward(self.moving, edge) + math.pi

    def wrench(self, names: list[str], theta: float, delta: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A reaction wrench of the contacts at this pose: forces in the actual cones, any magnitude."""
        total = np.zeros(3)
        for n in names:
            c = self.contacts[n]
            point, normal = self.contact_frame(c, theta, delta)
            half = math.atan(c.friction)
            angle = normal + rng.uniform(-half, half)
            f = rng.uniform(0.0, 5.0) * np.array([math.cos(angle), math.sin(angle)])
            total += [f[0], f[1], point[0] * f[1] - point[1] * f[0]]
        return total

    def producible(self, names: list[str], poses: list[tuple[float, np.ndarray]], w: np.ndarray,
                   tol: float) -> bool:
        """Whether some of ``poses`` produces ``w`` (within ``tol``) with forces in the actual cones."""
        for theta, delta in poses:
            columns = []
            for n in names:
                c = self.contacts[n]
                point, normal = self.contact_frame(c, theta, delta)
                for side in (-1, 1):
                    angle = normal + side * math.atan(c.friction)
                    f = np.array([math.cos(angle), math.sin(angle)])
                    columns.append([f[0], f[1], point[0] * f[1] - point[1] * f[0]])
            _, error = nnls(np.array(columns).T, w)
            if error <= tol:
                return True
        return False
