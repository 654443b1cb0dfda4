from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from navigator.config import LeaderParams
from navigator.planning.leader import follow_command

# turn_gain 1.5 1/s, speed_gain 1.0 1/s, follow_distance 2.0 m, max_speed 2.0 m/s
PARAMS = LeaderParams()
MAX_TURN = 1.5


def test_at_the_follow_distance_the_targets_speed_is_matched() -> None:
    command = follow_command((2.0, 0.0), (1.0, 0.0), PARAMS, MAX_TURN)
    assert command.speed == pytest.approx(1.0)
    assert command.turn_rate == 0.0


def test_farther_than_the_follow_distance_speeds_up_by_the_gain() -> None:
    # 1.0 m/s + 1.0 1/s x (2.5 - 2.0) m = 1.5 m/s
    assert follow_command((2.5, 0.0), (1.0, 0.0), PARAMS, MAX_TURN).speed == pytest.approx(1.5)
    # 1.0 + 1.0 x (4.0 - 2.0) = 3.0, clamped to max_speed 2.0
    assert follow_command((4.0, 0.0), (1.0, 0.0), PARAMS, MAX_TURN).speed == pytest.approx(2.0)


def test_nearer_than_the_follow_distance_slows_and_stops() -> None:
    # 1.0 + 1.0 x (1.6 - 2.0) = 0.6 m/s
    assert follow_command((1.6, 0.0), (1.0, 0.0), PARAMS, MAX_TURN).speed == pytest.approx(0.6)
    # a stopped target 1.5 m ahead: 0 + 1.0 x (1.5 - 2.0) < 0, clamped to 0
    assert follow_command((1.5, 0.0), (0.0, 0.0), PARAMS, MAX_TURN).speed == 0.0


def test_steers_toward_the_bearing_and_slows_by_its_cosine() -> None:
    # Target at (2, 2): bearing pi/4, distance 2 sqrt 2; at rest.
    command = follow_command((2.0, 2.0), (0.0, 0.0), PARAMS, MAX_TURN)
    assert command.turn_rate == pytest.approx(1.5 * math.pi / 4)  # 1.178 rad/s
    assert command.speed == pytest.approx((2 * math.sqrt(2) - 2.0) * math.cos(math.pi / 4))
    # Far to the right: the turning rate saturates at the vehicle's limit.
    assert follow_command((0.5, -2.0), (0.0, 0.0), PARAMS, MAX_TURN).turn_rate == -MAX_TURN


def test_only_the_targets_receding_velocity_counts() -> None:
    # Crossing in front at 1 m/s: nothing of it is along the line of sight.
    assert follow_command((2.0, 0.0), (0.0, 1.0), PARAMS, MAX_TURN).speed == 0.0
    # Coming toward the vehicle: does not make it back away or speed up.
    assert follow_command((3.0, 0.0), (-1.0, 0.0), PARAMS, MAX_TURN).speed == pytest.approx(1.0)
    # Receding at 45 deg to the line of sight: cos 45 deg of its 1 m/s.
    command = follow_command((2.0, 0.0), (math.sqrt(0.5), math.sqrt(0.5)), PARAMS, MAX_TURN)
    assert command.speed == pytest.approx(math.sqrt(0.5))


def test_a_target_behind_turns_on_the_spot() -> None:
    command = follow_command((-2.0, 0.1), (0.0, 0.0), PARAMS, MAX_TURN)
    assert command.speed == 0.0
    assert command.turn_rate == MAX_TURN


coordinate = st.floats(-8.0, 8.0)
velocity = st.floats(-3.0, 3.0)


@given(coordinate, coordinate, velocity, velocity)
def test_commands_stay_within_the_limits_and_turn_toward_the_target(
    x: float, y: float, vx: float, vy: float
) -> None:
    command = follow_command((x, y), (vx, vy), PARAMS, MAX_TURN)
    assert 0.0 <= command.speed <= PARAMS.max_speed
    assert abs(command.turn_rate) <= MAX_TURN
    assert command.turn_rate * y >= 0.0  # never away from the target's side
    # Mirror symmetry: a target on the other side gives the mirrored command.
    mirrored = follow_command((x, -y), (vx, -vy), PARAMS, MAX_TURN)
    assert mirrored.speed == pytest.approx(command.speed)
    assert mirrored.turn_rate == pytest.approx(-command.turn_rate)
