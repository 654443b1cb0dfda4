from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.registry import RegistryError
from navigator.sim.course import Barrel, Box, Course, Pothole, Wall, load_course, write_course
from navigator.sim.generate import (
    GENERATORS,
    AutonomousGenerator,
    GeneratorParams,
    Piece,
    cross_section_gap,
    generate_course,
    generator_kinds,
    largest_gap,
    sample_centreline,
)

Array = npt.NDArray[np.float64]
KINDS = ("autonomous", "debris", "leader")
# Sampling resolution of the brute-force cross-section check below.
STEP = 0.002


# --- an independent checker: brute force on the course as written, not the generator's code --


def project(route: Array, point: Array) -> tuple[float, Array, Array]:
    """Arc length, foot point and unit normal (left) of the route point closest to ``point``."""
    a, d = route[:-1], np.diff(route, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    t = np.clip(((point - a) * d).sum(axis=1) / length**2, 0.0, 1.0)
    foot = a + t[:, None] * d
    k = int(np.argmin(np.hypot(*(foot - point).T)))
    s = float(np.concatenate(([0.0], np.cumsum(length)))[k] + t[k] * length[k])
    tangent = d[k] / length[k]
    return s, foot[k], np.array([-tangent[1], tangent[0]])


def distance_to_polyline(points: Array, line: Array) -> Array:
    a, d = line[:-1], np.diff(line, axis=0)
    length2 = np.maximum((d * d).sum(axis=1), 1e-300)
    result = np.full(points.shape[0], np.inf)
    for chunk in range(0, points.shape[0], 256):
        p = points[chunk : chunk + 256, None, :] - a[None, :, :]
        t = np.clip((p * d[None]).sum(axis=2) / length2[None], 0.0, 1.0)
        dist = np.hypot(*(p - t[..., None] * d[None]).transpose(2, 0, 1))
        result[chunk : chunk + 256] = dist.min(axis=1)
    return result


def inside_rectangle(points: Array, rect: tuple[float, float, float, float, float]) -> Array:
    cx, cy, half_length, half_width, yaw = rect
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    along = np.cos(yaw) * dx + np.sin(yaw) * dy
    across = -np.sin(yaw) * dx + np.cos(yaw) * dy
    return np.asarray((np.abs(along) <= half_length) & (np.abs(across) <= half_width))


def blocked(course: Course, points: Array) -> npt.NDArray[np.bool_]:
    mask = np.zeros(points.shape[0], dtype=bool)
    centre = points.mean(axis=0)
    for thing in (*course.obstacles, *course.potholes):
        if isinstance(thing, Wall):
            for rect in thing.segment_boxes():
                mask |= inside_rectangle(points, rect)
            continue
        if math.hypot(thing.x - centre[0], thing.y - centre[1]) > 5.0:
            continue  # the cross-section is 6 m long: nothing farther can touch it
        if isinstance(thing, Barrel | Pothole):
            mask |= np.hypot(points[:, 0] - thing.x, points[:, 1] - thing.y) <= thing.radius
        else:
            rect = (thing.x, thing.y, thing.length / 2, thing.width / 2, thing.yaw)
            mask |= inside_rectangle(points, rect)
    return mask


def free_gap_at(course: Course, foot: Array, normal: Array, half: float = 2.0) -> float:
    """Longest free run across the lane on the cross-section through ``foot``.

    The cross-section reaches ``half`` metres either side of the route; it must cross both
    lines.
    """
    u = np.arange(-half, half + STEP / 2, STEP)
    points = foot[None, :] + u[:, None] * normal[None, :]
    near_lines = []
    for line in course.lines:
        array = np.array(line)
        close = np.hypot(*(array - foot).T) < half + 0.5
        if close.sum() >= 2:
            near_lines.append(array[np.flatnonzero(close).min() : np.flatnonzero(close).max() + 1])
    paint = np.zeros(u.size, dtype=bool)
    for near in near_lines:
        paint |= distance_to_polyline(points, near) <= course.line_width / 2
    left = u[paint & (u > 0)].min()
    right = u[paint & (u < 0)].max()
    free = (u > right) & (u < left) & ~blocked(course, points)
    # Longest run of consecutive free samples, from the edges of the runs.
    edges = np.diff(np.concatenate(([0], free.astype(np.int8), [0])))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    best = int(runs.max()) if runs.size else 0
    return (best - 1) * STEP


def stations(course: Course) -> list[float]:
    route = np.array(course.route)
    things = [t for t in (*course.obstacles, *course.potholes) if not isinstance(t, Wall)]
    return sorted(project(route, np.array([t.x, t.y]))[0] for t in things)


def circumradii(points: Array) -> Array:
    a, b, c = points[:-2], points[1:-1], points[2:]
    ab = np.hypot(*(b - a).T)
    bc = np.hypot(*(c - b).T)
    ca = np.hypot(*(a - c).T)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore"):
        return np.asarray(ab * bc * ca / (2.0 * cross))


def check_invariants(course: Course, params: GeneratorParams) -> None:
    route = np.array(course.route)
    length = course.route_length
    # The route's chords are shorter than the arcs they sample, by ds^2 / (24 R^2) relative.
    chord_loss = params.sample_step**2 / (24 * params.min_radius**2)
    assert params.min_length * (1 - chord_loss) - 1e-5 <= length <= params.max_length + 1e-5
    # Start: the route's first point, facing along it.
    assert (course.start.x, course.start.y) == course.route[0]
    d = route[1] - route[0]
    assert course.start.yaw == pytest.approx(math.atan2(d[1], d[0]), abs=1e-6)
    # Curvature: the route is sampled exactly on arcs, then rounded to 1e-6 m, which moves
    # the circumradius of 0.25 m triples by < 2e-4 of a 6 m radius.
    assert circumradii(route).min() >= params.min_radius * (1 - 1e-3)
    headings = np.arctan2(*np.diff(route, axis=0)[:, ::-1].T)
    assert np.abs(headings).max() <= math.radians(params.max_heading_deg) + 1e-3
    # Lane: two lines, lane_width apart at every sample, and no line point comes nearer the
    # route than half the lane (the lane never folds onto itself). The 2 mm is the sag of
    # the route's 0.25 m chords on the tightest arc.
    left, right = (np.array(line) for line in course.lines)
    assert np.hypot(*(left - right).T) == pytest.approx(params.lane_width, abs=1e-5)
    for line in (left, right):
        assert distance_to_polyline(line, route).min() >= params.lane_width / 2 - 2e-3
    # Obstacles: spaced groups, clear of the start and the goal, each leaving a gap.
    where = stations(course)
    if where:
        assert where[0] >= params.lead_in - 1e-3
        assert where[-1] <= length - params.lead_out + 1e-3
    steps = np.diff(where)
    # Things of one group share a cross-section; other groups are >= min_spacing away (less
    # 1 cm: projecting a point onto the sampled route moves it by a few mm at most).
    assert np.all((steps < 0.05) | (steps >= params.min_spacing - 0.01))
    for thing in (*course.obstacles, *course.potholes):
        assert isinstance(thing, Barrel | Box | Pothole)
        _, foot, normal = project(route, np.array([thing.x, thing.y]))
        # The brute-force run is short of the true gap by at most two samples.
        gap = free_gap_at(course, foot, normal, params.lane_width / 2 + 0.3)
        assert gap >= params.required_gap - 2 * STEP


# --- tests ---------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_gives_the_same_course(kind: str) -> None:
    assert generate_course(kind, 12345) == generate_course(kind, 12345)
    assert generate_course(kind, 12345) != generate_course(kind, 12346)


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_generated_courses_keep_their_invariants(kind: str, seed: int) -> None:
    course = generate_course(kind, seed)
    check_invariants(course, GENERATORS.get(kind).default_params)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 1])
