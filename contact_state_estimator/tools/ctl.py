"""``contact_state_ctl``: talk to a running contact_state_estimator without the ros2 CLI.

Subcommands::

    contact_state_ctl param list | param get NAME | param set NAME VALUE
    contact_state_ctl tare
    contact_state_ctl classify FX FY TZ [--frame F] [--epsilon EX EY ET]
    contact_state_ctl task
    contact_state_ctl echo [--count N]

``VALUE`` is read as YAML: ``0.002``, ``[0.0, 0.0, 0.1]``, ``xy``, ``true``.
``--node`` names the node (default ``contact_state_estimator``; relative
names follow ``--ros-args -r __ns:=...``), and ``--ros-args`` passes the
usual ROS arguments.  Exit codes: 0 done, 1 refused by the node, 2 usage
error or no node found (each with a one-line message on standard error),
141 when the reader of standard output went away (``| head``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any, Callable, Sequence, TextIO

import yaml

from . import BROKEN_PIPE, _quiet_stdout

#: Exit codes.
DONE, REFUSED, UNREACHABLE = 0, 1, 2


class CtlError(Exception):
    """A failure with its exit code and a one-line message."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


def parse_value(text: str) -> Any:
    """A parameter value from its YAML text; lists of numbers become doubles if any is a double."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CtlError(UNREACHABLE, f'value {text!r} is not valid YAML: {str(exc).splitlines()[0]}') from None
    if isinstance(value, list):
        if value and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value) and \
                any(isinstance(v, float) for v in value):
            value = [float(v) for v in value]
        if not value or not all(type(v) is type(value[0]) for v in value):
            raise CtlError(UNREACHABLE, f'value {text!r}: a list must hold one type of item')
    if value is None or isinstance(value, dict) or not isinstance(value, (bool, int, float, str, list)):
        # (YAML also reads dates, timestamps and !!binary: none is a parameter type)
        raise CtlError(UNREACHABLE, f'value {text!r} is not a number, string, boolean or list '
                                    f'(YAML reads it as {type(value).__name__})')
    if isinstance(value, list) and not all(isinstance(v, (bool, int, float, str)) for v in value):
        raise CtlError(UNREACHABLE, f'value {text!r}: a list must hold numbers, strings or booleans')
    return value


def show(value: Any) -> str:
    """A parameter value as one line of YAML."""
    if hasattr(value, 'tolist'):
        value = value.tolist()
    elif not isinstance(value, (str, bytes)) and hasattr(value, '__iter__'):
        value = list(value)
    text = str(yaml.safe_dump(value, default_flow_style=True, width=10**6))
    return text.strip().removesuffix('...').strip()


def estimate_line(msg: Any) -> str:
    """One readable line for a ContactEstimate."""
    stamp = f'{msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d}'
    pose = 'pose used' if msg.configuration_used else (msg.note or 'no pose')
    extra = f' x{msg.samples}' if msg.samples > 1 else ''
    return (f'{stamp} estimate: {msg.estimate} (p {msg.probability:.3f}, for {msg.time_in_estimate:.3f} s) '
            f'fused: {", ".join(msg.fused) or "(none)"}; {pose}{extra}')


def result_line(msg: Any) -> str:
    """One readable line for a ContactSituations."""
    stamp = f'{msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d}'
    minimal = ', '.join(msg.minimal) or '(none)'
    extra = ' uninformative' if msg.uninformative else ''
    if msg.samples > 1:
        extra += f' x{msg.samples}'
    return f'{stamp} minimal: {minimal} ({len(msg.compatible)} compatible){extra}'


class Session:
    """One rclpy context and node for the command's lifetime."""

    def __init__(self, ros_args: list[str], node_name: str, timeout: float) -> None:
        import rclpy  # noqa: PLC0415 - only this tool's commands need ROS
        from rclpy.context import Context  # noqa: PLC0415
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

        self.context = Context()
        rclpy.init(args=ros_args, context=self.context)
        self.node = rclpy.create_node(f'contact_state_ctl_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.target = node_name
        self.timeout = timeout

    def close(self) -> None:
        """Shut the context down."""
        from ..ros.shutdown import shut_down  # noqa: PLC0415

        self.executor.shutdown()
        self.node.destroy_node()
        shut_down(self.context)

    def spin_until(self, done: Callable[[], bool], timeout: float | None = None) -> bool:
        """Spin until ``done()`` or the timeout; returns ``done()``."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def name(self, suffix: str) -> str:
        """A name under the target node (``<node>/<suffix>``)."""
        return f'{self.target.rstrip("/")}/{suffix}'

    def call(self, srv_type: Any, suffix: str, request: Any, timeout: float | None = None) -> Any:
        """Call the node's service ``<node>/<suffix>``; CtlError when it is absent or silent."""
        client = self.node.create_client(srv_type, self.name(suffix))
        if not client.wait_for_service(timeout_sec=self.timeout):
            raise CtlError(UNREACHABLE, f'no node {self.target!r} found (service {client.srv_name} did not '
                                        f'appear within {self.timeout:g} s)')
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout):
            raise CtlError(UNREACHABLE, f'{client.srv_name} did not answer within '
                                        f'{self.timeout if timeout is None else timeout:g} s')
        return future.result()

    @property
    def full_name(self) -> str:
        """The target node's fully qualified name."""
        if self.target.startswith('/'):
            return self.target.rstrip('/')
        namespace = self.node.get_namespace().rstrip('/')
        return f'{namespace}/{self.target}'

    def require_node(self) -> None:
        """Wait for the target node to appear in the ROS graph, or CtlError."""
        def present() -> bool:
            names = {f'{ns.rstrip("/")}/{n}' for n, ns in self.node.get_node_names_and_namespaces()}
            return self.full_name in names
        if not self.spin_until(present):
            raise CtlError(UNREACHABLE, f'no node {self.full_name!r} found within {self.timeout:g} s')

    def topic_of(self, name: str) -> str:
        """The node's own relative topic ``name``, in the node's namespace."""
        head, _, _ = self.target.rstrip('/').rpartition('/')
        return f'{head}/{name}' if head or self.target.startswith('/') else name


