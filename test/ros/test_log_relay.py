"""Warnings from the input threads are queued there and written by the executor thread (ros/log_relay.py)."""

from __future__ import annotations

import threading

from ros_helpers import send, start, wrench_msg

from contact_state_estimator.ros.log_relay import LogRelay


class Recorder:
    """A logger that keeps what it is asked to write, and the thread that asked."""

    def __init__(self, logger=None) -> None:
        self.lines: list[tuple[str, str, str]] = []
        self._logger = logger

    def _write(self, level: str, text: str) -> None:
        self.lines.append((level, text, threading.current_thread().name))
        if self._logger is not None:
            getattr(self._logger, level)(text)

    def warning(self, text: str) -> None:
        self._write('warning', text)

    def error(self, text: str) -> None:
        self._write('error', text)


def test_messages_are_throttled_per_reason_and_written_only_by_flush():
    recorder, woken = Recorder(), []
    relay = LogRelay(recorder, lambda: woken.append(1))
    worker = threading.Thread(target=lambda: [relay.warn('empty', 'a'), relay.warn('empty', 'b'),
                                              relay.error('error', 'c')], name='wrench input')
    worker.start()
    worker.join()
    assert recorder.lines == [] and len(woken) == 2   # queued, not written; 'b' came within a second of 'a'
    relay.flush()
    assert recorder.lines == [('warning', 'a', 'MainThread'), ('error', 'c', 'MainThread')]
    assert not relay.due('empty') and relay.due('other')
    quiet = LogRelay(None, lambda: woken.append(1))
    quiet.warn('empty', 'dropped')
    quiet.flush()
    assert len(woken) == 2


def test_a_live_nodes_input_warning_is_written_by_the_executor(ros):
    node, probe = start(ros)
    recorder = Recorder(node.get_logger())
    node._log._logger = recorder
    results = send(node, probe, [wrench_msg([0.0, -3.0, 0.0], [0.0, 0.0, 0.0], 'block', sec=1)])   # pulls: empty
    assert list(results[0].compatible) == []
    assert probe.spin_until(lambda: any('no contact situation is compatible' in text
                                        for _, text, _ in recorder.lines), 5.0)
    assert {thread for *_, thread in recorder.lines} == {threading.current_thread().name}   # the spinning one
