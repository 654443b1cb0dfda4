"""Plane geometry shared by the judge, the simulated laser and the generators.

Every 3-D thing of a course reduces to two primitives: circles (barrels, the leader) and
oriented rectangles (boxes, and each segment of a wall). The vehicle's footprint is an
axis-aligned rectangle in ``base_link``. The kernels here are vectorised over obstacles so
that one numpy call handles all of them; lookups of the many short line segments go through
a bucket grid so that a query touches only the few segments near it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from navigator.config import VehicleParams
from navigator.sim.course import Barrel, Box, Course, Leader, Point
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
    def circle_bound(self) -> FloatArray:
        """Radius of each circle (its bounding circle)."""
        return self.circles[:, 2]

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
        points = np.array(leader.path, dtype=np.float64)
        self._points = points
        steps = np.hypot(*np.diff(points, axis=0).T)
        self._cumulative = np.concatenate(([0.0], np.cumsum(steps)))
        self.length = float(self._cumulative[-1])

    def position(self, t: float) -> Point:
        """The leader's centre [m] at time ``t`` [s] (clamped to the path's ends)."""
        s = min(max(self.leader.speed * t, 0.0), self.length)
        i = int(np.searchsorted(self._cumulative, s, side="right")) - 1
        i = min(max(i, 0), len(self._points) - 2)
        step = self._cumulative[i + 1] - self._cumulative[i]
        f = 0.0 if step <= 0.0 else (s - self._cumulative[i]) / step
        a, b = self._points[i], self._points[i + 1]
        return (float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1])))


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


def to_base(pose: Pose2D, points: FloatArray) -> FloatArray:
    """World points (..., 2) expressed in the frame ``pose`` (``base_from_world``)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx = points[..., 0] - pose.x
    dy = points[..., 1] - pose.y
    return np.stack((c * dx + s * dy, -s * dx + c * dy), axis=-1)


