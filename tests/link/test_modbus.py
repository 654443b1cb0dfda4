"""The link end to end on loopback: an in-process controller, real Modbus/TCP clients."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

import pytest
from pymodbus.client import ModbusTcpClient

from navigator.config import NavigatorConfig
from navigator.control.interlock import InterlockState
from navigator.link.modbus import MotorLink, MotorLinkError, MotorStatus
from navigator.link.registers import DiagnosticBlock, Mode
from navigator.link.server import ControllerSettings, ServerThread, turn_rate_limit
from navigator.types import SteeringCommand

VEHICLE = NavigatorConfig().vehicle
PERIOD = NavigatorConfig().pid.period
WAIT = 15.0  # [s] generous bound on every wait: a loaded 2-core machine
SLOW = 0.5  # [s] a watchdog that tolerates a stalled test thread in the sequence tests


def wait_until(
    what: str, check: Callable[[], bool], timeout: float = WAIT, poll: float = 0.01
) -> None:
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)


def settle(link: MotorLink, periods: int = 3) -> tuple[MotorStatus, DiagnosticBlock]:
    """Wait until the controller has run ``periods`` control periods since now."""
    start = link.read_diagnostics().ticks
    wait_until("control periods", lambda: link.read_diagnostics().ticks >= start + periods)
    return link.read_status(), link.read_diagnostics()


@pytest.fixture
def controller() -> Iterator[ServerThread]:
    with ServerThread(ControllerSettings(watchdog=SLOW)) as server:
        yield server


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_a_controller_that_is_not_there_is_named_in_the_error() -> None:
    port = free_port()
    with pytest.raises(MotorLinkError) as error:
        MotorLink.connect("127.0.0.1", port, timeout=2.0)
    assert str(error.value) == (
        f"127.0.0.1:{port}: no motor controller answering (connection refused)"
    )


def test_trip_and_re_arm_sequence(controller: ServerThread) -> None:
    link = MotorLink.connect("127.0.0.1", controller.port)
    try:
        status, diagnostics = settle(link)
        assert status.tripped  # latched at start, no trip counted
        assert not status.running
        assert status.trips == 0
        assert diagnostics.state == InterlockState.LATCHED

        # a live heartbeat with the mode register at its initial 0, then mode 1: armed
        link.send(SteeringCommand(0.5, 0.0))
        status, diagnostics = settle(link)
        assert diagnostics.state == InterlockState.STOP_SEEN
        assert diagnostics.accepted_speed_mm_s == 0  # speed commands ignored
        assert status.tripped
        link.set_mode(Mode.RUN)
        link.send(SteeringCommand(0.5, 0.0))
        status, diagnostics = settle(link)
        assert status.running
        assert not status.tripped
        assert diagnostics.accepted_speed_mm_s == 500

        def moving() -> bool:
            link.send(SteeringCommand(0.5, 0.0))
            return link.read_status().left_speed > 0.3

        wait_until("the wheels to move", moving, poll=0.02)

        # the navigation side falls silent: reads only, no heartbeat
        wait_until("the trip", lambda: link.read_status().trips == 1)
        status, diagnostics = settle(link)
        assert status.tripped
        assert not status.running
        assert diagnostics.state == InterlockState.LATCHED
        assert diagnostics.trip_heartbeat_age is not None
        assert SLOW < diagnostics.trip_heartbeat_age <= SLOW + PERIOD + 0.2

        # the heartbeat resumes with the mode still 1: still latched, commands ignored
        link.send(SteeringCommand(0.5, 0.0))
        status, diagnostics = settle(link)
        assert diagnostics.state == InterlockState.LATCHED
        assert status.tripped
        assert diagnostics.accepted_speed_mm_s == 0
        link.set_mode(Mode.RUN)  # mode 1 again, without the mode 0 first
        status, diagnostics = settle(link)
        assert diagnostics.state == InterlockState.LATCHED
        assert not status.running

        link.set_mode(Mode.STOP)
        status, diagnostics = settle(link)
        assert diagnostics.state == InterlockState.STOP_SEEN
        assert status.tripped  # bit 1 stays set until the run
        link.set_mode(Mode.RUN)
        link.send(SteeringCommand(0.5, 0.0))
        status, diagnostics = settle(link)
        assert diagnostics.state == InterlockState.RUNNING
        assert status.running
        assert not status.tripped
        assert status.trips == 1  # the re-arm is not a trip
        assert diagnostics.accepted_speed_mm_s == 500
    finally:
        link.close()
    assert any("trip 1" in line for line in controller.event_lines())


def test_out_of_range_commands_are_clamped_never_wrapped(controller: ServerThread) -> None:
    top_mm_s = round(VEHICLE.max_speed * 1000.0)
    turn_mrad_s = round(turn_rate_limit(VEHICLE) * 1000.0)
    # a plain pymodbus client writing raw registers: two's complement on the wire
    client = ModbusTcpClient("127.0.0.1", port=controller.port, timeout=5.0)  # connects on use
    monitor = MotorLink.connect("127.0.0.1", controller.port)
    try:
        heartbeat = client.read_holding_registers(0, count=1, device_id=1).registers[0]

        def write(speed: int, turn: int, mode: int) -> tuple[MotorStatus, DiagnosticBlock]:
            nonlocal heartbeat
            heartbeat = (heartbeat + 1) % 65536
            assert not client.write_registers(0, [heartbeat, speed, turn, mode]).isError()
            return settle(monitor)

        write(0, 0, 0)
        status, diagnostics = write(0x7FFF, 0x8000, 1)  # +32.767 m/s, -32.768 rad/s
        assert status.running
        assert diagnostics.accepted_speed_mm_s == top_mm_s
        assert diagnostics.accepted_turn_rate_mrad_s == -turn_mrad_s
        assert status.saturated
        status, diagnostics = write(0x8000, 0xFFFF, 1)  # -32.768 m/s, -0.001 rad/s
        assert diagnostics.accepted_speed_mm_s == -top_mm_s
        assert diagnostics.accepted_turn_rate_mrad_s == -1
        assert status.saturated
        status, diagnostics = write(0xFFFF, 2, 1)  # -1 mm/s: backwards and slow, not +65 m/s
        assert diagnostics.accepted_speed_mm_s == -1
        assert diagnostics.accepted_turn_rate_mrad_s == 2
    finally:
        client.write_registers(0, [(heartbeat + 1) % 65536, 0, 0, 0])
        client.close()  # type: ignore[no-untyped-call]  # unannotated in pymodbus
        monitor.close(stop=False)
    # the client saturates too: 100 m/s goes out as 32767 mm/s and arrives clamped
    with MotorLink.connect("127.0.0.1", controller.port) as link:
        link.arm()
        link.send(SteeringCommand(-100.0, 0.0))
        _, diagnostics = settle(link)
        assert diagnostics.accepted_speed_mm_s == -top_mm_s


def test_close_commands_stop(controller: ServerThread) -> None:
    monitor = MotorLink.connect("127.0.0.1", controller.port)
    link = MotorLink.connect("127.0.0.1", controller.port)
    link.arm()
    link.send(SteeringCommand(0.5, 0.0))
    status, _ = settle(monitor)
    assert status.running
    link.close()
    link.close()  # idempotent
    status, diagnostics = settle(monitor)
    assert diagnostics.state == InterlockState.STOPPED  # a stop, not a trip
    assert not status.running
    assert not status.tripped
    assert diagnostics.accepted_speed_mm_s == 0
    monitor.close(stop=False)
    with pytest.raises(MotorLinkError, match="closed link"):
        link.send(SteeringCommand(0.5, 0.0))


def test_a_controller_that_goes_away_is_named_and_stop_is_attempted() -> None:
    server = ServerThread(ControllerSettings(watchdog=SLOW)).start()
    link = MotorLink.connect("127.0.0.1", server.port, timeout=2.0)
    link.arm()
    server.stop()

    def drive_on() -> None:
        for _ in range(3):  # the first write may still find the socket's buffer open
            link.send(SteeringCommand(0.5, 0.0))

    with pytest.raises(MotorLinkError) as error:
        drive_on()
    message = str(error.value)
    assert message.startswith(f"127.0.0.1:{server.port}: send command failed")
    assert "stop not delivered" in message
    link.close()


def test_a_busy_port_is_a_clear_error(controller: ServerThread) -> None:
    with pytest.raises(MotorLinkError, match=rf"127\.0\.0\.1:{controller.port}: cannot listen"):
        ServerThread(port=controller.port).start()


CLIENT = """
import sys, time
from navigator.link.modbus import MotorLink
from navigator.types import SteeringCommand

