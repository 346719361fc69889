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
from functools import partial
import math
import sys
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike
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
from . import check_picture_path, describe, exit_code

SHEETS = (1, -1)
#: The dual axes: a wrench (fx, fy, tau) is the point (-fy, fx) / |tau|, in 1/m.
X_LABEL = "x' = -fy/|tau|  (1/m)"
Y_LABEL = "y' = fx/|tau|  (1/m)"
#: Each panel's cell (inches; square, as the dual plane is drawn to scale), the title band above the grid,
#: and the resolution: a panel of 3.5 in at 100 dpi keeps its plot at least ~250 px wide for any count.
PANEL_INCHES = 3.5
HEAD_INCHES = 0.9
DPI = 100
#: U' narrower than this share of the view gets a zoomed inset.
ZOOM_BELOW = 0.06
DOMAIN, BOX = 'C0', 'C3'


def view_radius(task: Task) -> float:
    """A square half-size showing most generators' dual points."""
    gens = np.vstack([p.generators for d in task.domains.values() for p in d.pieces] or [np.zeros((0, 3))])
    radii = np.hypot(*sheet_points(gens, 1).T).tolist() + np.hypot(*sheet_points(gens, -1).T).tolist()
    finite = [r for r in radii if math.isfinite(r)]
    return 1.5 * float(np.percentile(finite, 80)) if finite else 10.0


def _flat_outline(piece: ConvexCone, sheet: int) -> FloatArray:
    """A zero-width piece (a planar wedge or a ray) on a sheet: its dual points, in order along it."""
    g = piece.generators
    samples = [g[i] * (1 - t) + g[j] * t for i in range(len(g)) for j in range(i, len(g))
               for t in np.linspace(0, 1, 400 if i != j else 1)]
    pts = sheet_points(np.array(samples), sheet)
    if len(pts) > 1:   # order the points along the segment they lie on
        axis = pts[np.argmax(np.linalg.norm(pts - pts[0], axis=1))] - pts[0]
        pts = pts[np.argsort(pts @ axis)]
    return pts


def _window_polygon(normals: FloatArray, sheet: int, window: tuple[float, float, float, float]) -> Any:
    """The dual region of a cone inside ``window`` (x0, x1, y0, y1), as a shapely geometry."""
    x0, x1, y0, y1 = window
    radius = max(abs(x0), abs(x1), abs(y0), abs(y1)) * 1.01
    poly = sheet_polygon(normals, sheet, radius)
    if len(poly) < 3:
        return Polygon()
    return Polygon(poly).buffer(0).intersection(Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))


def _draw_domain(ax: Any, task: Task, keys: set[Any], sheet: int, window: tuple[float, float, float, float],
                 clip_edges: bool) -> tuple[bool, bool]:
    """Fill the situation's G' on one sheet inside ``window``; (drew an area, drew a zero-width piece)."""
    x0, x1, y0, y1 = window
    areas, flat = [], False
    for key in keys:
        for piece in task.domains[key].pieces:
            if np.linalg.matrix_rank(piece.generators, tol=1e-9) == 3:
                areas.append(_window_polygon(piece.normals, sheet, window))
                continue
            pts = _flat_outline(piece, sheet)
            inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1) \
                if len(pts) else np.zeros(0, dtype=bool)
            pts = pts[inside]
            if len(pts) == 1 or (len(pts) and np.ptp(pts, axis=0).max() < 1e-9 * (x1 - x0)):
                ax.plot(pts[0, 0], pts[0, 1], 'o', color=DOMAIN, ms=5)
                flat = True
            elif len(pts):
                ax.plot(pts[:, 0], pts[:, 1], '-', color=DOMAIN, lw=2.5, solid_capstyle='round')
                flat = True
    region = unary_union([a for a in areas if not a.is_empty]) if areas else Polygon()
    for part in getattr(region, 'geoms', [region]):
        if part.is_empty or part.geom_type != 'Polygon':
            continue
        ring = np.asarray(part.exterior.coords)
        ax.fill(ring[:, 0], ring[:, 1], color=DOMAIN, alpha=0.4, lw=0)
        for a, b in zip(ring[:-1], ring[1:]):
            on_border = clip_edges and any(
                abs(a[k] - edge) < 1e-6 * (x1 - x0) and abs(b[k] - edge) < 1e-6 * (x1 - x0)
                for k, edges in ((0, (x0, x1)), (1, (y0, y1))) for edge in edges)
            ax.plot([a[0], b[0]], [a[1], b[1]], color='k' if on_border else DOMAIN,
                    ls='--' if on_border else '-', lw=2.0 if on_border else 0.8)
    return not region.is_empty, flat


