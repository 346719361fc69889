"""ROS 2 node: ``WrenchStamped`` in, compatible contact situations out.

A thin layer: parameters are declared from :mod:`..estimation.parameters`
and validated there, messages are turned into numbers at the boundary, and
all geometry lives in the library.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
from dataclasses import dataclass
import functools
import gc
import math
import os
import struct
import sys
import tempfile
import threading
import time
from typing import Any, Callable, Iterator, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from contact_state_msgs.msg import ContactEstimate, ContactSituations, TaskDescription
from contact_state_msgs.srv import Classify

from .. import compiled
from ..errors import TaskError
from ..estimation.estimator import (
    FRAME_MISMATCH,
    NON_FINITE,
    OK,
    Classified,
    Estimator,
    EstimatorConfig,
    Sample,
    build_config,
    checked_epsilon,
)
from ..estimation.fusion import Fusion, fusion_settings
from ..estimation.output import OutputPolicy
from ..estimation.parameters import (
    DEFAULTS,
    EVERY_SAMPLE,
    ON_CHANGE,
    PARAMETERS,
    SPECS,
    ParameterSpec,
    help_table,
    unknown_reason,
    validate_value,
)
from ..estimation.sample_step import SampleStep, Tracked
from ..estimation.scene_view import SceneView
from ..estimation.statistics import LIVE_EMPTY, LIVE_RETURN_CODE, Statistics
from ..estimation.tare import TareCollector, TareError
from ..estimation.tracking import probability_of
from ..io.cdr import (
    CdrError,
    EstimateEncoder,
    SituationsEncoder,
    decode_wrench,
    decode_wrenches,
    encode_wrench,
    with_samples,
)
from . import blas_threads, callback_threads, compiled_input, log_relay
from .cpu_latency import PARAMETER as LATENCY
from .cpu_latency import CpuLatencyRequest
from .fastdds_profile import apply_profile
from .log_relay import LogRelay
from .markers import marker_array
from .message_model import MessageModel
from .messages import situations_msg, task_description_msg, wrench_numbers
from .pose_input import PoseInput
from .shutdown import shut_down
from .wrench_input import WrenchInput

NODE_NAME = 'contact_state_estimator'
EMPTY_WARNING = ('no contact situation is compatible with the measured wrench (unexpected contact, or a wrong '
                 'model, epsilon or bias)')
#: qos_profile_sensor_data (best effort, volatile) with a deeper queue, so that bursts at
#: kHz rates are not dropped; best effort still connects to reliable and best-effort publishers.
def sensor_qos(depth: int, reliable: bool = False) -> QoSProfile:
    """qos_profile_sensor_data with a queue of ``depth`` (parameter ``input_queue_depth``).

    With ``reliable`` (parameter ``input.reliable``) it is reliable instead of best effort.
    """
    return QoSProfile(history=qos_profile_sensor_data.history, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability)


OUTPUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: The task description is latched: a late subscriber gets the last one.
TASK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
OUTPUT_TOPIC = 'contact_situations'
ESTIMATE_TOPIC = 'contact_estimate'
INPUT_TOPIC = 'wrench'
RESET_SERVICE = '~/reset_tracking'
MARKERS_TOPIC = '~/markers'
#: Seconds between two marker arrays, at most (they are for eyes, not for control).
MARKER_PERIOD = 0.1
DIAGNOSTICS_TOPIC = '/diagnostics'
TASK_TOPIC = '~/task'
#: Hidden topics on which the rehearsals publish some of their made-up messages, so that the publication
#: path of rcl and Fast DDS is warm for the first real result (its first run costs 15-70 us against 3-10
#: for the next, whichever writer runs it).  Nothing else is ever published on them.
REHEARSAL_TOPICS = ('~/_rehearsal/contact_situations', '~/_rehearsal/contact_estimate')
#: How many of the rehearsal's made-up messages of each type it publishes on those topics.
REHEARSAL_PUBLICATIONS = 3
TARE_SERVICE = '~/tare'
CLASSIFY_SERVICE = '~/classify'
#: Wake-ups that bring at most this many messages take the single-sample path, one by one; larger ones are
#: classified and tracked as one numpy batch.  With the compiled inner loops the single path costs about
#: 10.5 us a sample warm, the batch path 33 us a sample for 3 samples, 10.5 for 16 and 5.4 for 256 (in
#: process, with tracking, 2026-12-15); in the node benchmark at 7 kHz with input.coalesce 1 ms (about 15
#: a wake-up) the batch path was the cheaper one (66 against 72 us a message).
SMALL_BATCH = 8
#: While inputs stream, how often the input thread asks DDS whether the results have subscribers (s): a
#: new subscriber gets results within this long of being matched (asking costs about 20 us on a cold
#: machine, more than a tenth of a 1 kHz sample's budget).
LISTEN_PERIOD = 0.02
#: The compiled loop's runs: at most this long (ns).  It then returns to Python, to ask who listens, merge its
#: counts and timings and store the tracker's state (a change pokes it back at once).  In the A/B at 1 kHz
#: on 2026-12-18, 0.1 s cost 9 us a message less than 0.02 s (docs/performance.md).
RUN_NS = 100_000_000
#: Made-up raw wrenches (fx, fy, fz, tx, ty, tz) of the rehearsals; and the times the node's rehearsal runs
#: each (those of a non-empty set) through its own single-sample path, half the rounds each way (see
#: ``_one``; Python specialises a function's bytecode after it has run a few times).
REHEARSAL_WRENCHES = ((0.0,) * 6, (3.0, -2.0, 1.0, 0.1, -0.2, 0.3), (-1.0, 4.0, 0.5, 0.0, 0.0, 0.05),
                      (2.0, 1.0, 0.0, 0.0, 0.0, -0.1), (0.0, 3.0, 0.0, 0.0, 0.0, 0.0))
REHEARSAL_ROUNDS = 8
#: How often the tare service checks its collector (s).
TARE_POLL = 0.005
#: The interpreter's thread switch interval in the node's process (s; Python's default is 0.005).
SWITCH_INTERVAL = 0.0005
#: The longest the executor waits in one step (s): how soon the main thread sees a SIGINT or SIGTERM.
SPIN_STEP = 0.1


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ROS descriptor of a parameter: its description, and dynamic typing (we validate)."""
    text = f'{spec.description} [{spec.unit}]' if spec.unit else spec.description
    # Integers are accepted for doubles (1 as well as 1.0): the types are checked by our
    # own validators, which give a reason instead of rclpy's type exception.
    return ParameterDescriptor(description=text, additional_constraints=spec.constraint_text,
                               read_only=spec.read_only, dynamic_typing=True)


