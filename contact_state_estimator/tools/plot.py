"""``contact_state_plot``: pictures of a task's parts and dual-plane domains.

Panels:

- the parts (geometric task files only), with each basic contact's region
  and nominal force direction;
- for each situation, its domain G' on the tau > 0 and tau < 0 sheets of
  the dual plane, clipped to a square; where a region runs to infinity the
  clipped border is dashed;
- with ``--wrench``, U' of the measured wrench's box on every situation
  panel, and which situations it meets.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, Sequence

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from ..errors import TaskError
from ..geometry.cones import ConvexCone, FloatArray
from ..geometry.domains import closure
from ..geometry.dual import sheet_points, sheet_polygon
from ..tasks.geometric import MOVING
from ..tasks.task import Task, validate_epsilon
from ..tasks.taskfile import load_task, parse_yaml, read_text
from ..tasks.validation import Where, parse_polygon
from . import check_picture_path, exit_code

SHEETS = (1, -1)


def view_radius(task: Task) -> float:
    """A square half-size showing most generators' dual points."""
    gens = np.vstack([p.generators for d in task.domains.values() for p in d.pieces] or [np.zeros((0, 3))])
    radii = np.hypot(*sheet_points(gens, 1).T).tolist() + np.hypot(*sheet_points(gens, -1).T).tolist()
    finite = [r for r in radii if math.isfinite(r)]
    return 1.5 * float(np.percentile(finite, 80)) if finite else 10.0


def _piece_outline(piece: ConvexCone, sheet: int, radius: float) -> tuple[FloatArray, bool]:
    """(polygon or polyline, is_area) of a piece on a sheet."""
    if np.linalg.matrix_rank(piece.generators, tol=1e-9) == 3:
        return sheet_polygon(piece.normals, sheet, radius), True
    # A planar wedge or a ray: its dual is a segment or a point; sample between generators.
    g = piece.generators
    samples = [g[i] * (1 - t) + g[j] * t for i in range(len(g)) for j in range(i, len(g))
               for t in np.linspace(0, 1, 50 if i != j else 1)]
    pts = sheet_points(np.array(samples), sheet)
    return pts[np.all(np.abs(pts) <= radius, axis=1)], False


def _draw_area(ax: Any, region: Any, radius: float, color: str) -> None:
    """Fill a shapely (multi)polygon; dash its border where the clip square cut it."""
    parts = getattr(region, 'geoms', [region])
    for part in parts:
        if part.is_empty or part.geom_type != 'Polygon':
            continue
        ring = np.asarray(part.exterior.coords)
        ax.fill(ring[:, 0], ring[:, 1], color=color, alpha=0.4, lw=0)
        for a, b in zip(ring[:-1], ring[1:]):
            on_border = any(abs(a[k]) >= radius * (1 - 1e-6) and abs(b[k]) >= radius * (1 - 1e-6)
                            and np.sign(a[k]) == np.sign(b[k]) for k in (0, 1))
            ax.plot([a[0], b[0]], [a[1], b[1]], color='k' if on_border else color,
                    ls='--' if on_border else '-', lw=2.0 if on_border else 0.8)


def _draw_parts(ax: Any, source: str) -> None:
    where = Where(source)
    data = parse_yaml(read_text(source), source)
    polygons = {MOVING: parse_polygon(where, data[MOVING]['polygon'], 'moving.polygon')}
    for name, spec in data['static'].items():
        polygons[name] = parse_polygon(where, spec['polygon'], f'static.{name}.polygon')
    for name, poly in polygons.items():
        closed = np.vstack([poly, poly[:1]])
        ax.fill(closed[:, 0], closed[:, 1], color='C0' if name == MOVING else '0.7', alpha=0.5)
        ax.plot(closed[:, 0], closed[:, 1], color='k', lw=0.8)
        ax.annotate(name, poly.mean(axis=0), ha='center', fontsize=8)
    ax.plot(0, 0, 'k+', ms=10)
    ax.annotate('O', (0, 0), xytext=(3, 3), textcoords='offset points', fontsize=8)


def _draw_contacts(ax: Any, task: Task) -> None:
    span = max(float(np.ptp(np.vstack([c.region for c in task.contacts]), axis=0).max()), 1e-3)
    for i, contact in enumerate(task.contacts):
        region = contact.region
        closed = np.vstack([region, region[:1]])
        ax.plot(closed[:, 0], closed[:, 1], 'o-', color=f'C{(i + 1) % 10}', ms=3, lw=2)
        centre = region.mean(axis=0)
        lo, hi = contact.direction_range
        for angle, style in ((contact.normal, '-'), (lo, ':'), (hi, ':')):
            tip = centre + 0.25 * span * np.array([math.cos(angle), math.sin(angle)])
            ax.annotate('', tip, centre, arrowprops={'arrowstyle': '->', 'ls': style,
                                                     'color': f'C{(i + 1) % 10}'})
        ax.annotate(contact.name, centre, xytext=(4, -10 - 8 * (i % 3)), textcoords='offset points',
                    fontsize=7, color=f'C{(i + 1) % 10}')
    ax.set_aspect('equal')
    ax.set_title('parts, contact regions and force cones (task frame)', fontsize=9)