def _draw_inset_domain(inset: Any, window: tuple[float, float, float, float], task: Task, keys: set[Any],
                       sheet: int) -> None:
    _draw_domain(inset, task, keys, sheet, window, clip_edges=False)


def _restricted_box(wrench: FloatArray, eps: FloatArray, sheet: int) -> tuple[FloatArray, FloatArray] | None:
    """The part of the box where tau has the sheet's sign, as (centre, half-widths); None if there is none."""
    lo, hi = wrench[2] - eps[2], wrench[2] + eps[2]
    tiny = 1e-12 * max(eps[2], abs(wrench[2]), 1e-300)
    lo, hi = (max(lo, tiny), hi) if sheet > 0 else (lo, min(hi, -tiny))
    if lo > hi:
        return None
    centre = np.array([wrench[0], wrench[1], 0.5 * (lo + hi)])
    return centre, np.array([eps[0], eps[1], 0.5 * (hi - lo)])


def _box_cone(centre: FloatArray, half: FloatArray) -> ConvexCone:
    corners = centre + np.array([[sx, sy, st] for sx in (-1, 1) for sy in (-1, 1) for st in (-1, 1)]) * half
    return ConvexCone.from_generators(corners)


def sheet_marks(task: Task, name: str, wrench: ArrayLike, eps: ArrayLike) -> dict[int, str]:
    """Per sheet: 'meets', 'misses', or "no U'" (the box has no wrench with that sign of tau).

    Exact: the box cut to that sign of tau is itself a box, classified by the task's engine.
    """
    g, e = np.asarray(wrench, dtype=np.float64), validate_epsilon(eps)
    out = {}
    for sheet in SHEETS:
        part = _restricted_box(g, e, sheet)
        if part is None:
            out[sheet] = "no U'"
            continue
        out[sheet] = 'meets' if name in task.classify(part[0], part[1]) else 'misses'
    return out


def _draw_box(ax: Any, wrench: FloatArray, eps: FloatArray, sheet: int, radius: float,
              domain: Callable[[Any, tuple[float, float, float, float]], object]) -> None:
    """U' on one sheet: its region where it is in view, an arrow at the border where it lies beyond."""
    part = _restricted_box(wrench, eps, sheet)
    if part is None:
        return
    centre, half = part
    poly = sheet_polygon(_box_cone(centre, half).normals, sheet, radius)
    x, y = -centre[1] / abs(centre[2]), centre[0] / abs(centre[2])   # the dual point of the box centre
    in_view = len(poly) >= 3 and max(abs(x), abs(y)) <= radius
    if len(poly) >= 3:
        closed = np.vstack([poly, poly[:1]])
        ax.fill(closed[:, 0], closed[:, 1], color=BOX, alpha=0.6, lw=0)
        ax.plot(closed[:, 0], closed[:, 1], color=BOX, lw=1.5)
    if in_view:
        ax.plot(x, y, 'x', color=BOX, ms=7, mew=2)
        size = float(np.ptp(poly, axis=0).max())
        if size < ZOOM_BELOW * 2 * radius:
            _zoom(ax, poly, (x, y), size, domain)
        return
    direction = np.array([x, y]) / max(math.hypot(x, y), 1e-300)   # U' lies far out this way
    tip = direction * radius / max(abs(direction).max(), 1e-300)
    ax.annotate("U' lies beyond\n(tau near 0)", tip, tip * 0.45, color=BOX, fontsize=7, ha='center',
                va='center', arrowprops={'arrowstyle': '-|>', 'color': BOX, 'lw': 2.5, 'mutation_scale': 18})


