from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from navigator.config import LaserMount
from navigator.sim.builtin import builtin_course
from navigator.sim.course import Barrel, Box, Course, Leader, Obstacle, Pothole, Wall
from navigator.sim.lidar import Lms200Params, SimulatedLms200
from navigator.types import Pose2D

CENTRE = 180  # beam straight ahead


def world(obstacles: Sequence[Obstacle] = (), **extra: object) -> Course:
    return Course(
        name="laser",
        route=((0.0, 0.0), (30.0, 0.0)),
        start=Pose2D(),
        obstacles=tuple(obstacles),
        **extra,  # type: ignore[arg-type]
    )


def barrel_ranges(distance: float, radius: float, angles: np.ndarray) -> np.ndarray:
    """Hand formula: range to a circle of ``radius`` centred ``distance`` straight ahead."""
    inside = radius**2 - (distance * np.sin(angles)) ** 2
    with np.errstate(invalid="ignore"):
        r = distance * np.cos(angles) - np.sqrt(inside)
    return np.where(inside >= 0.0, r, np.inf)


def test_scan_geometry_is_the_lms200s() -> None:
    scan = SimulatedLms200(world()).scan(Pose2D(), 1.25)
    assert scan.ranges.size == 361
    assert scan.angle_min == -math.pi / 2
    assert scan.angle_increment == math.pi / 360
    assert scan.angle_max == pytest.approx(math.pi / 2)
    assert scan.range_max == 8.0
    assert scan.range_min == 0.0
    assert scan.stamp == 1.25
    assert np.all(np.isinf(scan.ranges))  # an empty world returns nothing
    assert SimulatedLms200(world()).period == pytest.approx(1 / 37.5)


def test_a_barrel_three_metres_ahead_of_the_laser() -> None:
    # The laser is 0.35 m ahead of base_link: a barrel at x = 3.35 is 3 m ahead of it.
    laser = SimulatedLms200(world([Barrel(3.35, 0.0, 0.3, 0.95)]))
    ranges = laser.true_ranges(Pose2D())
    assert ranges[CENTRE] == pytest.approx(2.7)
    # The barrel spans asin(0.3 / 3) = 5.74 deg either side: beams -11..+11 (5.5 deg) hit,
    # beam 12 (6.0 deg) misses.
    assert math.degrees(math.asin(0.3 / 3.0)) == pytest.approx(5.739, abs=1e-3)
    hit = np.flatnonzero(np.isfinite(ranges))
    assert hit.tolist() == list(range(CENTRE - 11, CENTRE + 12))
    angles = np.radians(0.5 * (hit - CENTRE))
    assert ranges[hit] == pytest.approx(barrel_ranges(3.0, 0.3, angles))
    assert ranges[CENTRE + 11] == pytest.approx(
        3 * math.cos(math.radians(5.5)) - math.sqrt(0.09 - 9 * math.sin(math.radians(5.5)) ** 2)
    )


def test_left_is_positive_and_the_pose_rotates_the_scan() -> None:
    # Facing north from (10, 10): a barrel 3 m west of the laser is at +90 deg (the last beam).
    pose = Pose2D(10.0, 10.0, math.pi / 2)
    laser_x, laser_y = 10.0, 10.35
    laser = SimulatedLms200(world([Barrel(laser_x - 3.0, laser_y, 0.3, 0.95)]))
    ranges = laser.true_ranges(pose)
    assert ranges[360] == pytest.approx(2.7)
    assert np.isinf(ranges[0])
    assert np.isfinite(ranges[350])


def test_flat_things_are_invisible() -> None:
    course = world(
        potholes=(Pothole(2.0, 0.0, 0.3), Pothole(3.0, 1.0, 0.3)),
        lines=(((0.0, 1.5), (30.0, 1.5)), ((0.0, -1.5), (30.0, -1.5))),
    )
    assert np.all(np.isinf(SimulatedLms200(course).true_ranges(Pose2D())))


def test_things_below_the_scan_plane_are_passed_over() -> None:
    # The scan plane is 0.40 m up: a 0.3 m box is under it, a 0.5 m box is seen.
    low = SimulatedLms200(world([Box(2.6, 0.0, 0.5, 0.5, 0.0, 0.3)]))
    assert np.all(np.isinf(low.true_ranges(Pose2D())))
    tall = SimulatedLms200(world([Box(2.6, 0.0, 0.5, 0.5, 0.0, 0.5)]))
    ranges = tall.true_ranges(Pose2D())
    # Near face at x = 2.35, i.e. 2.0 m from the laser; a beam at angle a meets it at
    # 2 / cos a while 2 tan a <= 0.25: beams -14..+14 (7.0 deg gives 0.246 m, 7.5 deg 0.263).
    hit = np.flatnonzero(np.isfinite(ranges))
    assert hit.tolist() == list(range(CENTRE - 14, CENTRE + 15))
    angles = np.radians(0.5 * (hit - CENTRE))
    assert ranges[hit] == pytest.approx(2.0 / np.cos(angles))
    mounted_high = SimulatedLms200(world([Box(2.6, 0.0, 0.5, 0.5, 0.0, 0.5)]), LaserMount(z=0.6))
    assert np.all(np.isinf(mounted_high.true_ranges(Pose2D())))


