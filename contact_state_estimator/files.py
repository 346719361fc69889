"""The one file check everything shares: only regular files are opened (no FIFO, device or directory)."""

from __future__ import annotations

import os
from pathlib import Path
import stat

from .errors import InputError


def check_regular_file(path: str | Path, what: str = 'file') -> Path:
    """``path`` if it names a regular file (symlinks followed), else InputError."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise InputError(f'{path}: cannot read {what}: {exc.strerror}') from None
    if not stat.S_ISREG(mode):
        kind = 'a directory' if stat.S_ISDIR(mode) else 'a FIFO' if stat.S_ISFIFO(mode) else \
            'a device' if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else 'not a regular file'
        raise InputError(f'{path}: cannot read {what}: it is {kind}, not a regular file')
    return Path(path)
