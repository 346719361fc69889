"""The single-sample path's inner loops, compiled by numba when it is installed.

numba is optional.  Without it (or when it fails to load, or when the
environment variable ``CONTACT_STATE_ESTIMATOR_COMPILED`` is ``off``), the
same tests run as numpy calls, with the same results: :func:`loops` returns
None and the callers keep their numpy path.  Compiled, one call replaces a
handful of numpy calls, which matters on the node's per-message path at
1 kHz (see the README's Performance section).

The loops are compiled once per process, on first use, for fixed signatures
(about 2 s the first time; numba's on-disk cache, beside this package
or in the user's cache directory, makes later starts load them in tens of
milliseconds).  Nothing here imports rclpy.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
import os
import sys
import threading
from types import FunctionType
from typing import Any, Callable
import warnings

from . import inner_loops as _source

ENV = 'CONTACT_STATE_ESTIMATOR_COMPILED'   #: 'off' (or 0, false, no): keep the numpy path
OFF = ('off', '0', 'false', 'no')


@dataclass(frozen=True)
class Loops:
    """The compiled loops (the signatures of :mod:`.inner_loops`)."""

    separating_axis_flags: Callable[..., Any]
    tracker_step: Callable[..., Any]
    sample_step: Callable[..., Any]
    version: str   #: numba's
    convex_overlap: Callable[..., Any] | None = None   #: the configuration test's overlap of convex parts


_lock = threading.Lock()
_loaded: tuple[Loops | None, str] | None = None   #: (loops or None, what is in use and why)


def _signatures(numba: Any) -> tuple[Any, Any, Any]:
    types = numba.types
    f8_1d = types.Array(types.float64, 1, 'C', readonly=True)
    f8_2d = types.Array(types.float64, 2, 'C', readonly=True)
    i8_1d = types.Array(types.int64, 1, 'C', readonly=True)
    b1_1d = types.Array(types.boolean, 1, 'C', readonly=True)
    b1_2d = types.Array(types.boolean, 2, 'C', readonly=True)
    f8, i8 = types.float64, types.int64
    flags = types.Array(types.boolean, 1, 'C')(f8_2d, i8_1d, i8_1d, i8_1d, i8_1d, f8, f8, f8)
    # belief, move, explain, proper, rate, prior, fused, dt, weight, outlier, underflow, tie, outside, run,
    # current, hold
    step = types.Tuple((i8, types.Array(types.float64, 1, 'C'), i8))(
        f8_1d, f8_2d, f8_2d, b1_2d, f8_1d, f8_1d, b1_1d, f8, f8, f8, f8, f8, i8, i8, i8, f8)
    one = types.Tuple((types.Array(types.boolean, 1, 'C'), types.Array(types.boolean, 1, 'C'), i8,
                       types.Array(types.float64, 1, 'C'), i8))(
        f8_2d, i8_1d, i8_1d, i8_1d, i8_1d, f8, f8, f8, types.boolean, b1_1d, types.boolean,
        f8_1d, f8_2d, f8_2d, b1_2d, f8_1d, f8_1d, f8, f8, f8, f8, f8, i8, i8, i8, f8)
    return flags, step, one


def _overlap_signature(numba: Any) -> Any:
    types = numba.types
    f8_1d = types.Array(types.float64, 1, 'C')
    return types.Tuple((f8_1d, f8_1d))(types.Array(types.float64, 2, 'C', readonly=True),
                                       types.Array(types.float64, 3, 'C', readonly=True))


def _cell_signature(numba: Any) -> Any:
    types = numba.types
    f8_2d = types.Array(types.float64, 2, 'C', readonly=True)
    i8_1d = types.Array(types.int64, 1, 'C', readonly=True)
    f8, i8 = types.float64, types.int64
    # kinds, points, starts, ends, rows, k, rho, phi, cx, cy, parts, part_start, clip, clearance, tol, parallel,
    # grid size, bisections, slide samples
    return types.boolean(i8_1d, f8_2d, f8_2d, f8_2d, i8_1d, i8, f8, f8, f8, f8, f8_2d, i8_1d, f8_2d, f8, f8, f8,
                         i8, i8, i8)


def _calling(function: Any, **compiled: Any) -> Any:
    """``function`` with the names in ``compiled`` bound to those compiled functions (numba calls only those)."""
    names = {**function.__globals__, **compiled}
    twin = FunctionType(function.__code__, names, function.__name__, function.__defaults__, function.__closure__)
    twin.__qualname__, twin.__module__, twin.__doc__ = function.__qualname__, function.__module__, function.__doc__
    return twin


def _compile(numba: Any, function: Any, signature: Any) -> Any:
    try:
        return numba.njit(signature, cache=True)(function)
    except RuntimeError:   # no writable cache directory: compile for this process only
        return numba.njit(signature)(function)


#: The sources of every compiled function: numba's cache checks only the file a function is in, not the files of
#: the functions it calls, so its cache is cleared when any of these changes (:func:`clear_stale_cache`).
SOURCES = ('compiled/inner_loops.py', 'compiled/message_path.py', 'compiled/cell_solve.py', 'ros/compiled_input.py')


def clear_stale_cache() -> None:
    """Remove numba's cached machine code of this package when any compiled source changed since it was made.

    A compiled loop that calls a function of another file (the input loop calls the message path, which
    calls the inner loops) would else keep the old callee's code after an update.  Best effort: a cache
    folder that cannot be written is left alone.
    """
    import hashlib
    from pathlib import Path

    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in SOURCES:
        try:
            digest.update((package / name).read_bytes())
        except OSError:
            return
    folders = [package / 'compiled' / '__pycache__', package / 'ros' / '__pycache__']
    stamp = folders[0] / 'compiled_sources.sha256'
    try:
        if stamp.read_text() == digest.hexdigest():
            return
    except OSError:
        pass
    try:
        for folder in folders:
            for cached in list(folder.glob('*.nbi')) + list(folder.glob('*.nbc')):
                cached.unlink()
        folders[0].mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass


#: What numba's BLAS probe imports (:func:`_without_blas_probe`).
BLAS_PROBE = 'scipy.linalg.cython_blas'


@contextmanager
def _without_blas_probe() -> Iterator[None]:
    """Load or compile with numba, without the probe for BLAS that would import scipy.linalg.

    numba's first use imports ``numba.np.arraymath``, which looks for BLAS once by importing
    :data:`BLAS_PROBE`: where scipy is installed (a test dependency of this package, not a run one)
    that import took 0.3-0.5 s of every process's start.  None of the loops uses BLAS (no dot product,
    no ``@``, no linear algebra), so while they load, the probe finds the module absent, as it does
    where scipy is not installed.  numba then keeps its BLAS-free inner product for ``np.correlate``
    and ``np.convolve``, the only use of the probe's answer; a later compilation that needs BLAS
    imports it then, as always, and so does any later ``import scipy.linalg``.  Nothing changes
    where numba or the probed module was imported already.
    """
    if BLAS_PROBE in sys.modules or 'numba.np.arraymath' in sys.modules:
        yield
        return
    sys.modules[BLAS_PROBE] = None   # type: ignore[assignment]  # (an import of it raises ImportError)
    try:
        yield
    finally:
        if BLAS_PROBE in sys.modules and sys.modules[BLAS_PROBE] is None:
            del sys.modules[BLAS_PROBE]


def _load() -> tuple[Loops | None, str]:
    if os.environ.get(ENV, '').strip().lower() in OFF:
        return None, f'numpy ({ENV}={os.environ[ENV]})'
    clear_stale_cache()
    try:
        import numba
    except Exception as exc:  # noqa: BLE001 - ImportError, or numba refusing this numpy version
        return None, f'numpy (numba not available: {exc})'
    try:
        with _without_blas_probe():
            return _compile_all(numba)
    except Exception as exc:  # noqa: BLE001 - any compiler failure leaves the numpy path working
        return None, f'numpy (numba {getattr(numba, "__version__", "?")} failed to compile: {exc})'


def _compile_all(numba: Any) -> tuple[Loops, str]:
    """Every loop of :class:`Loops`, compiled or loaded from numba's cache; and the status that says so."""
    flags, step, one = _signatures(numba)
    flags_loop = _compile(numba, _source.separating_axis_flags, flags)
    step_loop = _compile(numba, _source.tracker_step, step)
    both = _calling(_source.sample_step, separating_axis_flags=flags_loop, tracker_step=step_loop)
    overlap = _calling(_source.convex_overlap, clipped_area=numba.njit(cache=True)(_source.clipped_area))
    loaded = Loops(flags_loop, step_loop, _compile(numba, both, one), str(numba.__version__),
                   _compile(numba, overlap, _overlap_signature(numba)))
    return loaded, f'compiled (numba {loaded.version})'


