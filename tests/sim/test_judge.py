from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np
import pytest

from navigator.config import VehicleParams
from navigator.sim.builtin import builtin_course
from navigator.sim.course import Barrel, Box, Course, Leader, Obstacle, Pothole, Wall
from navigator.sim.judge import Judge, JudgeParams, Outcome
from navigator.sim.shapes import Footprint, RouteTrack
from navigator.types import Pose2D

DT = 0.01  # a 100 Hz physics step
LINES = (((0.0, 1.5), (30.0, 1.5)), ((0.0, -1.5), (30.0, -1.5)))


def lane(
    obstacles: Sequence[Obstacle] = (),
    potholes: Sequence[Pothole] = (),
    *,
    lines: tuple[tuple[tuple[float, float], ...], ...] = LINES,
    time_limit: float = 300.0,
    leader: Leader | None = None,
) -> Course:
    """A 30 m straight lane along +x, lines at y = +-1.5 m, start at the origin."""
    return Course(
        name="test",
        route=((0.0, 0.0), (30.0, 0.0)),
        start=Pose2D(),
        lines=lines,
        obstacles=tuple(obstacles),
        potholes=tuple(potholes),
        time_limit=time_limit,
        leader=leader,
    )


def drive(
    judge: Judge, path: Callable[[float], Pose2D], until: float = 400.0
) -> tuple[Outcome | None, float, Pose2D]:
    """Step the judge along ``path(t)`` at 100 Hz; return the outcome, its time and pose."""
    steps = round(until / DT)
    pose = path(0.0)
    for n in range(1, steps + 1):
        t = n * DT
        pose = path(t)
        outcome = judge.step(t, pose)
        if outcome is not None:
            return outcome, t, pose
    return None, steps * DT, pose


def along_x(speed: float, y: float = 0.0, x0: float = 0.0) -> Callable[[float], Pose2D]:
    return lambda t: Pose2D(x0 + speed * t, y, 0.0)


def test_footprint_geometry_comes_from_the_vehicle() -> None:
    footprint = Footprint.of(VehicleParams())
    assert footprint.front == pytest.approx(0.35)
    assert footprint.rear == pytest.approx(-1.0)
    assert footprint.half_width == pytest.approx(0.475)
    judge = Judge(lane())
    left, right, caster = judge.wheel_points(Pose2D(1.0, 2.0, math.pi / 2))
    assert left == pytest.approx((0.6, 2.0))
    assert right == pytest.approx((1.4, 2.0))
    assert caster == pytest.approx((1.0, 1.0))


def test_driving_into_a_barrel_is_a_collision_when_the_front_touches_it() -> None:
    judge = Judge(lane([Barrel(10.0, 0.0, 0.3, 0.95)]))
    outcome, t, pose = drive(judge, along_x(1.0))
    assert outcome is Outcome.COLLISION
    # The front edge (0.35 m ahead of the axle) meets the barrel's face at x = 9.7.
    assert pose.x == pytest.approx(9.35, abs=DT)
    assert pose.x >= 9.35 - 1e-9
    assert judge.progress_m == pytest.approx(pose.x)
    assert judge.min_clearance_m == 0.0
    assert "obstacles[0] (barrel)" in judge.detail
    assert judge.outcome is Outcome.COLLISION
    assert t == pytest.approx(pose.x)


def test_a_barrel_beside_the_path_gives_its_clearance_and_no_collision() -> None:
    # Barrel edge at y = 0.7, footprint side at 0.475: clearance 0.225 m while alongside.
    judge = Judge(lane([Barrel(10.0, 1.0, 0.3, 0.95)]))
    outcome, _, _ = drive(judge, along_x(1.0))
    assert outcome is Outcome.FINISHED
    assert judge.min_clearance_m == pytest.approx(0.225)


def test_box_clearance_and_collision() -> None:
    # A 1 m x 0.2 m box along x at y = 1.0: its near side at y = 0.9 -> clearance 0.425 m.
    judge = Judge(lane([Box(10.0, 1.0, 1.0, 0.2, 0.0, 0.3)]))
    assert drive(judge, along_x(1.0))[0] is Outcome.FINISHED
    assert judge.min_clearance_m == pytest.approx(0.425)
    # Rotated 45 deg dead ahead: the front edge meets its nearest corner, at
    # x = 10 - (0.5 cos 45 + 0.1 sin 45) = 9.5757.
    judge = Judge(lane([Box(10.0, 0.0, 1.0, 0.2, math.pi / 4, 0.3)]))
    outcome, _, pose = drive(judge, along_x(1.0))
    assert outcome is Outcome.COLLISION
    corner = 10.0 - (0.5 + 0.1) * math.cos(math.pi / 4)
    assert pose.x == pytest.approx(corner - 0.35, abs=DT)