@dataclass
class _Snapshot:
    """Everything the wrench thread needs, swapped as one when the configuration changes."""

    estimator: Estimator
    encoder: SituationsEncoder
    policy: OutputPolicy
    fusion: Fusion
    estimates: EstimateEncoder
    view: SceneView | None = None   #: the live picture's shapes, when markers.enabled
    #: The single-sample path's classification and tracker step in one compiled call (None: two calls).
    step: SampleStep | None = None
    #: The compiled input loop's arrays (None: the loop is not available, and the Python path serves).
    model: MessageModel | None = None
    #: on_change: the run's latest unpublished result, without ``samples``, and its estimate.  Kept
    #: as what encodes them: a run's inputs are encoded only if the run's result is published.
    held: Callable[[], bytes] | None = None
    held_estimate: Callable[[], bytes] | None = None
    #: Made-up serialized wrenches for the node's rehearsal (:meth:`rehearse` has classified and encoded them).
    messages: list[bytes] = dataclasses.field(default_factory=list)

    @property
    def tracking(self) -> bool:
        """True when the tracker runs (and contact_estimate is published)."""
        return self.fusion.tracker is not None

    @property
    def every_sample(self) -> bool:
        """True in output.mode every_sample (each input's result is published, whatever the tracker says)."""
        return self.policy.mode == EVERY_SAMPLE

    @classmethod
    def of(cls, config: EstimatorConfig, previous: _Snapshot | None = None) -> _Snapshot:
        """Build everything, and run made-up samples through it.

        The first real sample then finds the per-epsilon matrices, the first
        cache entries and numpy's first-call set-up done.  With ``previous``
        (same task), the tracker, the latest pose and the caches of minimal
        sets and encoded bytes carry over; for a new task, those caches start
        with the sets of a spread of wrenches (``Estimator.likely_sets``).
        """
        estimator = Estimator(config)
        encoder = SituationsEncoder(config.task.name, estimator.names)
        fusion = Fusion(config.task, fusion_settings(config.values))
        estimates = EstimateEncoder(config.task.name, estimator.names)
        if previous is not None:
            fusion.carry_from(previous.fusion)
        if previous is not None and previous.fusion.task is config.task:   # the same minimal sets: the caches hold
            estimator.warm_from(previous.estimator)
            encoder.warm_from(previous.encoder)
            estimates.warm_from(previous.estimates)
        else:   # a new task: the minimal sets and bytes of most sets it can give, ahead of the first sample
            sets = estimator.likely_sets()
            encoder.prepare(sets)
            estimates.prepare(compatible for compatible, _, _ in sets)
        policy = OutputPolicy(str(config.values.get('output.mode', DEFAULTS['output.mode'])),
                              float(config.values.get('output.max_period', DEFAULTS['output.max_period'])))
        snapshot = cls(estimator, encoder, policy, fusion, estimates,
                       SceneView(config.task) if config.values.get('markers.enabled') else None,
                       SampleStep.of(estimator, fusion),
                       MessageModel.of(estimator, fusion, policy) if compiled_input.loaded().serve is not None
                       else None)
        snapshot.rehearse(config.frame_id)
        return snapshot

    def sample(self, values: Sequence[float], frame_id: str, fusion: Fusion,
               stamp: float) -> tuple[Sample, Tracked | None]:
        """One sample classified, and tracked by ``fusion`` if it tracks and the compiled step is in use.

        Without the compiled step the second is None, and the caller runs ``fusion.update_one``.
        """
        if self.step is not None:
            return self.step.run(values, frame_id, fusion, stamp)
        return self.estimator.sample(values, frame_id), None

    def rehearsal(self) -> _Snapshot:
        """A copy to run made-up samples through: its own tracker state and output policy, the same caches."""
        fusion = copy.copy(self.fusion)
        if self.fusion.tracker is not None:
            fusion.tracker = self.fusion.tracker.rehearsal()
        return dataclasses.replace(self, fusion=fusion, policy=OutputPolicy(self.policy.mode, self.policy.max_period),
                                   held=None, held_estimate=None)

    def rehearse(self, frame_id: str) -> None:
        """Run made-up samples through the single-sample path, publishing nothing and changing no state.

        The tracker runs on a copy.  Called when built, and again by the
        node's rehearsal (``ContactStateEstimatorNode._rehearse``): at start,
        once the node is whole and its input thread is up, just before that
        thread takes its first message (creating the node's entities and
        starting the thread evict the warm caches), and after every set, once
        it is swapped in.  Sets :attr:`messages`: the made-up wrenches whose
        sets are not empty, all now cached.
        """
        fusion = self.rehearsal().fusion
        messages = []
        for k, values in enumerate(REHEARSAL_WRENCHES * 2):
            data = encode_wrench(0, 0, frame_id, values)
            _, _, frame, six = decode_wrench(data)
            s, tracked = self.sample(six, frame, fusion, k * 1e-3)
            if s.compatible is None or s.minimal is None:
                continue
            if b'\x01' in s.key and k < len(REHEARSAL_WRENCHES):   # a non-empty set: nothing is warned about
                messages.append(data)
            self.encoder.encode_flags(0, 0, frame, s.compatible, s.minimal, s.uninformative, s.wrench)
            # and what a set not seen before costs: its minimal set, and its bytes (cached after one sample)
            minimal = self.estimator.minimal(s.compatible)
            self.encoder.encode_prefix(0, 0, frame, np.flatnonzero(s.compatible).tolist(),
                                       np.flatnonzero(minimal).tolist(), s.uninformative, s.wrench)
            _ = s.key
            if fusion.tracker is not None:
                fused, used, note, estimate, time_in = (tracked if tracked is not None
                                                        else fusion.update_one(s.compatible, k * 1e-3))
                _ = fused.tobytes() + estimate.to_bytes(4, 'little', signed=True)
                belief = fusion.tracker.belief
                self.estimates.encode_prefix(0, 0, frame, estimate, probability_of(estimate, belief), belief, time_in,
                                             fused, used, note)
                self.estimates.encode_prefix(0, 0, frame, estimate, probability_of(estimate, belief), belief, time_in,
                                             np.flatnonzero(fused).tolist(), used, note)   # fused, uncached
        self.messages = messages
        if self.model is not None:
            compiled_input.rehearse(self.model, messages)


