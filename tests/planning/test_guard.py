from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navigator.config import VehicleParams
from navigator.planning.guard import (
    GroundMarks,
    GuardParams,
    first_contact,
    guarded_command,
    sweep_poses,
)
from navigator.types import SteeringCommand, Twist

VEHICLE = VehicleParams()  # front 0.35 m ahead of the axle, rear 1.00 m behind, 0.95 m wide
PARAMS = GuardParams()


def test_point_ahead_is_reached_when_the_front_gets_there() -> None:
    points = np.array([[1.39, 0.0]])  # 1 m beyond the front and its 5 cm margin, less 1 cm
    t = first_contact(points, SteeringCommand(2.0, 0.0), VEHICLE, PARAMS)
    assert t == pytest.approx(0.5)  # 1 m at 2 m/s, on the 0.1 s grid


def test_point_beside_is_missed_going_straight_and_hit_turning_into_it() -> None:
    beside = np.array([[0.0, 0.475 + 0.10]])  # 10 cm left of the left side, level with the axle
    assert first_contact(beside, SteeringCommand(1.0, 0.0), VEHICLE, PARAMS) == math.inf
    # a spin to the right swings the left-rear corner across it
    assert first_contact(beside, SteeringCommand(0.0, -1.5), VEHICLE, PARAMS) < 1.0


def test_nothing_near_means_no_change() -> None:
    command = SteeringCommand(2.0, 0.3)
    assert guarded_command(command, np.array([[10.0, 10.0]]), VEHICLE, PARAMS, 1.5) == (
        command,
        False,
    )
    assert guarded_command(command, np.empty((0, 2)), VEHICLE, PARAMS, 1.5) == (command, False)


def test_turning_into_a_barrel_beside_is_replaced_by_a_safe_command() -> None:
    # a barrel's surface at the front-left corner, as when cutting into a bend too early
    barrel = 0.3 * np.column_stack(
        (np.cos(np.linspace(0, 2 * np.pi, 24)), np.sin(np.linspace(0, 2 * np.pi, 24)))
    )
    points = barrel + np.array([0.59, 0.85])
    command = SteeringCommand(1.0, 1.2)
    safe, changed = guarded_command(command, points, VEHICLE, PARAMS, 1.5)
    assert changed
    assert first_contact(points, safe, VEHICLE, PARAMS) == math.inf
    assert safe.turn_rate < command.turn_rate  # it turns away (or less), not into it


def test_boxed_in_stops() -> None:
    ring = 0.9 * np.column_stack(
        (np.cos(np.linspace(0, 2 * np.pi, 90)), np.sin(np.linspace(0, 2 * np.pi, 90)))
    )
    safe, changed = guarded_command(SteeringCommand(1.0, 0.5), ring, VEHICLE, PARAMS, 1.5)
    assert changed
    assert safe == SteeringCommand(0.0, 0.0)


@given(
    st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), max_size=30),
    st.floats(0.0, 2.5),
    st.floats(-1.5, 1.5),
)
def test_guarded_command_is_safe_or_a_stop(
    points: list[tuple[float, float]], speed: float, turn: float
) -> None:
    array = np.array(points, dtype=np.float64).reshape(-1, 2)
    command = SteeringCommand(speed, turn)
    safe, changed = guarded_command(command, array, VEHICLE, PARAMS, 1.5)
    assert (
        safe == SteeringCommand(0.0, 0.0) or first_contact(array, safe, VEHICLE, PARAMS) == math.inf
    )
    assert abs(safe.speed) <= speed + 1e-12
    # and it is no guard that always stops: a command that touches nothing goes through
    if first_contact(array, command, VEHICLE, PARAMS) == math.inf:
        assert not changed
        assert safe == command


def test_a_point_grazing_the_margin_does_not_freeze_the_vehicle() -> None:
    # 3 cm outside the right side, inside the 5 cm margin: driving on straight is fine;
    # spinning left swings the right-rear part of the body into it
    graze = np.array([[-0.4, -(0.475 + 0.03)]])
    assert first_contact(graze, SteeringCommand(1.5, 0.0), VEHICLE, PARAMS) == math.inf
    assert first_contact(graze, SteeringCommand(0.0, 1.0), VEHICLE, PARAMS) < 1.0