def param_list(session: Session, out: TextIO) -> int:
    """``param list``."""
    from rcl_interfaces.srv import ListParameters  # noqa: PLC0415
    result = session.call(ListParameters, 'list_parameters', ListParameters.Request())
    for name in sorted(result.result.names):
        print(name, file=out)
    return DONE


def param_get(session: Session, name: str, out: TextIO) -> int:
    """``param get NAME``."""
    from rcl_interfaces.srv import GetParameters  # noqa: PLC0415
    from rclpy.parameter import parameter_value_to_python  # noqa: PLC0415
    result = session.call(GetParameters, 'get_parameters', GetParameters.Request(names=[name]))
    if len(result.values) != 1 or result.values[0].type == 0:   # none, or PARAMETER_NOT_SET
        raise CtlError(REFUSED, f'{session.target}: no parameter {name!r}')
    print(show(parameter_value_to_python(result.values[0])), file=out)
    return DONE


def param_set(session: Session, name: str, text: str, out: TextIO) -> int:
    """``param set NAME VALUE``."""
    from rcl_interfaces.srv import SetParameters  # noqa: PLC0415
    from rclpy.parameter import Parameter  # noqa: PLC0415
    value = parse_value(text)
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    answer = session.call(SetParameters, 'set_parameters', request, timeout=max(session.timeout, 30.0))
    (result,) = answer.results
    if not result.successful:
        raise CtlError(REFUSED, f'{session.target} refused {name} = {show(value)}: {result.reason}')
    print(f'{name} = {show(value)}', file=out)
    return DONE


