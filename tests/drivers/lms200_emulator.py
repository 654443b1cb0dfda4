"""A SICK LMS-200 on a pseudo-terminal, for tests (spec: ``specs/lms200-protocol.md``).

The emulator opens a pty pair (``os.openpty``) and answers on the master side what a
scanner would answer, from a thread; the code under test opens :attr:`Lms200Emulator.port`
(the slave, ``/dev/pts/N``) as a serial port, exactly as it would open ``/dev/ttyUSB0``.

What it does, per the spec:

- reads host requests with the driver's own :class:`TelegramParser` (address 0x00), sends
  NAK ``0x15`` for a request whose CRC is wrong and ACK ``0x06`` followed by the reply
  telegram for every other one;
- ``0x20``: installation mode (password ``SICK_LMS``), continuous output on (``0x24``) /
  off (``0x25``), baud changes (``0x40`` 38400, ``0x41`` 19200, ``0x42`` 9600, ``0x48``
  500000; the ``0xA0`` reply goes out at the old baud, then the emulator's baud changes),
  anything else refused with ``0x02``;
- ``0x3B``: accepts 180 deg at 1 or 0.5 deg and 100 deg at 1, 0.5 or 0.25 deg;
- ``0x30 0x01``: one ``0xB0`` scan; ``0x31``: a ``0xB1`` status reply;
- in continuous mode, ``0xB0`` telegrams at ``rate_hz`` from the ``ranges`` callable
  (scan index -> ranges in metres, ``inf`` = no return), encoded in mm or cm.

Baud. A pty carries bytes at any speed, so the baud is nominal, but the host still sets it
with termios, and termios calls on a pty master act on the slave: the emulator reads the
host's baud (:meth:`Lms200Emulator.host_baud`) and, while it differs from its own, neither
hears requests nor sends anything, as a scanner at another baud would (it would see and
send garbage). A chunk of output is sent only if the host's baud, at the time of writing,
is the baud the chunk was made at.

Fault injection (thread-safe, changeable while running): :meth:`inject` writes raw bytes
(garbage, a truncated telegram, a false STX) before the next telegram;
:attr:`corrupt_every` spoils the CRC of every k-th streamed scan; :meth:`nak_next` answers
the next n requests with NAK and nothing else; :meth:`ack_only_next` acknowledges the next
n requests and answers nothing more; :attr:`silent` makes it ignore everything and send
nothing.

Observation: :attr:`requests` lists every verified request as (command, data);
:meth:`wait_for` waits for a condition on the emulator's state without sleeping blindly.

Reuse: ``with Lms200Emulator() as emulator: Lms200(emulator.port)...`` or
``start()`` / ``stop()``.
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import struct
import termios
import threading
import time
import tty
from collections import deque
from collections.abc import Callable
from types import TracebackType

import numpy as np
import numpy.typing as npt

from navigator.drivers.lms200 import (
    ACK,
    BAUD_MODES,
    CMD_CHANGE_MODE,
    CMD_REQUEST_STATUS,
    CMD_REQUEST_VALUES,
    CMD_SET_RANGE,
    HOST_ADDRESS,
    INSTALLATION_PASSWORD,
    MODE_CONTINUOUS,
    MODE_INSTALLATION,
    MODE_STOP_CONTINUOUS,
    NAK,
    REPLY_BIT,
    SCANNER_ADDRESS,
    UNIT_MM,
    VALUES_ALL,
    ScanGeometry,
    TelegramParser,
    build_telegram,
    codes_from_ranges,
    measurements_data,
)

RangesSource = Callable[[int], npt.ArrayLike]

STATUS_OK = 0x00
STATUS_TEXT = b"LMS200;30106 emulated"
MAX_BACKLOG = 64 * 1024  # bytes queued for a host that does not read; scans past it are dropped

_BAUD_OF_SPEED = {
    getattr(termios, f"B{baud}"): baud
    for baud in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 500000)
    if hasattr(termios, f"B{baud}")
}
_BAUD_BY_MODE = {mode: baud for baud, mode in BAUD_MODES.items()}


def default_ranges(geometry: ScanGeometry) -> RangesSource:
    """A room seen from its middle: 2..6 m, a gap of no returns, moving slowly by scan."""

    def ranges(index: int) -> npt.NDArray[np.float64]:
        angles = np.linspace(0.0, math.pi, geometry.count)
        metres = 4.0 + 2.0 * np.sin(3.0 * angles + 0.01 * index)
        metres[geometry.count // 3 : geometry.count // 3 + 20] = math.inf
        return metres

    return ranges


class Lms200Emulator:
    """A scanner on a pty; see the module docstring."""

    def __init__(
        self,
        ranges: RangesSource | None = None,
        *,
        rate_hz: float = 75.0,
        baud: int = 9600,
        unit: int = UNIT_MM,
        continuous: bool = False,
        geometry: ScanGeometry | None = None,
    ) -> None:
        if baud not in BAUD_MODES:
            msg = f"the LMS-200 has no {baud} baud mode"
            raise ValueError(msg)
        self.geometry = geometry if geometry is not None else ScanGeometry()
        self._ranges = ranges
        self.rate_hz = rate_hz
        self.baud = baud
        self.unit = unit
        self.continuous = continuous
        # knobs
        self.corrupt_every = 0
        self.silent = False
        self._naks_pending = 0
        self._mute_pending = 0
        self._injections: deque[bytes] = deque()
        # observations
        self.requests: list[tuple[int, bytes]] = []
        self.scans_sent = 0
        self.corrupted_sent = 0
        self.naks_sent = 0
        self.ignored_bytes = 0
        self.dropped_scans = 0
        self.error: BaseException | None = None
        self._parser = TelegramParser(HOST_ADDRESS)
        self._output: deque[tuple[int, bytes]] = deque()  # (baud made at, bytes)
        self._backlog = 0
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)

    # -- life cycle -------------------------------------------------------------------

    def start(self) -> Lms200Emulator:
        """Start answering; returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="lms200-emulator", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the pty. Raises what the thread died of, if anything."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._master = self._slave = -1
        if self.error is not None:
            raise self.error

    def __enter__(self) -> Lms200Emulator:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.stop()

    # -- knobs and observations ---------------------------------------------------------

    def inject(self, data: bytes) -> None:
        """Write ``data`` raw before the next telegram (or at once when idle)."""
        self._injections.append(bytes(data))

    def nak_next(self, count: int) -> None:
        """Answer the next ``count`` requests with NAK only."""
        with self._lock:
            self._naks_pending = count

    def ack_only_next(self, count: int) -> None:
        """Acknowledge the next ``count`` requests but send no reply to them."""
        with self._lock:
            self._mute_pending = count

    def host_baud(self) -> int | None:
        """The baud the host has set on its end of the pty (None if not a standard rate)."""
        speed = termios.tcgetattr(self._master)[5]
        return _BAUD_OF_SPEED.get(speed)

    def commands(self) -> list[tuple[int, int | None]]:
        """(command, first data byte or None) of every request received so far."""
        with self._lock:
            return [(cmd, data[0] if data else None) for cmd, data in self.requests]

    def wait_for(self, condition: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Wait until ``condition()`` holds (checked after every event); False on timeout."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while not condition():
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    return False
                self._changed.wait(min(remaining, 0.05))
            return True

    # -- the thread -------------------------------------------------------------------

    def _run(self) -> None:
        try:
            next_scan = time.monotonic()
            scan_index = 0
            while not self._stopping.is_set():
                now = time.monotonic()
                streaming = self.continuous and not self.silent
                if streaming and now >= next_scan:
                    self._stream_scan(scan_index)
                    scan_index += 1
                    period = 1.0 / self.rate_hz
                    next_scan = max(next_scan + period, now)
                elif not streaming:
                    next_scan = now
                if self._injections and not self.silent:
                    self._send(self._injections.popleft())
                wait = max(0.0, min(next_scan - now, 0.02)) if streaming else 0.02
                writers = [self._master] if self._output else []
                readable, writable, _ = select.select([self._master], writers, [], wait)
                if readable:
                    self._receive()
                if writable or self._output:
                    self._flush()
                with self._changed:
                    self._changed.notify_all()
        except BaseException as exc:  # reported by stop(), not lost in the thread
            self.error = exc

    def _receive(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:  # EIO: no slave open (cannot happen while we hold one)
            return
        if self.silent or self.host_baud() != self.baud:
            self.ignored_bytes += len(data)
            return
        bad_before = self._parser.bad_crc
        telegrams = self._parser.feed(data)
        for _ in range(self._parser.bad_crc - bad_before):
            self._nak()
        for telegram in telegrams:
            with self._lock:
                self.requests.append((telegram.command, telegram.data))
                nak = self._naks_pending > 0
                mute = not nak and self._mute_pending > 0
                if nak:
                    self._naks_pending -= 1
                if mute:
                    self._mute_pending -= 1
            if nak:
                self._nak()
            else:
                self._send(bytes((ACK,)))
                if not mute:
                    self._answer(telegram.command, telegram.data)

    def _nak(self) -> None:
        self.naks_sent += 1
        self._send(bytes((NAK,)))

    def _reply(self, command: int, data: bytes) -> None:
        self._send(build_telegram(command | REPLY_BIT, data + bytes((STATUS_OK,)), SCANNER_ADDRESS))

    def _answer(self, command: int, data: bytes) -> None:
        if command == CMD_CHANGE_MODE:
            self._change_mode(data)
        elif command == CMD_SET_RANGE and len(data) == 4:
            range_deg, resolution = struct.unpack("<HH", data)
            try:
                self.geometry = ScanGeometry(range_deg, resolution)
                accepted = 0x01
            except ValueError:
                accepted = 0x00
            current = struct.pack("<HH", self.geometry.range_deg, self.geometry.resolution_cdeg)
            self._reply(command, bytes((accepted,)) + current)
        elif command == CMD_REQUEST_VALUES and data == bytes((VALUES_ALL,)):
            self._send(self._scan_telegram(self.scans_sent))
            self.scans_sent += 1
        elif command == CMD_REQUEST_STATUS:
            self._reply(command, STATUS_TEXT + bytes(8))
        # Anything else: acknowledged, not answered.

    def _change_mode(self, data: bytes) -> None:
        mode = data[0] if data else -1
        outcome = 0x00
        new_baud = None
        if mode == MODE_INSTALLATION:
            outcome = 0x00 if data[1:] == INSTALLATION_PASSWORD else 0x01
        elif mode == MODE_CONTINUOUS:
            self.continuous = True
        elif mode == MODE_STOP_CONTINUOUS:
            self.continuous = False
        elif mode in _BAUD_BY_MODE:
            new_baud = _BAUD_BY_MODE[mode]
        else:
            outcome = 0x02
        self._reply(CMD_CHANGE_MODE, bytes((outcome,)))
        if new_baud is not None:
            self.baud = new_baud  # after the reply: it goes out at the old baud

    def _scan_telegram(self, index: int) -> bytes:
        source = self._ranges if self._ranges is not None else default_ranges(self.geometry)
        codes = codes_from_ranges(source(index), self.unit)
        data = measurements_data(codes, self.unit, STATUS_OK)
        return build_telegram(CMD_REQUEST_VALUES | REPLY_BIT, data, SCANNER_ADDRESS)

    def _stream_scan(self, index: int) -> None:
        if self._backlog > MAX_BACKLOG:
            self.dropped_scans += 1
            return
        telegram = self._scan_telegram(index)
        self.scans_sent += 1
        if self.corrupt_every > 0 and self.scans_sent % self.corrupt_every == 0:
            telegram = telegram[:-1] + bytes((telegram[-1] ^ 0xFF,))
            self.corrupted_sent += 1
        self._send(telegram)

    def _send(self, data: bytes) -> None:
        self._output.append((self.baud, data))
        self._backlog += len(data)

    def _flush(self) -> None:
        while self._output:
            baud, data = self._output[0]
            if self.host_baud() != baud:  # the host would hear garbage: say nothing
                self._output.popleft()
                self._backlog -= len(data)
                continue
            try:
                written = os.write(self._master, data)
            except BlockingIOError:
                return
            if written < len(data):
                self._output[0] = (baud, data[written:])
                self._backlog -= written
                return
            self._output.popleft()
            self._backlog -= len(data)