def loops() -> Loops | None:
    """The compiled loops, or None: use numpy (the reason is in :func:`status`)."""
    global _loaded
    if _loaded is None:
        with _lock:
            if _loaded is None:
                _loaded = _load()
    return _loaded[0]


_cell_lock = threading.Lock()
_cell: list[Callable[..., Any] | None] | None = None   #: [the compiled cell test, or None], once looked for


def cell_loop() -> Callable[..., Any] | None:
    """The compiled configuration test of a pose cell (:func:`.cell_solve.clear_pose_exists`), or None: use numpy.

    Compiled on first use, apart from :func:`loops` (10-20 s without numba's cache, about 0.04 s from
    it): only a node that gets poses needs it, and it is first asked for on the cell worker's thread.
    None where :func:`loops` is (numba off or missing) or where it fails to compile.
    """
    global _cell
    if _cell is None:
        available = loops() is not None   # (before the lock: loops() takes its own)
        with _cell_lock:
            if _cell is None:
                found: Callable[..., Any] | None = None
                if available:
                    try:
                        import numba

                        from . import cell_solve as source

                        found = source.compile_with(numba.njit, _cell_signature(numba))
                    except Exception as exc:  # noqa: BLE001 - any compiler failure leaves the numpy solver working
                        found = None
                        warnings.warn(f'the compiled configuration test failed to build, numpy solves the cells: '
                                      f'{exc}', RuntimeWarning, stacklevel=2)
                _cell = [found]
    return _cell[0]


def status() -> str:
    """What the inner loops run as, e.g. ``compiled (numba 0.68.1)`` or ``numpy (<why>)``."""
    loops()
    assert _loaded is not None
    return _loaded[1]


def reset() -> None:
    """Forget what was loaded: the next :func:`loops` and :func:`cell_loop` look again (tests, after ENV)."""
    global _loaded, _cell
    with _lock:
        _loaded = None
    with _cell_lock:
        _cell = None