def test_a_wall_across_the_lane_is_hit() -> None:
    judge = Judge(builtin_course("dead-end"))
    outcome, _, pose = drive(judge, along_x(1.0))
    assert outcome is Outcome.COLLISION
    assert pose.x == pytest.approx(15.0 - 0.05 - 0.35, abs=DT)  # wall face at 14.95
    assert "(wall)" in judge.detail


def test_crossing_a_line_is_out_of_lane_when_the_wheel_touches_the_paint() -> None:
    judge = Judge(lane())
    outcome, _, pose = drive(judge, lambda t: Pose2D(5.0, 0.5 * t, 0.0))
    assert outcome is Outcome.OUT_OF_LANE
    # Left wheel at y + 0.4 reaches the paint's edge 1.5 - 0.038 at y = 1.062.
    assert pose.y == pytest.approx(1.062, abs=0.5 * DT)
    assert pose.y >= 1.062 - 1e-9
    assert "left wheel" in judge.detail


def test_a_line_may_pass_under_the_body_between_the_wheels() -> None:
    # A line along the centre of a narrow lane: the wheels at +-0.4 m straddle it.
    lines = (((0.0, 0.0), (30.0, 0.0)),)
    judge = Judge(lane(lines=lines))
    assert drive(judge, along_x(1.0))[0] is Outcome.FINISHED


def test_a_wheel_in_a_pothole() -> None:
    judge = Judge(lane(potholes=[Pothole(10.0, 0.4, 0.3)]))
    outcome, _, pose = drive(judge, along_x(1.0))
    assert outcome is Outcome.POTHOLE
    assert pose.x == pytest.approx(9.7, abs=DT)
    assert "left wheel in potholes[0]" in judge.detail


def test_a_pothole_straddled_by_the_wheels_is_met_by_the_caster() -> None:
    # Drive wheels at +-0.4 pass either side of a 0.3 m disc; the caster, 1 m behind the
    # axle on the centreline, rolls into it when the axle is at 9.7 + 1.0.
    judge = Judge(lane(potholes=[Pothole(10.0, 0.0, 0.3)]))
    outcome, _, pose = drive(judge, along_x(1.0))
    assert outcome is Outcome.POTHOLE
    assert pose.x == pytest.approx(10.7, abs=DT)
    assert "caster" in judge.detail


def test_reaching_the_end_finishes() -> None:
    judge = Judge(lane())
    outcome, _, pose = drive(judge, along_x(2.0))
    assert outcome is Outcome.FINISHED
    assert pose.x == pytest.approx(29.0, abs=2 * DT)
    assert judge.progress_m == pytest.approx(pose.x)
    assert judge.min_clearance_m == math.inf  # no obstacles at all


def test_walled_in_is_stuck_after_twenty_seconds() -> None:
    judge = Judge(builtin_course("dead-end"))
    # Drive to 1 m short of the wall's face, then stand still.
    outcome, t, _ = drive(judge, lambda t: Pose2D(min(t, 13.6), 0.0, 0.0))
    assert outcome is Outcome.STUCK
    # Progress was 13.1 at t = 13.1; it stops growing at t = 13.6, so 20 s after the time
    # when progress was 13.6 - 0.5 = 13.1 the gain falls below 0.5 m: t = 33.1.
    assert t == pytest.approx(33.1, abs=1.5 * DT)
    assert judge.progress_m == pytest.approx(13.6)


@pytest.mark.parametrize(("speed", "stuck"), [(0.024, True), (0.026, False)])
def test_stuck_threshold_is_half_a_metre_in_twenty_seconds(speed: float, stuck: bool) -> None:
    judge = Judge(lane(time_limit=30.0))
    outcome, t, _ = drive(judge, along_x(speed))
    if stuck:
        assert outcome is Outcome.STUCK
        assert t == pytest.approx(20.0)
    else:
        assert outcome is Outcome.TIMEOUT
        assert t == pytest.approx(30.0)


def test_timeout_at_the_time_limit() -> None:
    judge = Judge(lane(time_limit=12.5))
    outcome, t, _ = drive(judge, along_x(0.5))
    assert outcome is Outcome.TIMEOUT
    assert t == pytest.approx(12.5)
    assert judge.progress_m == pytest.approx(6.25)


