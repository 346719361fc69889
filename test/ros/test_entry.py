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
