"""The interlock benchmark: kill a driving navigation client, measure how the wheels stop.

``navigator bench interlock`` calls :func:`run_interlock_bench` and prints
:func:`format_report`. Three processes, as on the vehicle:

1. the motor controller, ``navigator motor-controller --port 0 --plant sim`` (a free port;
   its first line says which), whose event lines give the monotonic time of each trip and
   the heartbeat value it last saw;
2. per run, a navigation client (a small Python script using :class:`~navigator.link.
   modbus.MotorLink`) that arms the controller and sends ``speed`` straight ahead at 50 Hz,
   printing each heartbeat with the monotonic time just before its write;
3. this process, which watches the controller over a read-only connection until the
   wheels are at speed, kills the client with SIGKILL, and then waits for the trip and the
   standstill.

Measured per run: the heartbeat's age when the controller zeroed the targets (the
controller's own record, input register 100: exact on its clock), the time from the
client's last heartbeat write to the trip (across processes: CLOCK_MONOTONIC is one clock
for the whole machine; the write is matched to the trip by heartbeat value and timed from
just before it was sent), the times from the trip to zero setpoints and to
standstill, the speed at the trip and the mean deceleration. The target: zero commanded
within the watchdog plus one control period, and a stop at the deceleration limit
(``vehicle.max_wheel_accel`` at the rim). Each later run re-arms the tripped controller
(mode 0 then mode 1), so the runs also exercise the re-arm.
"""

from __future__ import annotations

import os
import queue
import re
import signal
import statistics
import subprocess
import sys
import threading
import time
from typing import IO, Any

from navigator.config import NavigatorConfig
from navigator.link.modbus import MotorLink, MotorLinkError
from navigator.link.registers import DEFAULT_WATCHDOG

CLIENT_PERIOD = 0.02  # [s] the client's command rate, 50 Hz
START_TIMEOUT = 30.0  # [s] generous: a loaded 2-core machine imports numpy, OpenCV, numba
STOP_TIMEOUT = 10.0

CLIENT_SCRIPT = """
import sys, time
from navigator.link.modbus import MotorLink
from navigator.types import SteeringCommand

port, speed, period = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
link = MotorLink.connect("127.0.0.1", port, timeout=5.0)
link.arm()
command = SteeringCommand(speed, 0.0)
next_time = time.monotonic()
while True:
    # printed before the write: whichever heartbeat the controller saw last has its line
    sys.stdout.write(f"{(link.heartbeat + 1) % 65536} {time.monotonic():.6f}\\n")
    sys.stdout.flush()
    link.send(command)
    next_time += period
    time.sleep(max(0.0, next_time - time.monotonic()))
"""

_LISTENING = re.compile(r"listening on (\S+):(\d+)")
_TRIP = re.compile(r"t=(\S+) trip (\d+): heartbeat (\d+) unchanged")


class _LineReader:
    """A subprocess' stdout, line by line, on a thread (so reads can time out)."""

    def __init__(self, stream: IO[str]) -> None:
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        self._thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self._thread.start()

    def _pump(self, stream: IO[str]) -> None:
        for line in stream:
            self.lines.put(line.rstrip("\n"))

    def wait_for(self, pattern: re.Pattern[str], timeout: float) -> re.Match[str] | None:
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0.0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            self.seen.append(line)
            if match := pattern.search(line):
                return match
        return None

    def drain(self, timeout: float = 2.0) -> list[str]:
        self._thread.join(timeout)
        while True:
            try:
                self.seen.append(self.lines.get_nowait())
            except queue.Empty:
                return self.seen


def _python() -> list[str]:
    return [sys.executable, "-X", "utf8"]