def trigger(session: Session, service: str, out: TextIO, timeout: float | None = None) -> int:
    """``tare`` and ``reset``: call a Trigger service, print its message."""
    from std_srvs.srv import Trigger  # noqa: PLC0415
    result = session.call(Trigger, service, Trigger.Request(), timeout=timeout or session.timeout)
    if not result.success:
        raise CtlError(REFUSED, result.message)
    print(result.message, file=out)
    return DONE


def classify(session: Session, values: Sequence[float], frame: str, epsilon: Sequence[float] | None,
             out: TextIO) -> int:
    """``classify FX FY TZ``: the node's classify service."""
    from contact_state_msgs.srv import Classify  # noqa: PLC0415

    from ..ros.messages import wrench_msg  # noqa: PLC0415
    if len(values) == 3:
        force, torque = [values[0], values[1], 0.0], [0.0, 0.0, values[2]]
    elif len(values) == 6:
        force, torque = list(values[:3]), list(values[3:])
    else:
        raise CtlError(UNREACHABLE, f'classify needs FX FY TZ or FX FY FZ TX TY TZ, not {len(values)}')
    request = Classify.Request(wrench=wrench_msg(force, torque, frame), epsilon=list(epsilon or []))
    result = session.call(Classify, 'classify', request)
    if result.error:
        raise CtlError(REFUSED, f'{session.target}: {result.error}')
    r = result.result
    print(f'minimal: {", ".join(r.minimal) or "(none)"}', file=out)
    print(f'compatible: {", ".join(r.compatible) or "(none)"}', file=out)
    print(f'uninformative: {str(bool(r.uninformative)).lower()}', file=out)
    print(f'wrench (task frame): {", ".join(f"{v:.6g}" for v in r.wrench)}', file=out)
    return DONE


