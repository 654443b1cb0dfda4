"""Speed caps: limits on a command's speed, each naming why (ours; not in the paper).

A cap keeps the command's arc: speed and turning rate are scaled together, as the
manager's degraded-mode cap and the wheels' saturation do, so that a slower vehicle still
drives the path the planner chose. A cap of 0 is a stop (no turn on the spot either).

The caps that need no history (one scan is enough), :func:`history_free_caps`:

* **laser: all beams invalid**: no beam of the scan has a valid reading (NaN, error codes,
  below ``range_min``): stop. An unread scan is not an empty field;
* **laser: few valid beams**: fewer than ``laser_validity.min_valid_fraction`` of the beams
  valid: ``sparse_speed``;
* **laser: narrow field of view**: the scan leaves sectors of the planner's layout
  (-90..+90 deg) outside its first and last beam: ``narrow_fov_speed``;
* **side clearance**: the speed at which the vehicle can still stop before a lateral error
  closes the clearance beside its path (:mod:`navigator.planning.clearance`).

The Navigation Manager calls :func:`history_free_caps` each cycle with the points it
remembers; ``decide`` with the scan's own returns (:mod:`navigator.pipeline`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from navigator.config import NavigatorConfig
from navigator.fusion.vfh import LaserHistogram
from navigator.planning.clearance import clearance_limit
from navigator.types import FloatArray, SteeringCommand


@dataclass(frozen=True, slots=True)
class SpeedCap:
    """A limit on speed [m/s] (0: stop) and one line saying why, naming the cap."""

    limit: float
    reason: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.limit) and self.limit >= 0.0):
            msg = f"a speed cap must be finite and >= 0 m/s, got {self.limit!r} ({self.reason})"
            raise ValueError(msg)


def capped(
    command: SteeringCommand, caps: Iterable[SpeedCap]
) -> tuple[SteeringCommand, tuple[str, ...]]:
    """``command`` under the lowest of ``caps``, with the arc kept; and every cap's reason.

    Every cap given is named, in order: a cap is a condition in force, whether or not the
    command was already slower. The lowest limit applies: a command faster than it (either
    way: a reverse speed counts by its size) is scaled down, speed and turning rate alike;
    a limit of 0 stops the vehicle, turning on the spot included.
    """
    caps = tuple(caps)
    if not caps:
        return command, ()
    limit = min(cap.limit for cap in caps)
    reasons = tuple(cap.reason for cap in caps)
    if limit == 0.0:
        return SteeringCommand(0.0, 0.0), reasons
    speed = abs(command.speed)
    if speed > limit:
        scale = limit / speed
        command = SteeringCommand(command.speed * scale, command.turn_rate * scale)
    return command, reasons


def laser_caps(laser: LaserHistogram, config: NavigatorConfig) -> tuple[SpeedCap, ...]:
    """The caps of one scan's validity and field of view (module docstring)."""
    params = config.laser_validity
    if laser.valid_fraction == 0.0:
        return (SpeedCap(0.0, "laser: all beams invalid: stop"),)
    caps: list[SpeedCap] = []
    if laser.valid_fraction < params.min_valid_fraction:
        caps.append(
            SpeedCap(
                params.sparse_speed,
                f"laser: {laser.valid_fraction:.0%} valid beams (fewer than "
                f"{params.min_valid_fraction:.0%}): speed capped to {params.sparse_speed:.2f} m/s",
            )
        )
    if laser.narrow:
        low, high = (math.degrees(angle) for angle in laser.field_of_view)
        centres = laser.histogram.centres
        first, last = math.degrees(centres[0]), math.degrees(centres[-1])
        caps.append(
            SpeedCap(
                params.narrow_fov_speed,
                f"laser: field of view {low:+.0f}..{high:+.0f} deg, narrower than the planner's "
                f"{first:+.0f}..{last:+.0f} deg: speed capped to {params.narrow_fov_speed:.2f} m/s",
            )
        )
    return tuple(caps)


def clearance_cap(
    command: SteeringCommand, points_base: FloatArray, config: NavigatorConfig
) -> SpeedCap | None:
    """The side-clearance cap of ``command`` among ``points_base``; None when it does not bind."""
    limit = clearance_limit(points_base, command, config.vehicle, config.clearance)
    if limit.speed >= abs(command.speed):
        return None
    return SpeedCap(
        limit.speed,
        f"side clearance {limit.clearance:.2f} m within the stopping distance: "
        f"speed capped to {limit.speed:.2f} m/s",
    )


def history_free_caps(
    laser: LaserHistogram,
    command: SteeringCommand,
    points_base: FloatArray,
    config: NavigatorConfig,
) -> tuple[SpeedCap, ...]:
    """Every cap of one cycle that needs no history (module docstring), for ``command``.

    Args:
        laser: the cycle's laser histogram (validity, field of view).
        command: the planner's command, before any cap.
        points_base: (n, 2) obstacle points in ``base_link`` for the side clearance: the
            scan's returns, or everything the local map remembers.
        config: the laser validity, clearance and vehicle parameters.
    """
    caps = laser_caps(laser, config)
    if caps and caps[0].limit == 0.0:
        return caps  # a stop: no clearance to weigh
    side = clearance_cap(command, points_base, config)
    return caps if side is None else (*caps, side)