def test_generated_courses_load_back_from_their_files(tmp_path: Path, kind: str, seed: int) -> None:
    course = generate_course(kind, seed)
    path = tmp_path / f"{kind}-{seed}.yaml"
    write_course(course, path)
    assert load_course(path) == course


def test_the_checker_catches_a_blocked_lane() -> None:
    # The independent checker must be able to fail: two barrels leaving 1.2 m gaps.
    course = generate_course("autonomous", 3)
    route = np.array(course.route)
    s = 30.0
    _, foot, normal = project(route, route[int(s / 0.25)])
    barrels = tuple(
        Barrel(float(p[0]), float(p[1]), 0.3, 0.95)
        for p in (foot + 0.45 * normal, foot - 0.7 * normal)
    )
    blocked_course = Course(
        name="blocked",
        route=course.route,
        lines=course.lines,
        start=course.start,
        obstacles=barrels,
    )
    gap = free_gap_at(blocked_course, foot, normal)
    assert 1.462 - 0.75 - 2 * STEP - 1e-9 <= gap <= 1.462 - 0.75 + 1e-9
    assert gap < GeneratorParams().required_gap


def test_autonomous_courses_have_barrels_pairs_and_potholes() -> None:
    courses = [generate_course("autonomous", seed) for seed in range(8)]
    assert all(len(c.obstacles) >= 5 for c in courses)
    assert all(isinstance(o, Barrel) for c in courses for o in c.obstacles)
    assert sum(len(c.potholes) for c in courses) >= 8
    assert all(p.radius == 0.30 for c in courses for p in c.potholes)
    assert all(o.radius == 0.30 and o.height == 0.95 for c in courses for o in c.obstacles)  # type: ignore[union-attr]
    # Some cross-sections hold two barrels side by side.
    pairs = 0
    for c in courses:
        where = np.array(
            stations(Course(name="b", route=c.route, start=c.start, obstacles=c.obstacles))
        )
        pairs += int(np.sum(np.diff(where) < 0.05))
    assert pairs >= 4
    # The tightest arcs reach the minimum radius: the radius check is not vacuous.
    smallest = min(circumradii(np.array(c.route)).min() for c in courses)
    assert smallest < 6.5