def render(task_path: str, output: str, wrench: Sequence[float] | None = None,
           eps: Sequence[float] | None = None, names: Sequence[str] | None = None) -> int:
    """Draw the picture into ``output``; returns the number of panels drawn."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415

    task = load_task(task_path)
    chosen = list(names) if names else task.situation_names
    unknown = [n for n in chosen if n not in task.situation_names]
    if unknown:
        raise TaskError(f'--situations: unknown {unknown}; known: {task.situation_names}')
    geometric = 'moving' in (parse_yaml(read_text(task_path), task_path) or {})
    radius = view_radius(task)
    box: ConvexCone | None = None
    everything = False
    compatible: list[str] = []
    if wrench is not None and eps is not None:
        e = validate_epsilon(eps)
        g = np.asarray(wrench, dtype=np.float64)
        compatible = task.classify(g, e)
        everything = bool(np.all(np.abs(g) <= e))
        if not everything:
            corners = g + np.array([[sx, sy, st] for sx in (-1, 1) for sy in (-1, 1) for st in (-1, 1)]) * e
            box = ConvexCone.from_generators(corners)
    rows = math.ceil(len(chosen) / 2) + (1 if geometric else 0)
    fig = plt.figure(figsize=(16, 3.6 * rows))
    grid = fig.add_gridspec(rows, 4)
    panels = 0
    if geometric:
        ax = fig.add_subplot(grid[0, :])
        _draw_parts(ax, task_path)
        _draw_contacts(ax, task)
        panels += 1
    targets = dict(zip(task.situation_names, task.targets))
    for n, name in enumerate(chosen):
        row, col = n // 2 + (1 if geometric else 0), 2 * (n % 2)
        for k, sheet in enumerate(SHEETS):
            ax = fig.add_subplot(grid[row, col + k])
            panels += 1
            areas = []
            for key in closure(task.domains, targets[name]):
                for piece in task.domains[key].pieces:
                    outline, area = _piece_outline(piece, sheet, radius)
                    if area and len(outline) >= 3:
                        areas.append(Polygon(outline).buffer(0))
                    elif len(outline):
                        ax.plot(outline[:, 0], outline[:, 1], '.', color='C0', ms=2)
            if areas:
                _draw_area(ax, unary_union(areas), radius, 'C0')
            if everything:
                ax.fill([-radius, radius, radius, -radius], [-radius, -radius, radius, radius],
                        fill=False, hatch='//', color='C3', lw=0)
            elif box is not None:
                poly = sheet_polygon(box.normals, sheet, radius)
                if len(poly) >= 3:
                    closed = np.vstack([poly, poly[:1]])
                    ax.fill(closed[:, 0], closed[:, 1], color='C3', alpha=0.6)
                    ax.plot(closed[:, 0], closed[:, 1], color='C3', lw=1.5)
                    centre = poly.mean(axis=0)
                    ax.plot(*centre, 'x', color='C3', ms=8, mew=2)
            mark = ''
            if wrench is not None:
                mark = '  [meets U\']' if name in compatible else '  [misses U\']'
            ax.set_title(f"{name}: tau {'> 0' if sheet > 0 else '< 0'}{mark}", fontsize=8)
            ax.set_xlim(-1.08 * radius, 1.08 * radius)   # keep the dashed clip border visible
            ax.set_ylim(-1.08 * radius, 1.08 * radius)
            ax.set_aspect('equal')
            ax.tick_params(labelsize=6)
            ax.axhline(0, color='0.8', lw=0.5)
            ax.axvline(0, color='0.8', lw=0.5)
    note = 'G\' filled; dashed black: clipped, the region continues to infinity'
    if wrench is not None:
        note += f"; red: U' of wrench {list(wrench)} with epsilon {list(eps or [])}"
    fig.suptitle(f'{task.name}: dual-plane domains ({note})', fontsize=10)
    fig.tight_layout()
    fig.savefig(output, dpi=70)
    plt.close(fig)
    return panels


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit code 2 for a bad task file or argument."""
    parser = argparse.ArgumentParser(prog='contact_state_plot', description=__doc__.splitlines()[0])
    parser.add_argument('task', help='task YAML file')
    parser.add_argument('--wrench', nargs=3, type=float, metavar=('FX', 'FY', 'TAU'))
    parser.add_argument('--epsilon', nargs=3, type=float, metavar=('EX', 'EY', 'ET'))
    parser.add_argument('--situations', nargs='+', help='only these situations')
    parser.add_argument('-o', '--output', required=True, help='PNG file to write')
    args = parser.parse_args(argv)
    if (args.wrench is None) != (args.epsilon is None):
        parser.error('--wrench and --epsilon go together')
    def run() -> int:
        check_picture_path(args.output, '--output')
        panels = render(args.task, args.output, args.wrench, args.epsilon, args.situations)
        print(f'wrote {args.output} ({panels} panels)')
        return 0

    return exit_code(run)


if __name__ == '__main__':
    sys.exit(main())
