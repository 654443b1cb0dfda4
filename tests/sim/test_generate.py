from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from navigator.registry import RegistryError
from navigator.sim.course import (
    Barrel,
    Box,
    Course,
    Obstacle,
    Pothole,
    Wall,
    load_course,
    write_course,
)
from navigator.sim.generate import (
    GENERATORS,
    AutonomousGenerator,
    GeneratorParams,
    LaneFrame,
    Piece,
    barrel_row,
    cross_section_gap,
    generate_course,
    generator_kinds,
    largest_gap,
    sample_centreline,
    u_of_barrels,
)

Array = npt.NDArray[np.float64]
KINDS = tuple(generator_kinds())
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


def check_lane_invariants(course: Course, params: GeneratorParams) -> None:
    """Length, start, curvature, heading bound and the lane's width: every kind's lane."""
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


def check_invariants(course: Course, params: GeneratorParams) -> None:
    """The lane, then obstacles in spaced groups, each group on one cross-section."""
    check_lane_invariants(course, params)
    length = course.route_length
    route = np.array(course.route)
    # Obstacles: spaced groups, clear of the start and the goal, each leaving a gap.
    where = stations(course)
    if where:
        # less 1 cm, as for the spacing below: the generator places a thing at arc length
        # >= lead_in, and projecting it back onto the sampled route moves it by a few mm
        # (autonomous seed 4330: a thing projects 2.2 mm before the lead-in's end)
        assert where[0] >= params.lead_in - 1e-2
        assert where[-1] <= length - params.lead_out + 1e-2
    steps = np.diff(where)
    # Things of one group share a cross-section; other groups are >= min_spacing away (less
    # 1 cm: projecting a point onto the sampled route moves it by a few mm at most). Within
    # a group, two things on one normal of a curve project onto the route's 0.25 m chords at
    # stations apart by up to |u1 - u2| sin(0.25 / (2 R)): 3 m x 0.25 / 12 m = 0.063 m across
    # the lane on the tightest (6 m) curve (slip seed 1162097047: 0.051 m).
    assert np.all((steps < 0.1) | (steps >= params.min_spacing - 0.01))
    for thing in (*course.obstacles, *course.potholes):
        assert isinstance(thing, Barrel | Box | Pothole)
        _, foot, normal = project(route, np.array([thing.x, thing.y]))
        # The brute-force run is short of the true gap by at most two samples.
        gap = free_gap_at(course, foot, normal, params.lane_width / 2 + 0.3)
        assert gap >= params.required_gap - 2 * STEP


# --- traps: the same brute force, on a grid of cross-sections over each trap -------------------


def lane_coordinates(route: Array, point: Array) -> tuple[float, float]:
    """Arc length along the route and signed distance to its left, of ``point``."""
    s, foot, normal = project(route, point)
    return s, float((point - foot) @ normal)


def extent(route: Array, thing: Obstacle) -> tuple[float, float, float, float]:
    """``(s_lo, s_hi, u_lo, u_hi)``: arc length and lateral extent of a barrel or a wall.

    Exact where the route is straight: a barrel's centre +- its radius, a wall's corners.
    """
    if isinstance(thing, Barrel):
        s, lateral = lane_coordinates(route, np.array([thing.x, thing.y]))
        r = thing.radius
        return s - r, s + r, lateral - r, lateral + r
    su = np.array([lane_coordinates(route, p) for p in corners(thing)])
    return su[:, 0].min(), su[:, 0].max(), su[:, 1].min(), su[:, 1].max()


def corners(thing: Obstacle) -> Array:
    """The corners of a wall's segment rectangles."""
    assert isinstance(thing, Wall)
    points = []
    for cx, cy, hl, hw, yaw in thing.segment_boxes():
        c, s = math.cos(yaw), math.sin(yaw)
        for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            points.append((cx + a * hl * c - b * hw * s, cy + a * hl * s + b * hw * c))
    return np.array(points)


