"""A request to the kernel to keep the CPUs' wake-up from idle short, held while the node runs.

At 1 kHz the node sleeps about 0.7 ms between messages.  On this project's
machines (a VM whose idle driver halts the virtual CPU) the code that runs
after such a sleep is 2-4 times slower than the same code run warm, and that
wake-up cost, not the arithmetic, is most of the node's CPU per message.
Linux's PM QoS interface lets a process cap the exit latency of the idle
states the CPUs may enter: write a 32-bit number of microseconds to
``/dev/cpu_dma_latency`` and keep the file open; the request ends when it is
closed (or the process dies).  0 keeps idle CPUs polling.  The request is
system-wide and costs power (idle CPUs spin), so the node makes it only when
the parameter ``realtime.cpu_wakeup_latency_us`` asks for it.

Opening the device needs write permission on it (root, or a udev rule that
gives the node's group access).
"""

from __future__ import annotations

import os
import struct
from typing import BinaryIO

#: Linux's PM QoS CPU latency device.
DEVICE = '/dev/cpu_dma_latency'
#: The node's parameter that asks for a request.
PARAMETER = 'realtime.cpu_wakeup_latency_us'
#: The parameter's value for "make no request".
NO_REQUEST = -1


class CpuLatencyRequest:
    """One PM QoS CPU latency request: made by :meth:`hold`, kept until :meth:`release`."""

    def __init__(self, device: str | None = None) -> None:
        self.device = device or DEVICE   #: (the module's DEVICE at construction: tests point it elsewhere)
        self._file: BinaryIO | None = None   # a file object: closed (the request ended) if dropped unreleased
        self.value = NO_REQUEST    #: the microseconds held, or NO_REQUEST
        self.failure = ''          #: why the last :meth:`hold` failed ('' after a success)

    @property
    def held(self) -> bool:
        """Whether a request is in force."""
        return self._file is not None

    def hold(self, microseconds: int) -> None:
        """Request ``microseconds`` (>= 0) as the longest wake-up, replacing any earlier request; or OSError.

        On failure nothing is held (an earlier request of this object is released), and
        :attr:`failure` says why.
        """
        if microseconds < 0:
            raise ValueError(f'a CPU wake-up latency is >= 0 us, got {microseconds}')
        try:
            if self._file is None:
                self._file = open(os.open(self.device, os.O_WRONLY | os.O_CLOEXEC), 'wb', buffering=0)
            self._file.write(struct.pack('=i', microseconds))
        except OSError as exc:
            self.release()
            self.failure = failure_text(microseconds, exc, self.device)
            raise
        self.value, self.failure = microseconds, ''

    def release(self) -> None:
        """End the request (once; later calls do nothing)."""
        file, self._file = self._file, None
        self.value = NO_REQUEST
        if file is not None:
            file.close()

    def describe(self) -> str:
        """The state in words, for diagnostics."""
        if self.held:
            return f'{self.value} us requested ({self.device})'
        return f'no request ({self.failure})' if self.failure else 'no request'


def in_force(device: str | None = None) -> int:
    """The latency the kernel currently enforces, over every process's request, in us (or OSError)."""
    with open(device or DEVICE, 'rb') as f:
        value: int = struct.unpack('=i', f.read(4))[0]
    return value


def failure_text(microseconds: int, exc: OSError, device: str) -> str:
    """Why a request could not be made, and what to do about it."""
    hint = (' (it needs write access: run as root, or give the node\'s group access with a udev rule)'
            if isinstance(exc, PermissionError) else '')
    return (f'{PARAMETER}: cannot request {microseconds} us on {device}: '
            f'{exc.strerror or exc}{hint}')
