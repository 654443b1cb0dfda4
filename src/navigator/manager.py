"""The Navigation Manager: the one loop that runs the stack (paper, section 2).

Every sensor delivers timestamped samples at its own rate; the manager keeps the latest of
each, knows how old each is, and on every cycle fuses what is fresh enough:

* laser older than ``laser_stale`` (0.3 s) -> stop: the laser is the only sensor of 3-D
  obstacles;
* camera evidence older than ``camera_stale`` (0.5 s) -> fuse the laser alone, and cap the
  speed at ``degraded_speed`` (lines and potholes are then unseen);
* encoders older than ``encoder_stale`` (0.2 s) -> stop: the motor controller is not
  answering.

The manager keeps the **local map** (:mod:`navigator.mapping.local_map`): a rolling grid in
the odometry frame (dead reckoning from the encoders, section 3.3) into which every scan
writes its returns and every vision cycle its evidence grid, each at the pose the vehicle
had when the sensor sampled it (the odometry history interpolated to the sample's stamp:
motion compensation). The vision histogram the planner fuses is computed from the map at
every cycle, so paint and potholes that have passed under the cameras' near edge, and
obstacles that have left the laser's view, still count.

Before a command leaves, the footprint guard (:mod:`navigator.planning.guard`) sweeps the
vehicle along it: the body against the remembered laser returns, the wheels (and the body)
against the remembered camera marks on the ground.

It also owns the run state: ``idle`` until started, ``running``, ``stopped`` (by the user)
and ``estop`` (emergency stop, until cleared by a new start). Each transition is logged
(``logging`` and :attr:`NavigationManager.transitions`). Outside ``running`` the command is
always a stop.

Modes (``mode``):

* ``autonomous`` (the default): lanes and obstacles, the fused histogram and the planner,
  as above.
* ``leader``: follow the leader (paper, section 3.2). Each scan is cut into segments by the
  first derivative of range (:mod:`navigator.perception.laser_segments`); the target is
  tracked in the odometry frame by its predicted position
  (:mod:`navigator.perception.tracking`), the odometry pose of the moment mapping the
  segments there; each cycle the track, predicted to the cycle's time and brought back to
  ``base_link``, is followed by :mod:`navigator.planning.leader` (steer toward it, speed to
  hold ``config.leader.follow_distance``), and a lost target stops the vehicle. The
  staleness rules for the laser and the encoders and the run states apply unchanged. The
  cameras are not used: the paper's leader event has no lanes to keep, and the leader is
  seen by the laser; camera staleness therefore neither caps the speed nor shows in the
  cycle (its ``vision`` is None). The footprint guard still checks every command against
  the remembered laser points, but not against the target's own: a moving leader would
  leave a trail of remembered points along the very path to follow. So the points of a
  scan within the target's radius plus ``leader.exclusion_margin`` of its estimated centre
  (and those of the segment taken as the target) are not remembered, and remembered points
  that close to its current predicted centre are left out of the guard's check. Other
  obstacles are guarded against as in ``autonomous``. Each cycle reports the track
  (:class:`TargetReport`) in :attr:`CycleResult.target`.
* ``coverage``: sweep a field (landmine search; :mod:`navigator.planning.sweep`, given the
  field as a :class:`~navigator.planning.sweep.CoverageTask` in the odometry frame). The
  driver gets each scan's returns and drives row by row; between rows the alleyway planner,
  given the driver's goal bearing, steers on the fused histogram (laser and map, as in
  ``autonomous``); the caps and the footprint guard check every command (against the
  driver's obstacle cells too), and a turn on the spot the guard refuses becomes a slow
  forward turn. No backward penalty, no recovery. Each cycle reports the driver's step in
  :attr:`CycleResult.coverage`; ``done`` there means nothing reachable is left to cover.

The manager does no I/O itself: the simulator or the hardware loop feeds it samples and
sends its commands on.
"""

from __future__ import annotations

import bisect
import enum
import logging
import math
from collections import deque
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from navigator.config import NavigatorConfig
from navigator.fusion.grid_vfh import VisionHistogram, grid_histogram, grid_sector_table
from navigator.fusion.vfh import LaserHistogram, LaserHistogrammer, fuse_histograms
from navigator.geometry.frames import base_from_world, world_from_base
from navigator.geometry.grid import grid_from_params
from navigator.jit import compiled
from navigator.mapping.local_map import LocalMap
from navigator.mapping.shadow import in_shadow, unshadowed_grid
from navigator.perception import laser_segments
from navigator.perception.laser_segments import Segment, segment_scan, valid_beams
from navigator.perception.odometry import CasterAidedOdometry, OdometryError
from navigator.perception.tracking import TargetEstimate, TargetTracker
from navigator.planning import PlanResult, clearance, guard, make_planner
from navigator.planning.alleyway import AlleywayPlanner
from navigator.planning.caps import capped, history_free_caps
from navigator.planning.guard import GroundMarks, GuardParams, guarded_command
from navigator.planning.leader import follow_command
from navigator.planning.pockets import PocketFinder, PocketGrid, pocket_histogram
from navigator.planning.recovery import Recovery, RecoveryPhase, RecoveryStep
from navigator.planning.sweep import CoverageSweep, CoverageTask, SweepStep
from navigator.types import (
    BoolArray,
    CasterReading,
    EncoderReading,
    EvidenceGrid,
    FloatArray,
    LaserScan,
    PolarHistogram,
    Pose2D,
    SteeringCommand,
)

