"""Plane geometry shared by the judge, the simulated laser and the generators.

Every 3-D thing of a course reduces to two primitives: circles (barrels, the leader) and
oriented rectangles (boxes, and each segment of a wall). The vehicle's footprint is an
axis-aligned rectangle in ``base_link``.

The judge asks small questions at a high rate (is this wheel on a line? is anything near
the footprint?), so the per-query kernels here are scalar Python on a handful of candidates,
which beats numpy's per-call overhead at that size; the candidates come from bucket grids
built once per course, so that a query touches only the few things near it.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from navigator.config import VehicleParams
from navigator.jit import compiled
from navigator.sim.course import Barrel, Box, Course, Leader, Point, Rectangle
from navigator.types import FloatArray, IntArray, Pose2D


def _frozen_floats(rows: list[tuple[float, ...]], width: int) -> FloatArray:
    array = np.array(rows, dtype=np.float64).reshape(-1, width)
    array.setflags(write=False)
    return array


def _frozen_indices(values: list[int]) -> IntArray:
    array = np.array(values, dtype=np.intp)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class Solids:
    """The course's 3-D obstacles as arrays of primitives (world frame).

    Attributes:
        circles: (n, 4) rows ``x, y, radius, height``.
        circle_source: (n,) index of each circle's entry in ``course.obstacles``.
        boxes: (m, 6) rows ``x, y, half_length, half_width, yaw, height``.
        box_source: (m,) index of each box's entry in ``course.obstacles`` (a wall gives
            one box per segment, all with the wall's index).
    """

    circles: FloatArray
    circle_source: IntArray
    boxes: FloatArray
    box_source: IntArray

    @property
    def box_bound(self) -> FloatArray:
        """Radius of the circle around each box's centre that holds the whole box."""
        return np.hypot(self.boxes[:, 2], self.boxes[:, 3])


def course_solids(course: Course) -> Solids:
    """Split the course's obstacles into circles and oriented rectangles."""
    circles: list[tuple[float, ...]] = []
    circle_source: list[int] = []
    boxes: list[tuple[float, ...]] = []
    box_source: list[int] = []
    for i, obstacle in enumerate(course.obstacles):
        if isinstance(obstacle, Barrel):
            circles.append((obstacle.x, obstacle.y, obstacle.radius, obstacle.height))
            circle_source.append(i)
        elif isinstance(obstacle, Box):
            boxes.append(
                (
                    obstacle.x,
                    obstacle.y,
                    obstacle.length / 2,
                    obstacle.width / 2,
                    obstacle.yaw,
                    obstacle.height,
                )
            )
            box_source.append(i)
        else:
            for box in obstacle.segment_boxes():
                boxes.append((*box, obstacle.height))
                box_source.append(i)
    return Solids(
        circles=_frozen_floats(circles, 4),
        circle_source=_frozen_indices(circle_source),
        boxes=_frozen_floats(boxes, 6),
        box_source=_frozen_indices(box_source),
    )


class LeaderTrack:
    """Where the leader is: it drives its path at constant speed from t = 0, then stops."""

    def __init__(self, leader: Leader) -> None:
        self.leader = leader
        self._points = leader.path
        steps = [
            math.hypot(bx - ax, by - ay) for (ax, ay), (bx, by) in itertools.pairwise(leader.path)
        ]
        self._cumulative = [0.0, *itertools.accumulate(steps)]
        self.length = self._cumulative[-1]

    def position(self, t: float) -> Point:
        """The leader's centre [m] at time ``t`` [s] (clamped to the path's ends)."""
        s = min(max(self.leader.speed * t, 0.0), self.length)
        i = bisect.bisect_right(self._cumulative, s) - 1
        i = min(max(i, 0), len(self._points) - 2)
        step = self._cumulative[i + 1] - self._cumulative[i]
        f = 0.0 if step <= 0.0 else (s - self._cumulative[i]) / step
        (ax, ay), (bx, by) = self._points[i], self._points[i + 1]
        return (ax + f * (bx - ax), ay + f * (by - ay))


@dataclass(frozen=True, slots=True)
class Footprint:
    """The vehicle's outline in ``base_link``: ``rear <= x <= front``, ``|y| <= half_width``."""

    rear: float
    front: float
    half_width: float

    @classmethod
    def of(cls, vehicle: VehicleParams) -> Footprint:
        """The footprint of ``vehicle``: the axle sits ``axle_to_front`` behind the front."""
        return cls(
            rear=vehicle.axle_to_front - vehicle.length,
            front=vehicle.axle_to_front,
            half_width=vehicle.width / 2,
        )

    @property
    def centre_x(self) -> float:
        """Where the rectangle's centre lies along x in ``base_link``."""
        return (self.front + self.rear) / 2

    @property
    def half_length(self) -> float:
        """Half the rectangle's length."""
        return (self.front - self.rear) / 2

    @property
    def bound(self) -> float:
        """Radius of the circle around the centre that holds the whole footprint."""
        return math.hypot(self.half_length, self.half_width)

    def corners(self) -> FloatArray:
        """The four corners (4, 2) in ``base_link``, counter-clockwise from front-left."""
        return np.array(
            [
                [self.front, self.half_width],
                [self.rear, self.half_width],
                [self.rear, -self.half_width],
                [self.front, -self.half_width],
            ]
        )


