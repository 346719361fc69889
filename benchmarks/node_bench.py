"""Node benchmark: the console script in its own process, fed at a fixed rate, against a bare echo.

Three processes share the machine: this one publishes ``WrenchStamped`` at
the rate (header stamp = send time), the node (or the bare echo) handles
them, and a receiver process collects the results (raw: stamp, samples and
the compatible set).  Reported per case: sent, accounted for (the sum of
``samples``), drops, publish-to-result latency, and each process's CPU, and
for the node its RSS.

The two neighbours are kept light, as a driver and a consumer in C++ would
be (the "lean" harness, the default since 2026-12-15): the publisher sends
each input pre-serialized, its stamp written into a row serialized once, and
the receiver only keeps what it takes and when, and reads stamps, ``samples``
and sets after the run.  ``run_case(..., lean=False)`` is the harness of the
earlier figures (message objects published, results read as they arrive),
kept for A/Bs.  ``run_case(..., publisher='c', receiver='c')`` puts C
programs on rcl in the neighbours' places (the ``peers`` case).

The **echo** is the ceiling: the same wrench thread (``WrenchInput``), the
same raw decode and encode and ``publish(bytes)``, but no classification.

Cases (``--cases``):

- ``rate``: every_sample at each ``--rates`` rate, node and echo interleaved
  (with each one's CPU split by thread: input, executor, Fast DDS);
- ``on_change``: on_change at 7 kHz;
- ``params``: 1 kHz while a fourth process sets ``epsilon.tau`` 10 times a
  second between two values; every result must equal one of the two
  configurations' classification of its input;
- ``fastdds``: every_sample at each rate with and without the shipped Fast DDS
  profile (``config/fastdds/profiles.xml``), interleaved, with the node's
  CPU split by thread;
- ``c_echo``: the floor: ``benchmarks/c_echo.c`` (the same loop in C on rcl,
  no Python; built with gcc on first use) against the Python echo, each
  with one output and with the node's two (a pre-serialized estimate
  beside each result), and the node;
- ``peers``: every_sample at each rate, the node and the echo between C
  neighbours (``benchmarks/c_publisher.c`` and ``c_receiver.c``: rcl, no
  Python, as a C++ driver and controller would be) and between the Python
  ones, interleaved;
- ``wakeup``: every_sample at each rate, the node with and without
  ``realtime.cpu_wakeup_latency_us`` 0 (its PM QoS request that idle CPUs
  keep polling; also without tracking), and the echo with and without the
  same request (held by this process), interleaved; then, with the request,
  the node alone on one CPU (every thread, as under ``taskset -c``) and the
  publisher and receiver on the other, against unpinned; needs write access
  to /dev/cpu_dma_latency;
- ``first``: the first sample after start and after a parameter set, in
  process (the kernel is built with the configuration, not on first use);
- ``rss``: RSS of the node every 10 s over ``--long`` seconds at 1 kHz.

Run alone: ``.venv/bin/python benchmarks/node_bench.py --cases rate --rates 1000 --duration 10``.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import math
import os
from pathlib import Path
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np

from contact_state_estimator import compiled as compiled_loops
from contact_state_estimator.compiled import message_path
from contact_state_estimator.ros import compiled_input
from contact_state_estimator.ros.compiled_input import ENV as COMPILED_INPUT_ENV
from contact_state_estimator.ros.cpu_latency import DEVICE as LATENCY_DEVICE
from contact_state_estimator.ros.cpu_latency import NO_REQUEST, CpuLatencyRequest
from contact_state_estimator.ros.cpu_latency import PARAMETER as LATENCY_PARAMETER
from contact_state_estimator.ros.fastdds_profile import OPT_OUT_ENV, PROFILES_ENV, SHIPPED, apply_profile

ROOT = Path(__file__).resolve().parents[1]
#: Every case, in the order ``make bench`` runs them (``--cases``; bench.py's ``--node-cases``).
CASES = ('rate', 'coalesce', 'on_change', 'params', 'fastdds', 'c_echo', 'peers', 'wakeup', 'compiled', 'first',
         'poses', 'rss')
#: The soaks: only in ``make bench-long`` (the parameter storm, and RSS over 10 minutes).
LONG_CASES = ('params', 'rss')
PARAMS = ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml'
TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
WARM_UP = 2**31 - 1       #: header sec of the warm-up inputs (left out of the figures)
WARM_UPS = 20             #: warm-up inputs before each run (at least; more until the receiver has results)


class Harness:
    """The harness's waits (s), which the benchmark's smoke test shortens (it asserts no figure).

    ``warm_up_period`` between two warm-up inputs; ``idle``: the receiver ends after this long without a
    result; ``settle``: after the last timed input, before the node's CPU is read again.
    """

    warm_up_period = 0.1
    idle = 3.0
    settle = 1.0

READY_TIMEOUT = 30.0      #: the longest the warm-ups wait for the receiver's first result (s)
TAU = (0.000665, 0.0025)   #: the two epsilon.tau values of the params case


def _cpu_seconds(stat: str) -> float:
    """User plus system CPU seconds from the text of a /proc ``stat`` file (a process's or a thread's)."""
    fields = stat.rsplit(')', 1)[1].split()   # after the command name, which may hold spaces
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _ended(proc: subprocess.Popen[Any], timeout: float) -> bool:
    """Wait up to ``timeout`` s for ``proc`` to end; kill it if it does not.  True: it ended by itself."""
    try:
        proc.wait(timeout=timeout)
        return True
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return False


def _proc_stats(pid: int) -> tuple[float, float]:
    """(CPU seconds used, RSS MiB) of a process, from /proc."""
    cpu = _cpu_seconds(Path(f'/proc/{pid}/stat').read_text())
    rss = 0.0
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            rss = int(line.split()[1]) / 1024
    return cpu, rss


#: How the node's threads are grouped in the per-thread figures, by their OS name (``comm``).
THREAD_ROLES = (('in /', 'input'), ('pose input', 'pose'), ('pose cells', 'cells'), ('dds.ev', 'dds events'),
                ('dds.shm', 'dds shm'), ('dds.udp', 'dds udp'))


def _thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds of a process's threads, summed by role: ``input`` (the wrench thread), ``main``
    (the executor), Fast DDS's ``dds events`` and ``dds shm``/``dds udp`` receive threads, ``other``."""
    out: dict[str, float] = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            stat = (task / 'stat').read_text()
        except OSError:   # the thread ended meanwhile
            continue
        name = stat[stat.index('(') + 1:stat.rindex(')')]
        role = 'main' if task.name == str(pid) else next(
            (r for prefix, r in THREAD_ROLES if name.startswith(prefix)), 'other')
        out[role] = out.get(role, 0.0) + _cpu_seconds(stat)
    return out


def _self_cpu() -> float:
    t = os.times()
    return t.user + t.system


def compatible_names(data: bytes) -> bytes:
    """The ``compatible`` list of a serialized ContactSituations, joined by commas (a tiny CDR walk)."""
    position = 8                                        # after the encapsulation and the stamp (payload-relative)
    for _ in range(2):                                  # header.frame_id, task
        position += (-position) % 4
        (length,) = struct.unpack_from('<I', data, 4 + position)
        position += 4 + length
    position += (-position) % 4
    (count,) = struct.unpack_from('<I', data, 4 + position)
    position += 4
    names = []
    for _ in range(count):
        position += (-position) % 4
        (length,) = struct.unpack_from('<I', data, 4 + position)
        names.append(data[4 + position + 4:4 + position + 3 + length])
        position += 4 + length
    return b','.join(names)


def diagnostic_values(msg: Any) -> dict[str, str]:
    """Every key and value of a DiagnosticArray's statuses (the node publishes one status)."""
    return {kv.key: kv.value for status in msg.status for kv in status.values}


def wakeups_of(values: dict[str, str], default: int = -1) -> int:
    """The node's input wake-ups from its diagnostics' values ('input wake-ups': 'N (x samples a wake-up)')."""
    text = values.get('input wake-ups', '')
    return int(text.split()[0]) if text else default