def _zoom(ax: Any, poly: FloatArray, centre: tuple[float, float], size: float,
          domain: Callable[[Any, tuple[float, float, float, float]], object]) -> None:
    """An inset around a small U', with the situation's domain there: why it meets or misses shows."""
    half = 3.0 * max(size, 1e-9)
    window = (centre[0] - half, centre[0] + half, centre[1] - half, centre[1] + half)
    corner_x = 0.02 if centre[0] > 0 else 0.58   # the inset goes to the side away from U'
    corner_y = 0.02 if centre[1] > 0 else 0.58
    inset = ax.inset_axes([corner_x, corner_y, 0.4, 0.4])
    domain(inset, window)
    closed = np.vstack([poly, poly[:1]])
    inset.fill(closed[:, 0], closed[:, 1], color=BOX, alpha=0.6, lw=0)
    inset.plot(closed[:, 0], closed[:, 1], color=BOX, lw=1.5)
    inset.set_xlim(window[0], window[1])
    inset.set_ylim(window[2], window[3])
    inset.set_xticks([])
    inset.set_yticks([])
    # the label inside the inset: above it, it would run into the panel's own title
    inset.text(0.03, 0.97, 'zoom on U\'', transform=inset.transAxes, ha='left', va='top', fontsize=6,
               bbox={'facecolor': 'white', 'alpha': 0.7, 'lw': 0, 'pad': 1})
    inset.set_aspect('equal')


def _draw_parts(ax: Any, source: str) -> None:
    where = Where(source)
    data = parse_yaml(read_text(source), source)
    polygons = {MOVING: parse_polygon(where, data[MOVING]['polygon'], 'moving.polygon')}
    for name, spec in data['static'].items():
        polygons[name] = parse_polygon(where, spec['polygon'], f'static.{name}.polygon')
    for name, poly in polygons.items():
        closed = np.vstack([poly, poly[:1]])
        ax.fill(closed[:, 0], closed[:, 1], color='C0' if name == MOVING else '0.7', alpha=0.3)
        ax.plot(closed[:, 0], closed[:, 1], color='k', lw=0.8)
        low = poly.mean(axis=0) - (0.0, 0.3 * float(np.ptp(poly[:, 1])))   # below the centre: O is often there
        ax.annotate(name, low, ha='center', fontsize=8, color='0.3')
    ax.plot(0, 0, 'k+', ms=10)
    ax.annotate('O', (0, 0), xytext=(3, 3), textcoords='offset points', fontsize=8)


def _draw_contacts(ax: Any, task: Task) -> None:
    """Each contact's region and force cone, named in a legend (labels at shared vertices would overlap)."""
    span = max(float(np.ptp(np.vstack([c.region for c in task.contacts]), axis=0).max()), 1e-3)
    for i, contact in enumerate(task.contacts):
        colour = f'C{(i + 1) % 10}'
        region = contact.region
        closed = np.vstack([region, region[:1]])
        ax.plot(closed[:, 0], closed[:, 1], 'o-', color=colour, ms=4, lw=2,
                label=f'{contact.name}: normal {contact.normal:.3g} rad, cone +-{contact.half_width:.3g} rad')
        centre = region.mean(axis=0)
        lo, hi = contact.direction_range
        for angle, style in ((contact.normal, '-'), (lo, ':'), (hi, ':')):
            tip = centre + 0.25 * span * np.array([math.cos(angle), math.sin(angle)])
            ax.annotate('', tip, centre, arrowprops={'arrowstyle': '->', 'ls': style, 'color': colour})
    ax.set_aspect('equal')
    ax.set_xlabel('x (m, task frame)', fontsize=8)
    ax.set_ylabel('y (m)', fontsize=8)
    ax.legend(fontsize=7, loc='upper right', title='basic contacts (force on the moving part)', title_fontsize=7,
              framealpha=0.9)
    ax.set_title('parts, contact regions and force cones', fontsize=9)