def footprint_point_gap(footprint: Footprint, pose: Pose2D, x: float, y: float) -> float:
    """Distance [m] from the footprint at ``pose`` to the world point (x, y); 0 inside."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = x - pose.x, y - pose.y
    bx, by = c * dx + s * dy, -s * dx + c * dy
    over_x = max(footprint.rear - bx, bx - footprint.front, 0.0)
    over_y = max(abs(by) - footprint.half_width, 0.0)
    return math.hypot(over_x, over_y)


def footprint_circle_gap(
    footprint: Footprint, pose: Pose2D, x: float, y: float, radius: float
) -> float:
    """Signed gap [m] between the footprint and a circle: <= 0 where they touch or overlap."""
    return footprint_point_gap(footprint, pose, x, y) - radius


def footprint_box_gap(footprint: Footprint, pose: Pose2D, box: Rectangle) -> float:
    """Gap [m] between the footprint at ``pose`` and an oriented rectangle; 0 on contact.

    ``box`` is ``(x, y, half_length, half_width, yaw)`` in the world. Contact is decided by
    the separating-axis test on the four edge normals (touching counts); otherwise, since
    the closest points of two disjoint convex polygons include a vertex of one of them, the
    gap is the least of the 8 vertex-to-rectangle distances.
    """
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = box[0] - pose.x, box[1] - pose.y
    bx, by = c * dx + s * dy, -s * dx + c * dy  # box centre in base_link
    yaw = box[4] - pose.yaw
    cu, su = math.cos(yaw), math.sin(yaw)
    acu, asu = abs(cu), abs(su)
    hl, hw = box[2], box[3]
    fx, fy = footprint.half_length, footprint.half_width
    tx, ty = bx - footprint.centre_x, by
    # Separating axes: the footprint's x and y, the box's u = (cu, su) and v = (-su, cu).
    if not (
        abs(tx) > fx + hl * acu + hw * asu
        or abs(ty) > fy + hl * asu + hw * acu
        or abs(tx * cu + ty * su) > hl + fx * acu + fy * asu
        or abs(-tx * su + ty * cu) > hw + fx * asu + fy * acu
    ):
        return 0.0
    best = math.inf
    for a, b in ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)):
        # A corner of the box, in base_link, against the footprint ...
        px = bx + a * hl * cu - b * hw * su
        py = by + a * hl * su + b * hw * cu
        over_x = max(footprint.rear - px, px - footprint.front, 0.0)
        over_y = max(abs(py) - fy, 0.0)
        best = min(best, math.hypot(over_x, over_y))
        # ... and a corner of the footprint, in the box's frame, against the box.
        qx = (footprint.front if a > 0 else footprint.rear) - bx
        qy = b * fy - by
        over_u = max(abs(qx * cu + qy * su) - hl, 0.0)
        over_v = max(abs(-qx * su + qy * cu) - hw, 0.0)
        best = min(best, math.hypot(over_u, over_v))
    return best


def _cells(
    lo_x: float, lo_y: float, hi_x: float, hi_y: float, cell: float
) -> list[tuple[int, int]]:
    return [
        (ix, iy)
        for ix in range(math.floor(lo_x / cell), math.floor(hi_x / cell) + 1)
        for iy in range(math.floor(lo_y / cell), math.floor(hi_y / cell) + 1)
    ]


class SegmentGrid:
    """Many segments bucketed in a square grid, for "how far is the nearest one?" near a point.

    Each segment is listed in every cell its bounding box, grown by ``reach``, touches; so a
    query at a point finds every segment within ``reach`` of it in that point's one cell.
    Beyond ``reach`` the answer is only an upper bound (or inf where the cell is empty).
    """

    def __init__(
        self, polylines: Sequence[Sequence[Point]], reach: float, cell: float = 0.25
    ) -> None:
        self.reach = reach
        self.cell = cell
        self.count = 0
        buckets: dict[tuple[int, int], list[tuple[float, float, float, float, float]]] = {}
        for line in polylines:
            for (ax, ay), (bx, by) in itertools.pairwise(line):
                dx, dy = bx - ax, by - ay
                length2 = dx * dx + dy * dy
                # A zero-length segment is a point: t = 0 for it.
                segment = (ax, ay, dx, dy, 1.0 / length2 if length2 > 0.0 else 0.0)
                self.count += 1
                lo_x, hi_x = min(ax, bx) - reach, max(ax, bx) + reach
                lo_y, hi_y = min(ay, by) - reach, max(ay, by) + reach
                for key in _cells(lo_x, lo_y, hi_x, hi_y, cell):
                    buckets.setdefault(key, []).append(segment)
        self._buckets = {key: tuple(value) for key, value in buckets.items()}

    def distance(self, x: float, y: float) -> float:
        """Distance to the nearest segment listed in the cell of (x, y) (inf if none)."""
        segments = self._buckets.get((math.floor(x / self.cell), math.floor(y / self.cell)))
        if segments is None:
            return math.inf
        best = math.inf
        for ax, ay, dx, dy, inverse in segments:
            px, py = x - ax, y - ay
            t = min(max((px * dx + py * dy) * inverse, 0.0), 1.0)
            best = min(best, math.hypot(px - t * dx, py - t * dy))
        return best


class DiscGrid:
    """Things bounded by discs, bucketed so that a query lists those possibly near a point.

    A query at (x, y) returns (ascending) the index of every disc ``i`` with
    ``hypot(x - cx[i], y - cy[i]) <= bound[i] + reach``, and maybe a few more: the caller
    tests the candidates exactly.
    """

    def __init__(
        self, discs: Sequence[tuple[float, float, float]], reach: float, cell: float = 1.0
    ) -> None:
        self.reach = reach
        self.cell = cell
        buckets: dict[tuple[int, int], list[int]] = {}
        for i, (x, y, bound) in enumerate(discs):
            grow = bound + reach
            for key in _cells(x - grow, y - grow, x + grow, y + grow, cell):
                buckets.setdefault(key, []).append(i)
        self._buckets = {key: tuple(value) for key, value in buckets.items()}

    def near(self, x: float, y: float) -> tuple[int, ...]:
        """Candidate indices for the point (x, y)."""
        return self._buckets.get((math.floor(x / self.cell), math.floor(y / self.cell)), ())


@compiled
def _project_on_segments(
    segments: FloatArray, i0: int, i1: int, x: float, y: float, s_lo: float, s_hi: float
) -> tuple[float, float]:
    """Arc length and squared distance of the point of segments ``i0..i1 - 1`` nearest (x, y).

    Each row of ``segments`` is (start x, start y, dx, dy, arc length at start, length).
    """
    best_d2, best_s = math.inf, 0.0
    for i in range(i0, min(i1, segments.shape[0])):
        ax, ay, dx, dy, s0, length = segments[i]
        if length > 0.0:
            t = ((x - ax) * dx + (y - ay) * dy) / (length * length)
            # Only the part of a segment inside the window counts: one long segment
            # may reach far beyond it (the far leg of a hairpin, say).
            lo = (s_lo - s0) / length if s0 < s_lo else 0.0
            hi = (s_hi - s0) / length if s0 + length > s_hi else 1.0
            t = max(min(t, hi), lo)
        else:
            t = 0.0
        ex, ey = x - ax - t * dx, y - ay - t * dy
        d2 = ex * ex + ey * ey
        if d2 < best_d2:
            best_d2, best_s = d2, s0 + t * length
    return best_s, best_d2


class RouteTrack:
    """A polyline with arc length: projects points onto it, optionally within a window."""

    def __init__(self, points: Sequence[Point]) -> None:
        array = np.array(points, dtype=np.float64)
        self.points = array
        self.starts = array[:-1]
        self.deltas = np.diff(array, axis=0)
        lengths = np.hypot(self.deltas[:, 0], self.deltas[:, 1])
        self.lengths = lengths
        self.s_start = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
        self.s_end = self.s_start + lengths
        self.length = float(self.s_end[-1])
        # Plain lists for the bisections below; the projection itself is compiled.
        self._segments = np.column_stack((self.starts, self.deltas, self.s_start, lengths))
        self._s_start = self.s_start.tolist()
        self._s_end = self.s_end.tolist()

    def project(
        self, x: float, y: float, s_lo: float = -math.inf, s_hi: float = math.inf
    ) -> tuple[float, float]:
        """Arc length and distance of the route point closest to (x, y).

        Only the part of the route with arc length in ``[s_lo, s_hi]`` is searched, so that
        a route which doubles back is not short-cut onto its other leg.
        """
        count = self._segments.shape[0]
        i0 = min(bisect.bisect_left(self._s_end, s_lo), count - 1)
        i1 = max(bisect.bisect_right(self._s_start, s_hi), i0 + 1)
        best_s, best_d2 = _project_on_segments(self._segments, i0, i1, x, y, s_lo, s_hi)
        return best_s, math.sqrt(best_d2)

    def pose_at(self, s: float) -> tuple[Point, float]:
        """The point at arc length ``s`` (clamped) and the heading [rad] of its segment."""
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self.s_end, s, side="left"))
        k = min(k, self.starts.shape[0] - 1)
        f = 0.0 if self.lengths[k] <= 0.0 else (s - self.s_start[k]) / self.lengths[k]
        a, d = self.starts[k], self.deltas[k]
        point = (float(a[0] + f * d[0]), float(a[1] + f * d[1]))
        return point, math.atan2(float(d[1]), float(d[0]))