class Trap:
    """Obstacles standing together along the route, as the checker finds them.

    (A plain class: test_builtin.py loads this file by path, outside ``sys.modules``, where
    a dataclass cannot be built.)
    """

    def __init__(self, things: list[Obstacle], s_lo: float, s_hi: float) -> None:
        self.things = things
        self.s_lo = s_lo  # [m] its extent along the route
        self.s_hi = s_hi

    @property
    def kind(self) -> str:
        if any(isinstance(t, Wall) for t in self.things):
            return "dead-end"
        return "wall" if self.s_hi - self.s_lo < 0.7 else "u"


def find_traps(course: Course) -> list[Trap]:
    """Cluster the obstacles by arc length: a new trap where 2 m of route lie between."""
    route = np.array(course.route)
    spans = []
    for thing in course.obstacles:
        s_lo, s_hi, _, _ = extent(route, thing)
        spans.append((s_lo, s_hi, thing))
    spans.sort(key=lambda span: span[0])
    traps: list[Trap] = []
    for lo, hi, thing in spans:
        if traps and lo - traps[-1].s_hi < 2.0:
            traps[-1].things.append(thing)
            traps[-1].s_hi = max(traps[-1].s_hi, hi)
        else:
            traps.append(Trap([thing], lo, hi))
    return traps


def free_mask(course: Course, route: Array, stations: Array, u: Array) -> npt.NDArray[np.bool_]:
    """Free samples (inside the paint's inner edges, in no obstacle) on each cross-section.

    The route must be straight over ``stations``: the paint is found on the first and last
    cross-sections (by distance to the line polylines) and the tighter edges used for all.
    """
    s_route = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))))
    foot = np.stack([np.interp(stations, s_route, route[:, i]) for i in (0, 1)], axis=1)
    _, _, normal = project(route, foot[len(foot) // 2])
    points = (foot[:, None, :] + u[None, :, None] * normal[None, None, :]).reshape(-1, 2)
    inside = np.ones(u.size, dtype=bool)
    for k in (0, -1):
        section = foot[k] + u[:, None] * normal[None, :]
        paint = np.zeros(u.size, dtype=bool)
        for line in course.lines:
            array = np.array(line)
            near = array[np.hypot(*(array - foot[k]).T) < u.max() + 1.0]
            paint |= distance_to_polyline(section, near) <= course.line_width / 2
        inside &= (u < u[paint & (u > 0)].min()) & (u > u[paint & (u < 0)].max())
    clear = ~blocked(course, points).reshape(stations.size, u.size)
    return clear & inside[None, :]


def runs(free: npt.NDArray[np.bool_], u: Array) -> list[tuple[float, float]]:
    """The free runs of one cross-section as (lo, hi) lateral positions of their samples."""
    edges = np.diff(np.concatenate(([0], free.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(u[a]), float(u[b])) for a, b in zip(starts, stops, strict=True)]


def check_trap_invariants(course: Course, params: GeneratorParams) -> None:
    """Traps on straights, inside the lane, apart, each with a way past the whole of it."""
    check_lane_invariants(course, params)
    assert course.potholes == ()
    assert all(isinstance(t, Barrel | Wall) for t in course.obstacles)
    route = np.array(course.route)
    length = course.route_length
    traps = find_traps(course)
    assert traps
    # Apart: clear lane to see each trap from (the approach) and to leave it (the exit).
    assert traps[0].s_lo >= params.lead_in + params.trap_approach - 0.01
    assert traps[-1].s_hi <= length - params.lead_out
    for a, b in itertools.pairwise(traps):
        assert b.s_lo - a.s_hi >= params.trap_approach + params.trap_exit - 0.01
    s_route = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))))
    heading = np.arctan2(*np.diff(route, axis=0)[:, ::-1].T)
    half = params.lane_width / 2 + 0.3
    u = np.arange(-half, half + STEP / 2, STEP)
    for trap in traps:
        # On a straight, from trap_approach before it to trap_exit after it (less 0.3 m:
        # the route's samples need not fall on the straight's ends).
        on = (s_route[:-1] >= trap.s_lo - params.trap_approach + 0.3) & (
            s_route[1:] <= trap.s_hi + params.trap_exit - 0.3
        )
        assert np.ptp(heading[on]) < 1e-4
        # Inside the lane: within the paint's inner edges, less 5 cm.
        for thing in trap.things:
            _, _, u_lo, u_hi = extent(route, thing)
            inner = params.lane_width / 2 - params.line_width / 2 - 0.05
            assert -inner - 1e-5 <= u_lo <= u_hi <= inner + 1e-5
        # A way past the whole trap: a straight band, free on every cross-section over it
        # (every 5 cm, and through every barrel's centre), as wide as the required gap.
        barrel_s = [
            lane_coordinates(route, np.array([b.x, b.y]))[0]
            for b in trap.things
            if isinstance(b, Barrel)
        ]
        stations = np.union1d(np.arange(trap.s_lo - 0.3, trap.s_hi + 0.3, 0.05), barrel_s)
        # (Only the trap's own obstacles: the clustering left everything else 2 m away.)
        alone = dataclasses.replace(course, obstacles=tuple(trap.things))
        free = free_mask(alone, route, stations, u)
        everywhere = np.all(free, axis=0)
        widest = max(b - a for a, b in runs(everywhere, u))
        assert widest >= params.required_gap - 2 * STEP
        check_trap_shape(trap, route, free, u, params)
    # No overlap between barrels.
    barrels = [t for t in course.obstacles if isinstance(t, Barrel)]
    for one, other in itertools.combinations(barrels, 2):
        assert math.hypot(one.x - other.x, one.y - other.y) > one.radius + other.radius
    # The route is clear of obstacles outside the traps, by 1 m.
    outside = np.ones(len(route), dtype=bool)
    for trap in traps:
        outside &= (s_route < trap.s_lo - 1.0) | (s_route > trap.s_hi + 1.0)
    for thing in course.obstacles:
        if isinstance(thing, Barrel):
            d = np.hypot(*(route[outside] - [thing.x, thing.y]).T) - thing.radius
        else:
            assert isinstance(thing, Wall)
            d = distance_to_polyline(route[outside], np.array(thing.points)) - thing.thickness / 2
        assert d.min() >= 1.0


