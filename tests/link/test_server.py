"""The motor-controller device on a simulated clock: no sockets, exact times."""

from __future__ import annotations

import itertools

import pytest

from navigator.config import NavigatorConfig
from navigator.control.interlock import InterlockState
from navigator.link.registers import (
    DIAGNOSTIC_BASE,
    Diagnostic,
    DiagnosticBlock,
    InputBlock,
    StatusBits,
    command_registers,
)
from navigator.link.server import (
    ControllerSettings,
    MotorControllerDevice,
    TickReport,
    clamp_command,
    turn_rate_limit,
)
from navigator.types import SteeringCommand

CONFIG = NavigatorConfig()
VEHICLE = CONFIG.vehicle
PERIOD = CONFIG.pid.period


class Rig:
    """A device, a client's registers, and a clock stepped by hand."""

    def __init__(self, watchdog: float = 0.25, plant: str = "sim") -> None:
        self.device = MotorControllerDevice(
            ControllerSettings(watchdog=watchdog, plant="sim" if plant == "sim" else "none"),
            start=0.0,
        )
        self.now = 0.0
        self.heartbeat = 0
        self.registers = [0, 0, 0, 0]

    def write(self, speed: float | None = None, mode: int | None = None) -> None:
        self.heartbeat += 1
        self.registers[0] = self.heartbeat
        if speed is not None:
            self.registers[1], self.registers[2] = command_registers(SteeringCommand(speed, 0.0))
        if mode is not None:
            self.registers[3] = mode
        self.device.on_write(self.now, self.registers)

    def raw_write(self, registers: list[int]) -> None:
        self.registers = list(registers)
        self.device.on_write(self.now, self.registers)

    def tick(self) -> TickReport:
        self.now = round(self.now + PERIOD, 9)
        return self.device.tick(self.now)

    def arm(self) -> None:
        self.write(0.0, 0)
        self.write(0.0, 1)


def inputs(report: TickReport) -> InputBlock:
    return InputBlock.from_registers(report.inputs)


def diagnostics(report: TickReport) -> DiagnosticBlock:
    return DiagnosticBlock.from_registers(report.diagnostics)


def test_clamp_command_by_hand() -> None:
    top = VEHICLE.max_speed  # 75 rpm on 0.33 m wheels: 2.5918 m/s
    assert top == pytest.approx(2.5918, abs=1e-4)
    assert turn_rate_limit(VEHICLE) == pytest.approx(2.0 * top / 0.8)
    assert clamp_command(SteeringCommand(1.0, 0.5), VEHICLE) == (SteeringCommand(1.0, 0.5), False)
    assert clamp_command(SteeringCommand(5.0, 0.0), VEHICLE) == (SteeringCommand(top, 0.0), True)
    assert clamp_command(SteeringCommand(-32.768, -20.0), VEHICLE) == (
        SteeringCommand(-top, -turn_rate_limit(VEHICLE)),
        True,
    )


def test_latched_at_start_and_speed_commands_ignored_until_armed() -> None:
    rig = Rig()
    rig.write(speed=1.0)  # a live heartbeat, mode register still 0: "mode 0 seen"
    report = rig.tick()
    assert report.interlock.state is InterlockState.STOP_SEEN
    assert report.command == SteeringCommand(0.0, 0.0)
    assert inputs(report).status == StatusBits.TRIPPED
    rig.write(speed=1.0, mode=1)
    report = rig.tick()
    assert report.interlock.state is InterlockState.RUNNING
    assert report.command == SteeringCommand(1.0, 0.0)
    assert inputs(report).status == StatusBits.RUNNING
    assert diagnostics(report).accepted_speed_mm_s == 1000


