"""ROS 2 node: ``WrenchStamped`` in, compatible contact situations out.

A thin layer: parameters are declared and validated through
:mod:`.estimator`, messages are turned into numbers at the boundary, and
all geometry lives in the library.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import String

from ..errors import TaskError
from ..estimation.estimator import (
    DEFAULTS,
    EPSILON_MAX,
    FRAME_MISMATCH,
    NON_FINITE,
    PARAMETERS,
    Estimator,
    EstimatorConfig,
    ParameterSpec,
    build_config,
    result_json,
)
from ..estimation.statistics import Statistics

NODE_NAME = 'contact_state_estimator'
#: Seconds between two warnings of the same kind.
WARNING_PERIOD = 1.0
#: qos_profile_sensor_data (best effort, volatile) with a deeper queue, so that bursts at
#: kHz rates are not dropped; best effort still connects to reliable and best-effort publishers.
SENSOR_QOS = QoSProfile(
    history=qos_profile_sensor_data.history, depth=100, reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability)
OUTPUT_TOPIC = 'contact_situations'
INPUT_TOPIC = 'wrench'
DIAGNOSTICS_TOPIC = '/diagnostics'


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    text = f'{spec.description} [{spec.unit}]' if spec.unit else spec.description
    descriptor = ParameterDescriptor(description=text)
    if spec.name.startswith('epsilon.'):
        descriptor.floating_point_range = [FloatingPointRange(from_value=0.0, to_value=EPSILON_MAX, step=0.0)]
        descriptor.additional_constraints = 'finite and > 0'
    elif spec.name == 'reaction_sign':
        descriptor.integer_range = [IntegerRange(from_value=-1, to_value=1, step=2)]
    elif spec.name == 'plane':
        descriptor.additional_constraints = 'one of xy, yz, zx'
    elif spec.name == 'sensor_pose':
        descriptor.additional_constraints = 'three finite doubles [x, y, yaw]'
    return descriptor


class ContactStateEstimatorNode(Node):
    """Classifies every incoming wrench against the task's contact situations."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for spec in PARAMETERS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        self._config: EstimatorConfig = build_config(self._values())   # raises TaskError
        self._estimator = Estimator(self._config)
        self._pending: EstimatorConfig | None = None
        self.stats = Statistics()
        self._last_warning: dict[str, float] = {}
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._output = self.create_publisher(
            String, OUTPUT_TOPIC, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._input = self.create_subscription(WrenchStamped, INPUT_TOPIC, self._on_wrench, SENSOR_QOS)
        self._timer = self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(self._describe('started with'))

    @property
    def config(self) -> EstimatorConfig:
        """The configuration in force."""
        return self._config

    def _values(self) -> dict[str, Any]:
        return {name: self.get_parameter(name).value for name in DEFAULTS}

    def _describe(self, prefix: str) -> str:
        c = self._config
        return (f"{prefix} task '{c.task.name}' ({len(c.task.situation_names)} situations) from "
                f'{c.task_file}, epsilon {c.eps}, sensor {c.sensor}')

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        ours = {p.name: p.value for p in params if p.name in DEFAULTS}
        if not ours:
            return SetParametersResult(successful=True)
        try:
            self._pending = build_config({**self._values(), **ours}, previous=self._config)
        except TaskError as exc:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if self._pending is not None:
            self._config, self._pending = self._pending, None
            self._estimator = Estimator(self._config)
            self.get_logger().info(self._describe('now using'))

    def _due(self, reason: str) -> bool:
        """True at most once a second per reason (the throttle of warnings and errors).

        The check is done here: rclpy's own ``throttle_duration_sec`` inspects
        the caller's frame on every call, which costs more than classifying.
        """
        now = time.monotonic()
        if now - self._last_warning.get(reason, -math.inf) < WARNING_PERIOD:
            return False
        self._last_warning[reason] = now
        return True

    def _warn(self, reason: str, text: str) -> None:
        if self._due(reason):
            self.get_logger().warning(text)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        try:
            self._classify(msg)
        except Exception as exc:  # noqa: BLE001 - the node must outlive any one message
            self.stats.skipped['error'] += 1
            if self._due('error'):
                self.get_logger().error(f'sample dropped: {exc!r}')

    def _classify(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        start = time.perf_counter()
        outcome = self._estimator.process(msg.header.frame_id, (f.x, f.y, f.z), (t.x, t.y, t.z))
        self.stats.record(outcome, time.perf_counter() - start)
        if outcome.skipped == NON_FINITE:
            self._warn(NON_FINITE, 'skipping a wrench with NaN or inf components')
            return
        if outcome.skipped == FRAME_MISMATCH:
            self._warn(FRAME_MISMATCH, f"skipping a wrench in frame '{msg.header.frame_id}', expected "
                                       f"'{self._config.frame_id}'")
            return
        if not outcome.compatible:
            self._warn('empty', 'no contact situation is compatible with the measured wrench '
                                '(unexpected contact, or a wrong model or epsilon)')
        stamp = msg.header.stamp
        self._output.publish(String(data=result_json(
            stamp.sec, stamp.nanosec, msg.header.frame_id, self._config.task.name, outcome.compatible)))

    def publish_diagnostics(self) -> None:
        """Publish one DiagnosticArray with the counters and the configuration."""
        level, message, values = self.stats.report(self._config, time.monotonic())
        status = DiagnosticStatus(
            level=bytes([level]), name=f'{self.get_name()}: classification', message=message,
            hardware_id=self._config.frame_id or self._config.task.name,
            values=[KeyValue(key=k, value=v) for k, v in values])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)


def main(args: list[str] | None = None) -> int:
    """Console entry point; returns the process exit code."""
    rclpy.init(args=args)
    try:
        node = ContactStateEstimatorNode()
    except Exception as exc:  # noqa: BLE001 - report any start-up failure, then exit non-zero
        rclpy.logging.get_logger(NODE_NAME).error(f'cannot start: {exc}')
        rclpy.try_shutdown()
        return 1
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
