"""The motor controller: the paper's PLC side (section 2).

It receives speed and turning-rate commands over a link, turns them into wheel-speed
setpoints with the kinematics (arc kept under saturation), limits how fast the setpoints
change (the wheels' acceleration limit), and closes one PID loop per wheel on the encoder
feedback at a fixed period (100 Hz). The interlock: a command older than the watchdog
period means the link to the navigation computer is lost; the setpoints then go to zero,
ramped at the deceleration limit, and stay there until a fresh command re-arms it.

Wheel speeds are measured from encoder count differences over one period, so the loop
sees the encoders' quantisation as a real controller does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from navigator.config import OdometryParams, PidParams, VehicleParams
from navigator.control.kinematics import wheel_speeds_from_command
from navigator.control.pid import WheelPid
from navigator.types import EncoderReading, SteeringCommand, WheelSpeeds


@dataclass(frozen=True, slots=True)
class MotorOutput:
    """One control step: motor voltages [V], the setpoints and measurements [rad/s]."""

    left_voltage: float
    right_voltage: float
    setpoint: WheelSpeeds
    measured: WheelSpeeds
    tripped: bool  # the watchdog holds the vehicle (no fresh command)


class MotorController:
    """Kinematics, setpoint ramps, two wheel PIDs and the link-loss watchdog."""

    def __init__(
        self,
        vehicle: VehicleParams,
        pid: PidParams,
        encoders: OdometryParams,
        watchdog: float = 0.25,
    ) -> None:
        """Start tripped: nothing moves until the first command arrives.

        Args:
            vehicle: wheel radius, track and the wheel speed and acceleration limits.
            pid: gains, voltage limits and the control period.
            encoders: counts per wheel revolution (the same encoders odometry reads).
            watchdog: [s] a command older than this is treated as a lost link.
        """
        if not (math.isfinite(watchdog) and watchdog > 0.0):
            msg = f"motor watchdog must be > 0 s, got {watchdog}"
            raise ValueError(msg)
        self.vehicle = vehicle
        self.period = pid.period
        self.watchdog = watchdog
        self._rad_per_tick = 2.0 * math.pi / encoders.ticks_per_rev
        self._max_step = vehicle.max_wheel_accel * pid.period
        self._pids = (WheelPid(pid), WheelPid(pid))
        self._target = WheelSpeeds(0.0, 0.0)
        self._setpoint = WheelSpeeds(0.0, 0.0)
        self._command_stamp = -math.inf
        self._last: EncoderReading | None = None
        self._tripped = True

    @property
    def tripped(self) -> bool:
        """Whether the last step ran without a fresh command (the interlock holds)."""
        return self._tripped

    def command(self, command: SteeringCommand, stamp: float) -> None:
        """A command from the link, sent at ``stamp`` [s] (the controller's clock)."""
        self._target = wheel_speeds_from_command(command, self.vehicle)
        self._command_stamp = stamp

    def step(self, now: float, encoders: EncoderReading) -> MotorOutput:
        """One control period: returns the motor voltages to apply until the next step."""
        stale = now - self._command_stamp > self.watchdog
        self._tripped = stale
        target = WheelSpeeds(0.0, 0.0) if stale else self._target
        limit = self._max_step
        previous = self._setpoint
        self._setpoint = WheelSpeeds(
            previous.left + max(-limit, min(limit, target.left - previous.left)),
            previous.right + max(-limit, min(limit, target.right - previous.right)),
        )
        measured = self._measure(encoders)
        left_pid, right_pid = self._pids
        if stale and self._setpoint == WheelSpeeds(0.0, 0.0) and measured == WheelSpeeds(0.0, 0.0):
            left_pid.reset()  # at rest and held: no integral creep from quantised counts
            right_pid.reset()
            left = right = 0.0
        else:
            left = left_pid.update(self._setpoint.left, measured.left)
            right = right_pid.update(self._setpoint.right, measured.right)
        return MotorOutput(left, right, self._setpoint, measured, stale)

    def _measure(self, reading: EncoderReading) -> WheelSpeeds:
        last, self._last = self._last, reading
        if last is None or reading.stamp <= last.stamp:
            return WheelSpeeds(0.0, 0.0)
        scale = self._rad_per_tick / (reading.stamp - last.stamp)
        return WheelSpeeds(
            (reading.left_ticks - last.left_ticks) * scale,
            (reading.right_ticks - last.right_ticks) * scale,
        )