class ContactStateEstimatorNode(Node):
    """Classifies every incoming wrench against the task's contact situations."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        #: The sets and the tare, one at a time, beside the other callbacks (callback_threads).
        self._setting = callback_threads.setting_group(self)
        for spec in PARAMETERS:
            self.declare_parameter(spec.name, spec.default, descriptor(spec))
        for name in self._parameter_overrides:   # a name the node does not know is an error, not ignored
            reason = unknown_reason(name)
            if reason:
                raise TaskError(reason)
        values = self._values()
        for name, value in values.items():     # a bad start value gets the same message as a bad set
            reason = validate_value(name, value)
            if reason:
                raise TaskError(reason)
        self._config: EstimatorConfig = build_config(values)   # raises TaskError
        self._snapshot = _Snapshot.of(self._config)
        #: Built by the on-set callback, swapped in by the post-set one: (config, snapshot).
        self._pending: tuple[EstimatorConfig, _Snapshot] | None = None
        #: Snapshots swapped out whose on_change runs the wrench thread closes (publishes, with their count) first.
        self._closing: list[_Snapshot] = []
        self._latency = CpuLatencyRequest()   #: realtime.cpu_wakeup_latency_us, held while the node runs
        self._pending_latency: CpuLatencyRequest | None = None   #: made by a set being validated
        self.stats = Statistics()
        self._log = LogRelay(self.get_logger())   #: the hot threads' messages, written by the executor
        self._log.wake = self.create_guard_condition(self._log.flush).trigger
        self._tare: TareCollector | None = None
        self._tare_lock = threading.Lock()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._output = self.create_publisher(ContactSituations, OUTPUT_TOPIC, OUTPUT_QOS)
        self._estimate_pub = self.create_publisher(ContactEstimate, ESTIMATE_TOPIC, OUTPUT_QOS)
        self._task_pub = self.create_publisher(TaskDescription, TASK_TOPIC, TASK_QOS)
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.create_service(Trigger, TARE_SERVICE, self._on_tare, callback_group=self._setting)
        self.create_service(Classify, CLASSIFY_SERVICE, self._on_classify)
        self.create_service(Trigger, RESET_SERVICE, self._on_reset_tracking)
        self._poses = PoseInput(self, lambda: self._snapshot, self.stats, self._warn, self._on_input_error)
        self._timer = self.create_timer(1.0, self._guarded(self.publish_diagnostics))
        self._markers = self.create_publisher(MarkerArray, MARKERS_TOPIC, 1)
        self._latest: tuple[Any, Any, int, int] | None = None   #: (minimal, wrench, sec, nanosec) for markers
        self._drawn: tuple[Any, Any, int, int] | None = None
        self._marker_timer = self.create_timer(MARKER_PERIOD, self._guarded(self.publish_markers))
        self._arm_markers()
        self._publish_task()
        self._to_situations = self._to_estimate = True   #: contact_situations, contact_estimate subscribed
        #: Inside a wake-up of a few messages taken one by one: the results and estimates to send at its end,
        #: each topic in input order (so that a subscriber gets the wake-up's messages together, as from a batch).
        self._wake_up_sends: tuple[list[bytes], list[bytes]] | None = None
        self._asked = -math.inf   #: when the input thread last asked DDS (time.monotonic())
        #: The result publishers' rcl handles: the input thread publishes pre-serialized bytes on them directly
        #: (``publish_raw``), and holds them in use while it runs (wrench_input), as rclpy's publish() would per call.
        self._output_raw, self._estimate_raw = self._output.handle, self._estimate_pub.handle
        self._rehearsal_pubs = (self.create_publisher(ContactSituations, REHEARSAL_TOPICS[0], OUTPUT_QOS),
                                self.create_publisher(ContactEstimate, REHEARSAL_TOPICS[1], OUTPUT_QOS))
        self._input = WrenchInput(self, WrenchStamped, INPUT_TOPIC,
                                  sensor_qos(int(values['input_queue_depth']), bool(values['input.reliable'])),
                                  self._on_raw_batch, self._on_input_error, self._on_idle,
                                  hold=(self._output_raw, self._estimate_raw))
        self._buffers = compiled_input.SerializedBuffers()
        self._run_times = compiled_input.RunTimes()
        self.get_logger().info(self._describe('started with'))
        self._input.coalesce = float(values['input.coalesce'])
        self._arm_compiled()
        self._request_start_latency(int(values[LATENCY]))
        self._poses.start()
        # Last: nothing may answer before the node is whole.  The rehearsal runs after the input thread
        # is up (starting it evicts what the rehearsal warms) and before it takes its first message.
        self._input.start(before_serving=lambda: self._rehearse(self._snapshot, self._config.frame_id))

    def _rehearse(self, snapshot: _Snapshot, frame_id: str) -> None:
        """The snapshot's rehearsal, then its made-up messages through :meth:`_one`, on a stand-in for the node.

        Running the node's own code some times first makes the next real
        sample find it warm (and Python's specialised bytecode in place).  The
        stand-in is an uninitialised instance of this class that holds only
        what :meth:`_one` uses: a copy of the snapshot
        (:meth:`_Snapshot.rehearsal`), throwaway statistics, and lists in place
        of the publishers.  So nothing is published on the node's topics and
        this node's state is not touched, and it may run beside the wrench
        thread: it only reads what they share, since :meth:`_Snapshot.rehearse`
        has cached its sets.  The last few of those made-up messages are then
        published on the hidden :data:`REHEARSAL_TOPICS`, to warm the
        publication path (rcl, Fast DDS) that the real results share.
        A failure is logged and the node goes on without the warm-up.
        """
        try:   # (the snapshot's rehearsal has run once already, when it was built: a failure there is raised)
            snapshot.rehearse(frame_id)
            stand_in = object.__new__(type(self))
            sends: tuple[list[bytes], list[bytes]] = ([], [])
            vars(stand_in).update(_snapshot=snapshot.rehearsal(), stats=Statistics(), _tare=None, _latest=None,
                                  _to_situations=True, _to_estimate=True, _wake_up_sends=sends, _log=LogRelay(None))
            for round_ in range(REHEARSAL_ROUNDS):   # both ways (see _one), the last round as one message alone
                for message in snapshot.messages:
                    stand_in._one(message, together=(REHEARSAL_ROUNDS - round_) % 2 == 0)
            for publisher, sent in zip(self._rehearsal_pubs, sends):
                for message in sent[-REHEARSAL_PUBLICATIONS:]:
                    publisher.publish(message)
        except Exception as exc:  # noqa: BLE001 - a warm-up only: never a reason to stop or to refuse a set
            self.get_logger().warning(f'the rehearsal of the single-sample path failed (going on without): {exc!r}')

    def _request_start_latency(self, microseconds: int) -> None:
        """Make the start value's CPU latency request; if the kernel refuses, say why and go on without."""
        if microseconds < 0:
            return
        try:
            self._latency.hold(microseconds)
        except OSError:
            self.get_logger().warning(f'{self._latency.failure}; running without the request')
            return
        self.get_logger().info(f'CPU wake-up latency: {self._latency.describe()}')

    @property
    def config(self) -> EstimatorConfig:
        """The configuration in force."""
        return self._config

    @property
    def cpu_latency(self) -> CpuLatencyRequest:
        """The CPU wake-up latency request in force (``realtime.cpu_wakeup_latency_us``)."""
        return self._latency

    @property
    def input_topic(self) -> str:
        """The resolved name of the wrench topic."""
        return str(self._input.topic)

    def destroy_node(self) -> None:
        """Stop the wrench and pose threads, then destroy the node."""
        self._poses.stop()
        self._input.stop()
        if not self._input.alive:   # (else it may still take into them: left to the process's end)
            self._buffers.close()
        self._latency.release()
        self._drop_pending_latency()
        super().destroy_node()

    def _values(self) -> dict[str, Any]:
        return {name: self.get_parameter(name).value for name in DEFAULTS}

    def _describe(self, prefix: str) -> str:
        c = self._config
        return (f"{prefix} task '{c.task.name}' ({len(c.task.situation_names)} situations) from "
                f'{c.task_file}, epsilon {c.eps}, sensor {c.sensor}, bias {c.bias_force} N '
                f'{c.bias_torque} N*m, output {c.values["output.mode"]}')

    # -- parameters --------------------------------------------------------------------------

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        """On-set: build the whole new configuration, or refuse with the reason (never raises)."""
        ours = {p.name: p.value for p in params if p.name in SPECS}
        if not ours:
            return SetParametersResult(successful=True)
        self._drop_pending_latency()
        try:
            # The whole new configuration is built here, so that a set that cannot take effect is refused with
            # the build's reason (and the old value stays); the post-set callback only swaps it in.
            config = build_config({**self._values(), **ours}, previous=self._config)
            self._pending = (config, _Snapshot.of(config, self._snapshot))
            if LATENCY in ours:
                self._pending_latency = self._latency_request(int(ours[LATENCY]))
        except TaskError as exc:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(exc))
        except Exception as exc:  # noqa: BLE001 - nothing may escape into rclpy's parameter service
            self._pending = None
            return SetParametersResult(successful=False, reason=f'{type(exc).__name__}: {exc}')
        return SetParametersResult(successful=True)

    def _latency_request(self, microseconds: int) -> CpuLatencyRequest:
        """A new CPU latency request for a set of realtime.cpu_wakeup_latency_us (none held for -1), or TaskError.

        It is made while the set is validated, so that a refusal rejects the set and the old request stays.
        """
        request = CpuLatencyRequest(self._latency.device)
        if microseconds >= 0:
            try:
                request.hold(microseconds)
            except OSError as exc:
                raise TaskError(request.failure) from exc
        return request

    def _drop_pending_latency(self) -> None:
        pending, self._pending_latency = self._pending_latency, None
        if pending is not None:
            pending.release()

    def _apply(self, params: list[Parameter]) -> None:
        built, self._pending = self._pending, None
        latency, self._pending_latency = self._pending_latency, None
        if built is None:
            return
        pending, snapshot = built
        self._input.poke()   # the compiled loop hands the tracker's state back, for the new snapshot to carry
        if latency is not None:
            self._latency, old = latency, self._latency
            old.release()
            self.get_logger().info(f'CPU wake-up latency: {self._latency.describe()}')
        task_changed = pending.task is not self._config.task
        previous = self._snapshot
        snapshot.fusion.carry_from(previous.fusion)   # (again: the samples since it was built)
        self._closing.append(previous)   # its held on_change run goes out first (the wrench thread publishes it)
        self._config, self._snapshot = pending, snapshot
        self._input.coalesce = float(pending.values['input.coalesce'])
        self._arm_compiled()
        self._input.poke()
        self._arm_markers()
        if task_changed:
            self._publish_task()
        self.get_logger().info(self._describe('now using'))
        # Again, last: building, the parameter event and the log line evicted what the first rehearsal warmed.
        self._rehearse(snapshot, pending.frame_id)

    def _close_previous_run(self) -> None:
        """On the wrench thread: publish the held result of a snapshot a set swapped out, with its count.

        So the ``samples`` fields still add up to the inputs across a parameter set or a task switch.
        """
        while self._closing:
            old = self._closing.pop(0)
            if old.policy.mode != ON_CHANGE:
                continue
            emission = old.policy.close()
            if emission is not None:
                self._send_held(old, emission.samples, self._to_situations, self._to_estimate and old.tracking)
            old.held = old.held_estimate = None

    def _publish_task(self) -> None:
        now = self.get_clock().now().to_msg()
        self._task_pub.publish(task_description_msg(self._config.task, now.sec, now.nanosec))

    # -- warnings ----------------------------------------------------------------------------

    def _warn(self, reason: str, text: str) -> None:
        """A warning, at most one a second per reason; written by the executor thread (:mod:`.log_relay`).

        The throttle is checked here: rclpy's own ``throttle_duration_sec`` inspects the caller's frame on
        every call.
        """
        self._log.warn(reason, text)

    def _guarded(self, action: Any) -> Any:
        """``action`` wrapped so that an exception is logged (throttled) and counted, never raised."""
        def run(*args: Any) -> Any:
            try:
                return action(*args)
            except Exception as exc:  # noqa: BLE001 - a timer or callback must not kill the node
                self.stats.count_error()
                self._log.error('error', f'{getattr(action, "__name__", "callback")} failed: {exc!r}')
                return None
        return run

    # -- the wrench path (the wrench thread) -------------------------------------------------

    def _on_input_error(self, exc: BaseException) -> None:
        self.stats.count_error()
        self._log.error('error', f'wrench input: {exc!r}')

    @property
    def listening(self) -> tuple[bool, bool]:
        """Whether contact_situations and contact_estimate have subscribers, as the input thread last asked.

        A topic nobody subscribes to is not encoded: the results still count, the on_change runs
        and the tracker still advance, so a subscriber that comes later gets the next result.
        """
        return self._to_situations, self._to_estimate

    def _ask_listeners(self, now: float) -> None:
        """Ask DDS who subscribes to the results.

        The input thread asks at every idle wake-up, and at most every LISTEN_PERIOD while inputs stream.
        """
        self._asked = now
        self._to_situations = self._output.get_subscription_count() > 0
        self._to_estimate = self._estimate_pub.get_subscription_count() > 0

    def _send(self, situations: bytes | None, estimate: bytes | None, samples: int) -> None:
        """Publish one result (and its estimate), the ``samples`` field appended; None: not listened to."""
        self._send_situations(situations, samples)
        if estimate is not None:
            self._send_estimate(estimate, samples)

    def _send_situations(self, situations: bytes | None, samples: int) -> None:
        if situations is not None:
            message = situations + with_samples(samples)
            if self._wake_up_sends is None:
                self._output_raw.publish_raw(message)
            else:
                self._wake_up_sends[0].append(message)
            self.stats.count_published()
        else:
            self.stats.count_unsent()

    def _send_estimate(self, estimate: bytes, samples: int) -> None:
        message = EstimateEncoder.finish(estimate, samples)
        if self._wake_up_sends is None:
            self._estimate_raw.publish_raw(message)
        else:
            self._wake_up_sends[1].append(message)

    def _send_held(self, snapshot: _Snapshot, samples: int, to_situations: bool, to_estimate: bool) -> None:
        """Publish the on_change run's held result (encoded now), standing for ``samples``; then hold nothing."""
        held, held_estimate = snapshot.held, snapshot.held_estimate
        snapshot.held = snapshot.held_estimate = None
        if held is not None:
            self._send(held() if to_situations else None,
                       held_estimate() if to_estimate and held_estimate is not None else None, samples)

    def _compiled_can_serve(self, snapshot: _Snapshot) -> bool:
        """Whether the compiled loop can serve ``snapshot`` now: no tare, markers or coalescing."""
        return (snapshot.model is not None and snapshot.view is None and self._input.coalesce <= 0
                and self._tare is None)

    def _arm_compiled(self) -> None:
        """Let the input thread run the compiled loop where it can serve, and elsewhere not even ask it."""
        can = compiled_input.loaded().serve is not None and self._compiled_can_serve(self._snapshot)
        self._input.compiled = self._serve_compiled if can else None

    def _serve_compiled(self, subscription: Any, wait_set: Any, guard: Any) -> bool:
        """Serve the input in the compiled loop (``ros/compiled_input.py``) until it returns.

        False (serving nothing) where the Python path must serve: a tare
        running, markers, or ``input.coalesce`` (checked again here: a
        parameter set swaps the snapshot before it re-arms the input), or an
        on_change run whose held result does not fit the loop's buffers.
        """
        if self._closing:
            self._close_previous_run()
        snapshot = self._snapshot
        model = snapshot.model
        wrench_input = self._input
        if model is None or not self._compiled_can_serve(snapshot):
            return False
        expected = int(wrench_input.generation[0])
        now = time.monotonic()
        if now - self._asked >= LISTEN_PERIOD:
            self._ask_listeners(now)
        if not model.load(self._to_situations, self._to_estimate, snapshot.held, snapshot.held_estimate):
            return False
        run_times, buffers = self._run_times, self._buffers
        serve = compiled_input.loaded().serve
        run_times.start(self.stats)
        empty = int(self.stats.live[LIVE_EMPTY])
        try:
            reason = serve(wait_set.pointer, subscription.pointer, guard.pointer, self._output_raw.pointer,
                           self._estimate_raw.pointer, buffers.message, buffers.info, buffers.outputs,
                           wrench_input.generation, expected, RUN_NS, self.stats.live,
                           run_times.times, model.tracking, *model.arguments())
        finally:
            held = model.store()
            if model.on_change:
                snapshot.held, snapshot.held_estimate = held
            wrench_input.wakeups += run_times.merge_into(self.stats)
        if self.stats.live[LIVE_EMPTY] > empty:
            self._warn('empty', EMPTY_WARNING)
        if reason == compiled_input.FALLBACK:
            self._on_raw_batch([buffers.taken()])
        elif reason == compiled_input.IDLE:
            self._on_idle()
        elif reason == compiled_input.ERROR:
            raise RuntimeError(f'rcl returned {int(self.stats.live[LIVE_RETURN_CODE])} in the compiled input loop')
        return True

    def _why_python(self) -> str:
        """Why the Python input path serves where it does, rather than the compiled loop ('' if it need not)."""
        status = compiled_input.loaded()
        if status.serve is None:
            return status.status
        snapshot = self._snapshot
        reasons = [why for why, on in (('markers.enabled', snapshot.view is not None),
                                       ('input.coalesce > 0', self._input.coalesce > 0),
                                       ('a tare is running', self._tare is not None),
                                       ('outputs too long for its buffers', snapshot.model is None)) if on]
        return ', '.join(reasons) or ('only for the messages the compiled loop hands back (malformed, not UTF-8, '
                                      'another frame_id, values not finite)')

    def _on_idle(self) -> None:
        if self._closing:
            self._close_previous_run()
        snapshot = self._snapshot
        now = time.monotonic()
        self._ask_listeners(now)
        emission = snapshot.policy.flush(now)
        if emission is not None:
            self._send_held(snapshot, emission.samples, self._to_situations, self._to_estimate)

    def _on_raw_batch(self, raw: list[bytes]) -> None:
        """One wake-up's messages: decode, classify (one by one if few, else as one batch), publish."""
        if self._closing:
            self._close_previous_run()
        now = time.monotonic()
        if now - self._asked >= LISTEN_PERIOD:
            self._ask_listeners(now)
        if len(raw) == 1:
            self._one(raw[0])
            return
        if len(raw) <= SMALL_BATCH:   # one by one, and the wake-up's results sent together, as the batch path does
            self._wake_up_sends = ([], [])
            try:
                for data in raw:
                    self._one(data, together=True)
            finally:
                situations, estimates = self._wake_up_sends
                self._wake_up_sends = None
                for message in situations:
                    self._output_raw.publish_raw(message)
                for message in estimates:
                    self._estimate_raw.publish_raw(message)
            return
        decoded = decode_wrenches(raw)
        if decoded.bad:
            self.stats.count_malformed(len(decoded.bad))
            self._warn('malformed', f'skipping {len(decoded.bad)} malformed WrenchStamped message(s): '
                                    f'{decoded.bad[0][1]}')
        if decoded.frames:
            self.process_batch(decoded.force, decoded.torque, decoded.frames, decoded.sec, decoded.nanosec)

    def _one(self, data: bytes, together: bool = False) -> None:
        """One message: the single-sample path (same results as process_batch).

        ``together``: its results go out with the rest of its wake-up's, at the
        end.  It is then classified and tracked in one compiled call (where
        the loops are compiled), as it is in on_change, which needs the
        tracker's output before it decides to publish.  Otherwise (a wake-up of
        one message, every_sample) the result is published first, and the
        tracker runs after: one call would cost less CPU, but the result
        would wait for the tracker (in the A/B at 1 kHz the CPU was the same
        and the latency later: docs/performance.md).
        """
        try:
            sec, nanosec, frame, six = decode_wrench(data)
        except (CdrError, struct.error, TypeError) as exc:
            self.stats.count_malformed()
            self._warn('malformed', f'skipping a malformed WrenchStamped message: {exc}')
            return
        snapshot = self._snapshot
        stamp = sec + nanosec * 1e-9
        start = time.perf_counter()
        if together or not snapshot.every_sample:   # classified and tracked at once (where compiled)
            s, tracked = snapshot.sample(six, frame, snapshot.fusion, stamp)
        else:
            s, tracked = snapshot.estimator.sample(six, frame), None
        ok = s.status == OK
        compatible = s.compatible if ok else None
        empty = ok and b'\x01' not in s.key   # (the set's bytes: any() costs 13 us when cold)
        self.stats.record_sample(s.status, time.perf_counter() - start, empty, s.uninformative)
        if self._tare is not None and s.status != FRAME_MISMATCH:
            self._feed_tare_one(six)
        if not ok or empty:
            self._report_sample(s.status, frame, snapshot.estimator)
        if compatible is None or s.minimal is None:
            return
        minimal, uninformative, wrench = s.minimal, s.uninformative, s.wrench
        if snapshot.view is not None:
            self._latest = (minimal, wrench, sec, nanosec)
        tracking = snapshot.tracking

        def situations() -> bytes:
            return snapshot.encoder.encode_flags(sec, nanosec, frame, compatible, minimal, uninformative, wrench)
        if snapshot.every_sample:   # published before the estimate is encoded (with the compiled step, tracked already)
            self._send_situations(situations() if self._to_situations else None, 1)
        if tracking:
            fused, used, note, estimate, time_in = (tracked if tracked is not None
                                                    else snapshot.fusion.update_one(compatible, stamp))
            belief = snapshot.fusion.tracker.belief   # type: ignore[union-attr]

        def estimated() -> bytes:
            return snapshot.estimates.encode_prefix(sec, nanosec, frame, estimate, probability_of(estimate, belief),
                                                    belief, time_in, fused, used, note)
        if snapshot.every_sample:
            if tracking and self._to_estimate:
                self._send_estimate(estimated(), 1)
            return
        key = (s.key + fused.tobytes() + estimate.to_bytes(4, 'little', signed=True)   # choose()'s key
               if tracking else s.key)
        emissions = snapshot.policy.step(key, time.monotonic())
        if not emissions:   # on_change, the run goes on: this input is its result so far
            if snapshot.policy.pending:
                snapshot.held, snapshot.held_estimate = situations, estimated if tracking else None
            return
        to_situations, to_estimate = self._to_situations, self._to_estimate and tracking
        for emission in emissions:
            if emission.row == 0:
                self._send(situations() if to_situations else None, estimated() if to_estimate else None,
                           emission.samples)
            else:
                self._send_held(snapshot, emission.samples, to_situations, to_estimate)
        snapshot.held = snapshot.held_estimate = None   # after an emission the run has nothing pending

    def process_batch(self, force: Any, torque: Any, frames: list[str], sec: list[int],
                      nanosec: list[int]) -> None:
        """Classify a batch of raw samples (sensor frame) and publish what the output mode says."""
        snapshot = self._snapshot
        estimator = snapshot.estimator
        start = time.perf_counter()
        batch = estimator.classify(force, torque, frames)
        self.stats.record(batch, time.perf_counter() - start)
        if self._tare is not None:
            self._feed_tare(batch, force, torque)
        if batch.status.any() or not batch.compatible.any(axis=1).all():
            self._report_skips(batch, frames, estimator)
        ok = batch.status == 0
        rows = np.flatnonzero(ok)
        if snapshot.view is not None and len(rows):
            last = int(rows[-1])
            self._latest = (batch.minimal[last], batch.wrench[last].tolist(), sec[last], nanosec[last])
        encode = snapshot.encoder.encode_flags
        wrenches = batch.wrench.tolist()

        def situations_of(i: int) -> bytes:
            return encode(sec[i], nanosec[i], frames[i], batch.compatible[i], batch.minimal[i],
                          bool(batch.uninformative[i]), wrenches[i])
        to_situations = self._to_situations
        if snapshot.every_sample:   # the results do not wait for the tracker: published first
            for i in rows.tolist():
                self._send_situations(situations_of(i) if to_situations else None, 1)
        extra: list[bytes] | None = None
        estimate_of: Callable[[int], bytes] | None = None
        if snapshot.tracking and len(rows):
            stamps = np.asarray(sec, dtype=np.float64)[rows] + np.asarray(nanosec, dtype=np.float64)[rows] * 1e-9
            fused = snapshot.fusion.update(batch.compatible[rows], stamps)
            position = {int(r): k for k, r in enumerate(rows)}
            if not snapshot.every_sample:   # on_change: a run also ends when the estimate or fused set does
                extra = [b''] * len(ok)
                for k, r in enumerate(rows):
                    extra[int(r)] = fused.fused[k].tobytes() + int(fused.estimate[k]).to_bytes(4, 'little', signed=True)

            def estimate_of(i: int) -> bytes:
                k = position[i]
                e = int(fused.estimate[k])
                return snapshot.estimates.encode_prefix(
                    sec[i], nanosec[i], frames[i], e, probability_of(e, fused.posterior[k]), fused.posterior[k],
                    float(fused.time_in_estimate[k]), fused.fused[k], bool(fused.configuration_used[k]),
                    fused.note[k])
        to_estimate = self._to_estimate and estimate_of is not None
        if snapshot.every_sample:
            if to_estimate and estimate_of is not None:
                for i in rows.tolist():
                    self._send_estimate(estimate_of(i), 1)
            return
        emissions, hold = snapshot.policy.choose(ok, batch.compatible, time.monotonic(), extra)
        for emission in emissions:
            i = emission.row
            if i < 0:
                self._send_held(snapshot, emission.samples, to_situations, to_estimate)
            else:
                self._send(situations_of(i) if to_situations else None,
                           estimate_of(i) if to_estimate and estimate_of is not None else None, emission.samples)
        if emissions and snapshot.policy.pending == 0:
            snapshot.held = snapshot.held_estimate = None
        if hold >= 0:
            snapshot.held = functools.partial(situations_of, hold)
            snapshot.held_estimate = functools.partial(estimate_of, hold) if estimate_of is not None else None

    def _report_sample(self, status: int, frame: str, estimator: Estimator) -> None:
        if status == NON_FINITE:
            self._warn('non_finite', 'skipping a wrench with NaN or inf components')
        elif status == FRAME_MISMATCH:
            self._warn('frame_mismatch', f"skipping a wrench in frame '{frame[:200]}', expected "
                                         f"'{estimator.config.frame_id}'")
        else:
            self._warn('empty', EMPTY_WARNING)

    def _report_skips(self, batch: Classified, frames: list[str], estimator: Estimator) -> None:
        status = batch.status
        if (status == NON_FINITE).any():
            self._warn('non_finite', 'skipping a wrench with NaN or inf components')
        if (status == FRAME_MISMATCH).any():
            bad = frames[int((status == FRAME_MISMATCH).argmax())]
            self._warn('frame_mismatch', f"skipping a wrench in frame '{bad[:200]}', expected "
                                         f"'{estimator.config.frame_id}'")
        ok = status == 0
        if (ok & ~batch.compatible.any(axis=1)).any():
            self._warn('empty', EMPTY_WARNING)

    # -- tare --------------------------------------------------------------------------------

    def _feed_tare_one(self, six: Any) -> None:
        p = self._snapshot.estimator.payload   # the bias is measured with the payload's weight removed
        with self._tare_lock:
            if self._tare is not None:
                self._tare.add([[six[0] - p[0], six[1] - p[1], six[2] - p[2]]],
                               [[six[3] - p[3], six[4] - p[4], six[5] - p[5]]])

    def _feed_tare(self, batch: Classified, force: Any, torque: Any) -> None:
        keep = batch.status != FRAME_MISMATCH
        p = np.asarray(self._snapshot.estimator.payload)
        with self._tare_lock:
            if self._tare is not None and keep.any():
                self._tare.add(np.asarray(force)[keep] - p[:3], np.asarray(torque)[keep] - p[3:])

    def _on_tare(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Average the next tare.samples samples into the bias (blocks this thread, not the input)."""
        try:
            response.success, response.message = self._tare_once()
        except Exception as exc:  # noqa: BLE001 - a service callback must answer, not raise
            response.success, response.message = False, f'tare failed: {type(exc).__name__}: {exc}'
        finally:
            with self._tare_lock:
                self._tare = None
            self._arm_compiled()
        return response

    def _tare_once(self) -> tuple[bool, str]:
        config = self._config
        count = int(config.values['tare.samples'])
        collector = TareCollector(count, config.eps, config.sensor.plane)
        with self._tare_lock:
            if self._tare is not None:
                return False, 'a tare is already running'
            self._tare = collector
        self._arm_compiled()
        self._input.poke()   # the Python path feeds the tare
        deadline = time.monotonic() + float(config.values['tare.timeout'])
        while True:
            with self._tare_lock:
                done = collector.done
            if done or time.monotonic() > deadline or not self.context.ok():
                break
            time.sleep(TARE_POLL)
        with self._tare_lock:
            self._tare = None
            try:
                result = collector.result()
            except TareError as exc:
                late = '' if collector.done else f' within tare.timeout = {config.values["tare.timeout"]:g} s'
                return False, f'tare refused: {exc}{late}; the bias is unchanged'
        outcome = self.set_parameters_atomically([Parameter('bias.force', value=list(result.force)),
                                                  Parameter('bias.torque', value=list(result.torque))])
        if not outcome.successful:
            return False, f'tare refused: {outcome.reason}'
        self.get_logger().info(f'tared: {result.describe()}')
        return True, f'tared: {result.describe()}'

    # -- poses and tracking ------------------------------------------------------------------

    def _on_reset_tracking(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Restart the tracker from its prior (before the next sample)."""
        snapshot = self._snapshot
        if not snapshot.tracking:
            response.success, response.message = False, 'tracking is disabled (tracking.enabled is false)'
        else:
            snapshot.fusion.request_reset()
            self._input.poke()
            response.success, response.message = True, 'tracking restarts from the prior at the next sample'
        return response

    # -- classify service --------------------------------------------------------------------

    def _on_classify(self, request: Classify.Request, response: Classify.Response) -> Classify.Response:
        try:
            estimator = self._snapshot.estimator
            eps = checked_epsilon(list(request.epsilon), 'epsilon') if len(request.epsilon) else None
            force, torque = wrench_numbers(request.wrench)
            frame = request.wrench.header.frame_id
            batch = estimator.classify_one(force, torque, frame, eps)
            status = int(batch.status[0])
            if status == NON_FINITE:
                response.error = 'wrench has NaN or inf components (or overflows)'
            elif status == FRAME_MISMATCH:
                expected = estimator.config.frame_id
                response.error = f"wrench is in frame '{frame}', the node expects '{expected}'"
            else:
                stamp = request.wrench.header.stamp
                response.result = situations_msg(batch, 0, estimator.names, estimator.task.name,
                                                 stamp.sec, stamp.nanosec, frame)
        except TaskError as exc:
            response.error = str(exc)
        except Exception as exc:  # noqa: BLE001 - a bad request must not kill the node
            response.error = f'{type(exc).__name__}: {exc}'
        return response

    # -- markers -----------------------------------------------------------------------------

    def _arm_markers(self) -> None:
        """Run the marker timer only while markers are on.

        Each executor wake-up holds the GIL for a few hundred microseconds (rclpy rebuilds its wait set),
        and a wrench batch that arrives meanwhile waits for it: an idle 10 Hz timer costs the input thread.
        """
        if self._snapshot.view is None:
            self._marker_timer.cancel()
        elif self._marker_timer.is_canceled():
            self._marker_timer.reset()

    @property
    def markers_armed(self) -> bool:
        """Whether the marker timer runs (it does only while ``markers.enabled``)."""
        return not self._marker_timer.is_canceled()

    def publish_markers(self) -> None:
        """The latest result as markers, if markers are on and it is new (at most every MARKER_PERIOD)."""
        view, latest = self._snapshot.view, self._latest
        if view is None or latest is None or latest is self._drawn:
            return
        self._drawn = latest
        minimal, wrench, sec, nanosec = latest
        frame = self._config.task.frame_id or self._config.frame_id or 'task'
        self._markers.publish(marker_array(view, list(minimal), wrench, frame, sec, nanosec))

    # -- diagnostics -------------------------------------------------------------------------

    def publish_diagnostics(self) -> None:
        """Publish one DiagnosticArray with the counters and the configuration."""
        level, message, values = self.stats.report(self._config, time.monotonic())
        fusion = self._snapshot.fusion
        if fusion.tracker is not None:
            tracker = fusion.tracker
            values += [('tracking', 'on'), ('current estimate', tracker.estimate_name or '(none compatible)'),
                       ('estimate probability', f'{tracker.probability:.3f}')]
        else:
            values.append(('tracking', 'off'))
        wakeups, received = self._input.wakeups, self.stats.received
        values.append(('input wake-ups', f'{wakeups} ({received / wakeups:.2f} samples a wake-up)' if wakeups
                       else '0'))
        values.append(('cpu wake-up latency', self._latency.describe()))
        values.append(('inner loops', compiled.status()))
        values.append(('input loop', compiled_input.loaded().status))
        values.append(('input loop, why the Python path serves', self._why_python()))
        values.append(('blas threads', blas_threads.status()))
        cells = self._poses.cells
        values.append(('configuration', 'no part geometry (explicit task)' if fusion.configuration is None else
                       f'{fusion.configuration.solved} pose cells solved ({cells.solved} by the worker, longest '
                       f'{cells.longest * 1e3:.1f} ms; {cells.dropped} requests superseded)'))
        values.append(('poses superseded (latest wins)', str(self._poses.superseded)))
        values.append(('pose input', f'{self._poses.loop} (its wait and takes)'))
        estimator = self._snapshot.estimator
        values.append(('payload', self._config.payload.describe(estimator.orientation_known)))
        status = DiagnosticStatus(
            level=bytes([level]), name=f'{self.get_name()}: classification', message=message,
            hardware_id=self._config.frame_id or self._config.task.name,
            values=[KeyValue(key=k, value=v) for k, v in values])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)