def check_trap_shape(
    trap: Trap,
    route: Array,
    free: npt.NDArray[np.bool_],
    u: Array,
    params: GeneratorParams,
) -> None:
    """What makes each trap a trap: the straight line along the route runs into it."""
    body = params.vehicle_width
    if trap.kind == "u":
        check_u_opens_towards_the_start(trap, route, params)
        return
    # A wall: on the cross-section where the most is blocked, one way through as wide as the
    # body, not on the route (u = 0): the vehicle must steer to one side.
    k = int(np.argmin(free.sum(axis=1)))
    ways = [(a, b) for a, b in runs(free[k], u) if b - a >= body]
    assert len(ways) == 1
    ((lo, hi),) = ways
    assert lo > 0.0 or hi < 0.0
    if trap.kind == "wall":
        assert min(abs(lo), abs(hi)) >= params.trap_min_offset - 2 * STEP
        return
    # A dead end: the way out is at a line (within two samples of the paint's inner edge),
    # and on cross-sections before the closure an obstacle (the return) stands between the
    # route and the way out: the closure is in sight before the exit.
    inside = free.any(axis=0)
    edge = u[inside].max() if hi > 0 else u[inside].min()
    assert min(abs(hi - edge), abs(lo - edge)) <= 2 * STEP
    ahead = free[: max(k - 10, 1)]  # the cross-sections at least 0.5 m before the closure
    between = (u > 0.0) & (u < lo) if lo > 0.0 else (u < 0.0) & (u > hi)
    assert (~ahead[:, between]).any(axis=1).mean() > 0.5