def test_debris_courses_have_small_boxes_on_a_wider_road() -> None:
    course = generate_course("debris", 4)
    left, right = (np.array(line) for line in course.lines)
    assert np.hypot(*(left - right).T) == pytest.approx(4.0, abs=1e-5)
    assert course.obstacles
    assert course.potholes == ()
    for box in course.obstacles:
        assert isinstance(box, Box)
        assert 0.2 <= box.length <= 0.5
        assert 0.2 <= box.width <= 0.5


def test_leader_course_has_a_leader_on_the_centreline_and_no_obstacles() -> None:
    course = generate_course("leader", 5)
    assert course.obstacles == ()
    assert course.potholes == ()
    leader = course.leader
    assert leader is not None
    assert leader.speed == 1.0
    assert leader.follow_distance == 2.0
    assert leader.radius == 0.30
    route = np.array(course.route)
    first = np.array(leader.path[0])
    s, foot, _ = project(route, first)
    assert s == pytest.approx(3.0, abs=1e-4)
    assert np.hypot(*(foot - first)) < 1e-4
    # It overruns the goal by leader_overrun (5 m) along the final heading.
    end = np.array(leader.path[-1])
    assert np.hypot(*(end - route[-1])) == pytest.approx(5.0, abs=1e-4)


def test_length_override() -> None:
    course = generate_course("autonomous", 9, length=40.0)
    assert course.route_length == pytest.approx(40.0, abs=1e-4)
    check_invariants(course, GeneratorParams(min_length=40.0, max_length=40.0))


def test_registry_refuses_duplicates_and_names_known_kinds() -> None:
    assert generator_kinds() == ["autonomous", "debris", "leader"]
    with pytest.raises(RegistryError, match="already registered"):
        GENERATORS.register("autonomous")(AutonomousGenerator())
    with pytest.raises(RegistryError, match=r"known: autonomous, debris, leader.*'debris'"):
        generate_course("debri", 1)


def test_bad_seed_and_params_are_refused() -> None:
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        generate_course("autonomous", -1)
    with pytest.raises(ValueError, match="min_length <= max_length"):
        GeneratorParams(min_length=300.0, max_length=100.0)
    with pytest.raises(ValueError, match="min_radius > lane_width / 2"):
        GeneratorParams(min_radius=1.0)
    with pytest.raises(ValueError, match="lead_in \\+ lead_out < min_length"):
        generate_course("autonomous", 1, length=10.0)


def test_sample_centreline_follows_arcs_exactly() -> None:
    # A left quarter circle of radius 8 from the origin ends at (8, 8) heading north.
    points, headings, s = sample_centreline([Piece.arc(8.0, 90.0)], 0.25)
    assert s[-1] == pytest.approx(4.0 * math.pi)
    assert points[-1] == pytest.approx([8.0, 8.0])
    assert headings[-1] == pytest.approx(math.pi / 2)
    assert np.hypot(points[:, 0], points[:, 1] - 8.0) == pytest.approx(8.0)
    # Straight then right arc: continuous, the arc's centre 5 m to the right of its start.
    points, headings, _ = sample_centreline([Piece(2.0), Piece.arc(5.0, -45.0)], 0.5)
    assert points[4] == pytest.approx([2.0, 0.0])
    assert np.hypot(points[4:, 0] - 2.0, points[4:, 1] + 5.0) == pytest.approx(5.0)
    assert headings[-1] == pytest.approx(-math.pi / 4)


def test_largest_gap_by_hand() -> None:
    assert largest_gap([], -1.0, 1.0) == 2.0
    assert largest_gap([(-0.2, 0.2)], -1.0, 1.0) == pytest.approx(0.8)
    assert largest_gap([(-2.0, -0.5), (0.1, 0.3)], -1.0, 1.0) == pytest.approx(0.7)
    assert largest_gap([(-0.5, 0.5), (0.4, 2.0)], -1.0, 1.0) == pytest.approx(0.5)
    assert largest_gap([(-3.0, 3.0)], -1.0, 1.0) == 0.0


def test_cross_section_gap_by_hand() -> None:
    # A lane along +x, 3 m between line centres: inner paint edges at +-1.462.
    barrel = Barrel(5.0, 0.6, 0.3, 0.95)
    assert cross_section_gap([barrel], (5.0, 0.0), 0.0, 3.0, 0.076) == pytest.approx(1.762)
    # A box rotated 90 deg blocks its length across the lane.
    box = Box(5.0, -0.2, 1.0, 0.2, math.pi / 2, 0.3)
    assert cross_section_gap([box], (5.0, 0.0), 0.0, 3.0, 0.076) == pytest.approx(1.462 - 0.3)