USAGE = f"""usage: {NODE_NAME} [--ros-args -p task_file:=TASK.yaml [-p NAME:=VALUE ...] [--params-file P.yaml]]

Classifies geometry_msgs/WrenchStamped messages on 'wrench' into the contact
situations of a task file, publishing contact_state_msgs/ContactSituations on
'contact_situations'. Arrays of doubles must be written with doubles, e.g.
-p "sensor_pose:=[0.0, 0.03, 0.0]".

parameters:
"""

#: Hints for rcl's argument errors, by a phrase of its message.
_RCL_HINTS = {
    'Sequence should be of same type': 'write every number of an array of doubles with a decimal point, '
                                       'e.g. [0.0, 0.03, 0.0]',
    'Cannot have a value before ros__parameters': 'a params file has the form NODE_NAME: {ros__parameters: '
                                                  '{...}}; a task file is given with -p task_file:=FILE',
    'Sequences can only be values': 'the params file is not valid ROS params YAML',
}


def wants_help(args: list[str]) -> bool:
    """``-h``/``--help`` anywhere on the command line (also after ``--ros-args``)."""
    return any(a in ('-h', '--help') for a in args[1:])


def rcl_error_line(exc: BaseException) -> str:
    """The start-up error of rcl as one line: its own text without the C source locations, and a hint."""
    text = ' '.join(str(exc).split())
    text = text.split(', at /')[0].removeprefix('failed to initialize rcl: ').strip()
    if type(exc).__name__ == 'UnknownROSArgsError':
        text = f'unknown ROS arguments {text}'
    hint = next((h for phrase, h in _RCL_HINTS.items() if phrase in str(exc)), '')
    return f'{text} ({hint})' if hint else text


