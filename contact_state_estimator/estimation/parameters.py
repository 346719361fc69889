"""The node's parameters: names, defaults, meanings, ranges, and their validation.

One table serves the node (declarations and descriptors), its ``--help``,
the offline tools that read params files, and the README.  Every check is a
pure function returning a reason (empty when fine), so a rejected set can
say why and keep the old value.

Numbers are accepted as integers or doubles (``1`` or ``1.0``), and arrays
as lists, tuples or rclpy's ``array('d')``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

from ..errors import TaskError, shown
from .sensor import PLANES

#: Largest accepted epsilon component (a sanity bound).
EPSILON_MAX = 1e6
#: Largest accepted bias component, N and N*m (a sanity bound).
BIAS_MAX = 1e6
#: Largest accepted sensor offset, m.
POSE_MAX = 1e3
#: Sanity bounds of the payload: kg, m (centre of mass), m/s^2 (each gravity component).
PAYLOAD_MASS_MAX = 1e3
COM_MAX = 10.0
GRAVITY_MAX = 100.0
#: Output modes.
EVERY_SAMPLE, ON_CHANGE = 'every_sample', 'on_change'
#: Longest frame_id (UTF-8 bytes): a message's frame_id longer than this is refused as malformed (io.cdr).
FRAME_ID_MAX = (1 << 16) - 1


@dataclass(frozen=True)
class ParameterSpec:
    """One ROS parameter: its default, meaning and constraints."""

    name: str
    default: Any
    description: str
    unit: str = ''
    minimum: float | None = None        #: for numbers and the elements of arrays
    maximum: float | None = None
    minimum_exclusive: bool = False
    choices: tuple[Any, ...] = ()
    length: int | None = None           #: for arrays
    read_only: bool = False             #: set at start only

    @property
    def kind(self) -> str:
        """'string', 'double', 'integer', 'bool' or 'double_array' (from the default)."""
        if isinstance(self.default, bool):
            return 'bool'
        if isinstance(self.default, str):
            return 'string'
        if isinstance(self.default, int):
            return 'integer'
        if isinstance(self.default, float):
            return 'double'
        return 'double_array'

    @property
    def constraint_text(self) -> str:
        """The constraints in words (descriptors and --help)."""
        parts = []
        if self.choices:
            parts.append('one of ' + ', '.join(str(c) for c in self.choices))
        if self.length is not None:
            parts.append(f'{self.length} finite numbers')
        if self.kind == 'string' and self.maximum is not None:
            parts.append(f'at most {self.maximum:g} bytes')
        elif self.minimum is not None or self.maximum is not None:
            low = '' if self.minimum is None else (f'> {self.minimum:g}' if self.minimum_exclusive
                                                   else f'>= {self.minimum:g}')
            high = '' if self.maximum is None else f'<= {self.maximum:g}'
            parts.append(' and '.join(p for p in (low, high) if p))
        if self.read_only:
            parts.append('read-only after start')
        return '; '.join(parts)


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec('task_file', '', 'Task YAML file (required). Relative paths resolve against the working '
                  'directory, then the installed share/contact_state_estimator/config/tasks. Changing it '
                  'loads and validates the new file before the set is answered (the wrench path goes on '
                  'with the old task meanwhile); a bad one is refused and the old task stays.'),
    ParameterSpec('epsilon.fx', 0.0625, 'Half-width of the resolution box on fx, in the sensor axes (must '
                  'cover noise and drift too)', 'N', 0.0, EPSILON_MAX, True),
    ParameterSpec('epsilon.fy', 0.0625, 'Half-width of the resolution box on fy, in the sensor axes', 'N',
                  0.0, EPSILON_MAX, True),
    ParameterSpec('epsilon.tau', 0.001, 'Half-width of the resolution box on tau', 'N*m', 0.0, EPSILON_MAX,
                  True),
    ParameterSpec('sensor_pose', [0.0, 0.0, 0.0], '[x, y, yaw] of the sensor frame in the task frame; the '
                  'box stays axis-aligned in the sensor axes and is classified exactly', 'm, m, rad',
                  -POSE_MAX, POSE_MAX, length=3),
    ParameterSpec('reaction_sign', 1, '1 if the sensor reports the force on the part, -1 if the force the '
                  'part exerts', choices=(1, -1)),
    ParameterSpec('plane', 'xy', 'Components forming (fx, fy, tau): xy = (force.x, force.y, torque.z), '
                  'yz = (force.y, force.z, torque.x), zx = (force.z, force.x, torque.y)',
                  choices=tuple(PLANES)),
    ParameterSpec('frame_id', '', "Expected header.frame_id of incoming wrenches; '' accepts any",
                  maximum=FRAME_ID_MAX),
    ParameterSpec('bias.force', [0.0, 0.0, 0.0], 'Sensor offset subtracted from force (x, y, z) of every '
                  'sample, in the sensor frame, before plane, sign and pose; ~/tare measures it', 'N',
                  -BIAS_MAX, BIAS_MAX, length=3),
    ParameterSpec('bias.torque', [0.0, 0.0, 0.0], 'Sensor offset subtracted from torque (x, y, z) of every '
                  'sample, in the sensor frame', 'N*m', -BIAS_MAX, BIAS_MAX, length=3),
    ParameterSpec('tare.samples', 100, 'Valid samples that ~/tare averages into the new bias', '',
                  1, 1_000_000),
    ParameterSpec('output.mode', EVERY_SAMPLE, 'every_sample: one result per classified input, in order; '
                  'on_change: a result when the compatible set changes (the run of the previous set is '
                  'closed first) and at least every output.max_period', choices=(EVERY_SAMPLE, ON_CHANGE)),
    ParameterSpec('output.max_period', 0.1, 'on_change: longest time between two results while the set '
                  'stays the same', 's', 0.0, 3600.0, True),
    ParameterSpec('input.coalesce', 0.0, 'Seconds the wrench thread waits after a wake-up before it takes '
                  'what is queued, so that a high-rate stream is classified in batches: less CPU per '
                  'message, up to this much more latency. 0: take at once. Above 0 the Python input loop '
                  'serves (the compiled one takes each message at once)', 's', 0.0, 0.1),
    ParameterSpec('input_queue_depth', 1000, 'Depth of the wrench subscription queue: it must hold the '
                  'samples that arrive while the node is descheduled (7 kHz x 100 ms = 700)', '',
                  1, 100_000, read_only=True),
    ParameterSpec('input.reliable', False, 'Subscribe to wrench as reliable instead of best effort: from a '
                  'reliable publisher (contact_state_replay --publish, a bag player) nothing is then lost, '
                  'but a best-effort publisher (many drivers) no longer connects', read_only=True),
    ParameterSpec('realtime.cpu_wakeup_latency_us', -1, 'Longest wake-up from idle the CPUs may take while '
                  'the node runs, asked of the kernel (PM QoS: /dev/cpu_dma_latency, which needs write '
                  'access). 0 keeps idle CPUs polling: the fastest wake-ups, at the cost of power on every '
                  'core; the request is system-wide and ends with the node. -1: no request', 'us',
                  -1, 1_000_000),
    ParameterSpec('tare.timeout', 5.0, 'Seconds ~/tare waits for its samples before it gives up', 's',
                  0.0, 3600.0, True),
    ParameterSpec('pose_uncertainty.position', 0.001, 'Bound on the error of the measured position of the '
                  'moving part (topic pose), on its length', 'm', 0.0, 1.0),
    ParameterSpec('pose_uncertainty.orientation', 0.01, 'Bound on the error of the measured orientation of '
                  'the moving part', 'rad', 0.0, 0.5),
    ParameterSpec('pose_timeout', 0.1, 'A pose older (or newer) than this at a sample, by header stamps, is '
                  'not used for it: configuration then does not filter', 's', 0.0, 3600.0, True),
    ParameterSpec('tracking.enabled', True, 'Track the current situation over time and publish '
                  'contact_estimate'),
    ParameterSpec('tracking.mean_dwell', 0.2, 'Expected time in one situation (a task file\'s dwell: '
                  'overrides it per situation): a situation lasts on between samples dt apart with probability '
                  'exp(-dt / mean_dwell)', 's', 0.0, 3600.0, True),
    ParameterSpec('tracking.force_scale', 1.0, 'Scale of a loaded contact\'s force magnitude (exponential): '
                  'a situation with a contact that the sample does not need explains it about '
                  'hidden force / force_scale times less well (docs/tracking.md)', 'N', 0.0, 1e6, True),
    ParameterSpec('tracking.correlation_time', 0.002, 'Time over which consecutive samples are not independent '
                  'evidence (forces change on the robot\'s time scale): a sample dt after the last counts as '
                  'min(1, dt / correlation_time) of one; 0: every sample counts fully', 's', 0.0, 1.0),
    ParameterSpec('tracking.outlier_rate', 0.01, 'Share of samples that say nothing about the situation '
                  '(outliers, which look like any one of the S situations as often as another): a situation the '
                  'sample rules out keeps the likelihood outlier_rate / S, against at most 1',
                  '', 0.0, 0.5, True),
    ParameterSpec('payload.mass', 0.0, 'Mass of what the sensor carries (gripper and part), whose weight is '
                  'subtracted from every reading as the tool turns (docs/payload.md); 0: no compensation', 'kg',
                  0.0, PAYLOAD_MASS_MAX),
    ParameterSpec('payload.centre_of_mass', [0.0, 0.0, 0.0], "The payload's centre of mass in the sensor frame",
                  'm', -COM_MAX, COM_MAX, length=3),
    ParameterSpec('gravity', [0.0, 0.0, -9.81], 'The gravity vector in the frame of the pose messages', 'm/s^2',
                  -GRAVITY_MAX, GRAVITY_MAX, length=3),
    ParameterSpec('payload.orientation_source', 'pose', "pose: the payload turns with the pose topic's "
                  'orientation (none received yet: nothing is subtracted); fixed: payload.fixed_orientation, '
                  'for a fixed mount without a pose stream', choices=('pose', 'fixed')),
    ParameterSpec('payload.fixed_orientation', [0.0, 0.0, 0.0, 1.0], 'Quaternion [x, y, z, w] of the moving '
                  'part in the pose frame, with payload.orientation_source fixed (normalised; not zero)', '',
                  -1.0e3, 1.0e3, length=4),
    ParameterSpec('markers.enabled', False, 'Publish ~/markers (visualization_msgs/MarkerArray in the task '
                  "frame, at most 10 Hz): the parts, each contact's region and force cone coloured by whether it "
                  'belongs to the minimal set, and the measured force'),
)
SPECS: dict[str, ParameterSpec] = {p.name: p for p in PARAMETERS}
DEFAULTS: dict[str, Any] = {p.name: p.default for p in PARAMETERS}


#: Parameters of earlier versions, and what replaced them (a params file that sets one is refused, not ignored).
REMOVED = {'tracking.leak': 'the tracker\'s likelihood is now a model of the measurement: tracking.outlier_rate '
                            '(a sample that rules a situation out keeps this likelihood)',
           'tracking.contact_penalty': 'the preference for fewer contacts now follows from tracking.force_scale '
                                       '(N, docs/tracking.md)'}
#: Parameters that rclpy declares on every node, or that it reads itself.
ROS_OWN = ('use_sim_time', 'start_type_description_service')
ROS_OWN_PREFIXES = ('qos_overrides.',)


def unknown_reason(name: str) -> str:
    """'' when ``name`` is one of the node's parameters (or rclpy's own), else why a file must not set it."""
    if name in SPECS or name in ROS_OWN or name.startswith(ROS_OWN_PREFIXES):
        return ''
    if name in REMOVED:
        return f'{name} is no longer a parameter: {REMOVED[name]}'
    close = sorted(SPECS, key=lambda known: _distance(name, known))[0]
    return f'{name} is not a parameter of this node (did you mean {close}? contact_state_estimator --help lists them)'


def check_names(values: Mapping[str, Any], source: str) -> None:
    """TaskError naming ``source`` and the first name in ``values`` that the node does not know.

    A params file's setting that the node would silently ignore is refused instead.
    """
    for name in values:
        reason = unknown_reason(name)
        if reason:
            raise TaskError(f'{source}: {reason}')


def _distance(a: str, b: str) -> int:
    """Levenshtein distance (the nearest known name, for a typo's hint)."""
    row = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        previous, row[0] = row[0], i
        for j, cb in enumerate(b, 1):
            previous, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, previous + (ca != cb))
    return row[-1]


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_sequence(value: object) -> bool:
    return not isinstance(value, (str, bytes, Mapping)) and hasattr(value, '__len__') and \
        hasattr(value, '__getitem__')


