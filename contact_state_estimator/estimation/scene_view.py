"""What the live picture shows, as plain shapes in the task frame (the node turns them into RViz markers).

- the parts' polygons (geometric task files);
- each basic contact's region and force cone, coloured by whether it belongs
  to a situation of the current ``minimal`` set;
- the measured force as an arrow that ends where its line of action meets
  the moving part's outline (or, without the outline or a crossing, at the
  point of the line nearest O).

No ROS here: :mod:`..ros.markers` builds the messages.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np
from shapely.geometry import LineString, Polygon

from ..geometry.cones import FloatArray
from ..tasks.task import Task

RGBA = tuple[float, float, float, float]
PART = (0.6, 0.6, 0.6, 0.8)
MOVING_PART = (0.3, 0.5, 0.9, 0.8)
ACTIVE = (0.1, 0.8, 0.2, 1.0)       #: a contact of a situation in the minimal set
INACTIVE = (0.5, 0.5, 0.5, 0.6)
FORCE = (0.9, 0.1, 0.1, 1.0)
#: Arrow length per newton (m), and the cone arrows' length as a share of the parts' size.
FORCE_SCALE = 0.01
CONE_LENGTH = 0.2


@dataclass(frozen=True)
class Shape:
    """One marker's worth: a polyline (closed or not), a set of line segments, or an arrow."""

    name: str                    #: the marker namespace: 'parts', 'contacts', 'cones', 'force'
    key: str                     #: what it shows (a part or contact name), for a stable id
    kind: str                    #: 'line_strip', 'line_list' or 'arrow'
    points: FloatArray           #: (k, 2) task-frame points (an arrow: tail, head)
    colour: RGBA


class SceneView:
    """The static shapes of a task, and the per-result ones."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self.moving: Polygon | None = None
        self.parts: list[Shape] = []
        if task.geometry is not None:
            scene = task.geometry.scene
            self.moving = Polygon(scene.moving)
            self.parts.append(Shape('parts', 'moving', 'line_strip', _closed(scene.moving), MOVING_PART))
            for name, poly in scene.static.items():
                self.parts.append(Shape('parts', name, 'line_strip', _closed(np.asarray(poly)), PART))
        points = np.vstack([c.region for c in task.contacts] +
                           ([np.asarray(task.geometry.scene.moving)] if task.geometry is not None else []))
        self.size = max(float(np.ptp(points, axis=0).max()), 0.01)
        self._situation_contacts = [set(s.contacts) for s in task.situations]

    def active_contacts(self, minimal: Sequence[bool]) -> set[str]:
        """The contacts of the situations in the minimal set."""
        out: set[str] = set()
        for on, contacts in zip(minimal, self._situation_contacts):
            if on:
                out |= contacts
        return out

    def shapes(self, minimal: Sequence[bool], wrench: Sequence[float] | None) -> list[Shape]:
        """Everything to draw for one result: parts, contacts (coloured), and the force."""
        active = self.active_contacts(minimal)
        out = list(self.parts)
        for contact in self.task.contacts:
            colour = ACTIVE if contact.name in active else INACTIVE
            region = np.asarray(contact.region)
            out.append(Shape('contacts', contact.name, 'line_strip',
                             _closed(region) if len(region) > 2 else np.vstack([region, region[-1:]]), colour))
            centre = region.mean(axis=0)
            lo, hi = contact.direction_range
            length = CONE_LENGTH * self.size
            segments = []
            for angle in (lo, contact.normal, hi):
                segments += [centre, centre + length * np.array([math.cos(angle), math.sin(angle)])]
            out.append(Shape('cones', contact.name, 'line_list', np.array(segments), colour))
        if wrench is not None:
            arrow = self.force_arrow(wrench)
            if arrow is not None:
                out.append(Shape('force', 'measured', 'arrow', arrow, FORCE))
        return out

    def force_arrow(self, wrench: Sequence[float]) -> FloatArray | None:
        """(tail, head) of the measured force, its head on the line of action (None for no force)."""
        fx, fy, tau = (float(v) for v in wrench)
        norm2 = fx * fx + fy * fy
        if not norm2 > 1e-18 or not all(math.isfinite(v) for v in (fx, fy, tau)):
            return None
        f = np.array([fx, fy])
        nearest = tau * np.array([fy, -fx]) / norm2   # the point of the line closest to O
        head = nearest
        if self.moving is not None:
            far = 10 * self.size / math.sqrt(norm2)
            line = LineString([nearest - far * f, nearest + far * f])
            crossing = line.intersection(self.moving.exterior)
            points = [np.array(p.coords[0]) for p in getattr(crossing, 'geoms', [crossing])
                      if not p.is_empty and p.geom_type == 'Point']
            if points:   # where the force enters the part: the crossing furthest back along the force
                head = min(points, key=lambda p: float(np.dot(p - nearest, f)))
        return np.array([head - FORCE_SCALE * f, head])


def _closed(points: FloatArray) -> FloatArray:
    return np.vstack([points, points[:1]])