log = logging.getLogger("navigator.manager")
# Camera marks this far beyond the nearest laser return of their bearing are its image
# (mapping.shadow): a pothole right behind a barrel is kept, a wall's painted shadow not.
SHADOW_MARGIN = 0.25  # [m]
RETURN_RADIUS = 0.05  # [m] a return's extent: about the spacing of the returns at 4 m
# The recovery turns towards where the map's shortest way on is this far on (pockets).
WAY_REACH = 1.5  # [m]

GUARD_NOTE = "footprint guard: slowed or stopped"
# coverage: a refused turn on the spot becomes the planner's towards this bearing at most
_FORWARD_TURN = math.radians(80.0)
_FORWARD_SPEED = 0.3  # [m/s]


class RunState(enum.StrEnum):
    """Where the run is."""

    IDLE = "idle"
    RUNNING = "running"
    STOPPED = "stopped"
    ESTOP = "estop"


class Mode(enum.StrEnum):
    """What the manager drives by (module docstring)."""

    AUTONOMOUS = "autonomous"  # lanes and obstacles: the fused histogram and the planner
    LEADER = "leader"  # follow the leader: laser segments, the target track
    COVERAGE = "coverage"  # sweep a field in rows (planning.sweep), alleyway between them


@dataclass(frozen=True, slots=True)
class TargetReport:
    """The follow-the-leader target as one cycle saw it (leader mode only)."""

    lost: bool  # no target to follow: the vehicle stops
    estimate: TargetEstimate | None  # odom frame, predicted to the cycle; None: never acquired
    position_base: tuple[float, float] | None  # [m] its centre in base_link now
    distance: float  # [m] base_link's origin to its centre; inf without an estimate
    bearing: float  # [rad] of its centre from base_link, left positive; nan without one


@dataclass(frozen=True, slots=True)
class ManagerParams:
    """Staleness limits [s] and the degraded-mode speed cap [m/s]."""

    laser_stale: float = 0.3
    camera_stale: float = 0.5
    encoder_stale: float = 0.2
    degraded_speed: float = 1.0
    guard: GuardParams = field(default_factory=GuardParams)
    pose_history: float = 2.0  # [s] of odometry kept to place late samples where they were


@dataclass(frozen=True, slots=True)
class Transition:
    """One change of run state."""

    stamp: float
    before: RunState
    after: RunState
    reason: str


@dataclass(frozen=True, slots=True)
class CycleResult:
    """What one cycle decided, and on what."""

    stamp: float
    command: SteeringCommand
    state: RunState
    laser: PolarHistogram | None  # None: no fresh laser, the vehicle stops
    vision: PolarHistogram | None  # None: no fresh camera evidence (or no cameras)
    plan: PlanResult | None  # None when the cycle stopped before planning
    laser_age: float  # [s] inf: never received
    camera_age: float
    encoder_age: float
    note: str  # why the command is what it is, beyond the planner's own reason
    guarded: bool = False  # the footprint guard changed the planner's command
    target: TargetReport | None = None  # leader mode: the followed target; None otherwise
    recovery: RecoveryPhase = RecoveryPhase.NAVIGATE  # the recovery's phase (autonomous)
    coverage: SweepStep | None = None  # coverage mode: the driver's step; None otherwise


@dataclass(frozen=True, slots=True)
class _Stamped:
    stamp: float
    histogram: PolarHistogram


@dataclass(frozen=True, slots=True)
class _StampedScan:
    stamp: float
    analysis: LaserHistogram  # the histogram, unknown sectors, valid share, field of view