def render_figure(task_path: str, wrench: Sequence[float] | None = None, eps: Sequence[float] | None = None,
                  names: Sequence[str] | None = None) -> tuple[Any, int]:
    """The picture as a matplotlib Figure (the caller closes it), and its number of panels."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use('Agg')
    from matplotlib.lines import Line2D  # noqa: PLC0415
    from matplotlib.patches import Patch  # noqa: PLC0415
    import matplotlib.pyplot as plt  # noqa: PLC0415

    task = load_task(task_path)
    chosen = list(names) if names else task.situation_names
    unknown = [n for n in chosen if n not in task.situation_names]
    if unknown:
        raise TaskError(f'--situations: unknown {unknown}; known: {task.situation_names}')
    geometric = task.geometry is not None
    radius = view_radius(task)
    g = e = None
    everything = False
    if wrench is not None and eps is not None:
        e = validate_epsilon(eps)
        g = np.asarray(wrench, dtype=np.float64)
        everything = bool(np.all(np.abs(g) <= e))
    rows = math.ceil(len(chosen) / 2) + (1 if geometric else 0)
    height = PANEL_INCHES * rows + HEAD_INCHES
    fig = plt.figure(figsize=(4 * PANEL_INCHES, height), layout='constrained')
    grid = fig.add_gridspec(rows, 4)
    panels = 0
    if geometric:
        ax = fig.add_subplot(grid[0, :])
        _draw_parts(ax, task_path)
        _draw_contacts(ax, task)
        panels += 1
    targets = dict(zip(task.situation_names, task.targets))
    view = (-radius, radius, -radius, radius)
    for n, name in enumerate(chosen):
        row, col = n // 2 + (1 if geometric else 0), 2 * (n % 2)
        marks = sheet_marks(task, name, g, e) if g is not None and e is not None and not everything else {}
        for k, sheet in enumerate(SHEETS):
            ax = fig.add_subplot(grid[row, col + k])
            panels += 1
            keys = closure(task.domains, targets[name])
            _draw_domain(ax, task, keys, sheet, view, clip_edges=True)
            if everything:
                ax.fill([-radius, radius, radius, -radius], [-radius, -radius, radius, radius],
                        fill=False, hatch='//', color=BOX, lw=0)
            elif g is not None and e is not None:
                _draw_box(ax, g, e, sheet, radius, partial(_draw_inset_domain, task=task, keys=keys, sheet=sheet))
            mark = ''
            if everything:
                mark = "  [the box holds 0: everything fits]"
            elif marks:
                mark = f"  [{marks[sheet]} U']" if marks[sheet] != "no U'" else "  [no U' here]"
            ax.set_title(f"{name}: tau {'> 0' if sheet > 0 else '< 0'}{mark}", fontsize=7)
            ax.set_xlim(-1.08 * radius, 1.08 * radius)   # keep the dashed clip border visible
            ax.set_ylim(-1.08 * radius, 1.08 * radius)
            ax.set_aspect('equal')
            ax.tick_params(labelsize=7)
            ax.locator_params(nbins=5)
            ax.set_xlabel(X_LABEL, fontsize=7)
            ax.set_ylabel(Y_LABEL, fontsize=7)
            ax.axhline(0, color='0.8', lw=0.5)
            ax.axvline(0, color='0.8', lw=0.5)
    handles = [Patch(color=DOMAIN, alpha=0.4, label="G' (the situation's reaction wrenches)"),
               Line2D([], [], color=DOMAIN, lw=2.5, label="G' of zero width (a line: one point of contact)"),
               Line2D([], [], color='k', ls='--', lw=2, label='clipped: the region runs on to infinity')]
    if g is not None:
        handles.append(Patch(color=BOX, alpha=0.6, label=f"U' of wrench {list(wrench or [])}, epsilon "
                                                          f"{list(eps or [])}; an arrow where it lies beyond"))
    fig.legend(handles=handles, loc='outside lower center', fontsize=8, ncol=2)
    fig.suptitle(f'{task.name}: dual-plane domains, one panel per sheet (sign of tau)', fontsize=11, x=0.01,
                 ha='left')
    return fig, panels


def render(task_path: str, output: str, wrench: Sequence[float] | None = None,
           eps: Sequence[float] | None = None, names: Sequence[str] | None = None) -> int:
    """Draw the picture into ``output``; returns the number of panels drawn."""
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, panels = render_figure(task_path, wrench, eps, names)
    fig.savefig(output, dpi=DPI)
    plt.close(fig)
    return panels


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit code 2 for a bad task file or argument."""
    parser = argparse.ArgumentParser(prog='contact_state_plot', description=describe(__doc__))
    parser.add_argument('task', help='task YAML file')
    parser.add_argument('--wrench', nargs=3, type=float, metavar=('FX', 'FY', 'TAU'),
                        help='a measured wrench in the task frame: fx, fy in N, tau in N*m about O')
    parser.add_argument('--epsilon', nargs=3, type=float, metavar=('EX', 'EY', 'ET'),
                        help='its resolution box half-widths: N, N, N*m (with --wrench)')
    parser.add_argument('--situations', nargs='+', help='only these situations')
    parser.add_argument('-o', '--output', required=True, help='picture to write (.png, .pdf or .svg)')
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
