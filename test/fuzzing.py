"""Shared set-up of the property-based fuzz tests: example counts, a time bound, counted outcomes.

``FUZZ_EXAMPLES=N`` scales every fuzz test's number of examples by N/100
(default 100: the counts written in each test), for a longer run by hand;
``FUZZ_RANDOM=1`` draws fresh inputs (by default every run tries the same).
Run with ``-s`` to see how many inputs each test tried and how they ended.
"""

from __future__ import annotations

from collections import Counter
import os
import resource
import time
from typing import Any, Callable

from hypothesis import HealthCheck, settings

SCALE = int(os.environ.get('FUZZ_EXAMPLES', '100')) / 100
#: ``FUZZ_RANDOM=1``: fresh random inputs each run; by default the inputs are the same every run (CI).
RANDOM = os.environ.get('FUZZ_RANDOM', '') not in ('', '0')
#: Longest any one input may take, in seconds.
TIME_BOUND = 10.0
#: Most the process's peak memory may grow over a whole fuzz test, in MiB.
MEMORY_BOUND_MIB = 500


def fuzz_settings(examples: int) -> Any:
    """Hypothesis settings for a fuzz test of ``examples`` inputs (scaled), no per-example deadline."""
    return settings(max_examples=max(1, int(examples * SCALE)), deadline=None, derandomize=not RANDOM,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class Outcomes:
    """Counts how the inputs of one fuzz test ended; checks the time and memory bounds."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.counts: Counter[str] = Counter()
        self.start_peak = peak_mib()
        self.slowest = 0.0

    def run(self, action: Callable[[], Any], expected: tuple[type[BaseException], ...]) -> Any:
        """``action()``; an exception of ``expected`` is counted by its type, any other fails the test."""
        start = time.perf_counter()
        try:
            result = action()
            self.counts['accepted'] += 1
            return result
        except expected as exc:
            self.counts[type(exc).__name__] += 1
            return None
        finally:
            took = time.perf_counter() - start
            self.slowest = max(self.slowest, took)
            assert took < TIME_BOUND, f'{self.name}: one input took {took:.1f} s'

    def report(self) -> str:
        grown = peak_mib() - self.start_peak
        assert grown < MEMORY_BOUND_MIB, f'{self.name}: peak memory grew by {grown:.0f} MiB'
        total = sum(self.counts.values())
        parts = ', '.join(f'{k} {v}' for k, v in self.counts.most_common())
        line = f'{self.name}: {total} inputs ({parts}); slowest {self.slowest * 1e3:.0f} ms, peak +{grown:.0f} MiB'
        print(f'\n{line}')
        return line
