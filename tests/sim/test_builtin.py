from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from navigator.config import LaserMount
from navigator.sim.builtin import builtin_course, list_builtin_courses
from navigator.sim.course import Barrel, Box, CourseError, Obstacle, Wall, load_course, write_course
from navigator.sim.generate import GeneratorParams, generate_course
from navigator.sim.judge import Judge, Outcome
from navigator.sim.lidar import SimulatedLms200
from navigator.types import Pose2D

# The brute-force checker of test_generate.py (tests are not a package: load it by path).
_spec = importlib.util.spec_from_file_location(
    "generate_checks", Path(__file__).with_name("test_generate.py")
)
assert _spec is not None
assert _spec.loader is not None
checks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checks)


def test_the_named_courses_exist() -> None:
    assert list_builtin_courses() == [
        "curve-barrel",
        "dead-end",
        "debris",
        "follow",
        "potholes",
        "s-curve",
        "short",
        "slalom",
        "straight",
        "trap",
    ]


@pytest.mark.parametrize("name", list_builtin_courses())
def test_builtin_courses_are_valid_and_round_trip(tmp_path: Path, name: str) -> None:
    course = builtin_course(name)
    assert course.name == name
    assert course.description
    assert len(course.lines) == 2
    path = tmp_path / f"{name}.yaml"
    write_course(course, path)
    assert load_course(path) == course


@pytest.mark.parametrize("name", [n for n in list_builtin_courses() if n != "dead-end"])
def test_builtin_courses_leave_a_passable_gap(name: str) -> None:
    course = builtin_course(name)
    route = np.array(course.route)
    # Cross-sections reach 0.3 m past the lines (the lanes are 3, 4 or 6 m wide).
    half = float(np.hypot(*np.subtract(course.lines[0][0], course.lines[1][0]))) / 2 + 0.3
    for thing in (*course.obstacles, *course.potholes):
        assert not isinstance(thing, Wall)
        _, foot, normal = checks.project(route, np.array([thing.x, thing.y]))
        gap = checks.free_gap_at(course, foot, normal, half)
        assert gap >= GeneratorParams().required_gap - 2 * checks.STEP


def test_dead_end_is_closed() -> None:
    course = builtin_course("dead-end")
    (wall,) = course.obstacles
    assert isinstance(wall, Wall)
    assert wall.points == ((15.0, 2.0), (15.0, -2.0))  # beyond both lines at +-1.5


def test_straight_and_slalom_by_hand() -> None:
    straight = builtin_course("straight")
    assert straight.route == tuple((0.25 * i, 0.0) for i in range(121))
    assert straight.obstacles == (Barrel(10.0, 0.6, 0.3, 0.95), Barrel(20.0, -0.6, 0.3, 0.95))
    slalom = builtin_course("slalom")
    assert [o.y for o in slalom.obstacles] == [0.55, -0.55, 0.55, -0.55, 0.55]  # type: ignore[union-attr]


def test_short_is_the_seeded_forty_metre_course() -> None:
    short = builtin_course("short")
    assert short.route_length == pytest.approx(40.0, abs=1e-3)
    assert short.route == generate_course("autonomous", 7, length=40.0).route


def test_follow_leader_runs_ahead() -> None:
    course = builtin_course("follow")
    assert course.leader is not None
    judge = Judge(course)
    # Following 3 m behind the leader's centre at its own speed never collides.
    for n in range(1, 6001):
        t = 0.01 * n
        outcome = judge.step(t, Pose2D(min(1.0 * t, 44.5), 0.0, 0.0))
        if outcome is not None:
            break
    assert judge.outcome is Outcome.FINISHED


def test_unknown_name_lists_the_names() -> None:
    with pytest.raises(
        CourseError, match=r"did you mean 's-curve'\? known: curve-barrel, dead-end, debris"
    ):
        builtin_course("s_curve")