def check_u_opens_towards_the_start(trap: Trap, route: Array, params: GeneratorParams) -> None:
    """A U: two arm ends on the mouth line, the route between them, closed sides and back."""
    body = params.vehicle_width
    barrels = [t for t in trap.things if isinstance(t, Barrel)]
    assert len(barrels) == len(trap.things)
    r = barrels[0].radius
    su = np.array([lane_coordinates(route, np.array([b.x, b.y])) for b in barrels])
    s, lateral = su[:, 0], su[:, 1]
    mouth, back = s.min(), s.max()
    left, right = lateral.max(), lateral.min()
    # The two barrels nearest the start are the ends of the arms, at the U's two sides.
    ends = np.sort(lateral[s < mouth + 0.01])
    assert ends == pytest.approx([right, left], abs=1e-4)
    # The route enters the mouth: it passes between the arms' inner surfaces, which are
    # wider apart than the body.
    assert right + r < 0.0 < left - r
    assert (left - r) - (right + r) > body
    # Closed: each arm (from the mouth to the back) and the back row (from side to side)
    # leave no gap the body could pass.
    for row, along in (
        (np.abs(lateral - left) < 0.01, s),
        (np.abs(lateral - right) < 0.01, s),
        (s > back - 0.01, lateral),
    ):
        ordered = np.sort(along[row])
        assert np.diff(ordered).max() - 2 * r < body
        assert ordered[-1] - ordered[0] > 2 * r
    # The barrels' centroid is ahead of the mouth: the U opens towards the start.
    assert s.mean() > mouth + r


def check_field_invariants(course: Course, params: GeneratorParams) -> None:
    """A field course (sim.field_generate's docstring), checked with shapely, by brute force."""
    import shapely  # noqa: PLC0415 -- the field kind's checker only

    field = course.field
    assert field is not None
    assert not course.lines
    assert not course.potholes
    ring = shapely.LinearRing(field.boundary)
    assert ring.is_simple
    polygon = shapely.Polygon(ring)
    assert polygon.area > 0.0
    assert polygon.contains(shapely.Point(course.start.x, course.start.y))
    barrels = [o for o in course.obstacles if isinstance(o, Barrel)]
    assert len(barrels) == len(course.obstacles)
    assert params.field_min_barrels <= len(barrels) <= params.field_max_barrels
    for b in barrels:
        centre = shapely.Point(b.x, b.y)
        assert polygon.contains(centre)
        assert ring.distance(centre) - b.radius >= params.field_edge_gap - 1e-5
        assert math.hypot(b.x - course.start.x, b.y - course.start.y) >= params.field_start_gap
    for a, b in itertools.combinations(barrels, 2):
        gap = math.hypot(a.x - b.x, a.y - b.y) - a.radius - b.radius
        assert gap >= params.field_barrel_gap - 1e-5
    # the judge's reachable area (the barrels grown by 0.5 m) is one piece
    grown = shapely.unary_union([shapely.Point(b.x, b.y).buffer(b.radius + 0.5) for b in barrels])
    reachable = polygon.difference(grown)
    assert isinstance(reachable, shapely.Polygon)
    assert course.time_limit == math.ceil(
        params.field_time_factor * polygon.area / params.detector_width
    )


def check_slip_invariants(course: Course, params: GeneratorParams) -> None:
    """The autonomous kind's invariants, and slippery regions along the lane.

    Every region is a simple polygon (the course model checked that), lies within
    ``lane_width / 2 + slip_margin`` of the route (a few mm more: the route's chords),
    between ``lead_in`` and ``lead_out`` of the goal, with a slip and creep within the
    kind's draws; regions do not overlap along the route.
    """
    check_invariants(course, params)
    assert course.terrain, "a slip course has slippery terrain"
    route = np.array(course.route)
    reach = params.lane_width / 2 + params.slip_margin
    spans = []
    for region in course.terrain:
        ring = np.array(region.polygon)
        assert distance_to_polyline(ring, route).max() <= reach + 0.01
        along = [project(route, point)[0] for point in ring]
        assert min(along) >= params.lead_in - 0.01
        assert max(along) <= course.route_length - params.lead_out + 0.01
        spans.append((min(along), max(along)))
        slip, creep = region.longitudinal_slip, region.lateral_creep
        assert slip == params.slip_bump_slip or 0.0 <= slip <= params.slip_max
        assert creep == 0.0 or params.slip_min_creep - 1e-6 <= abs(creep) <= params.slip_max_creep
    spans.sort()
    assert all(b[0] >= a[1] + params.slip_min_gap - 0.02 for a, b in itertools.pairwise(spans))


CHECKERS: dict[str, Callable[[Course, GeneratorParams], None]] = {
    "autonomous": check_invariants,
    "debris": check_invariants,
    "leader": check_invariants,
    "trap": check_trap_invariants,
    "field": check_field_invariants,
    "slip": check_slip_invariants,
}


