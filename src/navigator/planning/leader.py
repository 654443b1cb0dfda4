"""The follow-the-leader controller: steer toward the target, hold ``follow_distance``.

The paper (section 3.2) tracks "the predicted position of the selected target obstacle"
and says no more of how the vehicle follows it. Ours, from the target's predicted
position ``(x, y)`` in ``base_link`` (its centre) and its velocity over the ground
expressed in ``base_link``'s axes:

- bearing ``b = atan2(y, x)``, distance ``d = hypot(x, y)``;
- turning rate ``w = turn_gain * b``, clamped to ``+-max_turn_rate`` (the same law as the
  planner's steering toward an alley's centroid, section 4.3);
- speed ``v = (v_t + speed_gain * (d - follow_distance)) * max(cos b, 0)``, clamped to
  ``[0, max_speed]``, where ``v_t >= 0`` is the target's velocity along the line of sight
  (how fast it is moving away; a target moving across, or toward the vehicle, adds
  nothing). With the vehicle's speed tracking the command, the distance error decays with
  time constant ``1 / speed_gain`` while the target's own speed is matched, so at constant
  target speed the follower settles at ``follow_distance`` without a steady error. The
  factor ``cos b`` slows the vehicle while the target is far to the side (it turns toward
  it first, rather than driving past) and stops it for a target behind.
- A lost target (or none): stop.

Pure: the target comes from :mod:`navigator.perception.tracking`, mapped to ``base_link``
by the manager.
"""

from __future__ import annotations

import math

from navigator.config import LeaderParams
from navigator.types import SteeringCommand


def follow_command(
    position: tuple[float, float],
    velocity: tuple[float, float],
    params: LeaderParams,
    max_turn_rate: float,
) -> SteeringCommand:
    """The command that follows a target at ``position`` moving at ``velocity``.

    Args:
        position: [m] the target's centre in ``base_link``.
        velocity: [m/s] the target's velocity over the ground, in ``base_link``'s axes.
        params: gains, ``follow_distance`` and ``max_speed``.
        max_turn_rate: [rad/s] the vehicle's turning-rate limit.
    """
    x, y = position
    distance = math.hypot(x, y)
    if distance == 0.0:
        return SteeringCommand(0.0, 0.0)
    bearing = math.atan2(y, x)
    turn_rate = min(max(params.turn_gain * bearing, -max_turn_rate), max_turn_rate)
    receding = max((velocity[0] * x + velocity[1] * y) / distance, 0.0)
    speed = receding + params.speed_gain * (distance - params.follow_distance)
    speed *= max(math.cos(bearing), 0.0)
    speed = min(max(speed, 0.0), params.max_speed)
    return SteeringCommand(speed, turn_rate)