link = MotorLink.connect("127.0.0.1", int(sys.argv[1]), timeout=5.0)
link.arm()
for k in range(10**9):  # drives until killed
    link.send(SteeringCommand(1.0, 0.0))
    if k == 10:
        print("driving", flush=True)
    time.sleep(0.02)
"""


def test_a_killed_client_process_trips_the_watchdog() -> None:
    with ServerThread(ControllerSettings()) as server:  # the spec's 0.25 s watchdog
        client = subprocess.Popen(
            [sys.executable, "-c", CLIENT, str(server.port)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        monitor = MotorLink.connect("127.0.0.1", server.port, timeout=5.0)
        try:
            assert client.stdout is not None
            assert client.stdout.readline().strip() == "driving", client.stderr
            wait_until("the wheels to move", lambda: monitor.read_status().left_speed > 0.5)
            status = monitor.read_status()
            assert status.running
            assert status.trips == 0  # a live client keeps it running
            client.send_signal(signal.SIGKILL)
            client.wait(WAIT)
            wait_until("the trip", lambda: monitor.read_status().trips == 1)
            diagnostics = monitor.read_diagnostics()
            age = diagnostics.trip_heartbeat_age
            assert age is not None
            # exact by construction on the controller's clock: after the watchdog, within
            # one period of it (the margin is for a late event loop on a loaded machine)
            assert 0.25 < age <= 0.25 + PERIOD + 0.1

            def stopped() -> bool:
                status = monitor.read_status()
                return (
                    monitor.read_diagnostics().trip_to_standstill is not None
                    and abs(status.left_speed) <= 0.006
                    and abs(status.right_speed) <= 0.006
                )

            wait_until("standstill", stopped)
            status = monitor.read_status()
            assert status.tripped
            assert not status.running
        finally:
            monitor.close(stop=False)
            if client.poll() is None:
                client.kill()
                client.wait()
            if client.stdout is not None:
                client.stdout.close()
            if client.stderr is not None:
                client.stderr.close()
        events = server.event_lines()
    assert any("trip 1" in line for line in events)
    assert any("standstill" in line for line in events)


def test_a_server_that_is_not_a_motor_controller_is_named() -> None:
    with socket.create_server(("127.0.0.1", 0)) as silent:  # accepts, never answers
        port = int(silent.getsockname()[1])
        with pytest.raises(MotorLinkError) as error:
            MotorLink.connect("127.0.0.1", port, timeout=0.5)
    assert str(error.value) == (
        f"127.0.0.1:{port}: no motor controller answering (no Modbus reply within 0.5 s)"
    )