def test_a_rotated_box_is_hit_on_its_corner() -> None:
    # A 1 m square turned 45 deg, centred 3 m ahead of the laser: its near corner points at
    # the laser, 3 - sqrt(0.5) away.
    laser = SimulatedLms200(world([Box(3.35, 0.0, 1.0, 1.0, math.pi / 4, 1.0)]))
    ranges = laser.true_ranges(Pose2D())
    assert ranges[CENTRE] == pytest.approx(3.0 - math.sqrt(0.5))
    assert ranges[CENTRE + 1] > ranges[CENTRE]
    assert ranges[CENTRE + 1] == pytest.approx(ranges[CENTRE - 1])


def test_the_dead_end_wall() -> None:
    laser = SimulatedLms200(builtin_course("dead-end"))
    ranges = laser.true_ranges(Pose2D(10.0, 0.0, 0.0))
    # Wall face at x = 14.95, laser at 10.35: 4.6 m ahead, 4.6 / cos a across +-2 m.
    assert ranges[CENTRE] == pytest.approx(4.6)
    assert ranges[CENTRE + 40] == pytest.approx(4.6 / math.cos(math.radians(20.0)))
    assert np.isinf(ranges[CENTRE + 80])  # 40 deg: 4.6 tan 40 = 3.9 m > the wall's 2.05


def test_nearest_wins_when_one_thing_hides_another() -> None:
    near, far = Barrel(3.35, 0.0, 0.3, 0.95), Barrel(5.35, 0.0, 0.3, 0.95)
    for order in ((near, far), (far, near)):
        ranges = SimulatedLms200(world(order)).true_ranges(Pose2D())
        assert ranges[CENTRE] == pytest.approx(2.7)
    # The far barrel (asin(0.3/5) wide) hides wholly in the near one's shadow (asin(0.3/3));
    # a wall behind shows around the near barrel: at 6 deg its face, 6.95 m ahead.
    wall = Wall(((8.35 - 1.0, 3.0), (8.35 - 1.0, -3.0)), 0.1, 1.0)
    ranges = SimulatedLms200(world((near, wall))).true_ranges(Pose2D())
    assert ranges[CENTRE] == pytest.approx(2.7)
    assert ranges[CENTRE + 12] == pytest.approx(6.95 / math.cos(math.radians(6.0)))


def test_beyond_eight_metres_is_no_return() -> None:
    laser = SimulatedLms200(world([Barrel(8.35 + 0.25, 0.0, 0.3, 0.95)]))  # face at 7.95 m
    assert laser.true_ranges(Pose2D())[CENTRE] == pytest.approx(7.95)
    laser = SimulatedLms200(world([Barrel(8.35 + 0.35, 0.0, 0.3, 0.95)]))  # face at 8.05 m
    assert np.all(np.isinf(laser.true_ranges(Pose2D())))


def test_things_behind_the_laser_are_not_seen() -> None:
    laser = SimulatedLms200(world([Barrel(-2.0, 0.0, 0.3, 0.95)]))
    assert np.all(np.isinf(laser.true_ranges(Pose2D(0.0, 0.0, 0.0))))


def test_the_leader_moves_with_time() -> None:
    leader = Leader(((3.35, 0.0), (20.0, 0.0)), speed=1.0, radius=0.3, follow_distance=2.0)
    laser = SimulatedLms200(world(leader=leader))
    assert laser.scan(Pose2D(), 0.0).ranges[CENTRE] == pytest.approx(2.7)
    assert laser.scan(Pose2D(), 2.0).ranges[CENTRE] == pytest.approx(4.7)


def test_noise_is_seeded_and_of_the_stated_size() -> None:
    laser = SimulatedLms200(builtin_course("dead-end"))
    pose = Pose2D(10.0, 0.0, 0.0)
    a = laser.scan(pose, 0.0, np.random.default_rng(7)).ranges
    b = laser.scan(pose, 0.0, np.random.default_rng(7)).ranges
    c = laser.scan(pose, 0.0, np.random.default_rng(8)).ranges
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.array_equal(np.isinf(a), np.isinf(laser.true_ranges(pose)))
    rng = np.random.default_rng(1)
    truth = laser.true_ranges(pose)
    hit = np.isfinite(truth)
    errors = np.concatenate(
        [laser.scan(pose, 0.0, rng).ranges[hit] - truth[hit] for _ in range(50)]
    )
    # ~4800 draws: the standard error of the sample sigma is 1 %, of the mean 1.4e-4 m.
    assert np.std(errors) == pytest.approx(0.01, rel=0.05)
    assert abs(np.mean(errors)) < 0.001