def test_trap_is_a_u_on_the_centreline_with_a_way_past() -> None:
    course = builtin_course("trap")
    assert course.route_length == pytest.approx(30.0)
    left, right = (np.array(line) for line in course.lines)
    assert np.hypot(*(left - right).T) == pytest.approx(6.0)
    barrels: list[Obstacle] = [o for o in course.obstacles if isinstance(o, Barrel)]
    assert len(barrels) == len(course.obstacles) == 8
    route = np.array(course.route)
    trap = checks.Trap(barrels, 0.0, 0.0)
    params = GeneratorParams()
    checks.check_u_opens_towards_the_start(trap, route, params)
    xs = np.array([b.x for b in barrels])  # type: ignore[union-attr]
    ys = np.array([b.y for b in barrels])  # type: ignore[union-attr]
    assert xs.min() - 0.3 == pytest.approx(10.0)  # the mouth at 10 m
    assert ys.min() == pytest.approx(-ys.max())  # centred on the centreline
    # The way past on each side: 2.962 - 1.35 = 1.612 m (paint's inner edge to the U's
    # outer edge), free on every cross-section from 0.3 m before the mouth to beyond the back.
    u = np.arange(-3.3, 3.3 + checks.STEP / 2, checks.STEP)
    stations = np.union1d(np.arange(9.7, 12.35, 0.05), xs)
    free = checks.free_mask(course, route, stations, u)
    ways = [b - a for a, b in checks.runs(free.all(axis=0), u) if b - a >= params.required_gap]
    assert ways == pytest.approx([1.612, 1.612], abs=2 * checks.STEP)


def test_curve_barrel_stands_on_the_outer_line_of_the_bend() -> None:
    course = builtin_course("curve-barrel")
    (barrel,) = course.obstacles
    assert isinstance(barrel, Barrel)
    route = np.array(course.route)
    s, lateral = checks.lane_coordinates(route, np.array([barrel.x, barrel.y]))
    # Half way round the 8 m arc (8 + 4 pi / 2 m along), on the right line: the outside of
    # a left bend, 1.5 m right of the centreline, i.e. 9.5 m from the arc's centre (8, 8).
    assert s == pytest.approx(8.0 + 2 * np.pi, abs=1e-3)
    assert lateral == pytest.approx(-1.5, abs=1e-3)
    right = np.array(course.lines[1])
    distance = checks.distance_to_polyline(np.array([[barrel.x, barrel.y]]), right)[0]
    assert distance < 1e-3
    assert np.hypot(barrel.x - 8.0, barrel.y - 8.0) == pytest.approx(9.5, abs=1e-3)


def test_debris_boxes_below_the_scan_plane_are_seen_by_no_laser_beam() -> None:
    course = builtin_course("debris")
    plane = LaserMount().z  # 0.40 m
    boxes = [o for o in course.obstacles if isinstance(o, Box)]
    assert len(boxes) == len(course.obstacles) == 6
    low = [b for b in boxes if b.height < plane]
    (tall,) = [b for b in boxes if b.height > plane]
    assert len(low) == 5
    assert all(b.height == 0.25 for b in low)
    left, right = (np.array(line) for line in course.lines)
    assert np.hypot(*(left - right).T) == pytest.approx(4.0)
    # Driving the centreline, every laser return lies on the tall box's outline (within the
    # 1 mm of the scanner's resolution and the tracing): the low boxes give none.
    laser = SimulatedLms200(course)
    hits = 0
    for x in np.arange(0.0, 40.0, 1.0):
        pose = laser.laser_pose(Pose2D(float(x), 0.0, 0.0))
        ranges = laser.true_ranges(Pose2D(float(x), 0.0, 0.0))
        angles = pose.yaw + np.linspace(-np.pi / 2, np.pi / 2, ranges.size)  # 0.5 deg
        seen = np.isfinite(ranges)
        r, a = ranges[seen], angles[seen]
        points = np.stack((pose.x + r * np.cos(a), pose.y + r * np.sin(a)), axis=1)
        for px, py in points:
            c, s = np.cos(tall.yaw), np.sin(tall.yaw)
            along, across = (
                c * (px - tall.x) + s * (py - tall.y),
                -s * (px - tall.x) + c * (py - tall.y),
            )
            assert abs(along) <= tall.length / 2 + 2e-3
            assert abs(across) <= tall.width / 2 + 2e-3
        hits += int(seen.sum())
    assert hits > 100  # the tall box is seen
