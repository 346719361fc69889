"""Command-line tools: thin ``main(argv) -> int`` wrappers over testable functions."""

from __future__ import annotations

import os
from pathlib import Path
import re
import sys
from typing import Any, Callable

from ..errors import BagError, InputError, TaskError

#: Exit codes: bad input (a file, key or value, named on standard error) ...
BAD_INPUT = 2
#: ... interrupted by SIGINT (128 + 2, as a shell reports it) ...
INTERRUPTED = 130
#: ... and the reader of standard output went away (128 + SIGPIPE).
BROKEN_PIPE = 141

#: The help of every bag tool's ``--accept-partial``.
ACCEPT_PARTIAL = ('use what can be read of a corrupt or truncated bag (skipping messages that do not decode), '
                  'with a warning that says how much is missing; without it such a bag is an error')


#: Picture formats the tools write (matplotlib picks the format from the suffix).
PICTURE_SUFFIXES = ('.png', '.pdf', '.svg')


def checked_params_file(path: str) -> dict[str, Any]:
    """A params file's values for the node; TaskError if it names a parameter the node does not know."""
    # (imported here: numpy and shapely come with them, which contact_state_ctl does without)
    from ..estimation.parameters import check_names  # noqa: PLC0415
    from ..io.paramsfile import load_params_file  # noqa: PLC0415

    values = load_params_file(path)
    check_names(values, path)
    return values


def check_output_path(path: str, option: str) -> Path:
    """``path`` if its folder exists (checked before the work that fills it), else InputError."""
    folder = Path(path).parent
    if not folder.is_dir():
        raise InputError(f'{option}: {path}: no such directory {str(folder)!r}')
    if Path(path).is_dir():
        raise InputError(f'{option}: {path} is a directory')
    return Path(path)


def check_picture_path(path: str, option: str) -> Path:
    """``path`` if it ends in a picture suffix we write and its folder exists, else InputError."""
    suffix = Path(path).suffix.lower()
    if suffix not in PICTURE_SUFFIXES:
        raise InputError(f'{option}: {path!r}: unknown picture format {suffix or "(no suffix)"!r}; use '
                         + ', '.join(PICTURE_SUFFIXES))
    return check_output_path(path, option)


def describe(doc: str | None) -> str:
    """A module docstring's first line as plain text for ``--help``: no reStructuredText quoting.

    ```contact_state_demo``: run ...`` becomes ``run ...`` (the program name is printed by argparse).
    """
    lines = (doc or '').strip().splitlines()
    first = lines[0] if lines else ''
    first = re.sub(r'^``[^`]+``:\s*', '', first)
    text = first.replace('``', '')
    return text[:1].upper() + text[1:]


def _quiet_stdout() -> None:
    """Point standard output at /dev/null, so that the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):   # no real file descriptor (a test's capture): nothing to protect
        pass


def exit_code(action: Callable[[], int]) -> int:
    """Run a tool's ``action`` and turn the ways it can fail into an exit code and one line.

    A bad task, bag, file or value prints ``error: ...`` and gives 2; SIGINT
    gives 130 without a traceback; a closed pipe on standard output (``| head``)
    ends quietly with 141.
    """
    try:
        code = action()
        sys.stdout.flush()   # a full disk or closed pipe on standard output shows here, not at exit
        return code
    except (BagError, InputError, TaskError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return BAD_INPUT
    except BrokenPipeError:
        _quiet_stdout()
        return BROKEN_PIPE
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return INTERRUPTED
    except OSError as exc:
        what = exc.strerror or str(exc) or type(exc).__name__
        where = exc.filename if exc.filename is not None else 'standard output or input'
        print(f'error: {where}: {what}', file=sys.stderr)
        return BAD_INPUT
