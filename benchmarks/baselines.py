"""Baselines the benchmark compares against (not used by the package)."""

from __future__ import annotations

import numpy as np
from reference import box_scale
from shapely.geometry import Polygon

from contact_state_estimator import Task
from contact_state_estimator.geometry.box import contains_origin, vertices
from contact_state_estimator.geometry.cones import ConvexCone
from contact_state_estimator.geometry.domains import closure
from contact_state_estimator.geometry.dual import sheet_polygon
from contact_state_estimator.tools.plot import view_radius


def lp_classify(task: Task, wrench: np.ndarray, eps: np.ndarray) -> list[str]:
    """One plain LP feasibility test of the model per situation (scipy linprog, HiGHS)."""
    out = []
    for j, situation in enumerate(task.situations):
        contacts = list(task.contacts_of(j))
        if box_scale(contacts, wrench, eps, stop_below=1.0) <= 1.0:
            out.append(situation.name)
    return out


class NaiveShapely:
    """Per sample: build U' and every G' polygon on both sheets with shapely, then intersect.

    No preparation and no memoisation; regions running to infinity are
    clipped to a square, so this is an approximation, used only for timing.
    """

    def __init__(self, task: Task) -> None:
        self.task = task
        self.radius = view_radius(task) * 10

    def classify(self, wrench: np.ndarray, eps: np.ndarray) -> list[str]:
        g = np.asarray(wrench, dtype=np.float64)[None, :]
        if contains_origin(g, eps)[0]:
            return self.task.situation_names
        box = ConvexCone.from_generators(vertices(g, eps)[0])
        out = []
        for name, target in zip(self.task.situation_names, self.task.targets):
            hit = False
            for sheet in (1, -1):
                u = sheet_polygon(box.normals, sheet, self.radius)
                if len(u) < 3:
                    continue
                u_poly = Polygon(u)
                for key in closure(self.task.domains, target):
                    for piece in self.task.domains[key].pieces:
                        cone = ConvexCone.from_generators(piece.generators)   # rebuilt every call
                        poly = sheet_polygon(cone.normals, sheet, self.radius)
                        if len(poly) >= 3 and Polygon(poly).intersects(u_poly):
                            hit = True
                            break
                    if hit:
                        break
                if hit:
                    break
            if hit:
                out.append(name)
        return out
