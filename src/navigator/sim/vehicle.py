"""The simulated vehicle: two DC gearmotors driving the wheels, a passive caster, encoders.

Motor model, per wheel (a first-order DC motor with its gearbox, the standard model with
the electrical time constant neglected)::

    d omega / dt = (K V - omega) / tau,   |d omega / dt| <= max_wheel_accel,
    |omega| <= max_wheel_speed (75 rpm: the gearmotor's rated speed)

with V the controller's voltage, K chosen so that the full 24 V would drive the unloaded
wheel 15 % past its rated speed (so the rated speed is reachable under load), and tau the
mechanical time constant. The caster is passive: it adds no constraint to a differential
drive on flat ground. The pose integrates the wheels' mean speeds over each step along the
exact arc (a constant twist over the step). Encoders count whole ticks of each wheel's
angle: the quantisation the controller and odometry see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from navigator.config import OdometryParams, PidParams, VehicleParams
from navigator.types import EncoderReading, Pose2D, Twist


@dataclass(frozen=True, slots=True)
class MotorPlantParams:
    """The gearmotors as the simulator models them."""

    time_constant: float = 0.12  # [s] mechanical, wheel + share of the vehicle's inertia
    headroom: float = 1.15  # no-load speed at full voltage / rated speed


class DiffDrivePlant:
    """Physics of the vehicle: wheel speeds, pose in the world, encoder counts."""

    def __init__(
        self,
        vehicle: VehicleParams,
        pid: PidParams,
        encoders: OdometryParams,
        start: Pose2D,
        params: MotorPlantParams | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.params = params if params is not None else MotorPlantParams()
        self.pose = start
        self.left_speed = 0.0  # [rad/s]
        self.right_speed = 0.0
        self._left_angle = 0.0  # [rad] wheel rotation since the start
        self._right_angle = 0.0
        self._gain = self.params.headroom * vehicle.max_wheel_speed / pid.output_max
        self._ticks_per_rad = encoders.ticks_per_rev / (2.0 * math.pi)

    @property
    def twist(self) -> Twist:
        """Body velocity now."""
        r, b = self.vehicle.wheel_radius, self.vehicle.track
        return Twist(
            r * (self.right_speed + self.left_speed) / 2.0,
            r * (self.right_speed - self.left_speed) / b,
        )

    def encoders(self, stamp: float) -> EncoderReading:
        """Whole encoder counts of each wheel at ``stamp``."""
        return EncoderReading(
            stamp,
            math.floor(self._left_angle * self._ticks_per_rad),
            math.floor(self._right_angle * self._ticks_per_rad),
        )

    def step(self, dt: float, left_voltage: float, right_voltage: float) -> None:
        """Advance ``dt`` seconds with these motor voltages held."""
        limit = self.vehicle.max_wheel_speed
        accel = self.vehicle.max_wheel_accel * dt
        tau = self.params.time_constant
        old_left, old_right = self.left_speed, self.right_speed
        new_left = old_left + max(
            -accel, min(accel, (self._gain * left_voltage - old_left) * dt / tau)
        )
        new_right = old_right + max(
            -accel, min(accel, (self._gain * right_voltage - old_right) * dt / tau)
        )
        self.left_speed = max(-limit, min(limit, new_left))
        self.right_speed = max(-limit, min(limit, new_right))
        mean_left = 0.5 * (old_left + self.left_speed)
        mean_right = 0.5 * (old_right + self.right_speed)
        self._left_angle += mean_left * dt
        self._right_angle += mean_right * dt
        r, b = self.vehicle.wheel_radius, self.vehicle.track
        distance = r * (mean_right + mean_left) / 2.0 * dt
        turn = r * (mean_right - mean_left) / b * dt
        self.pose = pose_after_arc(self.pose, distance, turn)


def pose_after_arc(pose: Pose2D, distance: float, turn: float) -> Pose2D:
    """The pose after driving ``distance`` [m] along an arc that turns by ``turn`` [rad]."""
    # chord = distance * sinc(turn / 2), along the mean heading: exact for a constant twist
    half = 0.5 * turn
    chord = distance if abs(half) < 1e-9 else distance * math.sin(half) / half
    heading = pose.yaw + half
    return Pose2D(
        pose.x + chord * math.cos(heading),
        pose.y + chord * math.sin(heading),
        math.atan2(math.sin(pose.yaw + turn), math.cos(pose.yaw + turn)),
    )