def test_rule_order_collision_pothole_out_of_lane_finished() -> None:
    # One pose at which every rule holds at once: at the goal, wheels on two lines at
    # y = +-0.4, the caster in a pothole, a barrel touching the front.
    pose = Pose2D(30.0, 0.0, 0.0)
    lines = (((0.0, 0.4), (31.0, 0.4)), ((0.0, -0.4), (31.0, -0.4)))
    barrel = Barrel(30.6, 0.0, 0.3, 0.95)
    pothole = Pothole(29.0, 0.0, 0.3)
    cases = [
        (lane([barrel], [pothole], lines=lines), Outcome.COLLISION),
        (lane([], [pothole], lines=lines), Outcome.POTHOLE),
        (lane([], [], lines=lines), Outcome.OUT_OF_LANE),
        (lane([], [], lines=()), Outcome.FINISHED),
    ]
    for course, expected in cases:
        assert Judge(course).step(0.01, pose) is expected


def test_rule_order_stuck_before_timeout() -> None:
    judge = Judge(lane(time_limit=20.0))
    outcome, t, _ = drive(judge, lambda _t: Pose2D(0.0, 0.0, 0.0))
    assert t == pytest.approx(20.0)
    assert outcome is Outcome.STUCK


def test_outcome_is_latched_after_the_end() -> None:
    judge = Judge(lane([Barrel(2.0, 0.0, 0.3, 0.95)]))
    assert judge.step(0.01, Pose2D(1.5, 0.0, 0.0)) is Outcome.COLLISION
    progress = judge.progress_m
    assert judge.step(0.02, Pose2D(29.5, 0.0, 0.0)) is Outcome.COLLISION
    assert judge.progress_m == progress


def test_a_non_finite_pose_is_an_error() -> None:
    judge = Judge(lane())
    assert judge.step(0.01, Pose2D(math.nan, 0.0, 0.0)) is Outcome.ERROR
    assert "not finite" in judge.detail


def test_the_leader_is_an_obstacle() -> None:
    # The leader drives towards the standing vehicle from 6 m: its edge reaches the front
    # (x = 0.35) when its centre is at 0.65, at t = 5.35 s.
    leader = Leader(((6.0, 0.0), (-10.0, 0.0)), speed=1.0, radius=0.3, follow_distance=2.0)
    judge = Judge(lane(leader=leader))
    outcome, t, _ = drive(judge, lambda _t: Pose2D(0.0, 0.0, 0.0), until=10.0)
    assert outcome is Outcome.COLLISION
    assert t == pytest.approx(5.35, abs=DT)
    assert "leader" in judge.detail
    assert judge.min_clearance_m == math.inf  # the leader is not counted as an obstacle


def test_progress_follows_a_route_that_doubles_back() -> None:
    # A hairpin: out along y = 0, back along y = 3. Driving out at y = 1.6 the return leg is
    # nearer (1.4 m) than the outbound one (1.6 m), yet progress must follow the outbound.
    route = ((0.0, 0.0), (20.0, 0.0), (20.0, 3.0), (0.0, 3.0))
    course = Course(name="hairpin", route=route, start=Pose2D())
    judge = Judge(course, params=JudgeParams(stuck_window=1000.0))
    assert RouteTrack(route).project(5.0, 1.6)[0] == pytest.approx(23.0 + 15.0)  # short-cut
    waypoints = np.array([(0.0, 1.6), (19.0, 1.6), (19.5, 1.6), (19.5, 3.0), (0.0, 3.0)])
    samples = [
        a + f * (b - a)
        for a, b in itertools.pairwise(waypoints)
        for f in np.arange(0.0, 1.0, 0.01 / np.hypot(*(b - a)))
    ]
    progress = []
    for n, (x, y) in enumerate(samples, start=1):
        outcome = judge.step(0.01 * n, Pose2D(float(x), float(y), 0.0))
        progress.append(judge.progress_m)
        if y == 1.6 and x <= 19.0:
            # The outbound leg: neither the return leg nor the bend (nearer for x > 18.4)
            # may capture progress before the vehicle has gone round.
            assert judge.progress_m == pytest.approx(x)
        if outcome is not None:
            break
    assert judge.outcome is Outcome.FINISHED
    assert np.all(np.diff(progress) >= -1e-12)
    # Finished 1 m from the end, on the return leg: 20 + 3 + 19.
    assert progress[-1] == pytest.approx(42.0, abs=0.011)


def test_judge_params_are_checked() -> None:
    with pytest.raises(ValueError, match="stuck_window"):
        JudgeParams(stuck_window=0.0)


def test_walls_made_of_several_segments() -> None:
    wall = Wall(((12.0, 1.0), (12.0, -0.5), (14.0, -0.5)), 0.1, 1.0)
    judge = Judge(lane([wall]))
    outcome, _, pose = drive(judge, along_x(1.0))
    assert outcome is Outcome.COLLISION
    assert pose.x == pytest.approx(12.0 - 0.05 - 0.35, abs=DT)
