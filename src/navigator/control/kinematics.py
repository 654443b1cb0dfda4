"""Differential-drive kinematics: steering command <-> wheel speeds (paper, section 2).

The motor controller receives a forward speed v [m/s] and a turning rate w [rad/s] and turns
them into the angular speeds of the two drive wheels (REP-103: x forward, y left, w
counter-clockwise positive, so a left turn spins the right wheel faster)::

    v_left  = v - w * track / 2        omega_left  = v_left  / wheel_radius
    v_right = v + w * track / 2        omega_right = v_right / wheel_radius

and back::

    v = r * (omega_right + omega_left) / 2        w = r * (omega_right - omega_left) / track

Saturation keeps the commanded arc. When either wheel would exceed ``max_wheel_speed``, both
wheel speeds are multiplied by the same factor ``max_wheel_speed / max(|omega_l|, |omega_r|)``.
Because the map from (v, w) to wheel speeds is linear, scaling both wheels scales v and w by
the same factor: the curvature w / v (the path on the ground) is unchanged, and so is the sign
of each. Clipping each wheel on its own would instead straighten a fast turn, which is how a
vehicle drifts wide into an obstacle the planner meant to pass; the vehicle should rather
follow the planned arc more slowly. A pure spin (v = 0) stays a pure spin.
"""

from __future__ import annotations

import math

from navigator.config import ConfigError, VehicleParams
from navigator.types import SteeringCommand, Twist, WheelSpeeds


def _check_vehicle(vehicle: VehicleParams) -> None:
    if not (math.isfinite(vehicle.wheel_diameter) and vehicle.wheel_diameter > 0.0):
        msg = f"vehicle.wheel_diameter must be a finite number > 0, got {vehicle.wheel_diameter}"
        raise ConfigError(msg)
    if not (math.isfinite(vehicle.track) and vehicle.track > 0.0):
        msg = f"vehicle.track must be a finite number > 0, got {vehicle.track}"
        raise ConfigError(msg)
    if not (math.isfinite(vehicle.max_wheel_rpm) and vehicle.max_wheel_rpm > 0.0):
        msg = f"vehicle.max_wheel_rpm must be a finite number > 0, got {vehicle.max_wheel_rpm}"
        raise ConfigError(msg)


def saturate_wheel_speeds(wheels: WheelSpeeds, max_wheel_speed: float) -> WheelSpeeds:
    """Scale both wheel speeds by one factor so that neither exceeds ``max_wheel_speed``.

    Wheel speeds already within the limit are returned unchanged (the same object). The
    faster wheel of a saturated pair ends exactly at the limit; the ratio of the two, and
    so the curvature of the arc they drive, is kept (module docstring).

    Args:
        wheels: Wheel angular speeds [rad/s].
        max_wheel_speed: The limit [rad/s], > 0.

    Raises:
        ValueError: ``max_wheel_speed`` is not a finite positive number, or a wheel speed is
            not finite.
    """
    if not (math.isfinite(max_wheel_speed) and max_wheel_speed > 0.0):
        msg = f"max_wheel_speed must be a finite number > 0, got {max_wheel_speed}"
        raise ValueError(msg)
    if not (math.isfinite(wheels.left) and math.isfinite(wheels.right)):
        msg = f"wheel speeds must be finite, got left {wheels.left}, right {wheels.right}"
        raise ValueError(msg)
    fastest = max(abs(wheels.left), abs(wheels.right))
    if fastest <= max_wheel_speed:
        return wheels
    scale = max_wheel_speed / fastest

    def scaled(speed: float) -> float:
        # The faster wheel is set to the limit itself, since fastest * scale may round to one
        # ulp either side of it; min() keeps a nearly-as-fast wheel from rounding above it.
        magnitude = max_wheel_speed if abs(speed) == fastest else abs(speed) * scale
        return math.copysign(min(magnitude, max_wheel_speed), speed)

    return WheelSpeeds(left=scaled(wheels.left), right=scaled(wheels.right))


def wheel_speeds_from_command(
    command: SteeringCommand, vehicle: VehicleParams, *, saturate: bool = True
) -> WheelSpeeds:
    """Wheel angular speeds [rad/s] that drive the commanded arc (paper, section 2).

    Args:
        command: Forward speed [m/s] and turning rate [rad/s], left positive.
        vehicle: Wheel radius, track and ``max_wheel_speed`` of the vehicle.
        saturate: With True (the default) the result is limited to ``max_wheel_speed`` by
            :func:`saturate_wheel_speeds`, keeping the arc; with False it is the plain
            kinematic inverse, whatever its magnitude.

    Raises:
        ValueError: the command is not finite, or the vehicle geometry is not usable
            (:class:`navigator.config.ConfigError`, naming the field).
    """
    _check_vehicle(vehicle)
    if not (math.isfinite(command.speed) and math.isfinite(command.turn_rate)):
        msg = (
            f"steering command must be finite, got speed {command.speed}, "
            f"turn_rate {command.turn_rate}"
        )
        raise ValueError(msg)
    half_track_rate = 0.5 * command.turn_rate * vehicle.track
    radius = vehicle.wheel_radius
    wheels = WheelSpeeds(
        left=(command.speed - half_track_rate) / radius,
        right=(command.speed + half_track_rate) / radius,
    )
    if not saturate:
        return wheels
    return saturate_wheel_speeds(wheels, vehicle.max_wheel_speed)


def twist_from_wheel_speeds(wheels: WheelSpeeds, vehicle: VehicleParams) -> Twist:
    """Body velocity (forward speed [m/s], yaw rate [rad/s]) driven by these wheel speeds.

    Raises:
        ValueError: the vehicle geometry is not usable (names the field).
    """
    _check_vehicle(vehicle)
    radius = vehicle.wheel_radius
    return Twist(
        linear=0.5 * radius * (wheels.right + wheels.left),
        angular=radius * (wheels.right - wheels.left) / vehicle.track,
    )


def command_from_wheel_speeds(wheels: WheelSpeeds, vehicle: VehicleParams) -> SteeringCommand:
    """The steering command whose (unsaturated) wheel speeds these are; inverse kinematics.

    Raises:
        ValueError: the vehicle geometry is not usable (names the field).
    """
    twist = twist_from_wheel_speeds(wheels, vehicle)
    return SteeringCommand(speed=twist.linear, turn_rate=twist.angular)
