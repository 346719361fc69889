"""The console script's signal handling, in process: what the unraisable hook keeps quiet and what it prints."""

from __future__ import annotations

import gc
import sys
from types import SimpleNamespace

import pytest

from contact_state_estimator.ros import entry


class _HalfBuilt:
    """Like llvmlite's ObjectRef cut short in its __init__: its __del__ deletes what __init__ never set."""

    def __init__(self) -> None:
        pass

    def __del__(self) -> None:
        del self.pointer   # AttributeError, raised where no one can catch it


@pytest.fixture()
def hook(monkeypatch):
    printed: list = []
    monkeypatch.setattr(entry, '_received', [])
    monkeypatch.setattr(sys, 'unraisablehook', entry._quiet_stops(printed.append))
    return printed


def test_before_a_signal_an_unraisable_error_is_printed(hook):
    _HalfBuilt()
    gc.collect()
    assert [type(u.exc_value) for u in hook] == [AttributeError]


def test_a_swallowed_stop_is_not_printed(hook):
    sys.unraisablehook(SimpleNamespace(exc_value=entry.Stopped(2)))
    assert hook == []


def test_after_a_signal_the_debris_of_an_interrupted_object_is_not_printed(hook):
    entry._received.append(2)
    _HalfBuilt()
    gc.collect()
    assert hook == []


def test_the_end_flushes_and_exits_with_the_code_without_finalization():
    """entry._end: what was printed (not yet flushed) comes out, the exit code is the node's, and nothing of
    the interpreter's finalization runs (an atexit handler, a __del__ at teardown): the final collection that
    took seconds on a loaded machine, where the HARD_EXIT timer cannot run."""
    import subprocess
    script = ('import atexit, sys\n'
              'from contact_state_estimator.ros import entry\n'
              'class Late:\n'
              '    def __del__(self): print("finalized")\n'
              'keep = Late()\n'
              'atexit.register(lambda: print("atexit ran"))\n'
              'print("said", end=""); sys.stderr.write("warned")\n'
              'entry._end(3)\n'
              'print("after")\n')
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 3
    assert done.stdout == 'said' and done.stderr == 'warned'