def receive(out: Path, idle: float, estimates: bool = False, lean: bool = True) -> int:
    """Receiver process: collect results until ``idle`` s without one; save arrivals and sets.

    The idle clock counts only once the benchmark has sent its timed inputs (it writes their count into
    ``out.sent``), so a slow gap between the warm-ups and the run never ends the receiver early (at most
    120 s in all).  Once it has a result for every timed input it ends at once, without the idle wait.

    It drains its subscription raw in the node's own input loop (``WrenchInput`` is generic), so that
    the receiver keeps up at 7 kHz; an executor callback per message would not.  With ``estimates``
    it also subscribes to contact_estimate (and counts them): the node then encodes and publishes both.
    ``lean``: it only keeps the results and their arrival times during the run, and reads their stamps,
    ``samples`` and sets after it (else it reads them as they arrive, as before 2026-12-15).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message

    from contact_state_estimator.ros.node import OUTPUT_QOS
    from contact_state_estimator.ros.wrench_input import WrenchInput
    from contact_state_msgs.msg import ContactEstimate, ContactSituations

    rows: list[tuple[int, int, int]] = []
    estimated = [0]
    taken = [-1]   #: the node's own count of samples received, from its latest diagnostics
    woken = [-1]   #: the node's input wake-ups, from the same
    loops = ['']   #: what the node's inner loops run as (its diagnostics' 'inner loops')
    diagnosed = [0.0]   #: when the latest diagnostics arrived (time.monotonic())
    sets: list[bytes] = []
    last = [time.monotonic()]

    kept: list[bytes] = []             #: lean: the results as received, read after the run
    arrivals: list[tuple[int, int]] = []   #: lean: (arrival, how many results) per wake-up
    ready = [False]   #: a result (and an estimate, when counted) has come: the run may start (see run_case)

    def mark_ready() -> None:
        if not ready[0] and (rows or kept) and (not estimates or estimated[0]):
            ready[0] = True
            Path(str(out) + '.ready').write_text('1')

    timed = [0, 0]   #: results and estimates of timed inputs (not warm-ups)

    def timed_in(batch: list[bytes]) -> int:   # (header sec, after the 4-byte CDR encapsulation)
        return sum(1 for data in batch if len(data) >= 8 and struct.unpack_from('<i', data, 4)[0] != WARM_UP)

    def on_batch(batch: list[bytes]) -> None:
        now = time.time_ns()
        timed[0] += timed_in(batch)
        if lean:
            kept.extend(batch)
            arrivals.append((now, len(batch)))
        else:
            for data in batch:
                rows.append(result_row(data, now))
                sets.append(compatible_names(data))
        last[0] = time.monotonic()
        mark_ready()

    rclpy.init()
    node = rclpy.create_node('node_bench_receiver')
    results = WrenchInput(node, ContactSituations, 'contact_situations', OUTPUT_QOS, on_batch, print)
    results.start()
    def on_diagnostics(batch: list[bytes]) -> None:
        for data in batch:
            values = diagnostic_values(deserialize_message(data, DiagnosticArray))
            taken[0] = int(values.get('samples received', taken[0]))
            woken[0] = wakeups_of(values, woken[0])
            loops[0] = values.get('inner loops', loops[0])
            diagnosed[0] = time.monotonic()
    diagnostics = WrenchInput(node, DiagnosticArray, '/diagnostics', QoSProfile(depth=10), on_diagnostics, print)
    diagnostics.start()
    if estimates:
        def count(batch: list[bytes]) -> None:
            estimated[0] += len(batch)
            timed[1] += timed_in(batch)
            mark_ready()
        estimate_input = WrenchInput(node, ContactEstimate, 'contact_estimate', OUTPUT_QOS, count, print)
        estimate_input.start()
    start, sent = time.monotonic(), Path(str(out) + '.sent')   # (written once the timed inputs are out)
    expected = 0   #: the timed inputs, from out.sent (0 until it is read whole)
    while time.monotonic() - start < 120:
        if sent.exists() and not expected:
            with contextlib.suppress(ValueError):
                expected = int(sent.read_text())
        every = 0 < expected <= timed[0] and (not estimates or expected <= timed[1])
        if sent.exists() and (rows or kept) and (every or time.monotonic() - last[0] >= idle):
            break
        time.sleep(0.05)
    # The node's count is read from diagnostics (every second): wait for one sent after the last result (a
    # loaded machine can delay the node's executor thread by seconds), for at most 30 s more; the echoes send
    # none.
    settled = time.monotonic() + 30
    while 0 < diagnosed[0] <= last[0] + 0.5 and time.monotonic() < settled:
        time.sleep(0.05)
    results.stop()
    diagnostics.stop()
    if estimates:
        estimate_input.stop()
    cpu = _self_cpu()   # what receiving cost, before the results are read (lean) and saved
    results_of = iter(kept)
    for now, n in arrivals:
        for data in itertools.islice(results_of, n):
            rows.append(result_row(data, now))
            sets.append(compatible_names(data))
    _save_counts(out, taken[0], woken[0], loops[0])
    Path(str(out) + '.estimates').write_text(f'{estimated[0]}')
    _save_results(out, rows, sets)
    Path(str(out) + '.cpu').write_text(f'{cpu}')
    rclpy.try_shutdown()
    return 0


def result_row(data: bytes, arrival: int) -> tuple[int, int, int]:
    """(header stamp in ns, ``arrival``, ``samples``) of a serialized ContactSituations."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return sec * 10**9 + nanosec, arrival, struct.unpack_from('<I', data, len(data) - 4)[0]


def _save_results(out: Path, rows: list[tuple[int, int, int]], sets: list[bytes]) -> None:
    """The receiver's results as ``run_case`` reads them: ``out`` (stamp, arrival, samples) and ``out.sets``."""
    np.save(out, np.array(rows, dtype=np.int64).reshape(-1, 3))
    Path(str(out) + '.sets').write_bytes(b''.join(struct.pack('<I', len(s)) + s for s in sets))


def _save_counts(out: Path, taken: int, woken: int, loops: str) -> None:
    """The node's counts from its diagnostics (-1: none came) and its 'inner loops', as ``run_case`` reads them."""
    Path(str(out) + '.received').write_text(f'{taken} {woken}')
    Path(str(out) + '.loops').write_text(loops)


def read_c_results(out: Path) -> int:
    """Turn the C receiver's ``out.raw`` (int64 arrival, uint32 length, bytes per result) into ``out`` and
    ``out.sets``, as the Python receiver writes them; the number of results."""
    blob = Path(str(out) + '.raw').read_bytes()
    rows, sets, k = [], [], 0
    while k < len(blob):
        arrival, n = struct.unpack_from('<qI', blob, k)
        data = blob[k + 12:k + 12 + n]
        if len(data) != n:
            raise ValueError(f'{out}.raw: a result of {n} bytes cut short at byte {k} of {len(blob)}')
        rows.append(result_row(data, arrival))
        sets.append(compatible_names(data))
        k += 12 + n
    _save_results(out, rows, sets)
    return len(rows)


def estimate_template() -> bytes:
    """A pre-serialized ContactEstimate of the corner task (its situations, the first one estimated), stamp 0:
    what the echoes publish on contact_estimate beside each result with ``estimates`` (stamp written in)."""
    from contact_state_estimator import load_task
    from contact_state_estimator.io.cdr import EstimateEncoder

    task = load_task(TASK)
    names = [s.name for s in task.situations]
    posterior = [1.0] + [0.0] * (len(names) - 1)
    prefix = EstimateEncoder(task.name, names).encode_prefix(0, 0, 'block', 0, 1.0, posterior, 0.0, [0], True, '')
    return EstimateEncoder.finish(prefix, 1)