def _start_controller() -> tuple[subprocess.Popen[str], _LineReader, int]:
    process = subprocess.Popen(  # noqa: S603 -- our own interpreter and module, fixed arguments
        [
            *_python(),
            "-m",
            "navigator.cli.main",
            "motor-controller",
            "--port",
            "0",
            "--plant",
            "sim",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert process.stdout is not None
    reader = _LineReader(process.stdout)
    match = reader.wait_for(_LISTENING, START_TIMEOUT)
    if match is None:
        _stop(process)
        err = process.stderr.read() if process.stderr else ""
        msg = f"motor controller did not start within {START_TIMEOUT} s: {err.strip()[-300:]}"
        raise MotorLinkError(msg)
    return process, reader, int(match.group(2))


def _stop(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _wait_until_at_speed(monitor: MotorLink, speed: float, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    steady_since: float | None = None
    while time.monotonic() < deadline:
        status = monitor.read_status()
        near = status.running and min(status.left_speed, status.right_speed) > 0.97 * speed
        if near:
            steady_since = steady_since if steady_since is not None else status.stamp
            if status.stamp - steady_since >= 0.3:
                return
        else:
            steady_since = None
        time.sleep(0.02)
    msg = f"{monitor.device}: the client's wheels did not reach {speed} m/s within {timeout} s"
    raise MotorLinkError(msg)


def _one_run(port: int, controller: _LineReader, speed: float, trips_before: int) -> dict[str, Any]:
    client = subprocess.Popen(  # noqa: S603 -- our own interpreter, fixed script
        [*_python(), "-c", CLIENT_SCRIPT, str(port), str(speed), str(CLIENT_PERIOD)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert client.stdout is not None
    client_lines = _LineReader(client.stdout)
    monitor = MotorLink.connect("127.0.0.1", port, timeout=5.0)
    try:
        _wait_until_at_speed(monitor, speed, START_TIMEOUT)
        client.send_signal(signal.SIGKILL)
        client.wait()
        writes = {
            int(fields[0]): float(fields[1])
            for fields in (line.split() for line in client_lines.drain())
        }
        deadline = time.monotonic() + STOP_TIMEOUT
        while True:
            status = monitor.read_status()
            diagnostics = monitor.read_diagnostics()
            if status.trips > trips_before and diagnostics.trip_to_standstill is not None:
                break
            if time.monotonic() > deadline:
                msg = (
                    f"{monitor.device}: no trip and standstill within {STOP_TIMEOUT} s of the kill"
                )
                raise MotorLinkError(msg)
            time.sleep(0.02)
    finally:
        monitor.close(stop=False)
        if client.poll() is None:
            client.kill()
            client.wait()
    trip = controller.wait_for(_TRIP, STOP_TIMEOUT)
    if trip is None:
        msg = "the motor controller printed no trip line"
        raise MotorLinkError(msg)
    trip_time, last_heartbeat = float(trip.group(1)), int(trip.group(3))
    write = writes.get(last_heartbeat)
    age = diagnostics.trip_heartbeat_age
    to_standstill = diagnostics.trip_to_standstill
    trip_speed = diagnostics.trip_speed_mm_s / 1000.0
    return {
        "heartbeat_age_at_trip_s": age,
        "last_write_to_trip_s": None if write is None else trip_time - write,
        "trip_to_setpoints_zero_s": diagnostics.trip_to_setpoints_zero,
        "trip_to_standstill_s": to_standstill,
        "speed_at_trip_mps": trip_speed,
        "deceleration_mps2": (
            diagnostics.trip_deceleration_mm_s2 / 1000.0
            if diagnostics.trip_deceleration_mm_s2
            else None
        ),
        "mean_deceleration_to_standstill_mps2": (
            trip_speed / to_standstill if to_standstill else None
        ),
        "setpoint_deceleration_mps2": (
            trip_speed / diagnostics.trip_to_setpoints_zero
            if diagnostics.trip_to_setpoints_zero
            else None
        ),
        "matched_last_write": write is not None,
        "trips": status.trips,
        "overruns": diagnostics.overruns,
    }


def run_interlock_bench(*, runs: int = 3, speed: float = 1.0) -> dict[str, Any]:
    """Start a controller, then ``runs`` times: drive at ``speed``, SIGKILL the client.

    Raises:
        MotorLinkError: a process did not start, or the controller did not trip or stop
            within the timeouts.
    """
    config = NavigatorConfig()
    period = config.pid.period
    watchdog = DEFAULT_WATCHDOG
    process, controller, port = _start_controller()
    try:
        results = [_one_run(port, controller, speed, trips_before=run) for run in range(runs)]
    finally:
        _stop(process)
    ages = [r["heartbeat_age_at_trip_s"] for r in results]
    writes = [r["last_write_to_trip_s"] for r in results if r["last_write_to_trip_s"] is not None]
    limit = watchdog + period
    return {
        "benchmark": "interlock: SIGKILL of a driving client -> trip -> standstill",
        "speed_mps": speed,
        "watchdog_s": watchdog,
        "period_s": period,
        "limit_s": limit,
        "deceleration_limit_mps2": config.vehicle.max_wheel_accel * config.vehicle.wheel_radius,
        "runs": results,
        "max_heartbeat_age_at_trip_s": max(ages),
        "max_last_write_to_trip_s": max(writes) if writes else None,
        "within_limit": all(a is not None and a <= limit for a in ages),
        "median_deceleration_mps2": statistics.median(
            r["deceleration_mps2"] or 0.0 for r in results
        ),
    }


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None:
        return "-"
    return str(value) if isinstance(value, int) else f"{value:.{digits}f}"


_COLUMNS = (
    # header, key, digits
    ("hb age at trip [s]", "heartbeat_age_at_trip_s", 4),
    ("last write->trip [s]", "last_write_to_trip_s", 4),
    ("trip->zero sp [s]", "trip_to_setpoints_zero_s", 4),
    ("trip->still [s]", "trip_to_standstill_s", 4),
    ("speed [m/s]", "speed_at_trip_mps", 3),
    ("decel [m/s^2]", "deceleration_mps2", 3),
    ("to still [m/s^2]", "mean_deceleration_to_standstill_mps2", 3),
    ("sp [m/s^2]", "setpoint_deceleration_mps2", 3),
    ("overruns", "overruns", 0),
)


def format_report(report: dict[str, Any]) -> str:
    """The report as a table, measured numbers beside the targets."""
    header = "run  " + "  ".join(f"{title:>{len(title)}}" for title, _, _ in _COLUMNS)
    rows = [
        f"{index:>3}  "
        + "  ".join(f"{_fmt(run[key], digits):>{len(title)}}" for title, key, digits in _COLUMNS)
        for index, run in enumerate(report["runs"], start=1)
    ]
    verdict = "within" if report["within_limit"] else "NOT within"
    limit = report["limit_s"]
    return "\n".join(
        [
            (
                f"interlock benchmark: a client drives {report['speed_mps']:.2f} m/s through "
                f"the motor controller (--plant sim) and is killed with SIGKILL; "
                f"{len(report['runs'])} runs"
            ),
            (
                f"target: wheels commanded to zero within watchdog + one period = "
                f"{report['watchdog_s']:.3f} + {report['period_s']:.3f} = {limit:.3f} s of "
                f"the last heartbeat; stop at the deceleration limit "
                f"{report['deceleration_limit_mps2']:.3f} m/s^2"
            ),
            "",
            header,
            *rows,
            "",
            (
                f"worst heartbeat age at trip {_fmt(report['max_heartbeat_age_at_trip_s'])} s "
                f"(controller's clock): {verdict} {limit:.3f} s; worst last write -> trip "
                f"{_fmt(report['max_last_write_to_trip_s'])} s (from the start of the client's "
                f"last heartbeat write to the controller's trip, one machine-wide monotonic clock)"
            ),
            (
                f"median deceleration {report['median_deceleration_mps2']:.3f} m/s^2 (limit "
                f"{report['deceleration_limit_mps2']:.3f}): the faster wheel from 90 % to 10 % "
                f"of its speed at the trip; 'to still' = speed / (trip -> both wheels within "
                f"+-1 count of rest), "
                f"'sp' = speed / (trip -> setpoints zero); overruns: control periods started "
                f"a whole period late since the controller started (a held-up event loop "
                f"slows the ramp, never speeds it)"
            ),
        ]
    )
