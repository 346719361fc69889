"""The geometric task form: derivations on hand-computed cases, and every validation error."""

import math
from pathlib import Path
import textwrap

import numpy as np
import pytest

from contact_state_estimator import TaskError, compiled, load_task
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
    assert c.friction == 0.25 and c.normal_uncertainty == pytest.approx(0.0, abs=1e-8)


def test_per_contact_derivation_is_the_papers(tmp_path):
    task = load(tmp_path, phi=0.05, text=BASE + 'domains: per_contact\n')
    assert task.contacts[0].normal == pytest.approx(math.pi / 2) and task.contacts[0].normal_uncertainty == \
        pytest.approx(0.05)   # +-phi: the contact on its own, overlaps not considered
    # T turned +-0.05 about O (its height changes by 0.04 sin(theta)), then +-2 mm: no overlap considered.
    low = -0.04 * math.sin(0.05) - 0.01 * math.cos(0.05) - 0.002
    high = 0.04 * math.sin(0.05) - 0.01 * math.cos(0.05) + 0.002
    assert sorted(task.contacts[1].region[:, 1]) == pytest.approx([low, high], abs=1e-6)


def test_orientation_uncertainty_turns_the_vertex_edge_normal_where_no_overlap_forbids_it(tmp_path):
    # v1 alone on the floor: turning the floor one way would push it into the block's bottom (v2 side),
    # so the floor's normal only turns the other way: [pi/2 - phi, pi/2].
    c = load(tmp_path, phi=0.05).contacts[0]
    # (within 1e-5 rad: an overlap thinner than 0.1 um on average still counts as touching)
    assert c.direction_range == pytest.approx((math.pi / 2 - 0.05 - math.atan(0.25),
                                               math.pi / 2 + math.atan(0.25)), abs=1e-5)


def test_edge_vertex_contact(tmp_path):
    c = load(tmp_path, rho=0.002).contacts[1]
    # T = (-0.04, -0.01) slides along the block's left edge x = -0.04: down 2 mm; up would lift the floor
    # (it moves with the step) into the block.
    assert sorted(c.region[:, 1]) == pytest.approx([-0.012, -0.010], abs=1e-6)
    assert np.allclose(c.region[:, 0], -0.04)
    assert c.normal == pytest.approx(0.0)                   # it pushes the block's left face to +x
    assert c.normal_uncertainty == 0.0 and c.friction == 0.1   # per-contact friction override


def test_position_uncertainty_grows_the_region(tmp_path):
    lengths = [np.ptp(load(tmp_path, rho=r).contacts[1].region[:, 1]) for r in (0.0005, 0.001, 0.004)]
    assert lengths == pytest.approx([0.0005, 0.001, 0.004], abs=1e-6)


def _turn(theta, point, centre=(0.0, 0.0)):
    c = np.asarray(centre)
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    return c + rot @ (np.asarray(point) - c)


def test_edge_vertex_region_is_the_exact_reachable_interval(tmp_path):
    """Without the floor, T alone: the interval is where R(theta) T + delta can meet the edge x = -0.04."""
    rho, phi = 0.002, 0.3
    text = BASE.replace("  floor: {polygon: [[-0.1, -0.1], [0.1, -0.1], [0.1, -0.03], [-0.1, -0.03]]}\n", '')
    text = text.replace('  on_floor: {vertex: [moving, 0], edge: [floor, 2]}\n', '').replace('[on_floor, t_left]',
                                                                                         '[t_left]')
    assert 'floor' not in text
    c = load(tmp_path, rho=rho, phi=phi, text=text).contacts[0]
    lo, hi = sorted(c.region[:, 1])
    # Dense reference: every theta, every delta_x that puts T' on the line, delta_y sampled; poses where the
    # turned step overlaps the block are out.
    from shapely.geometry import Polygon
    block = Polygon([(-0.04, -0.03), (0.04, -0.03), (0.04, 0.03), (-0.04, 0.03)])
    step = np.array([[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]])
    ys = []
    for th in np.linspace(-phi, phi, 801):
        p = _turn(th, [-0.04, -0.01])
        dx = -0.04 - p[0]
        if abs(dx) > rho:
            continue
        for dy in np.linspace(-rho, rho, 41):
            moved = np.array([_turn(th, q) for q in step]) + [dx, dy]
            common = block.intersection(Polygon(moved))
            if common.area <= 1e-7 * max(common.length, 1e-12) / 2 and -0.03 <= p[1] + dy <= 0.03:
                ys.append(p[1] + dy)
    assert lo == pytest.approx(min(ys), abs=2e-4) and hi == pytest.approx(max(ys), abs=2e-4)
    assert lo <= min(ys) + 1e-9 and hi >= max(ys) - 1e-9   # sound: it holds every sampled contact point