def reference_contact(points: np.ndarray, command: SteeringCommand) -> float:
    """An independent sweep over every point: pose at each step, point in the footprint?"""
    front = VEHICLE.axle_to_front + PARAMS.margin
    rear = VEHICLE.length - VEHICLE.axle_to_front + PARAMS.margin
    half = VEHICLE.width / 2 + PARAMS.margin
    for k in range(round(PARAMS.horizon / PARAMS.step) + 1):
        t = PARAMS.step * k
        theta = command.turn_rate * t
        if abs(command.turn_rate) < 1e-9:
            x, y = command.speed * t, 0.0
        else:
            r = command.speed / command.turn_rate
            x, y = r * math.sin(theta), r * (1 - math.cos(theta))
        for px, py in points:
            along = math.cos(theta) * (px - x) + math.sin(theta) * (py - y)
            across = -math.sin(theta) * (px - x) + math.cos(theta) * (py - y)
            if -rear <= along <= front and abs(across) <= half:
                return t
    return math.inf


@given(
    speed=st.floats(-2.5, 2.5),
    turn_rate=st.floats(-2.0, 2.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_sweep_agrees_with_a_point_by_point_reference(
    speed: float, turn_rate: float, seed: int
) -> None:
    # Points all around, near and far (the sweep skips those out of its reach), none within
    # the margin now (where the grazing rule applies instead).
    rng = np.random.default_rng(seed)
    points = rng.uniform(-5.0, 5.0, size=(40, 2))
    at_rest = SteeringCommand(0.0, 0.0)
    clear = np.array([reference_contact(p[None, :], at_rest) == math.inf for p in points])
    points = points[clear]
    command = SteeringCommand(speed, turn_rate)
    assert first_contact(points, command, VEHICLE, PARAMS) == reference_contact(points, command)


# --- ground marks (camera evidence remembered by the local map) -----------------------
# The default vehicle: drive wheels at (0, +-0.40), caster at (-1.00, 0); body x in
# [-1.00, 0.35], y in [-0.475, 0.475]. A mark is a 6 cm cell centre: a contact point
# touches it within 3 cm (Chebyshev: inside the cell); the body's front within 3 cm plus
# the guard's 5 cm margin.
NOTHING = np.empty((0, 2))


def on_ground(points: np.ndarray, *, body: bool = True, wide: bool = False) -> GroundMarks:
    """Marks that are paint for the wheels (with ``body`` for the front too, with ``wide``
    for the caster and the whole body too: a pothole or a box rather than a line)."""
    wide_ones = points if wide else NOTHING
    return GroundMarks(points, points if body else NOTHING, wide_ones, wide_ones)


def test_a_pothole_ahead_of_a_drive_wheel_is_reached_when_the_wheel_gets_there() -> None:
    # a mark on the left wheel's track, 1.0 m ahead of it; the front is 0.35 m ahead of
    # the axle. Against the wheel alone: at 2 m/s the contact point enters the cell after
    # (1.0 - 0.03) / 2 = 0.485 s, the 0.5 s step. With the front checked too, the front
    # (0.35 + 0.03 + 0.05 m) reaches it first: (1.0 - 0.43) / 2 = 0.285 s, the 0.3 s step.
    mark = np.array([[1.0, 0.40]])
    fast = SteeringCommand(2.0, 0.0)
    wheel_only = on_ground(mark, body=False)
    assert first_contact(NOTHING, fast, VEHICLE, PARAMS, wheel_only) == pytest.approx(0.5)
    assert first_contact(NOTHING, fast, VEHICLE, PARAMS, on_ground(mark, wide=True)) == (
        pytest.approx(0.3)
    )


def test_paint_beside_or_under_the_body_is_no_obstacle_to_it_but_still_to_a_wheel() -> None:
    # a line under the body, 0.2 m left of centre, from the axle to 0.3 m ahead: the body
    # stands over it and may drive on (no wheel runs over y = 0.2)
    line = np.column_stack((np.linspace(0.0, 0.3, 6), np.full(6, 0.2)))
    assert first_contact(NOTHING, SteeringCommand(1.0, 0.0), VEHICLE, PARAMS, on_ground(line)) == (
        math.inf
    )
    # a line beside the front half, 3 cm outside the body: a turn on the spot swings the
    # front corner over it, which the judge allows (only the wheels count for lines); the
    # drive wheels stay 0.4 m from the axle, the line's cells are 0.505 m or more from it
    beside = np.column_stack((np.linspace(-0.3, 0.3, 11), np.full(11, 0.505)))
    spin = SteeringCommand(0.0, -0.6)
    assert first_contact(NOTHING, spin, VEHICLE, PARAMS, on_ground(beside)) == math.inf
    # a mark under the body just ahead of the left wheel (0.2 m on): the wheel must not
    # roll onto it; (0.2 - 0.03) m at 1 m/s is 0.17 s, the 0.2 s step
    ahead_of_wheel = np.array([[0.2, 0.40]])
    t = first_contact(
        NOTHING, SteeringCommand(1.0, 0.0), VEHICLE, PARAMS, on_ground(ahead_of_wheel)
    )
    assert t == pytest.approx(0.2)


def test_a_wheel_beside_a_line_may_run_along_it_or_leave_it_but_not_go_onto_it() -> None:
    # a line parallel to the heading, its cells 5 cm right of the left wheel's contact
    # point (outside its 3 cm): driving straight on keeps the gap; a left turn takes the
    # left wheel away (it moves left); a right turn of 1.25 m radius (1 m/s, 0.8 rad/s)
    # swings it onto the line: the wheel's own radius is 1.25 - 0.40 = 0.85 m, so it
    # moves 5 cm right after about sqrt(2 x 0.85 x 0.05) = 0.29 m of its arc
    along = np.arange(-0.3, 1.5, 0.06)
    line = np.column_stack((along, np.full(along.size, 0.35)))
    marks = on_ground(line, body=False)
    assert first_contact(NOTHING, SteeringCommand(1.0, 0.0), VEHICLE, PARAMS, marks) == math.inf
    assert first_contact(NOTHING, SteeringCommand(1.0, 0.8), VEHICLE, PARAMS, marks) == math.inf
    assert first_contact(NOTHING, SteeringCommand(1.0, -0.8), VEHICLE, PARAMS, marks) < 1.0


def test_a_wheel_already_on_a_mark_can_still_drive_off_it() -> None:
    # the wheel stands on the mark (within half a cell); driving straight on takes it off
    on = np.array([[0.01, 0.41]])
    assert first_contact(NOTHING, SteeringCommand(1.0, 0.0), VEHICLE, PARAMS, on_ground(on)) == (
        math.inf
    )


def test_a_wheel_on_a_line_that_every_candidate_touches_escapes_slowly() -> None:
    # a line along the left wheel's own track, under it and 1.5 m on either side: every
    # candidate touches a cell of it; the escape leaves out the cells within 0.2 m of the
    # wheels and finds a slow arc that touches nothing farther out
    line = np.column_stack((np.arange(-1.5, 1.51, 0.06), np.full(51, 0.40)))
    safe, changed = guarded_command(
        SteeringCommand(1.0, 0.0), NOTHING, VEHICLE, PARAMS, 1.5, on_ground(line, body=False)
    )
    assert changed
    assert safe != SteeringCommand(0.0, 0.0)
    assert safe.turn_rate != 0.0  # straight on would run along the line, on it


def test_a_low_box_ahead_seen_only_by_the_cameras_makes_the_guard_steer_or_stop() -> None:
    # a 30 cm box 1 m ahead of the front, across the path: laser points none, marks many
    box = np.array(
        [[x, y] for x in np.arange(1.35, 1.66, 0.06) for y in np.arange(-0.2, 0.21, 0.06)]
    )
    command = SteeringCommand(2.0, 0.0)
    safe, changed = guarded_command(
        command, NOTHING, VEHICLE, PARAMS, 1.5, on_ground(box, wide=True)
    )
    assert changed
    assert first_contact(NOTHING, safe, VEHICLE, PARAMS, on_ground(box, wide=True)) == math.inf
    # and without the marks the guard would have let it through: the marks are what it saw
    assert guarded_command(command, NOTHING, VEHICLE, PARAMS, 1.5) == (command, False)


def test_a_turn_does_not_swing_the_side_into_a_low_box_but_may_over_a_line() -> None:
    # a mark 0.125 m right of the body's side beside its front: (0.30, -0.60), 0.671 m
    # from the axle at -63.4 deg. Turning right on the spot at 1 rad/s turns it about the
    # axle towards the front: it enters the body grown by the margin and half a cell
    # (x <= 0.43, |y| <= 0.555) at -55.8 deg, after 7.6 deg, 0.13 s: the 0.2 s step
    # (at 0.1 s it is at -57.7 deg, y = -0.567, still out). A box's face (wide) stops the
    # turn; a line beside the body does not (the body may cross paint), nor is it a
    # mark ahead of the front when the turn starts.
    mark = np.array([[0.30, -0.60]])
    right = SteeringCommand(0.0, -1.0)
    box = on_ground(mark, wide=True)
    line = on_ground(mark)
    assert first_contact(NOTHING, right, VEHICLE, PARAMS, box) == pytest.approx(0.2)
    assert first_contact(NOTHING, right, VEHICLE, PARAMS, line) == math.inf


def test_a_box_edge_the_side_already_overlaps_may_be_driven_along_not_into() -> None:
    # a box's edge cell at (0.0, 0.49), beside the axle: within half a cell of the body's
    # side (0.475 + 0.03 = 0.505) at t = 0, 0.015 m deep. Straight on it stays 0.015 m
    # deep until the rear passes it: no contact. Turning left on the spot at 1 rad/s turns
    # it about the axle to across = 0.49 cos(theta): 0.0175, 0.0248, 0.0369 m deep after
    # 0.1, 0.2, 0.3 s; the 0.3 s step is the first more than 1 cm deeper. Turning right
    # does the same (cos is even: the side's points 0.49 m from the axle, 0.12 m either
    # side of it, sweep through the cell); backing along it does not. As a line's cell
    # (not wide) it is no obstacle to the body.
    edge = np.array([[0.0, 0.49]])
    box = on_ground(edge, wide=True)
    for along in (SteeringCommand(1.0, 0.0), SteeringCommand(-1.0, 0.0)):
        assert first_contact(NOTHING, along, VEHICLE, PARAMS, box) == math.inf
    for spin in (SteeringCommand(0.0, 1.0), SteeringCommand(0.0, -1.0)):
        assert first_contact(NOTHING, spin, VEHICLE, PARAMS, box) == pytest.approx(0.3)
    line = on_ground(edge)
    assert first_contact(NOTHING, SteeringCommand(0.0, 1.0), VEHICLE, PARAMS, line) == math.inf


def test_the_caster_may_cross_a_line_but_not_a_pothole() -> None:
    # marks across the path 0.5 m behind the axle (under the body, between the drive
    # wheels, which are behind them already): driving on at 1 m/s the caster (1 m behind
    # the axle) reaches them after (0.5 - 0.03) m: 0.47 s, the 0.5 s step, if they are a
    # pothole's (wide); a line's cells are no obstacle to the caster
    across = np.column_stack((np.full(11, -0.5), np.linspace(-0.3, 0.3, 11)))
    on = SteeringCommand(1.0, 0.0)
    assert first_contact(NOTHING, on, VEHICLE, PARAMS, on_ground(across, wide=True)) == (
        pytest.approx(0.5)
    )
    line = on_ground(across)
    assert first_contact(NOTHING, on, VEHICLE, PARAMS, line) == math.inf


# --- the vehicle's own motion: the command meets a moving vehicle ------------------------
# The wheels' rims change speed at 6 rad/s^2 x 0.33 m = 1.98 m/s^2, after the guard's
# latency of one cycle (1 / 37.5 s = 0.0267 s) at the speeds they had.
STOP = SteeringCommand(0.0, 0.0)


def test_a_stop_from_speed_sweeps_the_stopping_distance() -> None:
    # from 2.5 m/s straight: d(t) = 2.5 x 0.0267 + 2.5 u - 0.99 u^2, u = t - 0.0267 (the
    # stop takes 2.5 / 1.98 = 1.26 s, past the 1 s horizon): d(0.1) = 0.0667 + 0.1833 -
    # 0.0053 = 0.2447 m, d(1.0) = 0.0667 + 2.4333 - 0.9378 = 1.5621 m
    poses = sweep_poses(STOP, Twist(2.5, 0.0), VEHICLE, PARAMS)
    assert poses.shape == (11, 3)
    assert poses[1, 0] == pytest.approx(0.2447, abs=2e-4)
    assert poses[-1, 0] == pytest.approx(1.5621, abs=2e-4)
    assert np.allclose(poses[:, 1:], 0.0)
    # standing still, a stop does not move; with no velocity given, the command's own arc
    assert np.allclose(sweep_poses(STOP, Twist(), VEHICLE, PARAMS), 0.0)
    assert np.allclose(sweep_poses(STOP, None, VEHICLE, PARAMS), 0.0)


def test_a_turn_from_rest_ramps_up() -> None:
    # 1 rad/s on the spot from rest: each rim to +-0.4 m/s, 0.2020 s at 1.98 m/s^2, after
    # the 0.0267 s latency: heading(1 s) = 0.2020 x 0.5 + (1 - 0.0267 - 0.2020) x 1.0
    # = 0.1010 + 0.7713 = 0.8723 rad (against 1.0 rad on the command's own arc)
    poses = sweep_poses(SteeringCommand(0.0, 1.0), Twist(), VEHICLE, PARAMS)
    assert poses[-1, 2] == pytest.approx(0.8723, abs=2e-4)
    assert np.allclose(poses[:, :2], 0.0, atol=1e-12)
    arc = sweep_poses(SteeringCommand(0.0, 1.0), None, VEHICLE, PARAMS)
    assert arc[-1, 2] == pytest.approx(1.0)


def test_a_stop_is_no_shelter_at_speed() -> None:
    # a barrel point 1.6 m ahead of the axle: the front plus the margin (0.40 m) reaches it
    # once the axle has gone 1.2 m. Stopping from 2.5 m/s: 2.5 u - 0.99 u^2 = 1.1333 at
    # u = 0.592 s, t = 0.619 s: the 0.7 s step (d(0.6) = 1.175 m, d(0.7) = 1.301 m).
    # Taken as standing (the command's arc, speed 0), the stop touched nothing.
    point = np.array([[1.6, 0.0]])
    assert first_contact(point, STOP, VEHICLE, PARAMS) == math.inf
    moving = Twist(2.5, 0.0)
    assert first_contact(point, STOP, VEHICLE, PARAMS, None, moving) == pytest.approx(0.7)
    # The guard, finding every candidate in contact at that speed, brakes: no turn of at
    # most 1.5 rad/s, ramped up at 4.95 rad/s^2 (2 x 1.98 / 0.8), takes the front's
    # 0.95 m of width off the point in time. Blind to the motion it picked a slower arc
    # as if the vehicle were at that speed already; with the motion, that arc hits.
    command = SteeringCommand(2.5, 0.0)
    safe, changed = guarded_command(command, point, VEHICLE, PARAMS, 1.5, None, moving)
    assert (safe, changed) == (STOP, True)
    blind, _ = guarded_command(command, point, VEHICLE, PARAMS, 1.5)
    assert blind.speed > 0.0
    assert first_contact(point, blind, VEHICLE, PARAMS, None, moving) < math.inf