class NavigationManager:
    """Latest-sample buffers, staleness rules, run state, and the fused planning cycle."""

    def __init__(
        self,
        config: NavigatorConfig,
        planner: str = "alleyway",
        params: ManagerParams | None = None,
        *,
        expect_cameras: bool = True,
        mode: Mode | str = Mode.AUTONOMOUS,
        coverage: CoverageTask | None = None,
    ) -> None:
        self.config = config
        try:
            self.mode = Mode(mode)
        except ValueError:
            known = ", ".join(m.value for m in Mode)
            msg = f"unknown navigation mode {mode!r} (known: {known})"
            raise ValueError(msg) from None
        self.params = params if params is not None else ManagerParams()
        self.expect_cameras = expect_cameras
        self.histogrammer = LaserHistogrammer(config.vfh, config.laser, config.laser_validity)
        self.planner = make_planner(planner, config)
        # coverage mode steers towards its goals with the paper's planner, given a bearing
        self.goal_planner = AlleywayPlanner(config) if self.mode == Mode.COVERAGE else None
        guard.load_kernels()
        clearance.load_kernels()
        laser_segments.load_kernels()
        ranges = np.ones(1)
        ranges.setflags(write=False)  # as a LaserScan holds them
        _odom_from_scan(ranges, np.ones(1, dtype=np.bool_), 0.0, 0.1, np.zeros(6), np.empty((1, 2)))
        self.state = RunState.IDLE
        self.transitions: list[Transition] = []
        self._laser: _StampedScan | None = None
        self._vision: _Stamped | None = None
        self._encoder_stamp = -math.inf
        self.odometry = CasterAidedOdometry(config.odometry, config.caster)  # paper, sec. 6
        self.travelled = 0.0  # [m] odometry path length
        # (stamp, pose, travelled) of every odometry update within pose_history
        self._poses: deque[tuple[float, Pose2D, float]] = deque()
        self.map = LocalMap(config.mapping)
        self._grid_geometry = grid_from_params(config.grid)
        self._grid_table = grid_sector_table(
            self._grid_geometry, self.histogrammer.layout, config.laser, config.vfh
        )
        # vision came as histograms without grids (a log of an older version): fuse those
        self._histograms_only = False
        self._grids = False  # a camera grid is in the map
        self.tracker = TargetTracker(config.leader)
        self.recovery = Recovery(config.recovery, config)
        self.pockets = PocketFinder(config.pockets) if config.pockets.enabled else None
        self.last_pockets: PocketGrid | None = None  # the latest search (figures, tests)
        self._pockets_stamp = -math.inf
        self._far_returns = np.empty((0, 2))  # the latest scan's returns beyond the map's reach
        self._returns = np.empty((0, 2))  # the latest scan's returns (odom): camera shadows
        # the latest camera grid written into the local map, at its pose (the global map's)
        self.mapped_grid: tuple[EvidenceGrid, Pose2D] | None = None
        rig, laser = config.cameras, config.laser
        self._shadow_origins = (
            (laser.x, laser.y),
            (rig.left.mount.x, rig.left.mount.y),
            (rig.right.mount.x, rig.right.mount.y),
        )
        # (stamp, phase, note) of every change of recovery phase, as transitions are kept
        self.recovery_changes: list[tuple[float, RecoveryPhase, RecoveryPhase, str]] = []
        self.sweep = coverage_driver(self.mode, coverage, config)
        self._new_returns = np.empty((0, 2))  # coverage: the latest scan's returns (odom)

    # --- run state ---------------------------------------------------------------------

    def _go(self, stamp: float, after: RunState, reason: str) -> None:
        if after == self.state:
            return
        transition = Transition(stamp, self.state, after, reason)
        self.transitions.append(transition)
        log.info("t=%.3f s: %s -> %s (%s)", stamp, transition.before, after, reason)
        self.state = after

    def start(self, stamp: float, reason: str = "start") -> None:
        """Begin (or resume) driving; also clears an emergency stop and the recovery's past."""
        if self.state != RunState.RUNNING:
            self.recovery.reset()
        self._go(stamp, RunState.RUNNING, reason)

    def stop(self, stamp: float, reason: str = "stop") -> None:
        """Stop driving (a normal stop)."""
        self._go(stamp, RunState.STOPPED, reason)

    def emergency_stop(self, stamp: float, reason: str) -> None:
        """Stop at once and stay stopped until :meth:`start`."""
        self._go(stamp, RunState.ESTOP, reason)

    # --- samples -------------------------------------------------------------------------

    def on_scan(self, scan: LaserScan) -> PolarHistogram:
        """A laser scan (stamped when it was taken); returns its histogram."""
        analysis = self.histogrammer.analyse(scan)
        self._laser = _StampedScan(scan.stamp, analysis)
        # every return in the odometry frame, once, at the pose of the scan's time: the map
        # keeps those within reach (less the target's, when following)
        pose, travelled = self.pose_at(scan.stamp)
        valid = valid_beams(scan)
        points = self._odom_points(scan, valid, pose)
        kept = scan.ranges[valid] <= self.config.mapping.laser_reach
        if self.mode == Mode.LEADER:
            kept &= ~self._track(scan, valid, points)[valid]
        self.map.add_returns(points[kept], scan.stamp, travelled)
        if self.sweep is not None:
            self._new_returns = points[kept]
        self._far_returns = points[~kept] if self.mode == Mode.AUTONOMOUS else points[:0]
        self._returns = points
        return analysis.histogram

    def _track(self, scan: LaserScan, valid: BoolArray, points_odom: FloatArray) -> BoolArray:
        """Update the target track with the scan; returns the beams that show the target.

        ``points_odom`` are the returns of the ``valid`` beams, in order, in odom.
        """
        segments = segment_scan(scan, self.config.laser, self.config.leader.jump)
        taken: Segment | None = self.tracker.update(scan.stamp, segments, self.odometry.pose)
        target = np.zeros(scan.ranges.size, dtype=np.bool_)
        if taken is not None:
            target[taken.first : taken.last + 1] = True
        estimate = self.tracker.estimate(scan.stamp)
        if estimate is not None and not estimate.lost:
            target[valid] |= self._near_target(points_odom, estimate)
        return target

    def _near_target(self, points_odom: FloatArray, estimate: TargetEstimate) -> BoolArray:
        """The points (odom) within the target's radius plus the exclusion margin of it."""
        reach = estimate.radius + self.config.leader.exclusion_margin
        offsets = points_odom - np.array(estimate.position)
        near: BoolArray = np.einsum("ij,ij->i", offsets, offsets) <= reach * reach
        return near

    def _odom_points(self, scan: LaserScan, valid: BoolArray, pose: Pose2D) -> FloatArray:
        """The ``valid`` returns of ``scan`` seen from ``pose``, in odom, (n, 2), in beam order."""
        mount = self.config.laser
        points = np.empty((int(np.count_nonzero(valid)), 2))
        _odom_from_scan(
            scan.ranges,
            valid,
            scan.angle_min,
            scan.angle_increment,
            np.array([mount.x, mount.y, mount.yaw, pose.x, pose.y, pose.yaw]),
            points,
        )
        return points

    def guard_points(self, target: TargetEstimate | None = None) -> FloatArray:
        """The remembered obstacle points, in ``base_link`` now, less those of ``target``."""
        p, pose = self.params.guard, self.odometry.pose
        points = self.map.obstacle_points(pose, p.reach, self._now, self.travelled)
        if target is not None and not target.lost:
            points_odom = world_from_base(pose, points)
            points = points[~self._near_target(points_odom, target)]
        return points

    def ground_marks(self, obstacles: FloatArray) -> GroundMarks:
        """The remembered camera marks on the ground near the vehicle, in ``base_link`` now.

        One read of the map gives every mark with its evidence and neighbours; the guard's
        three kinds are told apart from those (:class:`~navigator.planning.guard.GroundMarks`).
        Marks in the shadow of ``obstacles`` (base_link) as the laser sees them, more than
        ``SHADOW_MARGIN`` beyond, are the obstacles' images, not paint
        (:mod:`navigator.mapping.shadow`): a wall's would close the way beside it.
        """
        guard = self.params.guard
        paint = guard.wheel_mark_evidence
        points, evidence, neighbours, by_wide = self.map.ground_marks(
            self.odometry.pose,
            guard.reach,
            self._now,
            self.travelled,
            self.config.mapping.ground_evidence,
            paint,
            guard.caster_neighbours,
        )
        if obstacles.shape[0] and points.shape[0]:
            mount = self.config.laser
            kept = ~in_shadow(points, obstacles, (mount.x, mount.y), RETURN_RADIUS, SHADOW_MARGIN)
            points, evidence, neighbours = points[kept], evidence[kept], neighbours[kept]
            by_wide = by_wide[kept]
        wheels = evidence >= paint
        return GroundMarks(
            points[wheels],  # the drive wheels: every cell mostly paint
            points[neighbours >= guard.body_neighbours],  # the front: every mark, by default
            points[wheels & by_wide],  # the caster: potholes, with their rims; no lines
            points[by_wide],  # the whole body: boxes (and potholes), with their corners
        )

    def on_vision(
        self,
        stamp: float,
        histogram: PolarHistogram | None,
        grid: EvidenceGrid | None = None,
    ) -> None:
        """The vision histogram and evidence grid of the frames taken at ``stamp``.

        None (both): no usable evidence. ``grid`` is the grid the histogram was made of; it
        goes into the local map at the pose of ``stamp`` (autonomous mode), and the
        planner's vision histogram is then computed from the map. Without a grid (a log of
        an older version) the histogram is fused as it is.
        """
        self._vision = None if histogram is None else _Stamped(stamp, histogram)
        if histogram is None or self.mode != Mode.AUTONOMOUS:
            return
        if grid is None:
            self._histograms_only = True
            return
        pose, travelled = self.pose_at(stamp)
        # the obstacles' images are not paint (mapping.shadow): not written into the map
        obstacles = base_from_world(pose, self._returns)
        grid = unshadowed_grid(grid, obstacles, self._shadow_origins, RETURN_RADIUS, SHADOW_MARGIN)
        self.map.add_grid(grid, pose, stamp, travelled)
        self.mapped_grid = (grid, pose)
        self._grids = True

    def on_encoders(self, reading: EncoderReading, caster: CasterReading | None = None) -> None:
        """Encoder counts arrived (the motor controller is alive); dead-reckon with them.

        A reading no newer than the last one is left out: it neither moves the pose nor
        makes the encoders look fresher or staler. A stamp that is not finite is an
        :class:`~navigator.perception.odometry.OdometryError`: kept, NaN would have frozen
        the odometry (no later stamp compares greater) and hidden the encoders' staleness
        from the cap.

        Raises:
            OdometryError: the reading's stamp is not finite.
        """
        if not math.isfinite(reading.stamp):
            msg = f"encoder reading stamp must be finite, got {reading.stamp!r}"
            raise OdometryError(msg)
        if reading.stamp <= self._encoder_stamp:
            return
        before = self.odometry.pose
        after = self.odometry.update(reading, caster).pose
        self.travelled += math.hypot(after.x - before.x, after.y - before.y)
        poses = self._poses
        poses.append((reading.stamp, after, self.travelled))
        while poses[0][0] < reading.stamp - self.params.pose_history:
            poses.popleft()
        self._encoder_stamp = reading.stamp

    def pose_at(self, stamp: float) -> tuple[Pose2D, float]:
        """The odometry pose and path length at ``stamp``, interpolated in the history.

        After the latest update: the latest (the vehicle is taken to be where it was last
        known); before the oldest kept: the oldest.
        """
        poses = self._poses
        if not poses or stamp >= poses[-1][0]:
            return self.odometry.pose, self.travelled
        if stamp <= poses[0][0]:
            return poses[0][1], poses[0][2]
        i = bisect.bisect_right(poses, stamp, key=_stamp_of)
        (t0, a, d0), (t1, b, d1) = poses[i - 1], poses[i]
        f = (stamp - t0) / (t1 - t0)
        dyaw = math.remainder(b.yaw - a.yaw, math.tau)
        pose = Pose2D(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.yaw + f * dyaw)
        return pose, d0 + f * (d1 - d0)

    @property
    def _now(self) -> float:
        """The latest sample time the manager knows (the clock of the map's forgetting)."""
        return max(self._encoder_stamp, self._laser.stamp if self._laser is not None else -1.0)

    def map_histogram(self) -> PolarHistogram:
        """The vision histogram of the local map as seen from the vehicle now (section 3.5)."""
        pod = self.map.sector_pod(self._grid_table, self.odometry.pose, self._now, self.travelled)
        return PolarHistogram(self._grid_table.layout.centres, pod)

    def pocket_histogram(self) -> tuple[PolarHistogram, int]:
        """Dead-end pockets ahead blocked (:mod:`navigator.planning.pockets`), and how many.

        Searched every ``pockets.period`` (5 Hz: the search is a Dijkstra over 7056 cells);
        the pocket cells found are in odom, so each cycle sees them from where it is.
        """
        finder = self.pockets
        assert finder is not None
        pose = self.odometry.pose
        p = finder.params
        found = self.last_pockets
        if found is None or not 0.0 <= self._now - self._pockets_stamp < p.period:
            found = self._search_pockets(finder, pose)
        points = base_from_world(pose, found.points)
        # the search's clear radius about the axle, kept as the vehicle moves on
        points = points[np.einsum("ij,ij->i", points, points) > p.clear_radius**2]
        layout = self.histogrammer.layout
        if points.shape[0] == 0:
            return PolarHistogram(layout.centres, np.zeros(layout.count)), 0
        histogram = pocket_histogram(
            points, layout, self.config.laser, self.config.vfh, p.cell_size
        )
        return histogram, points.shape[0]

    def _search_pockets(self, finder: PocketFinder, pose: Pose2D) -> PocketGrid:
        """A new pocket search at ``pose``, kept as :attr:`last_pockets`."""
        heading = self.recovery.travel_heading
        frame = finder.frame(pose, pose.yaw if math.isnan(heading) else heading)
        p = finder.params
        blocked = self.map.blocked_cells(
            frame,
            (finder.rows, finder.cols),
            p.cell_size,
            p.camera_evidence,
            self._now,
            self.travelled,
        )
        mount = self.config.laser
        laser = world_from_base(pose, np.array([[mount.x, mount.y]]))[0]
        found = finder.find(frame, blocked, self._far_returns, (laser[0], laser[1]))
        self.last_pockets, self._pockets_stamp = found, self._now
        return found

    def map_grid(self) -> VisionHistogram:
        """The local map in the vision grid's geometry now, with its histogram and seen share.

        The cycle reads the POD straight from the map (:meth:`map_histogram`); this builds
        the grid, for the seen fraction of unknown laser sectors and for figures.
        """
        grid = self.map.base_grid(
            self._grid_geometry, self.odometry.pose, self._now, self.travelled
        )
        return grid_histogram(grid, self._grid_table)

    # --- the cycle -----------------------------------------------------------------------

    def cycle(self, now: float) -> CycleResult:
        """Fuse the latest samples and plan (or stop), as the staleness rules say."""
        p = self.params
        laser_age = now - self._laser.stamp if self._laser is not None else math.inf
        camera_age = now - self._vision.stamp if self._vision is not None else math.inf
        encoder_age = now - self._encoder_stamp
        target = self._target_report(now) if self.mode == Mode.LEADER else None
        # A stop, on nothing: each outcome below replaces what it has.
        base = CycleResult(
            now,
            SteeringCommand(0.0, 0.0),
            self.state,
            None,
            None,
            None,
            laser_age,
            camera_age,
            encoder_age,
            "",
            target=target,
        )
        if self.state != RunState.RUNNING:
            return replace(base, note=f"state {self.state}")
        if self._laser is None or laser_age > p.laser_stale:
            return replace(base, note=f"laser stale ({laser_age:.2f} s > {p.laser_stale} s): stop")
        if encoder_age > p.encoder_stale:
            note = f"encoders stale ({encoder_age:.2f} s > {p.encoder_stale} s): stop"
            return replace(base, note=note)
        base = replace(base, laser=self._laser.analysis.histogram)
        if target is not None:
            return self._follow(base, target)
        if self.sweep is not None:
            return self._cover(base, self._laser, now)
        return self._autonomous(base, self._laser, now, camera_age)

    def _cover(self, base: CycleResult, scan: _StampedScan, now: float) -> CycleResult:
        """Coverage mode (planning.sweep): the driver's command, capped and guarded.

        Between rows the alleyway planner steers towards the driver's goal on the fused
        histogram (laser and map, as in autonomous mode); along a row the driver follows the
        row's line. No backward penalty and no recovery: the rows turn back by design.
        """
        assert self.sweep is not None
        analysis = scan.analysis
        laser, _ = self._unknown_lifted(analysis)
        fused = fuse_histograms(laser, self.map_histogram())
        step = self.sweep.update(
            now, self.odometry.pose, self._new_returns, partial(self._towards, fused)
        )
        self._new_returns = self._new_returns[:0]
        # the guard also checks the driver's lasting obstacle cells: a turn on the spot at a
        # row's end swings the rear past what the local map may have forgotten
        cells = base_from_world(self.odometry.pose, self.sweep.obstacle_cells)
        near = np.einsum("ij,ij->i", cells, cells) <= self.params.guard.reach**2
        obstacles = np.concatenate((self.guard_points(), cells[near]))
        ground = self.ground_marks(obstacles)
        command, caps = self._capped(step.command, analysis, obstacles)
        command, guarded = self._sweep(command, obstacles, ground)
        notes = [step.note, *caps]
        spot = step.command.speed == 0.0 and step.command.turn_rate != 0.0
        if guarded and spot and math.isfinite(step.bearing):
            # a turn on the spot the guard refuses (the rear would swing into something):
            # the alleyway planner turns forward instead, towards the same side
            side = max(-_FORWARD_TURN, min(_FORWARD_TURN, step.bearing))
            planned = self.goal_planner_command(fused, side)
            # slowly, at the planner's turning rate: a tight arc, not a loop over swept ground
            forward = SteeringCommand(min(planned.speed, _FORWARD_SPEED), planned.turn_rate)
            command, caps = self._capped(forward, analysis, obstacles)
            command, guarded = self._sweep(command, obstacles, ground)
            notes.append("turning forward: no room to turn on the spot")
        notes.extend([GUARD_NOTE] if guarded else [])
        return replace(base, command=command, note="; ".join(notes), guarded=guarded, coverage=step)

    def goal_planner_command(self, fused: PolarHistogram, bearing: float) -> SteeringCommand:
        """The alleyway planner's command towards ``bearing`` (coverage mode)."""
        planner = self.goal_planner
        assert planner is not None  # built in coverage mode, the only caller
        return planner.plan(fused, goal=bearing).command

    def _towards(self, fused: PolarHistogram, bearing: float, cap: float) -> SteeringCommand:
        """The alleyway planner's command towards ``bearing``, its speed at most ``cap``."""
        command = self.goal_planner_command(fused, bearing)
        if command.speed > cap:
            scale = cap / command.speed  # keep the arc
            command = SteeringCommand(cap, command.turn_rate * scale)
        return command

    def _autonomous(
        self, base: CycleResult, scan: _StampedScan, now: float, camera_age: float
    ) -> CycleResult:
        """The fused cycle (autonomous mode), with fresh laser and encoders."""
        p = self.params
        analysis = scan.analysis
        laser = analysis.histogram
        fresh = self._vision is not None and camera_age <= p.camera_stale
        vision: PolarHistogram | None = None
        notes: list[str] = []
        fused = laser
        if not self._histograms_only:
            # the map holds every camera grid so far and the laser's returns: its histogram
            # counts what has left the sensors' view too (reported as the cycle's vision
            # histogram once a camera grid is in it)
            remembered = self.map_histogram()
            vision = remembered if self._grids else None
            laser, lifted = self._unknown_lifted(analysis)
            fused = fuse_histograms(laser, remembered)
            if lifted:
                notes.append(f"laser: {lifted} unknown sectors known from the map")
        elif fresh and self._vision is not None:
            vision = self._vision.histogram
            fused = fuse_histograms(laser, vision)
        if analysis.unknown.any():
            notes.append(
                f"laser: {int(np.count_nonzero(analysis.unknown))} sectors without a valid "
                f"reading, blocked at {self.config.laser_validity.unknown_distance:g} m"
            )
        if self.pockets is not None and not self._histograms_only:
            pockets, count = self.pocket_histogram()
            fused = fuse_histograms(fused, pockets)
            if count:
                notes.append(f"pockets: {count} cells ahead blocked")
        # the IGVC rule: never set off back along the course (recovery's direction of travel)
        fused = self.recovery.penalised(fused, self.odometry.pose.yaw)
        plan = self.planner.plan(fused)
        command = self._limited(plan.command, fresh, camera_age, notes)
        obstacles = self.guard_points()
        ground = self.ground_marks(obstacles)
        command, caps = self._capped(command, analysis, obstacles)
        command, guarded = self._sweep(command, obstacles, ground)
        step = self._recover(now, fused, obstacles, command)
        if step.command is not None:  # recovery drives: its commands are capped and guarded
            command, caps = self._capped(step.command, analysis, obstacles)
            command, guarded = self._sweep(command, obstacles, ground)
        notes.extend(caps)
        if step.phase != RecoveryPhase.NAVIGATE:
            notes.append(step.note)
        if guarded:
            notes.append(GUARD_NOTE)
        return replace(
            base,
            command=command,
            vision=vision,
            plan=plan,
            note="; ".join(notes),
            guarded=guarded,
            recovery=step.phase,
        )

    def _limited(
        self, command: SteeringCommand, fresh: bool, camera_age: float, notes: list[str]
    ) -> SteeringCommand:
        """The planner's command under the limits of state: stale cameras, a recent recovery.

        Each limit keeps the arc: speed and turning rate are scaled together, as the wheels'
        saturation does. Each that applies adds its note to ``notes``.
        """
        limit = math.inf
        if not fresh and self.expect_cameras:
            notes.append(f"camera stale ({camera_age:.2f} s): no new camera evidence, speed capped")
            limit = self.params.degraded_speed
        careful = self.recovery.careful_speed(self.odometry.pose)
        if careful is not None and command.speed > careful:
            notes.append(f"careful after a recovery: speed capped to {careful:g} m/s")
            limit = min(limit, careful)
        if command.speed <= limit:
            return command
        scale = limit / command.speed
        return SteeringCommand(command.speed * scale, command.turn_rate * scale)

    def _capped(
        self, command: SteeringCommand, analysis: LaserHistogram, obstacles: FloatArray
    ) -> tuple[SteeringCommand, tuple[str, ...]]:
        """``command`` under the caps that need no history (scan validity, side clearance).

        The side clearance is taken against every remembered obstacle, not the scan's
        returns alone (docs/navigation.md, "Side clearance").
        """
        return capped(command, history_free_caps(analysis, command, obstacles, self.config))

    def _unknown_lifted(self, analysis: LaserHistogram) -> tuple[PolarHistogram, int]:
        """The laser histogram with its unknown sectors unblocked where the map knows them.

        A sector without a valid reading is blocked at ``laser_validity.unknown_distance``
        unless the cameras have seen at least half of its ground within the look-ahead
        (the map's seen fraction): then the map's histogram, fused with it, speaks for the
        sector (what the cameras saw, and the laser's remembered returns).
        """
        if not analysis.unknown.any():
            return analysis.histogram, 0
        seen = self.map_grid().seen_fraction
        known = analysis.unknown & (seen >= 0.5)
        if not known.any():
            return analysis.histogram, 0
        values = np.where(known, analysis.returns.values, analysis.histogram.values)
        return PolarHistogram(analysis.histogram.centres, values), int(np.count_nonzero(known))

    def _recover(
        self, now: float, fused: PolarHistogram, obstacles: FloatArray, planned: SteeringCommand
    ) -> RecoveryStep:
        """The recovery's step this cycle; trap mouths it names go into the map as marks."""
        before = self.recovery.phase
        pose = self.odometry.pose
        found = self.last_pockets
        way_on = None if found is None else partial(found.way_heading, pose, WAY_REACH)
        step = self.recovery.update(now, pose, fused, obstacles, planned, way_on)
        for mouth in step.mouths:
            self.map.mark_segment(mouth.start, mouth.end, self.travelled)
            log.info("t=%.3f s: trap mouth marked blocked: %s -> %s", now, mouth.start, mouth.end)
        if step.phase != before:
            self.recovery_changes.append((now, before, step.phase, step.note))
            log.info("t=%.3f s: recovery %s -> %s (%s)", now, before, step.phase, step.note)
        return step

    def _sweep(
        self, command: SteeringCommand, obstacles: FloatArray, ground: GroundMarks | None
    ) -> tuple[SteeringCommand, bool]:
        return guarded_command(
            command,
            obstacles,
            self.config.vehicle,
            self.params.guard,
            self.config.steering.max_turn_rate,
            ground,
            self.odometry.twist,
        )

    def _guarded(
        self, command: SteeringCommand, target: TargetEstimate | None
    ) -> tuple[SteeringCommand, bool]:
        """The footprint guard on ``command`` (the followed target's points left out)."""
        return self._sweep(command, self.guard_points(target), None)

    def _target_report(self, now: float) -> TargetReport:
        estimate = self.tracker.estimate(now)
        if estimate is None:
            return TargetReport(True, None, None, math.inf, math.nan)
        x, y = base_from_world(self.odometry.pose, np.array(estimate.position))
        position = (float(x), float(y))
        return TargetReport(
            estimate.lost, estimate, position, math.hypot(*position), math.atan2(y, x)
        )

    def _follow(self, base: CycleResult, target: TargetReport) -> CycleResult:
        """Leader mode, with fresh laser and encoders: follow the target, or stop if lost."""
        if target.lost or target.estimate is None or target.position_base is None:
            return replace(base, note="leader: target lost: stop")
        yaw = self.odometry.pose.yaw
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy = target.estimate.velocity
        velocity = (c * vx + s * vy, -s * vx + c * vy)  # ground velocity in base_link axes
        command = follow_command(
            target.position_base,
            velocity,
            self.config.leader,
            self.config.steering.max_turn_rate,
        )
        command, guarded = self._guarded(command, target.estimate)
        note = f"leader: following at {target.distance:.2f} m"
        if guarded:
            note += f"; {GUARD_NOTE}"
        return replace(base, command=command, note=note, guarded=guarded)