class _Captured:
    def __init__(self) -> None:
        self.handle = tempfile.TemporaryFile()

    def text(self) -> str:
        self.handle.seek(0)
        return self.handle.read().decode('utf-8', 'replace')


@contextlib.contextmanager
def _stderr_captured() -> Iterator[_Captured]:
    """File descriptor 2 (where rcl's C code logs) into a temporary file for the block."""
    captured = _Captured()
    sys.stderr.flush()
    saved = os.dup(2)
    os.dup2(captured.handle.fileno(), 2)
    try:
        yield captured
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)


def _fail(text: str) -> int:
    print(f'[ERROR] [{NODE_NAME}]: cannot start: {text}', file=sys.stderr)
    return 1


def main(args: list[str] | None = None) -> int:
    """Console entry point; returns the process exit code (1: could not start).

    Run through :func:`.entry.main`, which makes SIGINT and SIGTERM raise
    :class:`.entry.Stopped`: the node then winds down from wherever it was,
    with exit 0.  rclpy's own signal handlers are left out, and the executor
    spins in steps of :data:`SPIN_STEP`, so that a signal is seen at once.
    """
    from .entry import Stopped, stop_requested
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(USAGE + help_table())
        return 0
    fastdds = apply_profile()   # before rclpy.init: Fast DDS reads its profile with the first participant
    node = None
    try:
        with _stderr_captured() as captured:
            try:
                rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
                failure = None
            except Exception as exc:  # noqa: BLE001 - rcl's argument and params-file errors, as one line
                failure = rcl_error_line(exc)
        if failure is not None:   # rcl's own "Failed to parse global arguments" says less than ours
            return _fail(failure)
        sys.stderr.write(captured.text())
        try:
            compiled.loops()   # numba's import and the compiled loops, before the collection below
            blas_threads.limit_to_one_thread()   # BLAS's spinning threads would take the stream's CPU
            log_relay.warm_up()   # inspect's module cache, which rclpy's first log call would fill (50-100 ms)
            gc.collect()       # the start-up garbage, while no thread of the node runs
            node = ContactStateEstimatorNode()
        except (Stopped, KeyboardInterrupt):
            raise
        except Exception as exc:  # noqa: BLE001 - report any start-up failure, then exit non-zero
            if stop_requested():   # a signal's Stopped, turned into this error inside compiled code
                return 0
            return _fail(' '.join(str(exc).split()) or type(exc).__name__)
        if stop_requested():   # a signal whose Stopped was swallowed (llvmlite's callbacks ignore exceptions)
            return 0
        # What is alive now (modules, numba's compiler, the task) stays alive: kept out of the cyclic collector,
        # a full collection, which would visit it all (about 40 ms here with numba loaded), cannot stall the input.
        gc.freeze()
        # A thread that holds the GIL (the executor answering a service, the cell worker solving) gives it up
        # after this long when another wants it (Python's default is 5 ms): the wrench and pose threads'
        # Python work then waits at most about this long behind it.
        sys.setswitchinterval(SWITCH_INTERVAL)
        executor = callback_threads.executor()
        executor.add_node(node)
        node.get_logger().info(fastdds)
        while rclpy.ok() and not stop_requested():
            executor.spin_once(timeout_sec=SPIN_STEP)
    except (Stopped, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        shut_down()
    return 0


if __name__ == '__main__':
    sys.exit(main())