def test_noise_never_breaks_the_range_limits() -> None:
    # A face 7.999 m ahead: noise pushes about half the returns out (inf), never to a
    # finite range above 8 m.
    laser = SimulatedLms200(world([Wall(((8.354, 3.0), (8.354, -3.0)), 0.01, 1.0)]))
    rng = np.random.default_rng(3)
    scans = [laser.scan(Pose2D(), 0.0, rng).ranges for _ in range(20)]
    finite = np.concatenate([s[np.isfinite(s)] for s in scans])
    assert finite.size > 0
    assert np.all(finite <= 8.0)
    assert any(np.isinf(s[CENTRE]) for s in scans)


def test_params_are_checked() -> None:
    with pytest.raises(ValueError, match="range_min < range_max"):
        Lms200Params(range_min=9.0)
    with pytest.raises(ValueError, match="range_noise"):
        Lms200Params(range_noise=-0.1)
    with pytest.raises(ValueError, match="scan_rate"):
        Lms200Params(scan_rate=0.0)


def brute_force_ranges(course: Course, pose: Pose2D, mount: LaserMount) -> np.ndarray:
    """Every beam against every circle and every rectangle edge (a segment), one by one."""
    ox = pose.x + math.cos(pose.yaw) * mount.x
    oy = pose.y + math.sin(pose.yaw) * mount.x
    angles = pose.yaw + np.radians(-90.0 + 0.5 * np.arange(361))
    dx, dy = np.cos(angles), np.sin(angles)
    best = np.full(361, np.inf)
    for thing in course.obstacles:
        if thing.height <= mount.z:
            continue
        if isinstance(thing, Barrel):
            cx, cy = thing.x - ox, thing.y - oy
            b = dx * cx + dy * cy
            disc = b * b - (cx * cx + cy * cy - thing.radius**2)
            root = b - np.sqrt(np.maximum(disc, 0.0))
            best = np.minimum(best, np.where((disc >= 0) & (root >= 0), root, np.inf))
            continue
        rects = (
            [(thing.x, thing.y, thing.length / 2, thing.width / 2, thing.yaw)]
            if isinstance(thing, Box)
            else list(thing.segment_boxes())
        )
        for cx, cy, hl, hw, yaw in rects:
            c, s = math.cos(yaw), math.sin(yaw)
            corners = [
                (cx + a * hl * c - b * hw * s, cy + a * hl * s + b * hw * c)
                for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))
            ]
            for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
                ex, ey = bx - ax, by - ay
                denominator = dx * ey - dy * ex
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    t = ((ax - ox) * ey - (ay - oy) * ex) / denominator  # along the beam
                    u = ((ax - ox) * dy - (ay - oy) * dx) / denominator  # along the edge
                hit = (np.abs(denominator) > 1e-15) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
                best = np.minimum(best, np.where(hit, t, np.inf))
    return np.where(best <= 8.0, best, np.inf)


tall = st.floats(0.5, 2.0)
things = st.one_of(
    st.builds(Barrel, st.floats(-8, 8), st.floats(-8, 8), st.floats(0.05, 1.0), tall),
    st.builds(
        Box,
        st.floats(-8, 8),
        st.floats(-8, 8),
        st.floats(0.05, 2.0),
        st.floats(0.05, 2.0),
        st.floats(-4, 4),
        tall,
    ),
    st.builds(
        Wall,
        st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8)), min_size=2, max_size=4).map(tuple),
        st.floats(0.02, 0.3),
        tall,
    ),
)


@settings(max_examples=80, deadline=None)
# Found by this test: the laser inside a wall's bounding disc, the wall behind it.
@example(obstacles=[Wall(((0.0, 0.0), (0.0, 2.0)), 0.25, 1.0)], x=0.0, y=1.0, yaw=0.5)
@given(
    obstacles=st.lists(things, min_size=1, max_size=6),
    x=st.floats(-3, 3),
    y=st.floats(-3, 3),
    yaw=st.floats(-math.pi, math.pi),
)
def test_matches_brute_force_ray_casting(
    obstacles: list[Obstacle], x: float, y: float, yaw: float
) -> None:
    course = Course(
        name="r",
        route=((20.0, 20.0), (30.0, 20.0)),
        start=Pose2D(20.0, 20.0),
        obstacles=tuple(obstacles),
    )
    pose = Pose2D(x, y, yaw)
    laser = SimulatedLms200(course)
    origin = laser.laser_pose(pose)
    assume(not any(o.contains(origin.x, origin.y) for o in obstacles))
    expected = brute_force_ranges(course, pose, LaserMount())
    got = laser.true_ranges(pose)
    assert np.array_equal(np.isinf(got), np.isinf(expected))
    finite = np.isfinite(got)
    assert got[finite] == pytest.approx(expected[finite], abs=1e-9)