def test_rotation_centre_moves_the_edge_vertex_region(tmp_path):
    text = BASE.replace('uncertainty: {position: RHO, orientation: PHI}',
                        'uncertainty: {position: 0.001, orientation: 0.05, centre: [-0.1, -0.01]}')
    c = load(tmp_path, text=text).contacts[1]
    # Turning about a point at T's own height, 0.06 to its left, moves T along the edge by 0.06 sin(theta)
    # (and off it by 0.06 (1 - cos theta), which the translation takes back); down only: up would lift the
    # floor into the block.  The translation adds 1 mm down.
    assert sorted(c.region[:, 1]) == pytest.approx([-0.01 - 0.06 * math.sin(0.05) - 0.001, -0.01], abs=1e-5)
    about_o = load(tmp_path, text=text.replace('centre: [-0.1, -0.01]', 'centre: [0, 0]')).contacts[1]
    assert not np.allclose(sorted(about_o.region[:, 1]), sorted(c.region[:, 1]), atol=1e-4)


def test_zero_uncertainty_accepts_a_vertex_drawn_exactly_on_a_slanted_edge(tmp_path):
    rng = np.random.default_rng(4)
    for _ in range(20):
        angle = rng.uniform(0.2, 1.2)
        d = np.array([math.cos(angle), math.sin(angle)])
        p, q = -0.03 * d, 0.03 * d                          # a slanted edge of a triangle through O
        s = p + rng.uniform(0.1, 0.9) * (q - p)             # a static vertex on it
        far = np.array([-d[1], d[0]]) * 0.05                # the triangle's apex, on one side
        out = -far * 0.01 + s                               # a static wedge tip touching from the other side
        text = textwrap.dedent(f"""\
            task: wedge
            moving: {{polygon: [{p.tolist()}, {q.tolist()}, {far.tolist()}]}}
            static: {{tip: {{polygon: [{s.tolist()}, {(out - d * 0.02 - far).tolist()}, {(out + d * 0.02 - far).tolist()}]}}}}
            basic_contacts: {{touch: {{vertex: [tip, 0], edge: [moving, 0]}}}}
            situations: {{touching: [touch]}}
            """)
        task = load(tmp_path, text=text)
        assert np.abs(task.contacts[0].region - s).max() <= 1e-6   # a point, up to the 0.1 um tolerance


def test_polygon_orientation_does_not_matter(tmp_path):
    cw = BASE.replace('[[-0.1, -0.1], [0.1, -0.1], [0.1, -0.03], [-0.1, -0.03]]',
                      '[[-0.1, -0.03], [0.1, -0.03], [0.1, -0.1], [-0.1, -0.1]]')
    cw = cw.replace('edge: [floor, 2]', 'edge: [floor, 0]')
    assert load(tmp_path, text=cw).contacts[0].normal == pytest.approx(math.pi / 2)


def _same_contacts(a_list, b_list):
    for a, b in zip(a_list, b_list, strict=True):
        assert a.name == b.name
        assert np.allclose(a.region, b.region, atol=1e-12)
        assert a.normal == pytest.approx(b.normal, abs=1e-12)
        assert (a.friction, a.normal_uncertainty) == pytest.approx((b.friction, b.normal_uncertainty))


def test_corner_example_matches_its_explicit_file():
    geometric = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
    explicit = load_task(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
    assert geometric.situations == explicit.situations
    _same_contacts(geometric.contacts, explicit.contacts)
    assert set(geometric.situation_contacts) == set(explicit.situation_contacts)
    for name, contacts in geometric.situation_contacts.items():
        _same_contacts(contacts, explicit.situation_contacts[name])
    # And the file is exactly what the documented command generates.
    text = explicit_text('config/tasks/block_in_corner.yaml')
    assert text == (ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml').read_text()


def test_a_derivation_on_the_numpy_path_is_not_served_to_the_compiled_one(monkeypatch):
    # The numpy path's overlap test (shapely) and the compiled one can differ in an area's last bit, and so
    # the corner's derived normals in their last digits: each path has its own cache entries.
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv(compiled.ENV, 'off')
    compiled.reset()
    try:
        explicit_text('config/tasks/block_in_corner.yaml')
    finally:
        monkeypatch.delenv(compiled.ENV)
        compiled.reset()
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
    (('edge: [floor, 2]}', 'edge: [floor, 2], normal: 1}'),
     r'basic_contacts\.on_floor: give either vertex and edge .* or region and normal'),
    (('uncertainty: {position: RHO, orientation: PHI}', 'uncertainty: {position: RHO, orientation: PHI, yaw: 1}'),
     r'uncertainty\.yaw: unknown key'),
    (('[[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]]', '[[-0.4, -0.1], [-0.3, -0.1], [-0.3, -0.01], [-0.4, -0.01]]'),
     r'basic_contacts\.t_left: cannot be reached: .* it would need [0-9.]+x the bounds'),
    (('[[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]]', '[[-0.2, -0.1], [-0.03, -0.1], [-0.03, -0.01], [-0.2, -0.01]]'),
     r'static\.step\.polygon: overlaps the moving part at the drawn configuration'),
    (('uncertainty: {position: RHO, orientation: PHI}', 'uncertainty: {position: RHO, orientation: PHI, centre: [1]}'),
     r'uncertainty\.centre: expected a point \[x, y\]'),
    (('  step: {polygon', '  step: {uncertainty: {position: -2}, polygon'), r'static\.step\.uncertainty\.position: must be >= 0'),
    (('friction: 0.25\n', 'friction: 0.25\ndomains: some\n'), r"domains: expected per_situation or per_contact \(got 'some'\)"),
    (('  free: []', '  free: []\n  bad: [on_floor, nothing]'), r"situations\.bad\[1\]: unknown basic contact"),
    (('[[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 0.03]]', '[[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 1.0e+300]]'),
     r'moving\.polygon\[3\]\[1\]: must be <= 1000'),
])
def test_validation_errors_name_key_and_value(tmp_path, edit, message):
    text = BASE.replace(*edit)
    assert text != BASE
    with pytest.raises(TaskError, match=message):
        load(tmp_path, text=text)