def echo(estimates: bool = False) -> int:
    """The ceiling: the node's input thread, decode, encode and publish (raw, as the node does since
    2026-12-17; ``Publisher.publish`` before), without classification.

    ``estimates``: also publish a pre-serialized estimate (``estimate_template``, the input's stamp
    written in) on contact_estimate after each result: the node's two outputs with none of its work."""
    from geometry_msgs.msg import WrenchStamped
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from contact_state_estimator.io.cdr import SituationsEncoder, decode_wrench, with_samples
    from contact_state_estimator.ros.node import OUTPUT_QOS, sensor_qos
    from contact_state_estimator.ros.wrench_input import WrenchInput
    from contact_state_msgs.msg import ContactEstimate, ContactSituations

    rclpy.init()
    node = rclpy.create_node('contact_state_estimator')
    pub = node.create_publisher(ContactSituations, 'contact_situations', OUTPUT_QOS)
    encoder = SituationsEncoder('echo', ['free'])
    # as the node publishes: raw bytes on the publishers' rcl handles, which the input thread holds in use
    results = pub.handle
    estimate_pub = node.create_publisher(ContactEstimate, 'contact_estimate', OUTPUT_QOS) if estimates else None
    estimated = estimate_pub.handle if estimate_pub is not None else None
    template = estimate_template() if estimates else b''

    def on_batch(raw: list[bytes]) -> None:
        for data in raw:
            sec, nanosec, frame, six = decode_wrench(data)
            results.publish_raw(encoder.encode_prefix(sec, nanosec, frame, [0], [0], False, six[:3]) + with_samples(1))
            if estimated is not None:
                estimated.publish_raw(template[:4] + data[4:12] + template[12:])

    wrench_input = WrenchInput(node, WrenchStamped, 'wrench', sensor_qos(1000), on_batch, print,
                               hold=[h for h in (results, estimated) if h is not None])
    wrench_input.start()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        wrench_input.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def numba_echo(estimates: bool = False) -> int:
    """The compiled ceiling: the node's compiled input loop's rcl calls (``ros/compiled_input.py``: wait, take,
    publish, from numba without the GIL) with none of its work: each input's stamp written into a
    pre-serialized result, and with ``estimates`` into a pre-serialized estimate too (the node's two outputs)."""
    from geometry_msgs.msg import WrenchStamped
    import numba
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.type_support import check_is_valid_msg_type

    from contact_state_estimator import compiled
    from contact_state_estimator.io.cdr import SituationsEncoder, with_samples
    from contact_state_estimator.ros import compiled_input
    from contact_state_estimator.ros.node import OUTPUT_QOS, sensor_qos
    from contact_state_msgs.msg import ContactEstimate, ContactSituations

    rclpy.init()
    node = rclpy.create_node('contact_state_estimator')
    pubs = [node.create_publisher(ContactSituations, 'contact_situations', OUTPUT_QOS)]
    if estimates:
        pubs.append(node.create_publisher(ContactEstimate, 'contact_estimate', OUTPUT_QOS))
    check_is_valid_msg_type(WrenchStamped)
    with node.handle:
        sub = _rclpy.Subscription(node.handle, WrenchStamped, 'wrench', sensor_qos(1000).get_c_qos_profile())
    context = node.context.handle
    with context:
        guard = _rclpy.GuardCondition(context)
    wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, context)
    buffers = compiled_input.SerializedBuffers()
    encoder = SituationsEncoder('echo', ['free'])
    templates = [encoder.encode_prefix(0, 0, 'block', [0], [0], False, [0.0] * 3) + with_samples(1),
                 estimate_template()][:len(pubs)]
    outputs = np.zeros((2, len(templates[-1]) + len(templates[0])), dtype=np.uint8)
    for row, template in enumerate(templates):
        outputs[row, :len(template)] = np.frombuffer(template, dtype=np.uint8)
        buffers.outputs[row, 0] = outputs[row].ctypes.data
        buffers.outputs[row, 1] = len(template)
    generation = np.zeros(1, dtype=np.int64)
    loop = numba.njit(nogil=True)(compiled._calling(_numba_echo_loop, **compiled_input.rcl_functions()))
    handles = (sub, guard, wait_set, *(p.handle for p in pubs))
    publishers = np.array([p.handle.pointer for p in pubs] + [0] * (2 - len(pubs)), dtype=np.uint64)
    stop = threading.Event()

    def serve() -> None:
        with contextlib.ExitStack() as held:
            for handle in handles:
                held.enter_context(handle)
            while not stop.is_set() and node.context.ok():
                loop(wait_set.pointer, sub.pointer, guard.pointer, publishers, len(pubs), buffers.message,
                     buffers.info, buffers.outputs, outputs, generation, 0, 100_000_000)
    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.set()
        generation[0] += 1
        with guard:
            guard.trigger_guard_condition()
        thread.join(2.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _numba_echo_loop(wait_set: int, subscription: int, guard: int, publishers: np.ndarray, count: int,
                     message: np.ndarray, info: np.ndarray, serialized: np.ndarray, outputs: np.ndarray,
                     generation: np.ndarray, expected: int, timeout: int) -> int:
    """:func:`numba_echo`'s loop (compiled there): until the generation changes or a wait times out."""
    taken = 0
    while generation[0] == expected:
        clear(wait_set)
        add_subscription(wait_set, subscription, 0)
        add_guard(wait_set, guard, 0)
        if wait(wait_set, timeout) != 0:
            return taken
        while take(subscription, message.ctypes.data, info.ctypes.data, 0) == 0:
            taken += 1
            for k in range(count):   # the input's stamp (bytes 4-12) into each output
                copy(outputs[k].ctypes.data + 4, message[0] + 4, 8)
                publish(publishers[k], serialized.ctypes.data + 64 * k, 0)
    return taken


# the names _numba_echo_loop calls (bound to rcl's functions by numba_echo)
clear = add_subscription = add_guard = wait = take = publish = copy = None


C_ECHO_SOURCE = ROOT / 'benchmarks' / 'c_echo.c'
C_RECEIVER_SOURCE = ROOT / 'benchmarks' / 'c_receiver.c'
C_PUBLISHER_SOURCE = ROOT / 'benchmarks' / 'c_publisher.c'
C_LIBS = ['rcl', 'rmw', 'rcutils', 'geometry_msgs__rosidl_typesupport_c',
          'contact_state_msgs__rosidl_typesupport_c']


def _ros_prefixes() -> list[Path]:
    """Where ROS headers and libraries are: this Python's prefix (the wheels) and the ament prefixes."""
    prefixes = [Path(sys.prefix)] + [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [p for k, p in enumerate(prefixes) if p not in prefixes[:k]]


def build_c_program(source: Path, out_dir: Path | None = None) -> Path:
    """Compile one of the benchmark's C programs on rcl (again when it or a header beside it changes) with gcc;
    the executable. Raises RuntimeError if it cannot.

    Each ROS package keeps its headers in ``include/<package>/``; the wheels' libraries need the
    directories of ``LD_LIBRARY_PATH`` (set when rclpy is imported) to link, and some of them refer to
    libpython, whose symbols a C program resolves by linking it.
    """
    import sysconfig

    import rclpy  # noqa: F401 - sets LD_LIBRARY_PATH to the wheels' library folders

    out_dir = out_dir or Path(sys.prefix) / 'build' / source.stem
    exe = out_dir / source.stem
    inputs = [source, *source.parent.glob('*.h')]   # its own source and the headers beside it (rcl_setup.h)
    if exe.exists() and exe.stat().st_mtime >= max(path.stat().st_mtime for path in inputs):
        return exe
    out_dir.mkdir(parents=True, exist_ok=True)
    includes = [f'-I{d}' for p in _ros_prefixes() if (p / 'include').is_dir()
                for d in sorted((p / 'include').iterdir()) if d.is_dir()]
    libs = [p / 'lib' for p in _ros_prefixes() if (p / 'lib').is_dir()]
    runtime = [d for d in os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if d]
    python_lib = str(sysconfig.get_config_var('LIBDIR'))
    version = sysconfig.get_config_var('LDVERSION') or f'{sys.version_info[0]}.{sys.version_info[1]}'
    command = ['gcc', '-O2', '-o', str(exe), str(source), *includes,
               *[f'-L{d}' for d in libs], *[f'-Wl,-rpath,{d}' for d in libs],
               *[f'-Wl,-rpath-link,{d}' for d in runtime],
               '-Wl,--no-as-needed', f'-L{python_lib}', f'-lpython{version}', f'-Wl,-rpath,{python_lib}',
               *[f'-l{lib}' for lib in C_LIBS], '-Wl,--unresolved-symbols=ignore-in-shared-libs']
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise RuntimeError(f'cannot build {source.name}: {exc}') from exc
    if done.returncode != 0:
        raise RuntimeError(f'cannot build {source.name} (gcc exit {done.returncode}): {done.stderr[-2000:]}')
    return exe


def build_c_echo(out_dir: Path | None = None) -> Path:
    """The C echo's executable (``build_c_program`` of ``c_echo.c``)."""
    return build_c_program(C_ECHO_SOURCE, out_dir)


def c_echo_command(work: Path, estimates: bool = False) -> list[str]:
    """The C echo's command line, with its result template (one encoded result) written into ``work``;
    ``estimates``: with an estimate template too (``estimate_template``), which it publishes after each result."""
    from contact_state_estimator.io.cdr import SituationsEncoder, with_samples

    template = work / 'c_echo_result.bin'
    encoder = SituationsEncoder('echo', ['free'])
    template.write_bytes(encoder.encode_prefix(0, 0, 'block', [0], [0], False, [0.0, 0.0, 0.0]) + with_samples(1))
    if not estimates:
        return [str(build_c_echo()), str(template)]
    second = work / 'c_echo_estimate.bin'
    second.write_bytes(estimate_template())
    return [str(build_c_echo()), str(template), str(second)]


def _service_client(name: str, service_type: Any, service: str) -> tuple[Any, Any]:
    """rclpy started, a node ``name`` and its client of the node's parameter service ``service``, matched."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node(name)
    client = node.create_client(service_type, f'/contact_state_estimator/{service}')
    client.wait_for_service(timeout_sec=30)
    return node, client


def set_params(duration: float, rate: float) -> int:
    """Parameter-set process: alternate epsilon.tau between the two TAU values at ``rate`` Hz."""
    from rcl_interfaces.srv import SetParameters
    import rclpy
    from rclpy.parameter import Parameter

    node, client = _service_client('node_bench_params', SetParameters, 'set_parameters')
    end = time.monotonic() + duration
    k = 0
    while time.monotonic() < end:
        request = SetParameters.Request(parameters=[Parameter('epsilon.tau', value=TAU[k % 2]).to_parameter_msg()])
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=5)
        k += 1
        time.sleep(max(0.0, 1.0 / rate - 0.002))
    print(k)
    rclpy.try_shutdown()
    return 0


def get_params(duration: float, rate: float) -> int:
    """Parameter-query process: get_parameters on the node at ``rate`` Hz; prints each answer's seconds (JSON)."""
    import json

    from rcl_interfaces.srv import GetParameters
    import rclpy

    node, client = _service_client('node_bench_queries', GetParameters, 'get_parameters')
    # One call before the timed ones, then "ready": the harness starts the run once this process has been
    # discovered and answered (a new participant's discovery is not a 5 Hz query's cost: see section_poses).
    future = client.call_async(GetParameters.Request(names=['epsilon.fx']))
    rclpy.spin_until_future_complete(node, future, timeout_sec=30)
    print('ready', flush=True)
    end = time.monotonic() + duration
    answers: list[float] = []
    while time.monotonic() < end:
        begun = time.monotonic()
        future = client.call_async(GetParameters.Request(names=['epsilon.fx', 'task_file']))
        rclpy.spin_until_future_complete(node, future, timeout_sec=10)
        answers.append(time.monotonic() - begun if future.done() else 10.0)
        time.sleep(max(0.0, 1.0 / rate - (time.monotonic() - begun)))
    print(json.dumps(answers))
    rclpy.try_shutdown()
    return 0


#: The pose stream of the pose cases: the corner's drawn (seated) pose, or moving about it (m, rad).
POSE_MOTION = (0.002, 0.02)


#: Seconds into a run after which its latency counts as steady (``p99_steady_ms``): with moving poses, the first
#: cold cells are solved in the first tenths of a second.
STEADY_AFTER = 1.0


def _p99_after(lat: np.ndarray, stamps: np.ndarray, sent_stamps: list[int], after: float) -> float:
    """p99 of the latencies of the inputs stamped ``after`` seconds or more after the first sent one."""
    if not len(lat) or not sent_stamps:
        return float('nan')
    late = lat[stamps >= sent_stamps[0] + after * 1e9]
    return float(np.percentile(late, 99)) if len(late) else float('nan')


def _pose_templates(n: int, moving: bool) -> list[bytes]:
    """Serialized PoseStamped rows (stamps written in at send time): still at the drawn pose, or moving."""
    from contact_state_estimator.io.cdr import encode_pose
    out = []
    for k in range(n):
        phase = 2 * math.pi * k / n
        x, y, yaw = ((POSE_MOTION[0] * math.sin(phase), POSE_MOTION[0] * math.sin(2 * phase),
                      POSE_MOTION[1] * math.sin(3 * phase)) if moving else (0.0, 0.0, 0.0))
        out.append(encode_pose(0, 0, 'corner', (x, y, 0.0, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))))
    return out


def _wrenches(n: int, seed: int = 0, steady: bool = False) -> np.ndarray:
    """Pushes into the corner.  Default: a new random push every sample (the set changes often).
    ``steady``: four pushes held for 700 samples each (100 ms at 7 kHz), with noise inside epsilon,
    as a held contact gives: the set rarely changes."""
    rng = np.random.default_rng(seed)
    if steady:
        pushes = np.array([[0.0, 4.0, 0.16], [0.0, 4.0, -0.16], [1.5, 4.0, 0.0], [-2.0, 3.0, 0.1]])
        rows = pushes[(np.arange(n) // 700) % 4] + rng.uniform(-0.5, 0.5, (n, 3)) * [0.0625, 0.0625, 0.000665]
        return rows
    rows = rng.normal(0, 0.5, (n, 3)) + [0.0, 4.0, 0.0]
    rows[:, 2] = 0.04 * rows[:, 1] + rng.normal(0, 0.004, n)
    return rows


def run_case(rate: float, duration: float, target: str = 'node', mode: str = 'every_sample',
             params_rate: float = 0.0, rss_every: float = 0.0, steady: bool = False,
             coalesce: float = 0.0, tracking: bool = True, estimates: bool = True,
             fastdds: str = 'default', wakeup_us: int = NO_REQUEST, pin: bool = False,
             compiled: bool = True, lean: bool = True, receiver: str = 'python',
             publisher: str = 'python', echo_estimates: bool = False, compiled_input: bool = True,
             pose_rate: float = 0.0, moving: bool = False, query_rate: float = 0.0,
             node_params: dict[str, str] | None = None) -> dict[str, Any]:
    """One run; ``target`` is 'node', 'echo', 'c_echo' or 'numba_echo' (the compiled loop's rcl calls alone); ``tracking`` False runs the node without its tracker;
    ``estimates`` False: nobody subscribes to contact_estimate (the node then does not encode it).  The echoes
    publish one result per input; with ``echo_estimates`` also a pre-serialized estimate on contact_estimate
    (the node's two outputs; the receiver then takes both).

    ``fastdds`` is the Fast DDS profile of the node's (or echo's) process alone: 'default' is the
    console script's own choice (the shipped profile, unless the environment chooses; the echo is
    given the same), 'off' none, anything else a profile file.

    ``wakeup_us`` >= 0: a PM QoS CPU wake-up latency request during the run, made by the node itself
    (``realtime.cpu_wakeup_latency_us``) or, for the echoes, by this process (or OSError).

    ``pin``: the node (or echo) runs on the last CPU alone (every thread, as under ``taskset -c``), and this
    process and the receiver on the others.

    ``compiled`` False: the node runs its inner loops as numpy calls (``CONTACT_STATE_ESTIMATOR_COMPILED=off``);
    the result's ``loops`` is what the node's diagnostics said they ran as.  ``compiled_input`` False: the
    node's input thread runs its Python loop (``CONTACT_STATE_ESTIMATOR_COMPILED_INPUT=off``), not the
    compiled one that calls rcl itself.

    ``lean`` (the default since 2026-12-15): this process publishes pre-serialized inputs (each row serialized
    once, its stamp written in at send time) and the receiver reads its results after the run; False: this
    process publishes message objects and the receiver reads each result as it arrives, the harness of the
    figures before that date, which costs the two neighbours of the node more CPU.

    ``receiver`` 'c': the results are taken by ``benchmarks/c_receiver.c`` (rcl, no Python: a consumer as a
    C++ controller would be; the node's diagnostics are then read by this process after the run) instead of
    the Python receiver (``lean`` then only concerns the publisher).

    ``publisher`` 'c': the inputs are sent by ``benchmarks/c_publisher.c`` (rcl, no Python: a driver as a C++
    one would be; the same pre-serialized rows and pacing) instead of this process (which still sends the
    warm-ups and reads the node's diagnostics); not with ``rss_every``.

    ``pose_rate`` > 0: this process also publishes a pose stream on ``pose`` at that rate (pre-serialized, the
    stamp written in at send time): the drawn pose, or with ``moving`` a motion of ``POSE_MOTION`` about it.
    ``query_rate`` > 0: a third process calls the node's get_parameters at that rate; the result's
    ``queries`` are the answers' seconds.
    """
    for name, value in (('receiver', receiver), ('publisher', publisher)):
        if value not in ('python', 'c'):
            raise ValueError(f"{name} must be 'python' or 'c', not {value!r}")
    if publisher == 'c' and rss_every:
        raise ValueError("rss_every needs publisher='python' (it samples the node's RSS while it publishes)")
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message

    from contact_state_estimator.ros.messages import wrench_msg

    env = os.environ.copy()
    env.setdefault('ROS_DOMAIN_ID', str(60 + os.getpid() % 30))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    if target == 'node':
        command = [str(Path(sys.executable).parent / 'contact_state_estimator'), '--ros-args', '--params-file',
                   str(PARAMS), '-p', f'output.mode:={mode}', '-p', f'input.coalesce:={coalesce}',
                   '-p', f'tracking.enabled:={str(tracking).lower()}',
                   '-p', f'{LATENCY_PARAMETER}:={wakeup_us}', '--log-level', 'warn',
                   *(a for name, value in (node_params or {}).items() for a in ('-p', f'{name}:={value}'))]
    elif target == 'c_echo':
        command = c_echo_command(Path(tempfile.mkdtemp()), echo_estimates)
    elif target == 'numba_echo':
        command = [sys.executable, __file__, '--numba-echo'] + (['--estimates'] if echo_estimates else [])
    else:
        command = [sys.executable, __file__, '--echo'] + (['--estimates'] if echo_estimates else [])
    node_env = dict(env)
    node_env[compiled_loops.ENV] = 'on' if compiled else 'off'
    node_env[COMPILED_INPUT_ENV] = 'on' if compiled_input else 'off'
    if fastdds == 'off':
        node_env.pop(PROFILES_ENV, None)
        node_env[OPT_OUT_ENV] = 'off'
    elif fastdds != 'default':
        node_env[PROFILES_ENV] = fastdds
    elif target in ('echo', 'c_echo', 'numba_echo'):   # the ceilings run under the profile the node would choose
        apply_profile(node_env)
    held = CpuLatencyRequest()   # the echoes' request: the node makes its own
    if wakeup_us >= 0 and target != 'node':
        held.hold(wakeup_us)
    every_cpu = os.sched_getaffinity(0)
    alone = {max(every_cpu)} if pin and len(every_cpu) > 1 else every_cpu
    if alone != every_cpu:
        os.sched_setaffinity(0, every_cpu - alone)   # the receiver, started below, inherits it
    node_proc = subprocess.Popen(command, env=node_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                 preexec_fn=(lambda: os.sched_setaffinity(0, alone)) if alone != every_cpu else None)
    out = Path(tempfile.mkdtemp()) / 'arrivals.npy'
    estimates = estimates and tracking if target == 'node' else echo_estimates
    if receiver == 'c':
        receiver_proc = subprocess.Popen([str(build_c_program(C_RECEIVER_SOURCE)), str(out), str(Harness.idle),
                                          '1' if estimates else '0'], env=env)
    else:
        receiver_proc = subprocess.Popen([sys.executable, __file__, '--receive', str(out), '--idle', str(Harness.idle)]
                                         + (['--estimates'] if estimates else []) + ([] if lean else ['--online']),
                                         env=env)
    setter = querier = None
    rss: list[float] = []
    rows = _wrenches(2800 if steady else 1000, steady=steady)
    templates = [serialize_message(wrench_msg([f[0], f[1], 0.0], [0.0, 0.0, f[2]], 'block')) for f in rows]
    total = int(rate * duration)
    driver = None
    if publisher == 'c':   # started now, so that its discovery overlaps the warm-ups
        driver_rows, driver_stamps = out.with_name('rows.bin'), out.with_name('sent.bin')
        driver_rows.write_bytes(struct.pack('<I', len(templates))
                                + b''.join(struct.pack('<I', len(t)) + t for t in templates))
        driver = subprocess.Popen([str(build_c_program(C_PUBLISHER_SOURCE)), str(driver_rows), str(rate), str(total),
                                   str(driver_stamps)], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  text=True)
    rclpy.init()
    try:
        node = rclpy.create_node('node_bench')
        pub = node.create_publisher(WrenchStamped, 'wrench',
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (pub.get_subscription_count() == 0
                                               or node.count_subscribers('contact_situations') == 0
                                               or (estimates and node.count_subscribers('contact_estimate') == 0)):
            time.sleep(0.1)
        # At least WARM_UPS, and then on until the receiver has had a result from the node or echo (and an
        # estimate, when it counts them): seeing the receiver in the graph does not mean the node's or echo's
        # publishers have matched it, and on a loaded machine that can take seconds more.
        # With the C publisher the warm-ups are its own (see c_publisher.c): a result of one shows that the
        # node's reader has matched that writer, which the publisher's "ready" (its own match) does not.
        if driver is not None and driver.stdout is not None and driver.stdout.readline().strip() != 'ready':
            raise RuntimeError(f'the C publisher did not start (exit {driver.poll()})')
        warm_ups, ready = 0, Path(str(out) + '.ready')
        ready_by = time.monotonic() + READY_TIMEOUT
        while warm_ups < WARM_UPS or (not ready.exists() and time.monotonic() < ready_by):
            if driver is not None and driver.stdin is not None:
                driver.stdin.write('warm\n')
                driver.stdin.flush()
            else:
                pub.publish(wrench_msg([0, 0, 0], [0, 0, 0], 'block', sec=WARM_UP))
            warm_ups += 1
            time.sleep(Harness.warm_up_period)
        # The node's own count before the timed inputs (a best-effort reader may miss the first warm-ups while
        # discovery completes on its side); the echoes publish no diagnostics.
        before, woken_before, _ = _counts_after(node, time.monotonic()) if target == 'node' else (-1, -1, '')
        if params_rate:
            setter = subprocess.Popen([sys.executable, __file__, '--set-params', str(duration), str(params_rate)],
                                      env=env, stdout=subprocess.PIPE, text=True)
            time.sleep(1.0)
        if query_rate:
            querier = subprocess.Popen([sys.executable, __file__, '--get-params', str(duration), str(query_rate)],
                                       env=env, stdout=subprocess.PIPE, text=True)
            if querier.stdout is None or querier.stdout.readline().strip() != 'ready':
                raise RuntimeError(f'the parameter querier did not start (exit {querier.poll()})')
            time.sleep(1.0)   # (its discovery settles)
        pose_pub = (node.create_publisher(PoseStamped, 'pose', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
                    if pose_rate else None)
        poses = _pose_templates(1000, moving) if pose_rate else []
        poses_sent = 0
        cpu0, rss0 = _proc_stats(node_proc.pid)
        threads0 = _thread_cpu(node_proc.pid)
        self0, wall0 = _self_cpu(), time.monotonic()
        sent = 0
        sent_stamps: list[int] = []
        start = time.perf_counter()
        next_rss = time.monotonic()
        if driver is not None and driver.stdin is not None and driver.stdout is not None:
            driver.stdin.write('go\n')
            driver.stdin.flush()
            done = driver.stdout.readline().split()
            if len(done) != 3 or done[0] != 'done':
                raise RuntimeError(f'the C publisher stopped before it was done (exit {driver.poll()})')
            driver_cpu, achieved_c = float(done[1]), float(done[2])
            sent_stamps = np.fromfile(driver_stamps, dtype=np.int64).tolist()
            sent = len(sent_stamps)
        while sent < total:
            # Catch-up pacing: publish whatever is due, then sleep 0.2 ms (no busy wait).
            due = min(total, int((time.perf_counter() - start) * rate) + 1)
            if pose_pub is not None:
                pose_due = int((time.perf_counter() - start) * pose_rate) + 1
                while poses_sent < pose_due:
                    now = time.time_ns()
                    template = poses[poses_sent % len(poses)]
                    pose_pub.publish(template[:4] + struct.pack('<iI', now // 10**9, now % 10**9) + template[12:])
                    poses_sent += 1
            while sent < due:
                now = time.time_ns()
                if lean:   # the serialized row with this stamp (bytes 4-12: header.stamp after the encapsulation)
                    template = templates[sent % len(templates)]
                    pub.publish(template[:4] + struct.pack('<iI', now // 10**9, now % 10**9) + template[12:])
                else:
                    f = rows[sent % len(rows)]
                    pub.publish(wrench_msg([f[0], f[1], 0.0], [0.0, 0.0, f[2]], 'block', now // 10**9, now % 10**9))
                sent_stamps.append(now)
                sent += 1
            if rss_every and time.monotonic() >= next_rss:
                rss.append(_proc_stats(node_proc.pid)[1])
                next_rss += rss_every
            time.sleep(0.0002)
        achieved = sent / (time.perf_counter() - start)
        count_file = out.with_name('sent.tmp')   # the receivers' idle clock may now end them (read whole)
        count_file.write_text(str(sent))
        os.replace(count_file, str(out) + '.sent')
        self1 = _self_cpu()
        if driver is not None:   # the publisher's own figures
            achieved, self1 = achieved_c, self0 + driver_cpu
        time.sleep(Harness.settle)
        cpu1, rss1 = _proc_stats(node_proc.pid)
        threads1 = _thread_cpu(node_proc.pid)
        node_cpus = sorted(os.sched_getaffinity(node_proc.pid))
        wall1 = time.monotonic()
        if receiver == 'c':   # it stops 3 s after its last result; the node's counts from a later diagnostics
            if receiver_proc.wait(timeout=120) != 0:
                raise RuntimeError(f'the C receiver failed (exit {receiver_proc.returncode})')
            _save_counts(out, *(_counts_after(node, time.monotonic()) if target == 'node' else (-1, -1, '')))
            read_c_results(out)
    finally:
        held.release()
        os.sched_setaffinity(0, every_cpu)
        rclpy.try_shutdown()
        if driver is not None:
            try:
                driver.communicate(timeout=30)   # its input closes: it ends
            except subprocess.TimeoutExpired:
                driver.kill()
                driver.wait()
        # Every child ends here, whatever went wrong above (a receiver that never goes idle, for example one
        # that hears another run's node in the same domain, is killed rather than left running).
        stuck = [name for name, proc in (('receiver', receiver_proc), ('parameter setter', setter),
                                          ('parameter querier', querier))
                 if proc is not None and not _ended(proc, 120)]
        node_proc.send_signal(signal.SIGINT)
        _ended(node_proc, 10)
        if stuck:
            raise RuntimeError(f'the {" and the ".join(stuck)} did not end within 120 s after the run')
    data = np.load(out)
    blob = Path(str(out) + '.sets').read_bytes()
    sets, k = [], 0
    while k < len(blob):
        n = struct.unpack_from('<I', blob, k)[0]
        sets.append(blob[k + 4:k + 4 + n])
        k += 4 + n
    keep = data[:, 0] < WARM_UP * 10**9
    # the node's diagnostics' counts of samples and wake-ups; -1: none came
    taken, woken = (int(v) for v in Path(str(out) + '.received').read_text().split())
    data, sets = data[keep], [s for s, ok in zip(sets, keep) if ok]
    lat = (data[:, 1] - data[:, 0]) / 1e6
    accounted = int(data[:, 2].sum())
    result = {'rate': rate, 'achieved': achieved, 'sent': sent, 'warm_ups': warm_ups, 'ready': ready.exists(),
              'messages': len(data), 'accounted': accounted,
              'drops': sent - accounted,
              'p50_ms': float(np.median(lat)) if len(lat) else float('nan'),
              'p99_ms': float(np.percentile(lat, 99)) if len(lat) else float('nan'),
              'p99_steady_ms': _p99_after(lat, data[:, 0], sent_stamps, STEADY_AFTER),
              'cpu_pct': 100 * (cpu1 - cpu0) / (wall1 - wall0),
              'us_per_msg': 1e6 * (cpu1 - cpu0) / max(sent, 1),
              'threads_us': {role: 1e6 * (cpu - threads0.get(role, 0.0)) / max(sent, 1)
                             for role, cpu in sorted(threads1.items())},
              'publisher_cpu_pct': 100 * (self1 - self0) / (wall1 - wall0),
              'receiver_cpu_s': float(Path(str(out) + '.cpu').read_text()),
              'rss0': rss0, 'rss1': rss1, 'rss': rss,
              'estimates': int(Path(str(out) + '.estimates').read_text()),
              # samples the node itself received (its diagnostics), less the warm-up ones; -1: unknown
              'node_received': taken - before if taken >= 0 and before >= 0 else -1,
              # the node's samples per input wake-up over the run (nan: unknown)
              'per_wakeup': ((taken - before) / (woken - woken_before)
                             if min(taken, before, woken, woken_before) >= 0 and woken > woken_before
                             else float('nan')),
              'loops': Path(str(out) + '.loops').read_text(),   # the node's 'inner loops' ('' for the echoes)
              'exit': node_proc.returncode if node_proc.returncode is not None else -1,
              'node_cpus': node_cpus,   # the CPUs the node (or echo) process may run on
              'sets': sets, 'stamps': data[:, 0], 'arrivals': data[:, 1], 'sent_stamps': np.array(sent_stamps, dtype=np.int64)}
    if setter is not None:
        result['param_sets'] = int((setter.stdout.read() if setter.stdout else '0').strip() or 0)
    result['queries'] = []
    if querier is not None:
        import json
        result['queries'] = json.loads((querier.stdout.read() if querier.stdout else '[]').strip() or '[]')
    result['poses_sent'] = poses_sent if pose_rate else 0
    return result


def _counts_after(node: Any, since: float, timeout: float = 10.0) -> tuple[int, int, str]:
    """('samples received', input wake-ups, 'inner loops') from the first of the node's diagnostics to arrive
    after ``since`` + 0.1 s (-1, -1, '': none)."""
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy

    seen: list[Any] = [-1, -1, '']

    def on_diagnostics(msg: DiagnosticArray) -> None:
        if time.monotonic() >= since + 0.1:
            values = diagnostic_values(msg)
            seen[:] = [int(values.get('samples received', seen[0])), wakeups_of(values, seen[1]),
                       values.get('inner loops', seen[2])]
    sub = node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    deadline = time.monotonic() + timeout
    try:
        while seen[0] < 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_subscription(sub)
    return seen[0], seen[1], seen[2]


def _consistency(result: dict[str, Any]) -> tuple[int, int]:
    """(results equal to one of the two configurations' classification of their input, results checked)."""
    from contact_state_estimator import load_task

    task = load_task(TASK)
    rows = _wrenches(1000)
    expected = []
    for tau in TAU:
        flags = task.classify_batch(rows, np.array([0.0625, 0.0625, tau]))
        expected.append([','.join(n for n, ok in zip(task.situation_names, f) if ok).encode() for f in flags])
    index = np.searchsorted(result['sent_stamps'], result['stamps'])
    good = sum(1 for i, got in zip(index, result['sets']) if got in (expected[0][i % 1000], expected[1][i % 1000]))
    return good, len(index)


def _compiled_path_once(model: Any, data: bytes) -> float:
    """Seconds for one message through the compiled input loop's path (classify, encode, track, encode).

    Called once from Python (numba's dispatch of its arguments included, which the loop itself does not pay
    per message), on a copy of the node's live arrays; it publishes nothing.
    """
    functions = compiled_input.loaded()
    twin = model.rehearsal()
    twin.load(True, True)
    n = len(data)
    twin.data[:n] = np.frombuffer(data, dtype=np.uint8)
    (cfg_f, cfg_i, frame, augmented, piece_start, piece_axes, target_start, target_pieces, subsets_t, pose, pose_f,
     pose_i, task, names, starts, notes, note_starts, scratch, scratch_bytes, compatible, fused, result, estimate,
     out_i, belief, move, explain, proper, rate, prior, state_f, state_i, *_) = twin.arguments()
    t = time.perf_counter()
    code = functions.classify_message(twin.data, n, cfg_f, cfg_i, frame, augmented, piece_start, piece_axes,
                                      target_start, target_pieces, subsets_t, pose, pose_f, pose_i, task, names,
                                      starts, scratch, scratch_bytes, compatible, fused, result, out_i)
    if code == message_path.HANDLED and twin.tracking:
        functions.track_message(twin.data, cfg_f, cfg_i, fused, belief, move, explain, proper, rate, prior, state_f,
                                state_i, task, names, starts, notes, note_starts, scratch, scratch_bytes, estimate, out_i)
    seconds = time.perf_counter() - t
    if code != message_path.HANDLED:
        raise RuntimeError('the compiled path handed the first sample back')
    return seconds


def _compiled_first(data: bytes) -> list[str]:
    """The first sample through the compiled input loop's path, after start and after a set (a table row), if
    the loop is there (where it is, it is the path the node's first sample takes)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from contact_state_estimator.ros.node import ContactStateEstimatorNode

    if compiled_input.loaded().serve is None:
        return []
    out = []
    for trial in range(5):
        context = Context()
        rclpy.init(context=context)
        node = ContactStateEstimatorNode(context=context, parameter_overrides=[Parameter('task_file', value=str(TASK))])
        after_start = _compiled_path_once(node._snapshot.model, data)
        node.set_parameters([Parameter('epsilon.tau', value=0.002 + 0.0001 * trial)])
        after_set = _compiled_path_once(node._snapshot.model, data)
        steady = _compiled_path_once(node._snapshot.model, data)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        out.append((after_start, after_set, steady))
    med = np.median(np.array(out), axis=0) * 1e6
    return [f'| none | {COMPILED_FIRST} | {med[0]:.1f} µs | {med[1]:.1f} µs | {med[2]:.1f} µs |']


#: The first-sample table's row label for the compiled input loop's path.
COMPILED_FIRST = 'the compiled input loop\'s path, called once from Python (it publishes nothing)'


def first_sample() -> list[str]:
    """In process: the first sample's cost after start and after a parameter set, without and with the node's
    CPU wake-up latency request (``realtime.cpu_wakeup_latency_us`` 0), with its inner loops compiled and (with
    the request) as numpy calls."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message

    from contact_state_estimator.ros.messages import wrench_msg
    from contact_state_estimator.ros.node import ContactStateEstimatorNode

    data = serialize_message(wrench_msg([0.3, 4.0, 0.0], [0.0, 0.0, 0.16], 'block'))
    firsts, idles = [], []
    parts: list[tuple[str, float, float]] = []
    inherited = os.environ.get(compiled_loops.ENV)
    try:
        for wakeup_us, compiled in ((NO_REQUEST, True), (0, True), (0, False)):
            os.environ[compiled_loops.ENV] = 'on' if compiled else 'off'
            compiled_loops.reset()
            loops = compiled_loops.status()
            out = []
            label = 'none'
            for trial in range(FIRST_TRIALS):
                context = Context()
                rclpy.init(context=context)
                node = ContactStateEstimatorNode(context=context, parameter_overrides=[
                    Parameter('task_file', value=str(TASK)), Parameter(LATENCY_PARAMETER, value=wakeup_us)])
                if wakeup_us >= 0:
                    label = f'{wakeup_us} us' if node.cpu_latency.held else f'{wakeup_us} us (not held: no access)'
                node._to_situations = node._to_estimate = True   # the whole path, as if both topics had subscribers
                node._ask_listeners = lambda now: None   # and kept so: the input thread's idle wake-ups ask DDS
                t = time.perf_counter()
                node._one(data)
                after_start = time.perf_counter() - t
                node.set_parameters([Parameter('epsilon.tau', value=0.002 + 0.0001 * trial)])
                t = time.perf_counter()
                node._one(data)
                after_set = time.perf_counter() - t
                t = time.perf_counter()
                node._one(data)
                steady = time.perf_counter() - t
                if trial == 0 and compiled:
                    idles.append((label, _after_idle(node)))
                    if wakeup_us == NO_REQUEST:
                        parts = _parts_after_idle(node)
                node.destroy_node()
                rclpy.try_shutdown(context=context)
                out.append((after_start, after_set, steady))
            med = np.median(np.array(out), axis=0) * 1e6
            firsts.append(f'| {label} | {loops} | {med[0]:.1f} µs | {med[1]:.1f} µs | {med[2]:.1f} µs |')
    finally:
        if inherited is None:
            os.environ.pop(compiled_loops.ENV, None)
        else:
            os.environ[compiled_loops.ENV] = inherited
        compiled_loops.reset()
    firsts += _compiled_first(data)
    (plain, plain_gaps), (held, held_gaps) = idles
    return [f'## 5. First sample (in process, median of {FIRST_TRIALS} node starts)', '',
            '| CPU wake-up request | inner loops | after start | after a parameter set | steady state |',
            '|---|---|---|---|---|', *firsts, '',
            'The kernel is built with each configuration (at start, and in the parameter set), not on the '
            'first sample; the whole single-sample path (decode, classify, encode, publish) is timed. Where the '
            'compiled input loop is there, the node\'s first sample takes its path instead (last row: decode, '
            'classify, encode, track, encode, without the publish).', '',
            'The same path (inner loops compiled where numba is installed), warm (not a first sample), after the '
            'machine was idle for a while, beside a fixed pure-Python loop (300 additions) as the machine\'s own '
            'reference (medians of 25):', '',
            f'| idle before the sample | single-sample path, request {plain} | pure-Python loop | '
            f'single-sample path, request {held} | pure-Python loop |', '|---|---|---|---|---|',
            *[f'| {gap * 1e3:g} ms | {path:.0f} µs | {loop:.1f} µs | {path2:.0f} µs | {loop2:.1f} µs |'
              for (gap, path, loop), (_, path2, loop2) in zip(plain_gaps, held_gaps)], '',
            'The same path part by part (no request, inner loops compiled where numba is installed; each part '
            'timed by wrapping it, which adds the wrapper\'s own cost to each), back to back and after 1 ms of sleep '
            f'with a pass over {EVICT_BYTES >> 20} MiB between samples, which evicts the caches as the other '
            'processes do between two samples at 1 kHz (medians of '
            f'{PART_ROUNDS - PART_WARM_UPS}):', '',
            '| part | back to back | after 1 ms and the evicting pass |', '|---|---|---|',
            *[f'| {part} | {warm:.1f} µs | {cold:.1f} µs |' for part, warm, cold in parts]]


#: The part-by-part timing of the single-sample path (:func:`_parts_after_idle`): rounds, the first of them
#: left out of the figures, and the bytes touched between two samples to evict the caches.
PART_ROUNDS = 65
PART_WARM_UPS = 5
#: Node starts of the first-sample case, and rounds of each idle gap (the first 5 of them warm-ups).
FIRST_TRIALS = 5
IDLE_ROUNDS = 30
EVICT_BYTES = 8 << 20


def _parts_after_idle(node: Any) -> list[tuple[str, float, float]]:
    """(part, median µs back to back, median µs after 1 ms of sleep and a cache-evicting pass) for each part of
    the node's single-sample path, timed by wrapping it, then the whole path and what is left outside the parts."""
    from contact_state_estimator.io.cdr import encode_wrench
    import contact_state_estimator.ros.node as node_module

    snapshot = node._snapshot
    # (a wake-up of one message in every_sample: classified, published, then tracked; not the one compiled call)
    owners = {'decoding': (node_module, 'decode_wrench'), 'classification': (snapshot.estimator, 'sample'),
              'statistics': (node.stats, 'record_sample'), 'encoding the result': (snapshot.encoder, 'encode_flags'),
              'publishing the result': (node, '_send_situations'),
              'tracker and fusion': (snapshot.fusion, 'update_one'),
              'encoding the estimate': (snapshot.estimates, 'encode_prefix'),
              'publishing the estimate': (node, '_send_estimate')}
    spent: dict[str, float] = {}

    def timed(part: str, function: Any) -> Any:
        def run(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[part] = spent.get(part, 0.0) + time.perf_counter() - start
        return run
    saved = [(owner, name, owner.__dict__.get(name)) for owner, name in owners.values()]   # to put back after
    evict = np.zeros(EVICT_BYTES, dtype=np.uint8)
    figures: dict[str, list[list[float]]] = {part: [[], []] for part in (*owners, 'the rest of the path', 'whole path')}
    try:
        for part, (owner, name) in owners.items():
            setattr(owner, name, timed(part, getattr(owner, name)))
        for k in range(PART_ROUNDS):
            for cold in (False, True):
                data = encode_wrench(20 + k, int(cold), 'block', [0.3, 4.0, 0.0, 0.0, 0.0, 0.16])
                if cold:
                    evict[::64] += 1
                    time.sleep(0.001)
                spent.clear()
                start = time.perf_counter()
                node._one(data)
                whole = time.perf_counter() - start
                if k >= PART_WARM_UPS:
                    for part in owners:
                        figures[part][cold].append(spent.get(part, 0.0))
                    figures['the rest of the path'][cold].append(whole - sum(spent.values()))
                    figures['whole path'][cold].append(whole)
    finally:
        for owner, name, before in saved:
            if before is None:
                delattr(owner, name)
            else:
                setattr(owner, name, before)
    return [(part, float(np.median(warm)) * 1e6, float(np.median(cold)) * 1e6)
            for part, (warm, cold) in figures.items()]


def _after_idle(node: Any) -> list[tuple[float, float, float]]:
    """(idle gap s, median µs of the single-sample path after it, median µs of a fixed loop after it)."""
    from contact_state_estimator.io.cdr import encode_wrench

    def loop() -> int:
        total = 0
        for i in range(300):
            total += i
        return total
    out = []
    for gap in (0.0, 0.0002, 0.001, 0.01, 0.05):
        path, fixed = [], []
        for k in range(IDLE_ROUNDS):
            data = encode_wrench(10 + k, 0, 'block', [0.3, 4.0, 0.0, 0.0, 0.0, 0.16])
            time.sleep(gap)
            t = time.perf_counter()
            node._one(data)
            path.append(time.perf_counter() - t)
            time.sleep(gap)
            t = time.perf_counter()
            loop()
            fixed.append(time.perf_counter() - t)
        out.append((gap, float(np.median(path[5:])) * 1e6, float(np.median(fixed[5:])) * 1e6))
    return out


def _drops(r: dict[str, Any]) -> str:
    """Drops, and where: before the node (its input queue) or after it (results not received)."""
    if not r['drops'] or r.get('node_received', -1) < 0:
        return f'{r["drops"]:,}'
    before = r['sent'] - r['node_received']
    return f'{r["drops"]:,} ({before:,} in, {r["drops"] - before:,} out)'


def _row(label: str, r: dict[str, Any]) -> str:
    return (f'| {label} | {r["rate"]:,.0f} Hz ({r["achieved"]:,.0f}) | {r["sent"]:,} | {r["messages"]:,} | '
            f'{r["accounted"]:,} | {_drops(r)} | {r["p50_ms"]:.2f} ms | {r["p99_ms"]:.2f} ms | '
            f'{r["cpu_pct"]:.0f} % ({r["us_per_msg"]:.0f} µs/msg) | {r["publisher_cpu_pct"]:.0f} % | '
            f'{r["receiver_cpu_s"]:.1f} s | {r["rss0"]:.0f} → {r["rss1"]:.0f} MiB |')


def _per_wakeup_median(runs: list[dict[str, Any]]) -> float:
    """The node's samples per input wake-up, median over ``runs`` (nan where its diagnostics did not say)."""
    known = [r['per_wakeup'] for r in runs if np.isfinite(r.get('per_wakeup', float('nan')))]
    return float(np.median(known)) if known else float('nan')


def _per_wakeup(runs: list[dict[str, Any]]) -> str:
    """', x samples a wake-up' (the median over ``runs``), or ''."""
    median = _per_wakeup_median(runs)
    return f', {median:.2f} samples a wake-up' if np.isfinite(median) else ''


def _threads(runs: list[dict[str, Any]]) -> str:
    """Median CPU per input of each role's threads over ``runs`` (see ``_thread_cpu``)."""
    roles = sorted({role for r in runs for role in r['threads_us']}, key=lambda role: -float(np.median(
        [r['threads_us'].get(role, 0.0) for r in runs])))
    return ', '.join(f'{role} {np.median([r["threads_us"].get(role, 0.0) for r in runs]):.0f}' for role in roles
                     ) + ' µs/msg'


#: The Fast DDS profile the console script applies by default (10 ms nack suppression on its writers).
FASTDDS_PROFILE = ROOT / 'config' / SHIPPED


def _interleaved(rate: float, duration: float, repeats: int, arms: dict[str, dict[str, Any]]) -> list[str]:
    """One rate of an A/B case: each arm (label: ``run_case`` keywords) in turn for ``repeats`` rounds, a row
    per run, then each arm's medians and its CPU by thread."""
    lines = [f'#### every_sample at {rate:,.0f} Hz ({duration:g} s a run)', '', *HEADER]
    runs: dict[str, list[dict[str, Any]]] = {label: [] for label in arms}
    for k in range(repeats):
        for label, kwargs in arms.items():
            r = run_case(rate, duration, **kwargs)
            runs[label].append(r)
            lines.append(_row(f'{label}, run {k + 1}', r))
    lines.append('')
    for label, runs_of in runs.items():
        loops = sorted({r['loops'] for r in runs_of if r['loops']})
        lines.append(f'- {label}: median {np.median([r["us_per_msg"] for r in runs_of]):.0f} µs/msg, '
                     f'p99 {np.median([r["p99_ms"] for r in runs_of]):.2f} ms{_per_wakeup(runs_of)}; '
                     f'threads {_threads(runs_of)}' + (f'; loops {", ".join(loops)}.' if loops else '.'))
    return lines + ['']


def section_fastdds(duration: float, rates: tuple[float, ...], repeats: int) -> list[str]:
    """The node with and without the shipped Fast DDS profile, interleaved, with its threads' CPU."""
    lines = ['### The shipped Fast DDS profile (config/fastdds/profiles.xml), A/B', '',
             'The node with the profile (its default) and without it (`CONTACT_STATE_ESTIMATOR_FASTDDS_PROFILE=off`), '
             'in turn; "threads" is the node\'s CPU per input by thread: its wrench input thread, its main '
             '(executor) thread and Fast DDS\'s own threads.', '']
    inherited = os.environ.pop(PROFILES_ENV, None)
    if inherited:
        lines += [f'({PROFILES_ENV} was set to {inherited}; left out of these runs.)', '']
    arms = {'node with the profile': {'target': 'node', 'fastdds': str(FASTDDS_PROFILE)},
            'node without': {'target': 'node', 'fastdds': 'off'}}
    try:
        for rate in rates:
            lines += _interleaved(rate, duration, repeats, arms)
    finally:
        if inherited:
            os.environ[PROFILES_ENV] = inherited
    return lines


def section_c_echo(duration: float, rates: tuple[float, ...], repeats: int) -> list[str]:
    """The floor: the C echo (benchmarks/c_echo.c) against the Python echo, each with one output and with the
    node's two, and the node itself, interleaved, with threads."""
    lines = ['### The floor: a C echo on rcl against the Python echo, with one output and with two', '',
             'Both wait, take serialized and publish one pre-serialized result per input; the C one has no '
             'Python at all. "Two outputs": each also publishes a pre-serialized estimate the size of the '
             "corner task's on contact_estimate, which the receiver takes too: the node's I/O (tracking on, "
             'both topics listened to) with none of its work. Both run under the Fast DDS profile the node '
             'would choose; the node runs by default.', '']
    try:
        build_c_echo()
    except RuntimeError as exc:
        return lines + [f'Not run: {exc}', '']
    arms = {'c_echo': {'target': 'c_echo'}, 'echo': {'target': 'echo'},
            'c_echo, two outputs': {'target': 'c_echo', 'echo_estimates': True},
            'echo, two outputs': {'target': 'echo', 'echo_estimates': True},
            'numba echo, two outputs': {'target': 'numba_echo', 'echo_estimates': True}, 'node': {'target': 'node'}}
    for rate in rates:
        lines += _interleaved(rate, duration, repeats, arms)
    return lines


def section_peers(duration: float, rates: tuple[float, ...], repeats: int) -> list[str]:
    """The node and the echo beside C neighbours (benchmarks/c_publisher.c and c_receiver.c) and beside the
    Python ones, interleaved."""
    lines = ['### The neighbours: a C driver and consumer against the Python ones, A/B', '',
             'The same node (and echo) between a publisher and a receiver on rcl in C, as a C++ driver and '
             'controller would be, and between the Python publisher and receiver of the other cases.', '']
    try:
        build_c_program(C_PUBLISHER_SOURCE)
        build_c_program(C_RECEIVER_SOURCE)
    except RuntimeError as exc:
        return lines + [f'Not run: {exc}', '']
    c_peers = {'receiver': 'c', 'publisher': 'c'}
    for rate in rates:
        lines += _interleaved(rate, duration, repeats, {
            'node, C peers': c_peers, 'node, Python peers': {},
            'echo, C peers': {'target': 'echo', **c_peers}, 'echo, Python peers': {'target': 'echo'}})
    return lines


def section_wakeup(duration: float, rates: tuple[float, ...], repeats: int) -> list[str]:
    """The node and the echo with and without a PM QoS request that idle CPUs keep polling, interleaved; then,
    with the request, the node pinned to a CPU of its own against unpinned."""
    lines = ['### CPU wake-up latency request (realtime.cpu_wakeup_latency_us 0), A/B', '',
             'The node makes the request itself; for the echo this process holds the same request during its '
             'runs. The request is system-wide: publisher and receiver wake up faster too.', '']
    if not os.access(LATENCY_DEVICE, os.W_OK):
        return lines + [f'Not run: {LATENCY_DEVICE} is not writable here (needs root or a udev rule).', '']
    for rate in rates:
        lines += _interleaved(rate, duration, repeats, {
            'node': {}, 'node, 0 us requested': {'wakeup_us': 0},
            'node, tracking off, 0 us requested': {'wakeup_us': 0, 'tracking': False},
            'echo': {'target': 'echo'}, 'echo, 0 us requested': {'target': 'echo', 'wakeup_us': 0}})
    return lines + section_pinned(duration, rates, repeats)


def section_compiled(duration: float, rates: tuple[float, ...], repeats: int) -> list[str]:
    """The node with its inner loops compiled (numba, the default where installed) and as numpy calls, with and
    without the CPU wake-up request, interleaved; and, with the request, without tracking."""
    lines = ['### Compiled inner loops (numba) against numpy, A/B', '',
             'The same node with its inner loops compiled (the default where numba is installed) and as numpy '
             f'calls (`{compiled_loops.ENV}=off`); "loops" below is what its diagnostics said.', '']
    if compiled_loops.loops() is None:
        return lines + [f'Not run: {compiled_loops.status()}.', '']
    arms: dict[str, dict[str, Any]] = {'node': {}, 'node, Python input loop': {'compiled_input': False},
                                       'node, numpy loops': {'compiled': False}}
    if os.access(LATENCY_DEVICE, os.W_OK):
        arms.update({'node, 0 us requested': {'wakeup_us': 0},
                     'node, 0 us requested, numpy loops': {'wakeup_us': 0, 'compiled': False},
                     'node, 0 us requested, tracking off': {'wakeup_us': 0, 'tracking': False}})
    else:
        lines += [f'(Without the wake-up request arms: {LATENCY_DEVICE} is not writable here.)', '']
    for rate in rates:
        lines += _interleaved(rate, duration, repeats, arms)
    return lines


def section_pinned(duration: float, rates: tuple[float, ...], repeats: int) -> list[str]:
    """With the wake-up request: the node (or echo) alone on the last CPU, publisher and receiver on the others,
    against the node unpinned, interleaved."""
    lines = ['### With the request, the node on a CPU of its own (pinned), A/B', '',
             'Pinned: every thread of the node (or echo) on the last CPU, as under `taskset -c`, and the '
             'publisher and receiver on the others.', '']
    if len(os.sched_getaffinity(0)) < 2:
        return lines + ['Not run: this process may use one CPU only.', '']
    for rate in rates:
        lines += _interleaved(rate, duration, repeats, {
            'node, 0 us requested': {'wakeup_us': 0}, 'node, 0 us requested, pinned': {'wakeup_us': 0, 'pin': True},
            'echo, 0 us requested, pinned': {'target': 'echo', 'wakeup_us': 0, 'pin': True}})
    return lines


HEADER = ['| process | rate (achieved) | sent | results | inputs accounted | drops | latency p50 | latency p99 | '
          'CPU | publisher CPU | receiver CPU | RSS start → end |',
          '|---|---|---|---|---|---|---|---|---|---|---|---|']


def _p99(values: list[float]) -> str:
    return f'{np.percentile(values, 99) * 1e3:.1f} ms' if values else ''


def pose_costs() -> list[str]:
    """In process: the pose path's look-up in a solved cell, and cold cells on the corner and the peg."""
    from contact_state_estimator import compiled, load_task
    from contact_state_estimator.estimation.pose_cells import CellSolver
    from contact_state_estimator.estimation.poses import planar_pose
    from contact_state_estimator.io.cdr import decode_pose, encode_pose
    from contact_state_estimator.tasks.configuration import ConfigurationTest, PlanarPose, PoseBounds

    rows = []
    rng = np.random.default_rng(3)
    compiled.cell_loop()   # (a node loads it with its first cold cell, once: not a cell's cost)
    for name in ('block_in_corner', 'peg_in_hole'):
        task = load_task(ROOT / 'config' / 'tasks' / f'{name}.yaml')
        test = ConfigurationTest(task.geometry, [s.contacts for s in task.situations], PoseBounds(0.001, 0.01))
        cold = []
        for _ in range(25):
            pose = PlanarPose(*rng.uniform(-0.004, 0.004, 2), float(rng.uniform(-0.04, 0.04)))
            if test.cached(pose) is not None:
                continue
            start = time.perf_counter()
            test.compatible(pose)
            cold.append(time.perf_counter() - start)
        solver = CellSolver()
        data = encode_pose(1, 2, 'corner', (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        test.compatible(PlanarPose(0.0, 0.0, 0.0))
        looks, paths = [], []
        for _ in range(3000):
            start = time.perf_counter()
            flags, _ = solver.look_up(test, PlanarPose(0.0, 0.0, 0.0))
            looks.append(time.perf_counter() - start)
            start = time.perf_counter()
            _, _, _, seven = decode_pose(data)
            solver.look_up(test, planar_pose(seven[:3], seven[3:]))
            paths.append(time.perf_counter() - start)
        solver.stop()
        rows.append(f'| {name} ({len(task.situations)} situations) | {np.median(cold) * 1e3:.1f} ms | '
                    f'{np.percentile(cold, 99) * 1e3:.1f} ms | {len(cold)} | {np.median(looks) * 1e6:.1f} µs | '
                    f'{np.median(paths) * 1e6:.1f} µs |')
    return ['| task | cold cell median | cold cell p99 | cold cells | look-up in a solved cell | decode, plane '
            'and look-up |', '|---|---|---|---|---|---|', *rows]


#: The payload arm's node parameters (the weight itself is not in the benchmark's wrenches: the arm measures
#: the cost of the compensation, not its effect, which the payload section does).
PAYLOAD_PARAMS = {'payload.mass': '1.0', 'payload.centre_of_mass': '[0.01, 0.0, 0.05]'}


def section_poses(duration: float, repeats: int) -> list[str]:
    """Poses at robot rates beside the wrenches, and get_parameters at 5 Hz from a third process."""
    arms = [('no pose, no queries', 1000.0, {}),
            ('no pose, get_parameters 5 Hz', 1000.0, {'query_rate': 5.0}),
            ('poses 1 kHz still, get_parameters 5 Hz', 1000.0, {'pose_rate': 1000.0, 'query_rate': 5.0}),
            ('poses 1 kHz moving, get_parameters 5 Hz', 1000.0, {'pose_rate': 1000.0, 'moving': True,
                                                                'query_rate': 5.0}),
            ('poses 1 kHz moving, get_parameters 5 Hz, a 1 kg payload compensated', 1000.0,
             {'pose_rate': 1000.0, 'moving': True, 'query_rate': 5.0, 'node_params': PAYLOAD_PARAMS}),
            ('7 kHz wrenches, poses 1 kHz moving, get_parameters 5 Hz', 7000.0,
             {'pose_rate': 1000.0, 'moving': True, 'query_rate': 5.0}),
            ('poses 5 kHz still', 1000.0, {'pose_rate': 5000.0})]
    lines = ['### Poses at robot rates (corner task, Mini45 epsilon, the node\'s defaults)', '',
             f'This process publishes the wrenches and a pose stream on `pose` (the drawn pose, or moving '
             f'±{POSE_MOTION[0] * 1e3:g} mm and ±{POSE_MOTION[1]:g} rad about it); a third process calls '
             f'`get_parameters` where noted. {duration:g} s a run ({2 * duration:g} s at 1 kHz), {repeats} a case, '
             'all in this run. CPU by thread: the wrench input, the pose input, the cell worker.', '',
             f'"p99 after {STEADY_AFTER:g} s" leaves out the run\'s first second, where moving poses meet their '
             'first cold cells. The querier is discovered, and has had one answer, before a run starts.', '',
             '| case | node CPU a message | ratio to the first | latency p99 | p99 after '
             f'{STEADY_AFTER:g} s | get_parameters p99 | drops | threads (µs a message) |',
             '|---|---|---|---|---|---|---|---|']
    base = None
    for label, rate, kwargs in arms:
        runs = [run_case(rate, 2 * duration if rate <= 1000 else duration, 'node', **kwargs) for _ in range(repeats)]
        cpu = float(np.median([r['us_per_msg'] for r in runs]))
        base = base or cpu
        queries = [q for r in runs for q in r['queries']]
        threads = ', '.join(f'{role} {np.median([r["threads_us"].get(role, 0.0) for r in runs]):.0f}'
                            for role in ('input', 'pose', 'cells'))
        lines.append(f'| {label} | {cpu:.0f} µs | {cpu / base:.2f} | '
                     f'{np.median([r["p99_ms"] for r in runs]):.2f} ms | '
                     f'{np.median([r["p99_steady_ms"] for r in runs]):.2f} ms | {_p99(queries)} | '
                     f'{[r["drops"] for r in runs]} | {threads} |')
    lines += ['', 'In process, the pose path\'s parts (the cold cells: random poses within 4 mm and 0.04 rad of '
              'the drawn pose):', '', *pose_costs()]
    return lines


def section_node(duration: float, rates: tuple[float, ...] = (1000.0, 7000.0), repeats: int = 3,
                 cases: tuple[str, ...] = CASES,
                 long: float = 600.0, ab_rates: tuple[float, ...] | None = None) -> list[str]:
    """Markdown for the node's cases; ``ab_rates``: the rates of the A/B sections (default: ``rates``)."""
    ab = rates if ab_rates is None else ab_rates
    lines = ['## 4. The node, as separate processes (corner task, Mini45 epsilon)', '',
             f'Publisher (this process), node or echo, and receiver share 2 cores; {duration:g} s per run, '
             f'{repeats} runs per case, node and echo interleaved; latency is result arrival minus the header '
             'stamp set at publish (one clock). "inputs accounted" sums the results\' `samples`. Drops are '
             'split into "in" (lost before the node: sent minus the samples its diagnostics counted) and '
             '"out" (classified, but the results did not reach the receiver).', '']
    if 'rate' in cases:
        for rate in rates:
            lines += [f'### every_sample at {rate:,.0f} Hz ({2 * duration if rate <= 1000 else duration:g} s a run)',
                      '', *HEADER]
            full, lean, off = 'node', 'node, no estimate subscriber', 'node, tracking off'
            runs: dict[str, list[dict[str, Any]]] = {full: [], lean: [], off: [], 'echo': []}
            seconds = 2 * duration if rate <= 1000 else duration   # 1 kHz: 60 s by default, 7 kHz: 30 s
            for k in range(repeats):
                for target in runs:
                    r = run_case(rate, seconds, 'echo' if target == 'echo' else 'node',
                                 tracking=target in (full, lean), estimates=target == full)
                    runs[target].append(r)
                    lines.append(_row(f'{target} run {k + 1}', r))
            med = {t: float(np.median([r['us_per_msg'] for r in rs])) for t, rs in runs.items()}
            p99 = {t: float(np.median([r['p99_ms'] for r in rs])) for t, rs in runs.items()}
            lines += ['', f'Medians: node {med[full]:.0f} µs/msg ({med[lean]:.0f} with nobody on contact_estimate, '
                          f'{med[off]:.0f} without tracking), echo {med["echo"]:.0f} µs/msg (ratio '
                          f'{med[full] / max(med["echo"], 1e-9):.2f}); latency p99 node {p99[full]:.2f} ms '
                          f'({p99[lean]:.2f} ms, {p99[off]:.2f} ms), echo {p99["echo"]:.2f} ms; drops node '
                          f'{[r["drops"] for r in runs[full]]}, {[r["drops"] for r in runs[lean]]}, '
                          f'{[r["drops"] for r in runs[off]]}, echo {[r["drops"] for r in runs["echo"]]}; '
                          f'estimates received (node) {[r["estimates"] for r in runs[full]]}.', '',
                      f'CPU by thread, medians: node {_threads(runs[full])}; echo {_threads(runs["echo"])}. '
                      f'The node took {_per_wakeup_median(runs[full]):.2f} samples a wake-up (median).', '']
    if 'coalesce' in cases:
        lines += ['### every_sample at 7,000 Hz with input.coalesce 1 ms', '', *HEADER]
        for k in range(repeats):
            lines.append(_row(f'node run {k + 1}', run_case(7000.0, duration, 'node', coalesce=0.001)))
        lines.append('')
    if 'on_change' in cases:
        lines += ['### on_change at 7,000 Hz (held contacts: four pushes of 100 ms in turn)', '', *HEADER]
        for k in range(repeats):
            lines.append(_row(f'node run {k + 1}', run_case(7000.0, duration, 'node', 'on_change', steady=True)))
            for coalesce in (0.001, 0.002):
                lines.append(_row(f'node, input.coalesce {coalesce * 1e3:g} ms, run {k + 1}',
                                  run_case(7000.0, duration, 'node', 'on_change', steady=True, coalesce=coalesce)))
            lines.append(_row(f'node every_sample run {k + 1}', run_case(7000.0, duration, 'node', steady=True)))
        lines.append('')
    if 'params' in cases:
        lines += ['### 1 kHz with 10 parameter sets a second', '', *HEADER]
        for k in range(repeats):
            r = run_case(1000.0, duration, 'node', params_rate=10.0)
            good, checked = _consistency(r)
            lines.append(_row(f'node run {k + 1}', r))
            lines.append(f'|  | {r.get("param_sets", 0)} sets; results matching one configuration: '
                         f'{good:,} of {checked:,} |||||||||||')
        lines.append('')
    if 'fastdds' in cases:
        lines += section_fastdds(duration, ab, repeats)
    if 'c_echo' in cases:
        lines += section_c_echo(duration, ab, repeats)
    if 'peers' in cases:
        lines += section_peers(duration, ab, repeats)
    if 'wakeup' in cases:
        lines += section_wakeup(duration, ab, repeats)
    if 'compiled' in cases:
        lines += section_compiled(duration, ab, repeats)
    if 'first' in cases:
        lines += first_sample() + ['']
    if 'poses' in cases:
        lines += section_poses(duration, repeats) + ['']
    if 'rss' in cases:
        r = run_case(1000.0, long, 'node', rss_every=10.0)
        rss = r['rss']
        lines += [f'### RSS over {long:g} s at 1 kHz', '',
                  f'Node RSS sampled every 10 s: start {rss[0]:.1f} MiB, end {rss[-1]:.1f} MiB, max '
                  f'{max(rss):.1f} MiB, growth from the first minute to the end '
                  f'{rss[-1] - rss[min(6, len(rss) - 1)]:+.1f} MiB; drops {r["drops"]:,} of {r["sent"]:,}.', '']
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 7000.0])
    parser.add_argument('--duration', type=float, default=30.0)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--long', type=float, default=600.0, help='seconds of the RSS run')
    parser.add_argument('--cases', nargs='+', default=list(CASES), choices=CASES)
    parser.add_argument('--receive', type=Path, help=argparse.SUPPRESS)   # internal: receiver process
    parser.add_argument('--idle', type=float, default=Harness.idle, help=argparse.SUPPRESS)   # internal: receiver
    parser.add_argument('--estimates', action='store_true', help=argparse.SUPPRESS)   # internal: receiver, echo
    parser.add_argument('--online', action='store_true', help=argparse.SUPPRESS)   # internal: receiver, not lean
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)   # internal: echo process
    parser.add_argument('--numba-echo', action='store_true', help=argparse.SUPPRESS)   # internal: compiled echo
    parser.add_argument('--set-params', nargs=2, type=float, help=argparse.SUPPRESS)   # internal
    parser.add_argument('--get-params', nargs=2, type=float, help=argparse.SUPPRESS)   # internal
    args = parser.parse_args(argv)
    if args.receive:
        return receive(args.receive, idle=args.idle, estimates=args.estimates, lean=not args.online)
    if args.echo:
        return echo(args.estimates)
    if args.numba_echo:
        return numba_echo(args.estimates)
    if args.set_params:
        return set_params(*args.set_params)
    if args.get_params:
        return get_params(*args.get_params)
    print('\n'.join(section_node(args.duration, tuple(args.rates), args.repeats, tuple(args.cases), args.long)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
