from __future__ import annotations

import itertools
import math

import pytest

from navigator.config import NavigatorConfig
from navigator.control.kinematics import wheel_speeds_from_command
from navigator.control.motor import MotorController
from navigator.sim.vehicle import DiffDrivePlant
from navigator.types import Pose2D, SteeringCommand

CONFIG = NavigatorConfig()


def rig() -> tuple[MotorController, DiffDrivePlant]:
    motor = MotorController(CONFIG.vehicle, CONFIG.pid, CONFIG.odometry, watchdog=0.25)
    plant = DiffDrivePlant(CONFIG.vehicle, CONFIG.pid, CONFIG.odometry, Pose2D())
    return motor, plant


def drive(motor: MotorController, plant: DiffDrivePlant, start: float, seconds: float) -> float:
    dt = CONFIG.pid.period
    steps = round(seconds / dt)
    t = start
    for k in range(steps):
        t = start + k * dt
        out = motor.step(t, plant.encoders(t))
        plant.step(dt, out.left_voltage, out.right_voltage)
    return start + steps * dt


def test_starts_tripped_and_holds_still() -> None:
    motor, plant = rig()
    drive(motor, plant, 0.0, 1.0)
    assert motor.tripped
    assert plant.pose == Pose2D()


def test_tracks_a_commanded_arc() -> None:
    motor, plant = rig()
    command = SteeringCommand(1.5, 0.5)
    t = 0.0
    for _ in range(300):  # 3 s, a fresh command every 10 ms
        motor.command(command, t)
        t = drive(motor, plant, t, CONFIG.pid.period)
    twist = plant.twist
    assert twist.linear == pytest.approx(1.5, abs=0.03)
    assert twist.angular == pytest.approx(0.5, abs=0.02)
    assert not motor.tripped


def test_saturated_command_keeps_its_arc_on_the_real_wheels() -> None:
    motor, plant = rig()
    command = SteeringCommand(2.5, 1.5)  # the outer wheel would need more than 75 rpm
    expected = wheel_speeds_from_command(command, CONFIG.vehicle)
    t = 0.0
    for _ in range(400):
        motor.command(command, t)
        t = drive(motor, plant, t, CONFIG.pid.period)
    assert max(abs(plant.left_speed), abs(plant.right_speed)) <= CONFIG.vehicle.max_wheel_speed
    assert plant.right_speed / plant.left_speed == pytest.approx(
        expected.right / expected.left, rel=0.02
    )


def test_watchdog_stops_the_wheels_after_link_loss_at_the_decel_limit() -> None:
    motor, plant = rig()
    t = 0.0
    for _ in range(300):
        motor.command(SteeringCommand(2.0, 0.0), t)
        t = drive(motor, plant, t, CONFIG.pid.period)
    last_command = t - CONFIG.pid.period
    speeds = []
    trip_time = None
    dt = CONFIG.pid.period
    for k in range(300):  # the navigation side falls silent
        now = t + k * dt
        out = motor.step(now, plant.encoders(now))
        plant.step(dt, out.left_voltage, out.right_voltage)
        if out.tripped and trip_time is None:
            trip_time = now
        speeds.append(plant.left_speed)
    assert trip_time is not None
    # tripped within the watchdog period plus one control period
    assert trip_time - last_command <= 0.25 + dt + 1e-9
    assert abs(speeds[-1]) < 0.05
    # and the wheels slow no faster than the deceleration limit allows
    decel = max(abs(b - a) / dt for a, b in itertools.pairwise(speeds))
    assert decel <= CONFIG.vehicle.max_wheel_accel * 1.001


def test_watchdog_rearms_on_a_fresh_command() -> None:
    motor, plant = rig()
    motor.command(SteeringCommand(1.0, 0.0), 0.0)
    t = drive(motor, plant, 0.0, 1.0)
    assert motor.tripped
    motor.command(SteeringCommand(1.0, 0.0), t)
    drive(motor, plant, t, 0.05)
    assert not motor.tripped


def test_bad_watchdog_is_refused() -> None:
    with pytest.raises(ValueError, match="watchdog"):
        MotorController(CONFIG.vehicle, CONFIG.pid, CONFIG.odometry, watchdog=0.0)


def test_encoder_counts_agree_with_the_kinematics() -> None:
    plant = DiffDrivePlant(CONFIG.vehicle, CONFIG.pid, CONFIG.odometry, Pose2D())
    dt = 0.01
    for _ in range(500):
        plant.step(dt, 12.0, 18.0)
    reading = plant.encoders(5.0)
    per_tick = CONFIG.vehicle.wheel_diameter * math.pi / CONFIG.odometry.ticks_per_rev
    left, right = reading.left_ticks * per_tick, reading.right_ticks * per_tick
    # heading from the counts (odometry) equals the plant's heading to one tick of quantisation
    heading = (right - left) / CONFIG.vehicle.track
    assert math.atan2(math.sin(heading), math.cos(heading)) == pytest.approx(
        plant.pose.yaw, abs=2 * per_tick / CONFIG.vehicle.track
    )
    assert reading.right_ticks > reading.left_ticks > 0
