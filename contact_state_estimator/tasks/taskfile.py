"""Reading and validating YAML task files (the explicit form).

Every problem raises :class:`TaskError` with ``<file>: <key path>: <what>``
and the offending value.  Files are parsed with PyYAML's safe loader, capped
in size, and refused if they use aliases (no alias bombs) or repeat a key.
"""

from __future__ import annotations

import math
from pathlib import Path
import re
from typing import Any

import numpy as np
import yaml

from ..errors import InputError, TaskError
from ..files import check_regular_file
from ..geometry.contact import BasicContact
from .geometric import explicit_from_geometric, geometry_from
from .task import Situation, Task
from .validation import ANGLE_MAX, Where, check_simple, parse_points

#: Task files larger than this are refused.
MAX_FILE_BYTES = 1 << 20
#: Deepest nesting of mappings and lists accepted in a YAML file.
MAX_DEPTH = 32
#: Most points in one contact region.
MAX_REGION_POINTS = 64
#: Most basic contacts in one situation.
MAX_SITUATION_CONTACTS = 16

TOP_KEYS = {'task', 'frame_id', 'description', 'basic_contacts', 'situations', 'situation_contacts',
            'transitions', 'dwell'}
#: Bounds of a situation's expected dwell (s), the tracker's.
DWELL_MIN, DWELL_MAX = 1e-4, 3600.0
CONTACT_KEYS = {'region', 'normal', 'friction', 'normal_uncertainty'}


#: libyaml's parser when PyYAML was built with it (the wheels are), about ten times faster than PyYAML's own.
_SAFE_LOADER: Any = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


class _UniqueKeyLoader(_SAFE_LOADER):  # type: ignore[misc]
    """PyYAML's SafeLoader (on libyaml's parser), refusing repeated mapping keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, (list, dict)):
                raise yaml.constructor.ConstructorError(
                    None, None, f'unhashable key {key!r}', key_node.start_mark)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        mapping: dict[Any, Any] = super().construct_mapping(node, deep=deep)
        return mapping


#: YAML 1.2 floats: PyYAML (YAML 1.1) reads ``1e-3`` or ``1e300`` (no dot) as strings, which nobody means.
_FLOAT = re.compile(r'''^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$''', re.X)
_UniqueKeyLoader.add_implicit_resolver('tag:yaml.org,2002:float', _FLOAT, list('-+0123456789.'))


def _yaml_error(source: str, exc: yaml.YAMLError) -> TaskError:
    """One line: the file, where, and what (PyYAML's own text names '<unicode string>' and spans lines)."""
    mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
    where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark is not None else ''
    what = ' '.join(str(p) for p in (getattr(exc, 'context', None), getattr(exc, 'problem', None)) if p)
    return TaskError(f'{source}: {where}invalid YAML: {what or str(exc).splitlines()[0]}')


def parse_yaml(text: str, source: str) -> Any:
    """Parse ``text`` safely: no aliases, no repeated keys, no nesting deeper than MAX_DEPTH."""
    try:
        depth = 0
        for event in yaml.parse(text, Loader=_SAFE_LOADER):
            if isinstance(event, yaml.AliasEvent):
                line = event.start_mark.line + 1 if event.start_mark else '?'
                raise TaskError(f'{source}: line {line}: YAML aliases are not allowed')
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    line = event.start_mark.line + 1 if event.start_mark else '?'
                    raise TaskError(f'{source}: line {line}: YAML nested deeper than {MAX_DEPTH} levels')
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise _yaml_error(source, exc) from None
    except RecursionError:
        raise TaskError(f'{source}: YAML nested too deeply') from None


def read_text(path: str | Path) -> str:
    """Read a small UTF-8 text file, or raise TaskError naming it (only regular files are opened)."""
    source = str(path)
    try:
        check_regular_file(path, 'task file')
    except InputError as exc:
        raise TaskError(str(exc)) from None
    try:
        with open(path, 'rb') as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise TaskError(f'{source}: cannot read task file: {exc.strerror}') from None
    if len(data) > MAX_FILE_BYTES:
        raise TaskError(f'{source}: task file larger than {MAX_FILE_BYTES} bytes')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise TaskError(f'{source}: not UTF-8 text: {exc}') from None


def load_task(path: str | Path) -> Task:
    """Load and validate a task file."""
    source = str(path)
    return task_from_dict(parse_yaml(read_text(path), source), source)


def parse_region(where: Where, value: Any, path: str) -> np.ndarray:
    """A point, a segment or a convex polygon (returned counter-clockwise)."""
    if not isinstance(value, (list, tuple)) or not value:
        where.fail(path, 'expected a list of 1 or more points [[x, y], ...]', value)
    if len(value) > MAX_REGION_POINTS:
        where.fail(path, f'a region may have at most {MAX_REGION_POINTS} points (each adds pieces to every '
                   f'domain it is in)', f'{len(value)} points', show=True)
    pts = parse_points(where, value, path)
    if len(pts) <= 2:
        return pts
    polygon = check_simple(where, pts, value, path)
    if not polygon.exterior.is_ccw:
        pts = pts[::-1]
    edges = np.roll(pts, -1, axis=0) - pts
    turns = list(edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1))
    if min(turns) < 0:
        where.fail(path, 'polygon is not convex', value)
    # Drop collinear middle points, which add nothing.
    keep = [(i + 1) % len(pts) for i, t in enumerate(turns) if t > 0]
    return pts[sorted(keep)]