def coverage_driver(
    mode: Mode, task: CoverageTask | None, config: NavigatorConfig
) -> CoverageSweep | None:
    """The coverage driver of a ``coverage`` run (None in the other modes)."""
    if mode != Mode.COVERAGE:
        return None
    if task is None:
        msg = "coverage mode needs a coverage task (a field to sweep)"
        raise ValueError(msg)
    return CoverageSweep(task, config.coverage, config.steering.max_turn_rate)


def _stamp_of(entry: tuple[float, Pose2D, float]) -> float:
    return entry[0]


@compiled
def _odom_from_scan(
    ranges: FloatArray,
    seen: BoolArray,
    angle_min: float,
    angle_increment: float,
    frames: FloatArray,
    out: FloatArray,
) -> None:
    """The ``seen`` returns in the odometry frame: through ``base_from_laser``, then the pose.

    ``frames`` holds the laser mount (x, y, yaw) in ``base_link`` and the vehicle's pose
    (x, y, yaw) in the odometry frame.
    """
    mount_x, mount_y, mount_yaw, x, y, yaw = (
        frames[0],
        frames[1],
        frames[2],
        frames[3],
        frames[4],
        frames[5],
    )
    c, s = math.cos(yaw), math.sin(yaw)
    n = 0
    for i in range(ranges.size):
        if seen[i]:
            angle = (angle_min + angle_increment * i) + mount_yaw
            base_x = mount_x + ranges[i] * math.cos(angle)
            base_y = mount_y + ranges[i] * math.sin(angle)
            out[n, 0] = x + c * base_x - s * base_y
            out[n, 1] = y + s * base_x + c * base_y
            n += 1
