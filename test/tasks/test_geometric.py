"""The geometric task form: derivations on hand-computed cases, and every validation error."""

import math
from pathlib import Path
import textwrap

import numpy as np
import pytest
from shapely.geometry import Point

from contact_state_estimator import TaskError, load_task
from contact_state_estimator.tasks.geometric import reachable
from contact_state_estimator.tools.explicit import explicit_text

ROOT = Path(__file__).resolve().parents[2]

BASE = textwrap.dedent('''\
    task: t
    moving:
      polygon: [[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 0.03]]
    static:
      floor: {polygon: [[-0.1, -0.1], [0.1, -0.1], [0.1, -0.03], [-0.1, -0.03]]}
      step: {polygon: [[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]]}
    uncertainty: {position: RHO, orientation: PHI}
    friction: 0.25
    basic_contacts:
      on_floor: {vertex: [moving, 0], edge: [floor, 2]}
      t_left: {vertex: [step, 2], edge: [moving, 3], friction: 0.1}
    situations:
      free: []
      both: [on_floor, t_left]
    ''')


def load(tmp_path, rho=0.002, phi=0.0, text=None):
    path = tmp_path / 'geo.yaml'
    path.write_text((text or BASE).replace('RHO', str(rho)).replace('PHI', str(phi)))
    return load_task(path)


def test_vertex_on_a_horizontal_edge(tmp_path):
    c = load(tmp_path).contacts[0]
    assert c.region.tolist() == [[-0.04, -0.03]]            # the vertex itself
    assert c.normal == pytest.approx(math.pi / 2)           # the floor pushes up
    assert c.friction == 0.25 and c.normal_uncertainty == 0.0


def test_orientation_uncertainty_widens_the_vertex_edge_cone(tmp_path):
    c = load(tmp_path, phi=0.05).contacts[0]
    assert c.normal_uncertainty == pytest.approx(0.05)
    assert c.direction_range == pytest.approx((math.pi / 2 - math.atan(0.25) - 0.05,
                                               math.pi / 2 + math.atan(0.25) + 0.05))


def test_edge_vertex_contact(tmp_path):
    c = load(tmp_path, rho=0.002).contacts[1]
    # T = (-0.04, -0.01) slides +-2 mm along the block's left edge x = -0.04.
    assert sorted(c.region[:, 1]) == pytest.approx([-0.012, -0.008])
    assert np.allclose(c.region[:, 0], -0.04)
    assert c.normal == pytest.approx(0.0)                   # it pushes the block's left face to +x
    assert c.normal_uncertainty == 0.0 and c.friction == 0.1   # per-contact friction override


def test_position_uncertainty_grows_the_region(tmp_path):
    lengths = [np.ptp(load(tmp_path, rho=r).contacts[1].region[:, 1]) for r in (0.0005, 0.001, 0.004)]
    assert lengths == pytest.approx([0.001, 0.002, 0.008])


def test_edge_vertex_region_holds_every_reachable_contact_point(tmp_path):
    rho, phi = 0.002, 0.03
    c = load(tmp_path, rho=rho, phi=phi).contacts[1]
    lo, hi = sorted(c.region[:, 1])
    rng = np.random.default_rng(0)
    s = np.array([-0.04, -0.01])
    for _ in range(2000):
        th = rng.uniform(-phi, phi)
        p = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]) @ s + rng.uniform(-rho, rho, 2)
        if abs(p[0] + 0.04) < 1e-4:          # on the edge line (up to the sampling band)
            assert lo - 1e-4 <= p[1] <= hi + 1e-4
    assert reachable(s, 0.0, 0.0).distance(Point(s)) == 0


def test_polygon_orientation_does_not_matter(tmp_path):
    cw = BASE.replace('[[-0.1, -0.1], [0.1, -0.1], [0.1, -0.03], [-0.1, -0.03]]',
                      '[[-0.1, -0.03], [0.1, -0.03], [0.1, -0.1], [-0.1, -0.1]]')
    cw = cw.replace('edge: [floor, 2]', 'edge: [floor, 0]')
    assert load(tmp_path, text=cw).contacts[0].normal == pytest.approx(math.pi / 2)


def test_corner_example_matches_its_explicit_file():
    geometric = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
    explicit = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
    assert geometric.situations == explicit.situations
    for a, b in zip(geometric.contacts, explicit.contacts):
        assert a.name == b.name
        assert np.allclose(a.region, b.region, atol=1e-12)
        assert a.normal == pytest.approx(b.normal, abs=1e-12)
        assert (a.friction, a.normal_uncertainty) == pytest.approx((b.friction, b.normal_uncertainty))
    # And the file is exactly what the documented command generates.
    text = explicit_text('config/tasks/block_in_corner.yaml')
    assert text == (ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml').read_text()


@pytest.mark.parametrize(('edit', 'message'), [
    (('vertex: [moving, 0]', 'vertex: [moving, 4]'),
     r'basic_contacts\.on_floor\.vertex: index out of range: moving has 4 .*\(got 4\)'),
    (('edge: [floor, 2]', 'edge: [floor, -1]'), r'basic_contacts\.on_floor\.edge: index out of range'),
    (('edge: [floor, 2]', 'edge: [roof, 2]'), r"basic_contacts\.on_floor\.edge: unknown part.*\(got 'roof'\)"),
    (('edge: [floor, 2]', 'edge: [floor, x]'), r"basic_contacts\.on_floor\.edge: index must be an integer"),
    (('edge: [floor, 2]', 'edge: [moving, 2]'), r"basic_contacts\.on_floor: one of vertex and edge must be on 'moving'"),
    (('vertex: [step, 2], edge: [moving, 3]', 'vertex: [step, 2], edge: [floor, 3]'),
     r"basic_contacts\.t_left: one of vertex and edge must be on 'moving'"),
    (('edge: [floor, 2]', 'edge: floor'), r'basic_contacts\.on_floor\.edge: expected \[part, index\]'),
    (('position: RHO', 'position: -1'), r'uncertainty\.position: must be >= 0 \(got -1\)'),
    (('orientation: PHI', 'orientation: 1.0'), r'uncertainty\.orientation: must be < pi/4'),
    (('orientation: PHI', 'orientation: -0.1'), r'uncertainty\.orientation: must be >= 0'),
    (('[[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]]', '[[-0.2, -0.1], [-0.04, -0.01], [-0.04, -0.1], [-0.2, -0.01]]'),
     r'static\.step\.polygon: polygon is self-intersecting'),
    (('polygon: [[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 0.03]]', 'polygon: [[0, 0], [1, 1]]'),
     r'moving\.polygon: a polygon needs at least 3 points'),
    (('  step: {', '  moving: {'), r"static\.moving: 'moving' is the held part's name"),
    (('friction: 0.25\n', 'friction: 0.25\ncolour: red\n'), r'colour: unknown key'),
    (('edge: [floor, 2]}', 'edge: [floor, 2], normal: 1}'), r'basic_contacts\.on_floor\.normal: unknown key'),
    (('uncertainty: {position: RHO, orientation: PHI}', 'uncertainty: {position: RHO, orientation: PHI, yaw: 1}'),
     r'uncertainty\.yaw: unknown key'),
    (('[[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]]', '[[-0.4, -0.1], [-0.3, -0.1], [-0.3, -0.01], [-0.4, -0.01]]'),
     r'basic_contacts\.t_left: the static vertex cannot reach the moving edge'),
])
def test_validation_errors_name_key_and_value(tmp_path, edit, message):
    text = BASE.replace(*edit)
    assert text != BASE
    with pytest.raises(TaskError, match=message):
        load(tmp_path, text=text)