def to_world(pose: Pose2D, points: FloatArray) -> FloatArray:
    """Points (..., 2) given in the frame ``pose``, expressed in the world (``world_from_base``)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    x, y = points[..., 0], points[..., 1]
    return np.stack((pose.x + c * x - s * y, pose.y + s * x + c * y), axis=-1)


def rect_point_distance(footprint: Footprint, points: FloatArray) -> FloatArray:
    """Distance (...,) from the footprint to points (..., 2) in ``base_link``; 0 inside."""
    over_x = np.maximum(
        np.maximum(footprint.rear - points[..., 0], points[..., 0] - footprint.front), 0.0
    )
    over_y = np.maximum(np.abs(points[..., 1]) - footprint.half_width, 0.0)
    return np.asarray(np.hypot(over_x, over_y))


def footprint_circle_distance(
    footprint: Footprint, pose: Pose2D, circles: FloatArray
) -> FloatArray:
    """Signed gap (n,) between the footprint at ``pose`` and circles (n, >=3: x, y, r).

    Positive: the clearance [m]; zero or negative: they touch or overlap.
    """
    centres = to_base(pose, circles[:, :2])
    return rect_point_distance(footprint, centres) - circles[:, 2]


def footprint_box_distance(footprint: Footprint, pose: Pose2D, boxes: FloatArray) -> FloatArray:
    """Gap (m,) between the footprint at ``pose`` and oriented rectangles (m, >=5).

    Rows are ``x, y, half_length, half_width, yaw`` in the world. The gap is 0 where the
    two overlap or touch (separating-axis test on the four edge normals); otherwise the
    distance, which for two disjoint convex polygons is reached at a vertex of one of them,
    so it is the least of the 8 vertex-to-rectangle distances.
    """
    if boxes.shape[0] == 0:
        return np.empty(0)
    centre = to_base(pose, boxes[:, :2])
    yaw = boxes[:, 4] - pose.yaw
    cu, su = np.cos(yaw), np.sin(yaw)
    hl, hw = boxes[:, 2], boxes[:, 3]
    fx, fy = footprint.half_length, footprint.half_width
    tx = centre[:, 0] - footprint.centre_x
    ty = centre[:, 1]
    acu, asu = np.abs(cu), np.abs(su)
    # Separating axes: the footprint's x and y, the box's u = (cu, su) and v = (-su, cu).
    sep_x = np.abs(tx) > fx + hl * acu + hw * asu
    sep_y = np.abs(ty) > fy + hl * asu + hw * acu
    sep_u = np.abs(tx * cu + ty * su) > hl + fx * acu + fy * asu
    sep_v = np.abs(-tx * su + ty * cu) > hw + fx * asu + fy * acu
    separated = sep_x | sep_y | sep_u | sep_v
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    # Box corners in base_link: centre + a hl u + b hw v.
    lx = signs[None, :, 0] * hl[:, None]
    ly = signs[None, :, 1] * hw[:, None]
    corners = np.stack(
        (
            centre[:, None, 0] + lx * cu[:, None] - ly * su[:, None],
            centre[:, None, 1] + lx * su[:, None] + ly * cu[:, None],
        ),
        axis=-1,
    )
    to_footprint = rect_point_distance(footprint, corners).min(axis=1)
    # Footprint corners in each box's frame, then the clamp distance to the box.
    fc = footprint.corners()
    dx = fc[None, :, 0] - centre[:, None, 0]
    dy = fc[None, :, 1] - centre[:, None, 1]
    bx = dx * cu[:, None] + dy * su[:, None]
    by = -dx * su[:, None] + dy * cu[:, None]
    over_x = np.maximum(np.abs(bx) - hl[:, None], 0.0)
    over_y = np.maximum(np.abs(by) - hw[:, None], 0.0)
    to_box = np.hypot(over_x, over_y).min(axis=1)
    return np.where(separated, np.minimum(to_footprint, to_box), 0.0)


def point_segment_distance(
    points: FloatArray, starts: FloatArray, deltas: FloatArray, length2: FloatArray
) -> FloatArray:
    """Distances (p, k) from points (p, 2) to segments ``starts + t deltas``, t in [0, 1]."""
    px = points[:, None, 0] - starts[None, :, 0]
    py = points[:, None, 1] - starts[None, :, 1]
    t = np.clip((px * deltas[None, :, 0] + py * deltas[None, :, 1]) / length2[None, :], 0.0, 1.0)
    return np.asarray(np.hypot(px - t * deltas[None, :, 0], py - t * deltas[None, :, 1]))


class SegmentGrid:
    """Many segments bucketed in a square grid, for "how far is the nearest one?" near a point.

    Each segment is listed in every cell its bounding box, grown by ``reach``, touches; so a
    query at a point finds every segment within ``reach`` of it in that point's one cell.
    Beyond ``reach`` the answer is only an upper bound (or inf where the cell is empty).
    """

    def __init__(
        self, polylines: Sequence[Sequence[Point]], reach: float, cell: float = 1.0
    ) -> None:
        starts: list[Point] = []
        ends: list[Point] = []
        for line in polylines:
            starts.extend(line[:-1])
            ends.extend(line[1:])
        self.reach = reach
        self.cell = cell
        self.starts = np.array(starts, dtype=np.float64).reshape(-1, 2)
        self.deltas = np.array(ends, dtype=np.float64).reshape(-1, 2) - self.starts
        # A zero-length segment is a point: any positive divisor gives t = 0 for it.
        self.length2 = np.maximum(np.einsum("ij,ij->i", self.deltas, self.deltas), 1e-300)
        lo = np.minimum(self.starts, self.starts + self.deltas) - reach
        hi = np.maximum(self.starts, self.starts + self.deltas) + reach
        buckets: dict[tuple[int, int], list[int]] = {}
        first = np.floor(lo / cell).astype(np.int64)
        last = np.floor(hi / cell).astype(np.int64)
        for k in range(self.starts.shape[0]):
            for ix in range(int(first[k, 0]), int(last[k, 0]) + 1):
                for iy in range(int(first[k, 1]), int(last[k, 1]) + 1):
                    buckets.setdefault((ix, iy), []).append(k)
        self._buckets = {key: np.array(value, dtype=np.intp) for key, value in buckets.items()}

    def nearest_distance(self, points: FloatArray) -> FloatArray:
        """For each point (p, 2): the distance to the nearest segment listed in its cell."""
        result = np.full(points.shape[0], math.inf)
        for i in range(points.shape[0]):
            key = (math.floor(points[i, 0] / self.cell), math.floor(points[i, 1] / self.cell))
            near = self._buckets.get(key)
            if near is None:
                continue
            d = point_segment_distance(
                points[i : i + 1], self.starts[near], self.deltas[near], self.length2[near]
            )
            result[i] = d.min()
        return result


class RouteTrack:
    """A polyline with arc length: projects points onto it, optionally within a window."""

    def __init__(self, points: Sequence[Point]) -> None:
        array = np.array(points, dtype=np.float64)
        self.points = array
        self.starts = array[:-1]
        self.deltas = np.diff(array, axis=0)
        lengths = np.hypot(self.deltas[:, 0], self.deltas[:, 1])
        self.lengths = lengths
        self.length2 = np.maximum(lengths * lengths, 1e-300)
        self.s_start = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
        self.s_end = self.s_start + lengths
        self.length = float(self.s_end[-1])

    def project(
        self, x: float, y: float, s_lo: float = -math.inf, s_hi: float = math.inf
    ) -> tuple[float, float]:
        """Arc length and distance of the route point closest to (x, y).

        Only segments overlapping ``[s_lo, s_hi]`` of arc length are searched, so that a
        route which doubles back is not short-cut onto its other leg.
        """
        i0 = int(np.searchsorted(self.s_end, s_lo, side="left"))
        i1 = int(np.searchsorted(self.s_start, s_hi, side="right"))
        i0 = min(i0, self.starts.shape[0] - 1)
        i1 = max(i1, i0 + 1)
        starts = self.starts[i0:i1]
        deltas = self.deltas[i0:i1]
        px = x - starts[:, 0]
        py = y - starts[:, 1]
        t = (px * deltas[:, 0] + py * deltas[:, 1]) / self.length2[i0:i1]
        # Only the part of each segment inside the window counts: one long segment may
        # reach far beyond it (the far leg of a hairpin, say).
        lengths = np.maximum(self.lengths[i0:i1], 1e-300)
        t_lo = np.maximum((s_lo - self.s_start[i0:i1]) / lengths, 0.0)
        t_hi = np.minimum((s_hi - self.s_start[i0:i1]) / lengths, 1.0)
        t = np.minimum(np.maximum(t, t_lo), np.maximum(t_hi, t_lo))
        d2 = (px - t * deltas[:, 0]) ** 2 + (py - t * deltas[:, 1]) ** 2
        k = int(np.argmin(d2))
        s = float(self.s_start[i0 + k] + t[k] * self.lengths[i0 + k])
        return s, math.sqrt(float(d2[k]))

    def pose_at(self, s: float) -> tuple[Point, float]:
        """The point at arc length ``s`` (clamped) and the heading [rad] of its segment."""
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self.s_end, s, side="left"))
        k = min(k, self.starts.shape[0] - 1)
        f = 0.0 if self.lengths[k] <= 0.0 else (s - self.s_start[k]) / self.lengths[k]
        a, d = self.starts[k], self.deltas[k]
        point = (float(a[0] + f * d[0]), float(a[1] + f * d[1]))
        return point, math.atan2(float(d[1]), float(d[0]))
