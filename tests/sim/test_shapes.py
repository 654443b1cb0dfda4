from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.config import VehicleParams
from navigator.sim.builtin import builtin_course
from navigator.sim.course import Barrel, Box, Course, Leader, Wall
from navigator.sim.shapes import (
    DiscGrid,
    Footprint,
    LeaderTrack,
    RouteTrack,
    SegmentGrid,
    course_solids,
    footprint_box_gap,
    footprint_circle_gap,
    footprint_point_gap,
)
from navigator.types import FloatArray, Pose2D


def point_segment_distance(
    points: FloatArray, starts: FloatArray, deltas: FloatArray, length2: FloatArray
) -> FloatArray:
    """Brute force: distances (p, k) from points to segments ``starts + t deltas``."""
    px = points[:, None, 0] - starts[None, :, 0]
    py = points[:, None, 1] - starts[None, :, 1]
    t = np.clip((px * deltas[None, :, 0] + py * deltas[None, :, 1]) / length2[None, :], 0.0, 1.0)
    return np.asarray(np.hypot(px - t * deltas[None, :, 0], py - t * deltas[None, :, 1]))


def test_crossing_box_without_corner_inside_is_still_an_overlap() -> None:
    # A long thin bar across the middle of the footprint: no corner of either shape lies
    # inside the other, so only the separating-axis test can see the overlap.
    footprint = Footprint.of(VehicleParams())
    bar = (-0.325, 0.0, 2.0, 0.05, math.pi / 2)
    assert footprint_box_gap(footprint, Pose2D(), bar) == 0.0
    away = (-0.325, 3.0, 1.0, 0.05, 0.0)  # along x, 3 m to the left
    assert footprint_box_gap(footprint, Pose2D(), away) == pytest.approx(3.0 - 0.05 - 0.475)
    # A diagonal box off the front-left corner: corner-to-edge distance by hand.
    diagonal = (1.35, 1.475, math.sqrt(0.5), 0.1, -math.pi / 4)
    expected = math.hypot(1.0, 1.0) - 0.1  # from the footprint corner (0.35, 0.475)
    assert footprint_box_gap(footprint, Pose2D(), diagonal) == pytest.approx(expected)
    # The same in a moved and turned frame: only relative placement matters.
    pose = Pose2D(4.0, -2.0, 0.7)
    c, s = math.cos(0.7), math.sin(0.7)
    x, y = 4.0 + c * 1.35 - s * 1.475, -2.0 + s * 1.35 + c * 1.475
    moved = (x, y, math.sqrt(0.5), 0.1, 0.7 - math.pi / 4)
    assert footprint_box_gap(footprint, pose, moved) == pytest.approx(expected)


def test_circle_distance_in_a_rotated_frame() -> None:
    footprint = Footprint.of(VehicleParams())
    pose = Pose2D(5.0, 5.0, math.pi / 2)  # facing north: the front edge is at y = 5.35
    assert footprint_circle_gap(footprint, pose, 5.0, 6.35, 0.5) == pytest.approx(0.5)
    # 0.2 m east of the right side (x = 5.475 when facing north).
    assert footprint_circle_gap(footprint, pose, 5.675, 5.0, 0.1) == pytest.approx(0.1)
    assert footprint_point_gap(footprint, pose, 5.0, 4.5) == 0.0  # inside
    assert footprint_point_gap(footprint, pose, 5.0, 3.0) == pytest.approx(1.0)  # behind


def test_solids_split_obstacles_into_circles_and_boxes() -> None:
    course = Course(
        name="s",
        route=((0.0, 0.0), (10.0, 0.0)),
        start=Pose2D(),
        obstacles=(
            Barrel(5.0, 1.0, 0.3, 0.95),
            Wall(((6.0, 0.0), (8.0, 0.0), (8.0, 1.0)), 0.2, 1.0),
            Box(3.0, -1.0, 0.4, 0.2, 0.5, 0.3),
        ),
    )
    solids = course_solids(course)
    assert solids.circles.tolist() == [[5.0, 1.0, 0.3, 0.95]]
    assert solids.circle_source.tolist() == [0]
    assert solids.box_source.tolist() == [1, 1, 2]
    assert solids.boxes[0] == pytest.approx([7.0, 0.0, 1.1, 0.1, 0.0, 1.0])
    assert solids.boxes[2] == pytest.approx([3.0, -1.0, 0.2, 0.1, 0.5, 0.3])
    assert solids.box_bound[2] == pytest.approx(math.hypot(0.2, 0.1))
    assert not solids.circles.flags.writeable


