"""Command-line tools: thin ``main(argv) -> int`` wrappers over testable functions."""

from __future__ import annotations

import sys
from typing import Callable

from ..errors import BagError, InputError, TaskError


def exit_code(action: Callable[[], int]) -> int:
    """Run a tool's ``action``; a bad task, bag or file prints ``error: ...`` and gives 2."""
    try:
        return action()
    except (BagError, InputError, TaskError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'error: {exc.filename}: {exc.strerror}', file=sys.stderr)
        return 2