TWO_ON_FLOOR = BASE.replace('  both: [on_floor, t_left]', '  both: [on_floor, t_left]\n  flat: [on_floor, v2]') \
    .replace('  t_left: {', '  v2: {vertex: [moving, 1], edge: [floor, 2]}\n  t_left: {')


def test_per_situation_domains_fix_what_the_situation_forces(tmp_path):
    per_situation = load(tmp_path, phi=0.05, text=TWO_ON_FLOOR)
    flat = per_situation.situation_names.index('flat')
    # Both bottom vertices on the floor: the floor is not turned, so its normal is exact.
    for contact in per_situation.contacts_of(flat):
        assert contact.normal == pytest.approx(math.pi / 2) and contact.normal_uncertainty < 1e-8
    per_contact = load(tmp_path, phi=0.05, text=TWO_ON_FLOOR + 'domains: per_contact\n')
    assert per_contact.situation_contacts == {}
    assert all(c.normal_uncertainty == pytest.approx(0.05) for c in per_contact.contacts_of(flat))   # +-phi
    # A tilted push through v1 only: the floor turned by -0.04 rad.  per_contact accepts it for 'flat'
    # (v2 carries nothing), per_situation does not (flat means not turned).
    direction = math.pi / 2 - 0.04 - math.atan(0.25) + 1e-3
    w = np.array([math.cos(direction), math.sin(direction), 0.0]) * 5
    w[2] = -0.04 * w[1] - (-0.03) * w[0]
    eps = (1e-3, 1e-3, 1e-5)
    assert 'flat' in per_contact.classify(w, eps) and 'flat' not in per_situation.classify(w, eps)


def test_an_infeasible_situation_is_refused_with_what_it_would_need(tmp_path):
    text = BASE.replace('  t_left: {', '  v1_step: {vertex: [moving, 0], edge: [step, 2]}\n  t_left: {')
    with pytest.raises(TaskError, match=r'basic_contacts\.v1_step: cannot be reached: .* a tilt of .* rad and an '
                                        r'offset of \(.*\) mm, against bounds of \+-0 rad and \+-2 mm'):
        load(tmp_path, text=text)


def test_a_situation_whose_contacts_cannot_hold_together_is_refused(tmp_path):
    # A roof 10 mm above the block, fixed to the floor: the block touches one or the other, never both.
    text = BASE.replace('  step: {', '  roof: {polygon: [[-0.1, 0.04], [0.1, 0.04], [0.1, 0.1], [-0.1, 0.1]]}\n  step: {')
    text = text.replace('  t_left: {', '  v3_roof: {vertex: [moving, 2], edge: [roof, 0]}\n  t_left: {')
    text = text.replace('  both: [on_floor, t_left]', '  both: [on_floor, t_left]\n  squeezed: [on_floor, v3_roof]')
    with pytest.raises(TaskError, match=r"situations\.squeezed: cannot happen: no pose within the bounds makes "
                                        r"\['on_floor', 'v3_roof'\] hold at once .*not even with 200x the bounds"):
        load(tmp_path, rho=0.012, phi=0.0, text=text)
    assert 'squeezed' not in load(tmp_path, rho=0.012, phi=0.0, text=text.replace(
        '  squeezed: [on_floor, v3_roof]', '  up: [v3_roof]')).situation_names


def test_a_part_with_its_own_uncertainty_moves_on_its_own(tmp_path):
    shared = load(tmp_path, rho=0.002, phi=0.0)
    alone = load(tmp_path, text=BASE.replace('  step: {polygon', '  step: {uncertainty: {position: 0.002}, polygon')
                 .replace('RHO', '0.002').replace('PHI', '0.0'))
    # Shared, lifting the step lifts the floor into the block: T only slides down.  On its own it slides both ways.
    assert sorted(shared.contacts[1].region[:, 1]) == pytest.approx([-0.012, -0.010], abs=1e-6)
    assert sorted(alone.contacts[1].region[:, 1]) == pytest.approx([-0.012, -0.008], abs=1e-6)


def test_an_explicit_contact_in_a_geometric_file_is_taken_as_given(tmp_path):
    text = BASE.replace('  t_left: {vertex: [step, 2], edge: [moving, 3], friction: 0.1}',
                        '  t_left: {region: [[-0.04, -0.03], [-0.04, 0.03]], normal: 0.0, friction: 0.1}')
    c = load(tmp_path, text=text).contacts[1]
    assert c.region.tolist() == [[-0.04, -0.03], [-0.04, 0.03]] and c.friction == 0.1