@settings(max_examples=60, deadline=None)
@given(
    bx=st.floats(-3, 3),
    by=st.floats(-3, 3),
    yaw=st.floats(-math.pi, math.pi),
    hl=st.floats(0.05, 1.5),
    hw=st.floats(0.05, 1.5),
)
def test_box_distance_matches_brute_force(
    bx: float, by: float, yaw: float, hl: float, hw: float
) -> None:
    # Sample both outlines densely: the least sampled distance bounds the exact one from
    # above, within the sample spacing; overlap shows as a box point inside the footprint.
    footprint = Footprint.of(VehicleParams())
    exact = footprint_box_gap(footprint, Pose2D(), (bx, by, hl, hw, yaw))
    u = np.linspace(-1.0, 1.0, 201)
    c, s = math.cos(yaw), math.sin(yaw)
    outline = []
    for a, b in (
        (u, np.ones_like(u)),
        (u, -np.ones_like(u)),
        (np.ones_like(u), u),
        (-np.ones_like(u), u),
    ):
        outline.append(
            np.stack((bx + a * hl * c - b * hw * s, by + a * hl * s + b * hw * c), axis=1)
        )
    box_points = np.concatenate(outline)
    inside_grid = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2)
    box_area = np.stack(
        (
            bx + inside_grid[:, 0] * hl * c - inside_grid[:, 1] * hw * s,
            by + inside_grid[:, 0] * hl * s + inside_grid[:, 1] * hw * c,
        ),
        axis=1,
    )
    in_footprint = (
        (box_area[:, 0] >= footprint.rear)
        & (box_area[:, 0] <= footprint.front)
        & (np.abs(box_area[:, 1]) <= footprint.half_width)
    )
    if in_footprint.any():
        assert exact == 0.0
        return
    corners = footprint.corners()
    f_outline = np.concatenate(
        [
            a + np.linspace(0, 1, 201)[:, None] * (b - a)
            for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True)
        ]
    )
    sampled = np.hypot(*(box_points[:, None, :] - f_outline[None, :, :]).transpose(2, 0, 1)).min()
    spacing = max(2 * hl, 2 * hw, footprint.front - footprint.rear) / 200
    # A thin overlap slipping between the area samples makes the outlines cross, so then
    # sampled <= spacing and exact = 0 still passes the lower bound.
    assert exact <= sampled + 1e-9
    assert exact >= sampled - spacing


def test_disc_grid_lists_every_disc_within_reach() -> None:
    rng = np.random.default_rng(2)
    discs = [
        (float(x), float(y), float(r))
        for x, y, r in rng.uniform([0, 0, 0.1], [20, 20, 1.0], (40, 3))
    ]
    grid = DiscGrid(discs, reach=1.5)
    for x, y in rng.uniform(-2, 22, (300, 2)):
        near = set(grid.near(float(x), float(y)))
        must = {i for i, (cx, cy, r) in enumerate(discs) if math.hypot(x - cx, y - cy) <= r + 1.5}
        assert must <= near
    assert grid.near(-50.0, -50.0) == ()


def test_point_segment_distance_by_hand() -> None:
    starts = np.array([[0.0, 0.0], [0.0, 0.0]])
    deltas = np.array([[2.0, 0.0], [0.0, 0.0]])  # a segment and a point
    length2 = np.maximum((deltas**2).sum(axis=1), 1e-300)
    points = np.array([[1.0, 1.0], [3.0, 0.0], [-1.0, -1.0]])
    d = point_segment_distance(points, starts, deltas, length2)
    assert d[:, 0] == pytest.approx([1.0, 1.0, math.sqrt(2)])
    assert d[:, 1] == pytest.approx([math.sqrt(2), 3.0, math.sqrt(2)])


def test_segment_grid_finds_everything_within_reach() -> None:
    course = builtin_course("s-curve")
    grid = SegmentGrid(course.lines, reach=0.5)
    rng = np.random.default_rng(0)
    points = rng.uniform([-2.0, -3.0], [32.0, 20.0], size=(400, 2))
    brute = np.full(points.shape[0], np.inf)
    for line in course.lines:
        a = np.array(line[:-1])
        d = np.diff(np.array(line), axis=0)
        brute = np.minimum(
            brute, point_segment_distance(points, a, d, (d**2).sum(axis=1)).min(axis=1)
        )
    found = np.array([grid.distance(float(x), float(y)) for x, y in points])
    near = brute <= 0.5
    assert near.sum() > 20  # the sample does probe the lines
    assert found[near] == pytest.approx(brute[near])
    assert np.all(found >= brute - 1e-12)  # beyond reach: an upper bound or inf


def test_route_track_projection_and_window() -> None:
    track = RouteTrack(((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)))
    assert track.length == 20.0
    assert track.project(4.0, 1.0) == pytest.approx((4.0, 1.0))
    assert track.project(12.0, 5.0) == pytest.approx((15.0, 2.0))
    # Limited to [0, 8]: the point beside s = 15 projects to the window's end.
    s, d = track.project(12.0, 5.0, 0.0, 8.0)
    assert s == pytest.approx(8.0)
    assert d == pytest.approx(math.hypot(4.0, 5.0))
    point, heading = track.pose_at(15.0)
    assert point == pytest.approx((10.0, 5.0))
    assert heading == pytest.approx(math.pi / 2)
    assert track.pose_at(-1.0)[0] == (0.0, 0.0)


def test_leader_track_drives_its_path_then_stops() -> None:
    leader = Leader(
        ((0.0, 0.0), (3.0, 0.0), (3.0, 4.0)), speed=2.0, radius=0.3, follow_distance=2.0
    )
    track = LeaderTrack(leader)
    assert track.length == 7.0
    assert track.position(0.0) == (0.0, 0.0)
    assert track.position(1.0) == pytest.approx((2.0, 0.0))
    assert track.position(2.5) == pytest.approx((3.0, 2.0))
    assert track.position(100.0) == pytest.approx((3.0, 4.0))
    assert track.position(-1.0) == (0.0, 0.0)