# --- tests ---------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_gives_the_same_course(kind: str) -> None:
    assert generate_course(kind, 12345) == generate_course(kind, 12345)
    assert generate_course(kind, 12345) != generate_course(kind, 12346)


def test_every_registered_kind_has_a_checker() -> None:
    assert set(CHECKERS) == set(generator_kinds())


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=4330)  # autonomous: a thing 2.2 mm before the lead-in's end, projected
def test_generated_courses_keep_their_invariants(kind: str, seed: int) -> None:
    course = generate_course(kind, seed)
    CHECKERS[kind](course, GENERATORS.get(kind).default_params)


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
    assert generator_kinds() == ["autonomous", "debris", "field", "leader", "slip", "trap"]
    with pytest.raises(RegistryError, match="already registered"):
        GENERATORS.register("autonomous")(AutonomousGenerator())
    with pytest.raises(
        RegistryError, match=r"known: autonomous, debris, field, leader, slip, trap.*'debris'"
    ):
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


# --- traps ---------------------------------------------------------------------------------

TRAP = GENERATORS.get("trap").default_params


def test_trap_courses_mix_the_three_traps_and_say_so() -> None:
    seen = {"u": 0, "wall": 0, "dead-end": 0}
    for seed in range(8):
        course = generate_course("trap", seed)
        kinds = [trap.kind for trap in find_traps(course)]
        for kind in seen:
            seen[kind] += kinds.count(kind)
        # The description counts what the checker finds.
        assert course.description.endswith(
            f"traps: {kinds.count('u')} x U, {kinds.count('wall')} x offset gap, "
            f"{kinds.count('dead-end')} x dead end"
        )
        # The other kinds' lengths (a 1e-4 share lost to the chords of the arcs) and time
        # limit: length / 0.5 m/s, at least 120 s, in whole seconds.
        assert 100.0 * (1 - 1e-4) <= course.route_length <= 200.0 + 1e-5
        assert course.time_limit == math.ceil(max(120.0, course.route_length / 0.5))
    assert min(seen.values()) >= 3


def test_u_traps_open_towards_the_start() -> None:
    checked = 0
    for seed in range(6):
        course = generate_course("trap", seed)
        route = np.array(course.route)
        for trap in find_traps(course):
            if trap.kind == "u":
                check_u_opens_towards_the_start(trap, route, TRAP)
                checked += 1
    assert checked >= 4


def test_the_trap_checker_catches_a_closed_way_and_a_reversed_u() -> None:
    course = generate_course("trap", 2)  # three U traps, on straights heading along +x
    route = np.array(course.route)
    first = find_traps(course)[0]
    assert first.kind == "u"
    barrels = [b for b in first.things if isinstance(b, Barrel)]
    centres = np.array([(b.x, b.y) for b in barrels])
    s = np.array([lane_coordinates(route, c)[0] for c in centres])
    _, foot, normal = project(route, centres[np.argmin(s)])  # beside the mouth
    tangent = np.array([normal[1], -normal[0]])
    # A barrel 2.1 m to each side of the route, 1 m past the mouth: within the way on the
    # U's open side (which runs from the U, 1.1 to 1.3 m from the route, to the paint at
    # 2.712 m), leaving 0.5-0.7 m and 0.3 m beside it; no 1.45 m way is left.
    extra = tuple(
        Barrel(float(x), float(y), 0.3, 0.95)
        for x, y in (foot + tangent + side * 2.1 * normal for side in (1, -1))
    )
    closed = dataclasses.replace(course, obstacles=(*course.obstacles, *extra))
    with pytest.raises(AssertionError):
        check_trap_invariants(closed, TRAP)
    # The same U mirrored along the route about its middle: it opens towards the goal.
    middle = (s.min() + s.max()) / 2
    moved = centres + 2 * (middle - s)[:, None] * tangent[None, :]
    mirrored: list[Obstacle] = [
        Barrel(float(x), float(y), b.radius, b.height)
        for b, (x, y) in zip(barrels, moved, strict=True)
    ]
    with pytest.raises(AssertionError):
        check_u_opens_towards_the_start(Trap(mirrored, first.s_lo, first.s_hi), route, TRAP)


