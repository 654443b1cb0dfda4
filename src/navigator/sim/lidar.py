"""A simulated SICK LMS-200: 361 beams at 0.5 deg over 180 deg, 8 m range mode (paper, 3.2).

Model:

- Geometry: beam i points at ``angle_min + i * angle_increment`` in the laser frame
  (REP-103: 0 ahead, left positive, -90..+90 deg). The laser sits at ``LaserMount`` in
  ``base_link`` (0.35 m ahead of the axle, 0.40 m up) and scans a horizontal plane.
- What it sees: 3-D things only. Barrels and the leader are circles, boxes are oriented
  rectangles, walls are their thick segments (square caps, as in the course model). Lines
  and potholes are paint on the ground and return nothing. A thing whose ``height`` does
  not reach the scan plane (``height <= mount.z``) is passed over, as by the real sensor:
  low debris is for the cameras to find. The leader counts as barrel-tall.
- Ranges: the nearest hit along each beam (occlusion). Nothing within ``range_max``
  (8 m: the LMS-200's 8 m / mm mode, whose largest code 8183 mm means "no return") gives
  ``inf``. Gaussian range noise (sigma 0.01 m; the datasheet's typical +-15 mm at 1 sigma
  is of this order) is added to every return, drawn from the ``numpy.random.Generator``
  passed in; a noisy range below ``range_min`` is clipped to it and one beyond
  ``range_max`` becomes ``inf``.
- Rate: 37.5 Hz (:attr:`Lms200Params.scan_rate`). The mirror turns at 75 Hz; a 0.5 deg
  scan interlaces two 1 deg sweeps, so a full 361-beam scan is ready every second turn.
  (The real serial link at 38.4 kbaud delivers fewer; the simulator models the sensor,
  not a slow link.) All beams of a scan are taken at one instant; the motion blur of the
  13 ms sweep is not modelled.

Ray casting is vectorised: all beams against all nearby circles in one (beams, circles)
array pass, and the same against nearby rectangles with the slab method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import LaserMount
from navigator.sim.course import Course
from navigator.sim.shapes import LeaderTrack, course_solids
from navigator.types import FloatArray, LaserScan, Pose2D

# A beam direction component smaller than this is replaced by it: the slab method then
# treats the beam as parallel to that pair of box faces, without dividing by zero.
_PARALLEL = 1e-12


@dataclass(frozen=True, slots=True)
class Lms200Params:
    """Scan geometry, range mode, noise and rate of the simulated LMS-200."""

    beam_count: int = 361
    angle_min: float = -math.pi / 2
    angle_increment: float = math.pi / 360  # 0.5 deg
    range_min: float = 0.0
    range_max: float = 8.0  # [m] 8 m range mode
    range_noise: float = 0.01  # [m] standard deviation of the Gaussian range error
    scan_rate: float = 37.5  # [Hz] interlaced 0.5 deg scans at a 75 Hz mirror

    def __post_init__(self) -> None:
        if self.beam_count < 1:
            msg = f"Lms200Params.beam_count must be >= 1, got {self.beam_count}"
            raise ValueError(msg)
        for name in ("angle_min", "angle_increment", "range_min", "range_max", "range_noise"):
            if not math.isfinite(getattr(self, name)):
                msg = f"Lms200Params.{name} must be finite, got {getattr(self, name)!r}"
                raise ValueError(msg)
        if self.angle_increment <= 0.0:
            msg = f"Lms200Params.angle_increment must be > 0, got {self.angle_increment}"
            raise ValueError(msg)
        if not 0.0 <= self.range_min < self.range_max:
            msg = (
                "Lms200Params needs 0 <= range_min < range_max, got "
                f"{self.range_min}, {self.range_max}"
            )
            raise ValueError(msg)
        if self.range_noise < 0.0:
            msg = f"Lms200Params.range_noise must be >= 0, got {self.range_noise}"
            raise ValueError(msg)
        if not (math.isfinite(self.scan_rate) and self.scan_rate > 0.0):
            msg = f"Lms200Params.scan_rate must be finite and > 0, got {self.scan_rate}"
            raise ValueError(msg)

    @property
    def period(self) -> float:
        """Time between scans [s]."""
        return 1.0 / self.scan_rate


class SimulatedLms200:
    """Casts the LMS-200's beams into a course.

    Args:
        course: the world; its obstacles are fixed, its leader moves with time.
        mount: where the laser sits on the vehicle (``laser2base``).
        params: scan geometry, range mode, noise and rate.
    """

    def __init__(
        self,
        course: Course,
        mount: LaserMount | None = None,
        params: Lms200Params | None = None,
    ) -> None:
        self.course = course
        self.mount = mount if mount is not None else LaserMount()
        self.params = params if params is not None else Lms200Params()
        solids = course_solids(course)
        # Only what reaches the scan plane can reflect the beam.
        self._circles = np.ascontiguousarray(solids.circles[solids.circles[:, 3] > self.mount.z])
        boxes = solids.boxes[solids.boxes[:, 5] > self.mount.z]
        self._boxes = np.ascontiguousarray(boxes)
        self._box_bound = np.hypot(boxes[:, 2], boxes[:, 3])
        self._box_cos = np.cos(boxes[:, 4])
        self._box_sin = np.sin(boxes[:, 4])
        self._leader = LeaderTrack(course.leader) if course.leader is not None else None
        p = self.params
        self._beam_angles = p.angle_min + p.angle_increment * np.arange(p.beam_count)
        self._beam_cos = np.cos(self._beam_angles)
        self._beam_sin = np.sin(self._beam_angles)

    @property
    def period(self) -> float:
        """Time between scans [s] (1 / scan_rate)."""
        return self.params.period

    def laser_pose(self, pose: Pose2D) -> Pose2D:
        """The laser's pose in the world for the vehicle (base_link) at ``pose``."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        m = self.mount
        return Pose2D(pose.x + c * m.x - s * m.y, pose.y + s * m.x + c * m.y, pose.yaw + m.yaw)

    def true_ranges(self, pose: Pose2D, t: float = 0.0) -> FloatArray:
        """Noise-free range of every beam [m] (inf: no return within range_max).

        Args:
            pose: base_link in the world.
            t: simulated time [s], for the leader's position.
        """
        laser = self.laser_pose(pose)
        c, s = math.cos(laser.yaw), math.sin(laser.yaw)
        # World directions of the beams: rotate the laser-frame unit vectors by the yaw.
        dx = c * self._beam_cos - s * self._beam_sin
        dy = s * self._beam_cos + c * self._beam_sin
        reach = self.params.range_max
        ranges = np.full(self.params.beam_count, math.inf)
        circles = self._circles[:, :3]
        if self._leader is not None:
            lx, ly = self._leader.position(t)
            circles = np.vstack((circles, [[lx, ly, self._leader.leader.radius]]))
        if circles.shape[0]:
            self._cast_circles(laser, (dx, dy), circles, ranges)
        if self._boxes.shape[0]:
            self._cast_boxes(laser, (dx, dy), ranges)
        ranges[ranges > reach] = math.inf
        return ranges

    def scan(self, pose: Pose2D, stamp: float, rng: np.random.Generator | None = None) -> LaserScan:
        """One scan from the vehicle at ``pose`` at time ``stamp`` [s].

        Args:
            pose: base_link in the world.
            stamp: simulated time [s]; it places the leader and stamps the scan.
            rng: source of the range noise; None gives a noise-free scan. One draw of
                ``beam_count`` normals is taken per scan whatever is in view, so the
                stream of draws does not depend on the course.
        """
        p = self.params
        ranges = self.true_ranges(pose, stamp)
        if rng is not None and p.range_noise > 0.0:
            noise = rng.normal(0.0, p.range_noise, p.beam_count)
            hit = np.isfinite(ranges)
            ranges[hit] = np.maximum(ranges[hit] + noise[hit], p.range_min)
            ranges[ranges > p.range_max] = math.inf
        return LaserScan(
            angle_min=p.angle_min,
            angle_increment=p.angle_increment,
            range_min=p.range_min,
            range_max=p.range_max,
            ranges=ranges,
            stamp=stamp,
        )

    def _cast_circles(
        self,
        laser: Pose2D,
        directions: tuple[FloatArray, FloatArray],
        circles: FloatArray,
        ranges: FloatArray,
    ) -> None:
        """Lower ``ranges`` in place to the nearest hit of each beam on ``circles`` (x, y, r)."""
        dx, dy = directions
        c, s = math.cos(laser.yaw), math.sin(laser.yaw)
        reach = self.params.range_max
        ox = circles[:, 0] - laser.x
        oy = circles[:, 1] - laser.y
        r = circles[:, 2]
        # Circles out of reach, or wholly behind the scan's half plane, cannot be hit.
        ahead = c * ox + s * oy
        near = (np.hypot(ox, oy) < reach + r) & (ahead > -r)
        if not near.any():
            return
        ox, oy, r = ox[near], oy[near], r[near]
        # |t d - o|^2 = r^2  ->  t = b -+ sqrt(b^2 - (|o|^2 - r^2)), b = d . o
        b = dx[:, None] * ox[None, :] + dy[:, None] * oy[None, :]
        inside = ox * ox + oy * oy - r * r
        disc = b * b - inside[None, :]
        with np.errstate(invalid="ignore"):
            t = b - np.sqrt(disc)
        # A laser inside a circle sees it at range 0; a miss or a circle behind sees nothing.
        t = np.where(inside[None, :] <= 0.0, 0.0, t)
        t = np.where((disc >= 0.0) & (t >= 0.0), t, math.inf)
        np.minimum(ranges, t.min(axis=1), out=ranges)

    def _cast_boxes(
        self, laser: Pose2D, directions: tuple[FloatArray, FloatArray], ranges: FloatArray
    ) -> None:
        """Lower ``ranges`` in place to the nearest hit of each beam on the visible boxes."""
        dx, dy = directions
        c, s = math.cos(laser.yaw), math.sin(laser.yaw)
        reach = self.params.range_max
        boxes = self._boxes
        ox = boxes[:, 0] - laser.x
        oy = boxes[:, 1] - laser.y
        bound = self._box_bound
        near = (np.hypot(ox, oy) < reach + bound) & (c * ox + s * oy > -bound)
        if not near.any():
            return
        bc, bs = self._box_cos[near], self._box_sin[near]
        hl, hw = boxes[near, 2], boxes[near, 3]
        # The laser origin and the beam directions in each box's own frame.
        px = -(ox[near] * bc + oy[near] * bs)
        py = -(-ox[near] * bs + oy[near] * bc)
        ux = dx[:, None] * bc[None, :] + dy[:, None] * bs[None, :]
        uy = -dx[:, None] * bs[None, :] + dy[:, None] * bc[None, :]
        ux = np.where(np.abs(ux) < _PARALLEL, _PARALLEL, ux)
        uy = np.where(np.abs(uy) < _PARALLEL, _PARALLEL, uy)
        # Slab method: the beam is inside the box between the latest entry and earliest exit.
        tx1 = (-hl[None, :] - px[None, :]) / ux
        tx2 = (hl[None, :] - px[None, :]) / ux
        ty1 = (-hw[None, :] - py[None, :]) / uy
        ty2 = (hw[None, :] - py[None, :]) / uy
        t_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
        t_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
        hit = (t_in <= t_out) & (t_out >= 0.0)
        t = np.where(hit, np.maximum(t_in, 0.0), math.inf)
        np.minimum(ranges, t.min(axis=1), out=ranges)