def _check_number(spec: ParameterSpec, value: float, what: str) -> str:
    if not math.isfinite(value):
        return f'{what} must be finite, got {shown(value)}'
    low, high = spec.minimum, spec.maximum
    if low is not None and (value <= low if spec.minimum_exclusive else value < low):
        return f'{what} must be {">" if spec.minimum_exclusive else ">="} {low:g}, got {shown(value)}'
    if high is not None and value > high:
        return f'{what} must be <= {high:g}, got {shown(value)}'
    return ''


def validate_value(name: str, value: object) -> str:
    """Check one parameter on its own (no file access): empty when fine, else the reason."""
    spec = SPECS.get(name)
    if spec is None:
        return ''
    kind = spec.kind
    if spec.choices:
        ok = value in spec.choices and not isinstance(value, bool) and type(value) is not float
        return '' if ok else f'{name} must be one of {", ".join(map(str, spec.choices))}, got {shown(value)}'
    if kind == 'string':
        if not isinstance(value, str):
            return f'{name} must be a string, got {shown(value)}'
        size = len(value.encode('utf-8', 'surrogatepass'))
        if spec.maximum is not None and size > spec.maximum:
            return f'{name} must be at most {spec.maximum:g} bytes (UTF-8), got {size}'
        return ''
    if kind == 'bool':
        return '' if isinstance(value, bool) else f'{name} must be true or false, got {shown(value)}'
    if kind == 'integer':
        if not isinstance(value, int) or isinstance(value, bool):
            return f'{name} must be an integer, got {shown(value)}'
        return _check_number(spec, float(value), name)
    if kind == 'double':
        if not _is_number(value):
            return f'{name} must be a number, got {shown(value)}'
        return _check_number(spec, float(value), name)   # type: ignore[arg-type]
    # double_array
    if not _is_sequence(value) or (spec.length is not None and len(value) != spec.length):  # type: ignore[arg-type]
        return f'{name} must be a list of {spec.length} numbers, got {shown(value)}'
    items = list(value)   # type: ignore[call-overload]
    if not all(_is_number(v) for v in items):
        return f'{name} must be a list of {spec.length} numbers, got {shown(value)}'
    for i, v in enumerate(items):
        reason = _check_number(spec, float(v), f'{name}[{i}]')
        if reason:
            return reason
    return ''


def as_floats(value: Sequence[float]) -> tuple[float, ...]:
    """A validated array parameter as a tuple of floats."""
    return tuple(float(v) for v in value)


def help_table() -> str:
    """The parameter table of ``--help``."""
    lines = []
    for spec in PARAMETERS:
        default = spec.default if spec.default != '' else "''"
        unit = f' [{spec.unit}]' if spec.unit else ''
        lines.append(f'  {spec.name} (default {default}){unit}')
        lines.append(f"      {spec.description.rstrip('.')}.")
        if spec.constraint_text:
            lines.append(f'      Constraints: {spec.constraint_text}.')
    return '\n'.join(lines)
