"""Bounded, checked reading (and failure-naming writing) of the tools' text files.

- Only regular files are opened (after following symlinks): a FIFO, a
  device such as ``/dev/zero`` or a directory is refused before any read.
- Lines are read with a length bound, so input without newlines cannot
  exhaust memory; standard input gets the same bound.
- Text must be UTF-8; a byte-order mark is dropped.
- CSV errors (a field over the csv module's limit, a stray quote) name the
  file and line.

Every problem is an :class:`~contact_state_estimator.errors.InputError`.
"""

from __future__ import annotations

from contextlib import contextmanager
import csv
from pathlib import Path
import sys
from typing import Iterator, TextIO

from ..errors import InputError
from ..files import check_regular_file

#: Longest accepted line, in characters.
MAX_LINE = 1 << 20


@contextmanager
def open_text(path: str | None, what: str = 'input') -> Iterator[tuple[TextIO, str]]:
    """(handle, name) of ``path``, or of standard input when ``path`` is None or '-'."""
    if path is None or path == '-':
        yield sys.stdin, '<stdin>'
        return
    check_regular_file(path, what)
    try:
        handle = open(path, encoding='utf-8-sig', newline='')
    except OSError as exc:
        raise InputError(f'{path}: cannot read {what}: {exc.strerror}') from None
    with handle:
        yield handle, str(path)


def bounded_lines(handle: TextIO, source: str, max_line: int = MAX_LINE) -> Iterator[str]:
    """The lines of ``handle``, each at most ``max_line`` characters; the first without a BOM."""
    number = 0
    while True:
        try:
            line = handle.readline(max_line + 1)
        except UnicodeDecodeError as exc:
            raise InputError(f'{source}: line {number + 1}: not UTF-8 text ({exc.reason} at byte '
                             f'{exc.start} of the chunk)') from None
        except OSError as exc:
            raise InputError(f'{source}: read failed: {exc.strerror or exc}') from None
        if not line:
            return
        number += 1
        if len(line) > max_line:
            raise InputError(f'{source}: line {number} is longer than {max_line} characters '
                             '(not a text file, or no line breaks)')
        if number == 1:
            line = line.removeprefix('\ufeff')
        yield line


def csv_records(handle: TextIO, source: str) -> tuple[list[str], Iterator[tuple[int, dict[str, str | None]]]]:
    """(header, rows with the line each ends on) of a CSV; errors become InputError."""
    reader = csv.DictReader(bounded_lines(handle, source))
    try:
        header = [name.strip() for name in (reader.fieldnames or [])]
    except csv.Error as exc:
        raise InputError(f'{source}: line {reader.line_num}: {exc}') from None
    reader.fieldnames = header

    def rows() -> Iterator[tuple[int, dict[str, str | None]]]:
        try:
            for row in reader:
                yield reader.line_num, row
        except csv.Error as exc:
            raise InputError(f'{source}: line {reader.line_num}: {exc}') from None

    return header, rows()


def write_text(path: str | Path, text: str, what: str = 'output') -> None:
    """Write ``text`` to ``path``; a failure names the file (InputError)."""
    try:
        with open(path, 'w', encoding='utf-8') as handle:
            handle.write(text)
    except OSError as exc:
        raise InputError(f'{path}: cannot write {what}: {exc.strerror or exc}') from None


@contextmanager
def open_output(path: str | None, what: str = 'output', newline: str | None = None) -> Iterator[TextIO]:
    """A handle on ``path`` (standard output when None); write failures name the file (InputError)."""
    if path is None:
        yield sys.stdout
        return
    try:
        handle = open(path, 'w', encoding='utf-8', newline=newline)
    except OSError as exc:
        raise InputError(f'{path}: cannot write {what}: {exc.strerror or exc}') from None
    try:
        with handle:
            yield handle
    except OSError as exc:
        if isinstance(exc, BrokenPipeError) or exc.filename is not None:
            raise
        raise InputError(f'{path}: cannot write {what}: {exc.strerror or exc}') from None