def task(session: Session, out: TextIO) -> int:
    """``task``: the latched task description."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    from contact_state_msgs.msg import TaskDescription  # noqa: PLC0415
    session.require_node()
    got: list[Any] = []
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    session.node.create_subscription(TaskDescription, session.name('task'), got.append, qos)
    if not session.spin_until(lambda: bool(got)):
        raise CtlError(UNREACHABLE, f'no task description from {session.target!r} on {session.name("task")} '
                                    f'within {session.timeout:g} s')
    description = got[-1]
    print(f'task: {description.task}', file=out)
    print(f'frame: {description.header.frame_id or "(none)"}', file=out)
    print(f'source: {description.source}', file=out)
    print(f'basic contacts: {", ".join(description.basic_contacts)}', file=out)
    print(f'situations ({len(description.situations)}):', file=out)
    width = max((len(s.name) for s in description.situations), default=0)
    for s in description.situations:
        print(f'  {s.name:<{width}}  {", ".join(s.contacts) or "(no contact)"}', file=out)
    return DONE


def echo(session: Session, count: int | None, topic: str | None, out: TextIO, estimates: bool = False) -> int:
    """``echo``: one line per result (or, with ``estimates``, per current-situation estimate)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    from contact_state_msgs.msg import ContactEstimate, ContactSituations  # noqa: PLC0415
    session.require_node()
    seen = [0]
    line = estimate_line if estimates else result_line

    def on_result(msg: Any) -> None:
        if count is None or seen[0] < count:
            print(line(msg), file=out, flush=True)
            seen[0] += 1

    name = topic or session.topic_of('contact_estimate' if estimates else 'contact_situations')
    session.node.create_subscription(ContactEstimate if estimates else ContactSituations, name, on_result,
                                     QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    if not session.spin_until(lambda: session.node.count_publishers(name) > 0):
        raise CtlError(UNREACHABLE, f'nobody publishes {name} (waited {session.timeout:g} s)')
    try:
        while count is None or seen[0] < count:
            session.executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    return DONE


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``contact_state_ctl`` (ROS arguments removed)."""
    parser = argparse.ArgumentParser(
        prog='contact_state_ctl', description='Control a running contact_state_estimator node: parameters, '
        'tare, classify, task description, results.',
        epilog='Exit codes: 0 done, 1 refused by the node, 2 usage error or no node found. '
               'ROS arguments go after --ros-args.')
    parser.add_argument('--node', default='contact_state_estimator', help='node name (default %(default)s)')
    parser.add_argument('--timeout', type=float, default=5.0, help='seconds to wait for the node (default 5)')
    sub = parser.add_subparsers(dest='command', required=True)
    param = sub.add_parser('param', help='list, get or set parameters')
    verbs = param.add_subparsers(dest='verb', required=True)
    verbs.add_parser('list', help='parameter names')
    get = verbs.add_parser('get', help='one value, as YAML')
    get.add_argument('name')
    put = verbs.add_parser('set', help='set a value (read as YAML)')
    put.add_argument('name')
    put.add_argument('value', help='e.g. 0.002, [0.0, 0.0, 0.1], xy')
    sub.add_parser('tare', help='average the next tare.samples readings into the bias')
    sub.add_parser('reset', help='restart tracking of the current situation from its prior')
    cls = sub.add_parser('classify', help='which situations a wrench (sensor frame) is compatible with')
    cls.add_argument('values', nargs='+', type=float, metavar='N',
                     help='FX FY TZ (force.x N, force.y N, torque.z N*m) or FX FY FZ TX TY TZ')
    cls.add_argument('--frame', default='', help='header.frame_id of the wrench')
    cls.add_argument('--epsilon', nargs=3, type=float, metavar=('EX', 'EY', 'ET'),
                     help="override the node's epsilon (N, N, N*m)")
    sub.add_parser('task', help="print the node's task: contacts and situations")
    ech = sub.add_parser('echo', help='print each result as one line')
    ech.add_argument('--count', type=int, help='stop after N results')
    ech.add_argument('--topic', help='results topic (default: the node namespace\'s contact_situations, or '
                                     'contact_estimate with --estimate)')
    ech.add_argument('--estimate', action='store_true', help='the current-situation estimates instead')
    return parser


def run(args: argparse.Namespace, ros_args: list[str], out: TextIO) -> int:
    """One command; raises CtlError."""
    if not math.isfinite(args.timeout) or args.timeout <= 0:
        raise CtlError(UNREACHABLE, f'--timeout must be > 0, got {args.timeout}')
    if args.command == 'classify' and not all(math.isfinite(v) for v in args.values):
        raise CtlError(UNREACHABLE, 'classify: the wrench must be finite numbers')
    if args.command == 'echo' and args.count is not None and args.count < 1:
        raise CtlError(UNREACHABLE, f'--count must be >= 1, got {args.count}')
    try:
        session = Session(ros_args, args.node, args.timeout)
    except Exception as exc:  # noqa: BLE001 - bad ROS arguments and the like: one line
        raise CtlError(UNREACHABLE, f'cannot start ROS: {str(exc).splitlines()[0] if str(exc) else exc!r}') \
            from None
    try:
        if args.command == 'param':
            if args.verb == 'list':
                return param_list(session, out)
            if args.verb == 'get':
                return param_get(session, args.name, out)
            return param_set(session, args.name, args.value, out)
        if args.command == 'tare':
            return trigger(session, 'tare', out, max(session.timeout, 60.0))
        if args.command == 'reset':
            return trigger(session, 'reset_tracking', out)
        if args.command == 'classify':
            return classify(session, args.values, args.frame, args.epsilon, out)
        if args.command == 'task':
            return task(session, out)
        return echo(session, args.count, args.topic, out, args.estimate)
    finally:
        session.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    full = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' in full:
        index = full.index('--ros-args')
        ours, ros = full[:index], ['contact_state_ctl', *full[index:]]
    else:
        ours, ros = full, ['contact_state_ctl']
    args = build_parser().parse_args(ours)
    try:
        code = run(args, ros, sys.stdout)
        sys.stdout.flush()   # a closed pipe on standard output shows here, not at exit
        return code
    except CtlError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return exc.code
    except BrokenPipeError:   # (contact_state_ctl task | head -1): quietly, as the other tools
        _quiet_stdout()
        return BROKEN_PIPE
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