def test_u_of_barrels_by_hand() -> None:
    # Corners 3 x 0.7 = 2.1 m apart (laterals -1.05, +1.05), arms two spacings long: arm
    # barrels at along 0.3 (surface on the mouth line), 1.0 and 1.7, the back row at 1.7.
    barrels = u_of_barrels(LaneFrame((10.0, 0.0), 0.0), centre=0.0, spacing=0.7, arm_spacings=2)
    assert np.array([(b.x, b.y) for b in barrels]) == pytest.approx(
        np.array(
            [
                (10.3, -1.05),
                (11.0, -1.05),
                (11.7, -1.05),
                (11.7, -0.35),
                (11.7, 0.35),
                (11.7, 1.05),
                (11.0, 1.05),
                (10.3, 1.05),
            ]
        )
    )
    # Heading north: along is +y, the lane's left is -x.
    turned = u_of_barrels(
        LaneFrame((0.0, 0.0), math.pi / 2), centre=0.5, spacing=0.8, arm_spacings=3
    )
    assert (turned[0].x, turned[0].y) == pytest.approx((-0.5 + 1.2, 0.3))
    assert (turned[3].x, turned[3].y) == pytest.approx((-0.5 + 1.2, 0.3 + 3 * 0.8))
    with pytest.raises(ValueError, match="spacing must be > 2 radius"):
        u_of_barrels(LaneFrame((0.0, 0.0), 0.0), centre=0.0, spacing=0.6, arm_spacings=2)


def test_barrel_row_by_hand() -> None:
    # From 0.2 towards -2.662, 0.8 m apart: centres -0.1, -0.9, -1.7; a fourth (-2.5) would
    # reach -2.8, past the stop. The slit left, -2.0 to -2.662, is narrower than 0.8.
    row = barrel_row(LaneFrame((5.0, 0.0), 0.0), 0.3, 0.2, -2.662, 0.8)
    assert np.array([(b.x, b.y) for b in row]) == pytest.approx(
        np.array([(5.3, -0.1), (5.3, -0.9), (5.3, -1.7)])
    )
    assert barrel_row(LaneFrame((5.0, 0.0), 0.0), 0.3, 2.0, 2.5, 0.8) == []


def test_trap_parameters_that_cannot_fit_are_refused() -> None:
    # The offset gap needs the most: both sides of the centreline, 0.2 m to the gap's near
    # edge, the widest way (1.45 + 0.01 + 0.3, and 1e-4), a barrel (0.6) and 0.05 to the
    # paint: 2 x (0.2 + 1.76 + 0.6 + 0.05) = 5.22 m between the paint's inner edges.
    narrow = dataclasses.replace(TRAP, lane_width=4.0)
    with pytest.raises(ValueError, match=r"lane_width - line_width >= 5\.220 .* got 3\.924"):
        generate_course("trap", 0, params=narrow)
    loose = dataclasses.replace(TRAP, trap_max_barrel_gap=0.4)
    with pytest.raises(ValueError, match=r"trap_max_barrel_gap .* < vehicle_width"):
        generate_course("trap", 0, params=loose)
    with pytest.raises(ValueError, match="trap_u_fraction \\+ trap_wall_fraction <= 1"):
        GeneratorParams(trap_u_fraction=0.7, trap_wall_fraction=0.4)


def test_only_the_slip_kind_has_terrain() -> None:
    for kind in KINDS:
        for seed in (0, 1, 2):
            assert bool(generate_course(kind, seed).terrain) == (kind == "slip")


def test_slip_courses_hold_every_kind_of_region() -> None:
    # Over a few seeds: one side's mud, wet grass across the lane, a slope, a bump.
    seen = set()
    for seed in range(6):
        for region in generate_course("slip", seed).terrain:
            if region.longitudinal_slip == 0.8:
                seen.add("bump")
            elif region.lateral_creep:
                seen.add("slope")
            else:
                seen.add("mud or wet")
    assert seen == {"bump", "slope", "mud or wet"}