def test_the_two_watchdogs_agree_and_the_ramp_runs_at_the_deceleration_limit() -> None:
    rig = Rig()
    rig.arm()
    for k in range(150):  # 1.5 s at 1 m/s, a heartbeat every other period
        if k % 2 == 0:
            rig.write(speed=1.0)
        report = rig.tick()
        assert report.output.tripped == (not rig.device.interlock.live(rig.now))
    last_heartbeat = rig.device.interlock.heartbeat_stamp
    setpoints = []  # from the period before the trip on
    previous = 0.0
    trip_report = None
    for _ in range(120):  # the client falls silent
        report = rig.tick()
        stale = rig.now - last_heartbeat > 0.25
        # the motor controller's own watchdog and the interlock: the same verdict, every period
        assert report.output.tripped == stale
        assert report.interlock.tripped == stale
        if stale and trip_report is None:
            trip_report = report
            setpoints.append(previous)
        if trip_report is not None:
            setpoints.append(report.output.setpoint.left)
        previous = report.output.setpoint.left
    assert trip_report is not None
    # zeroed at the first period after the age exceeded 0.25 s: within one period of it
    age = trip_report.stamp - last_heartbeat
    assert 0.25 < age <= 0.25 + PERIOD + 1e-9
    record = diagnostics(report)
    assert record.trip_heartbeat_age == pytest.approx(age, abs=1e-6)
    # the setpoint ramp: max_wheel_accel per period, down to zero, never faster
    step = VEHICLE.max_wheel_accel * PERIOD
    drops = [a - b for a, b in itertools.pairwise(setpoints) if a > 0.0]
    assert len(drops) == 51
    assert drops[:-1] == [pytest.approx(step)] * 50  # the last step is the remainder
    assert 0.0 < drops[-1] <= step
    assert setpoints[-1] == 0.0
    assert record.trip_to_setpoints_zero is not None
    # 1 m/s is 3.03 rad/s at the wheel: 51 periods of 0.06 rad/s, the first at the trip
    assert record.trip_to_setpoints_zero == pytest.approx(50 * PERIOD, abs=1e-6)
    assert inputs(report).trips == 1


def test_wheels_reach_standstill_and_the_deceleration_is_recorded() -> None:
    rig = Rig()
    rig.arm()
    for k in range(150):
        if k % 2 == 0:
            rig.write(speed=1.0)
        rig.tick()
    for _ in range(300):
        report = rig.tick()
    record = diagnostics(report)
    assert record.trip_to_standstill is not None
    assert record.trip_speed_mm_s == pytest.approx(1000, abs=30)
    limit = VEHICLE.max_wheel_accel * VEHICLE.wheel_radius * 1000.0
    assert 0.8 * limit <= record.trip_deceleration_mm_s2 <= limit * 1.02
    # at rest the held wheel may dither by one count: +-5 mm/s over the 0.1 s window
    block = inputs(report)
    assert abs(block.left_speed_mm_s) <= 6
    assert abs(block.right_speed_mm_s) <= 6
    assert rig.device.plant is not None
    assert abs(rig.device.plant.left_speed) * VEHICLE.wheel_radius < 0.01
    # stopping took the ramp (0.5 s) and the wheels' lag behind it, not seconds of creep
    assert 0.5 <= record.trip_to_standstill <= 1.0


def test_out_of_range_registers_are_clamped_with_their_sign_and_flagged() -> None:
    rig = Rig()
    rig.arm()
    rig.raw_write([rig.heartbeat + 1, 0x8000, 0x7FFF, 1])  # -32.768 m/s, +32.767 rad/s
    report = rig.tick()
    assert report.command == SteeringCommand(-VEHICLE.max_speed, turn_rate_limit(VEHICLE))
    assert report.saturated
    assert StatusBits.SATURATED in inputs(report).status
    rig.raw_write([rig.heartbeat + 2, 0xFFFF, 0, 1])  # -1 mm/s: tiny and backwards, not +65 m/s
    report = rig.tick()
    assert report.command == SteeringCommand(-0.001, 0.0)


def test_arc_keeping_wheel_saturation_counts_as_saturated() -> None:
    rig = Rig()
    rig.arm()
    rig.write(speed=2.5)
    rig.registers[2] = 1500  # 1.5 rad/s at 2.5 m/s: the outer wheel past 75 rpm
    rig.device.on_write(rig.now, rig.registers)
    report = rig.tick()
    assert report.command == SteeringCommand(2.5, 1.5)  # within each field's limit
    assert report.saturated


def test_trip_deadline_and_no_plant() -> None:
    rig = Rig(plant="none")
    assert rig.device.trip_deadline() is None  # latched: nothing to watch
    rig.arm()
    rig.tick()
    assert rig.device.trip_deadline() == pytest.approx(rig.now - PERIOD + 0.25)
    for _ in range(100):
        rig.write(speed=1.0)
        report = rig.tick()
    block = inputs(report)
    assert (block.left_ticks, block.right_ticks) == (0, 0)  # no wheels to move
    assert StatusBits.SATURATED in block.status  # the PIDs wind to the limit


def test_diagnostic_addresses_are_where_the_block_puts_them() -> None:
    rig = Rig()
    report = rig.tick()
    assert len(report.diagnostics) == 14
    assert report.diagnostics[Diagnostic.STATE - DIAGNOSTIC_BASE] == InterlockState.LATCHED
    assert report.diagnostics[Diagnostic.TICKS - DIAGNOSTIC_BASE] == 1


def test_unknown_plant_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown plant"):
        MotorControllerDevice(ControllerSettings(plant="real"), start=0.0)  # type: ignore[arg-type]