def _contact(where: Where, name: str, value: Any, path: str) -> BasicContact:
    spec = where.mapping(value, path)
    where.keys(spec, path, CONTACT_KEYS, {'region', 'normal'})
    region = parse_region(where, spec['region'], f'{path}.region')
    normal = where.number(spec['normal'], f'{path}.normal', -ANGLE_MAX, ANGLE_MAX)
    friction = where.number(spec.get('friction', 0.0), f'{path}.friction', minimum=0.0)
    spread = where.number(spec.get('normal_uncertainty', 0.0), f'{path}.normal_uncertainty', 0.0, math.pi)
    width = 2 * (math.atan(friction) + spread)
    if width >= math.pi:
        where.fail(path, f'force cone 2*(atan(friction) + normal_uncertainty) = {width:.6g} rad '
                   'must be < pi', {'friction': friction, 'normal_uncertainty': spread})
    return BasicContact(name, region, normal, friction, spread)


def _situation(where: Where, name: str, value: Any, path: str, known: set[str]) -> Situation:
    if value is None:
        value = []
    if not isinstance(value, list):
        where.fail(path, 'expected a list of basic contact names ([] for no contact)', value)
    if len(value) > MAX_SITUATION_CONTACTS:
        where.fail(path, f'a situation may have at most {MAX_SITUATION_CONTACTS} basic contacts (its domain '
                   'grows with the number of their triples)', f'{len(value)} contacts', show=True)
    members: list[str] = []
    for i, item in enumerate(value):
        item_path = f'{path}[{i}]'
        where.name(item, item_path)
        if item not in known:
            where.fail(item_path, f'unknown basic contact; known: {sorted(known)}', item)
        if item in members:
            where.fail(item_path, 'basic contact listed twice', item)
        members.append(item)
    return Situation(name, tuple(members))


def task_from_dict(data: Any, source: str = '<task>') -> Task:
    """Validate a parsed task file and build the :class:`Task`."""
    where = Where(source)
    top = where.mapping(data, '(top level)')
    geometry = None
    if 'moving' in top:   # the geometric form
        original = top
        top = explicit_from_geometric(top, where)
        geometry = geometry_from(original, where)
    where.keys(top, '', TOP_KEYS, {'task', 'basic_contacts', 'situations'})
    name = where.name(top['task'], 'task')
    frame_id = top.get('frame_id', '')
    if not isinstance(frame_id, str):
        where.fail('frame_id', 'expected a string', frame_id)
    contacts_spec = where.mapping(top['basic_contacts'], 'basic_contacts')
    if not contacts_spec:
        where.fail('basic_contacts', 'expected at least one basic contact', contacts_spec)
    contacts = []
    for key, spec in contacts_spec.items():
        where.name(key, f'basic_contacts.{key}')
        contacts.append(_contact(where, key, spec, f'basic_contacts.{key}'))
    situations_spec = where.mapping(top['situations'], 'situations')
    if not situations_spec:
        where.fail('situations', 'expected at least one situation', situations_spec)
    known = {c.name for c in contacts}
    situations = []
    for key, members in situations_spec.items():
        where.name(key, f'situations.{key}')
        situations.append(_situation(where, key, members, f'situations.{key}', known))
    own = _situation_contacts(where, top.get('situation_contacts', {}), situations)
    transitions = _transitions(where, top.get('transitions', {}), [s.name for s in situations])
    dwell = _dwell(where, top.get('dwell', {}), [s.name for s in situations])
    try:
        return Task(name, contacts, situations, frame_id=frame_id, source=source, situation_contacts=own,
                    geometry=geometry, transitions=transitions, dwell=dwell)
    except TaskError as exc:
        raise TaskError(f'{source}: {exc}') from None


def _transitions(where: Where, value: Any, names: list[str]) -> dict[str, list[str]]:
    """The optional ``transitions`` map: situation -> the only situations that may follow it."""
    spec = where.mapping(value, 'transitions')
    out: dict[str, list[str]] = {}
    for sname, successors in spec.items():
        path = f'transitions.{sname}'
        if sname not in names:
            where.fail(path, f'unknown situation; situations: {names}', sname)
        if successors is None:
            successors = []
        if not isinstance(successors, list):
            where.fail(path, 'expected a list of situation names ([] for none)', successors)
        for i, item in enumerate(successors):
            if not isinstance(item, str) or item not in names:
                where.fail(f'{path}[{i}]', 'unknown situation', item)
            if item == sname:
                where.fail(f'{path}[{i}]', 'a situation does not follow itself (staying is always allowed)', item)
        if len(set(successors)) != len(successors):
            where.fail(path, 'a situation is listed twice', successors)
        out[sname] = list(successors)
    return out


def _dwell(where: Where, value: Any, names: list[str]) -> dict[str, float]:
    """The optional ``dwell`` map: situation -> its expected time (s), for the tracker."""
    spec = where.mapping(value, 'dwell')
    out: dict[str, float] = {}
    for sname, seconds in spec.items():
        path = f'dwell.{sname}'
        if sname not in names:
            where.fail(path, f'unknown situation; situations: {names}', sname)
        out[sname] = where.number(seconds, path, DWELL_MIN, DWELL_MAX)
    return out


def _situation_contacts(where: Where, value: Any, situations: list[Situation]) -> dict[str, list[BasicContact]]:
    """The optional per-situation contacts: situation -> its contacts restricted to its own poses."""
    spec = where.mapping(value, 'situation_contacts')
    members = {s.name: s.contacts for s in situations}
    out: dict[str, list[BasicContact]] = {}
    for sname, contacts in spec.items():
        path = f'situation_contacts.{sname}'
        if sname not in members:
            where.fail(path, f'unknown situation; known: {sorted(members)}', sname)
        contacts = where.mapping(contacts, path)
        if set(contacts) != set(members[sname]):
            where.fail(path, f'must give exactly the situation\'s contacts {list(members[sname])}',
                       sorted(contacts))
        out[sname] = [_contact(where, c, contacts[c], f'{path}.{c}') for c in members[sname]]
    return out
