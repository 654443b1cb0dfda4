"""The Navigation Manager: the one loop that runs the stack (paper, section 2).

Every sensor delivers timestamped samples at its own rate; the manager keeps the latest of
each, knows how old each is, and on every cycle fuses what is fresh enough:

* laser older than ``laser_stale`` (0.3 s) -> stop: the laser is the only sensor of 3-D
  obstacles;
* camera evidence older than ``camera_stale`` (0.5 s) -> fuse the laser alone, and cap the
  speed at ``degraded_speed`` (lines and potholes are then unseen);
* encoders older than ``encoder_stale`` (0.2 s) -> stop: the motor controller is not
  answering.

Before a command leaves, the footprint guard (:mod:`navigator.planning.guard`) sweeps the
footprint along it against the laser returns near the vehicle, remembered in the odometry
frame (dead reckoning from the encoders, section 3.3;
:mod:`navigator.perception.laser_memory`), so that obstacles the vehicle is passing still
count after they leave the laser's view.

It also owns the run state: ``idle`` until started, ``running``, ``stopped`` (by the user)
and ``estop`` (emergency stop, until cleared by a new start). Each transition is logged
(``logging`` and :attr:`NavigationManager.transitions`). Outside ``running`` the command is
always a stop.

Modes (``mode``):

* ``autonomous`` (the default): lanes and obstacles, the fused histogram and the planner,
  as above.
* ``leader``: follow the leader (paper, section 3.2). Each scan is cut into segments by the
  first derivative of range (:mod:`navigator.perception.segmentation`); the target is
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

The manager does no I/O itself: the simulator or the hardware loop feeds it samples and
sends its commands on.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, field, replace

import numpy as np

from navigator.config import NavigatorConfig
from navigator.fusion.vfh import LaserHistogrammer, fuse_histograms
from navigator.geometry.frames import base_from_world
from navigator.jit import compiled
from navigator.perception import segmentation
from navigator.perception.laser_memory import LaserMemory, LaserMemoryParams
from navigator.perception.odometry import Odometry
from navigator.perception.segmentation import Segment, segment_scan, valid_beams
from navigator.perception.tracking import TargetEstimate, TargetTracker
from navigator.planning import PlanResult, guard, make_planner
from navigator.planning.guard import GuardParams, guarded_command
from navigator.planning.leader import follow_command
from navigator.types import (
    BoolArray,
    EncoderReading,
    FloatArray,
    LaserScan,
    PolarHistogram,
    SteeringCommand,
)

log = logging.getLogger("navigator.manager")

GUARD_NOTE = "footprint guard: slowed or stopped"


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
    memory: LaserMemoryParams = field(default_factory=LaserMemoryParams)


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


@dataclass(frozen=True, slots=True)
class _Stamped:
    stamp: float
    histogram: PolarHistogram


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
        self.histogrammer = LaserHistogrammer(config.vfh, config.laser)
        self.planner = make_planner(planner, config)
        guard.load_kernels()
        segmentation.load_kernels()
        ranges = np.ones(1)
        ranges.setflags(write=False)  # as a LaserScan holds them
        _odom_from_scan(ranges, np.ones(1, dtype=np.bool_), 0.0, 0.1, np.zeros(6), np.empty((1, 2)))
        self.state = RunState.IDLE
        self.transitions: list[Transition] = []
        self._laser: _Stamped | None = None
        self._vision: _Stamped | None = None
        self._encoder_stamp = -math.inf
        self.odometry = Odometry(config.odometry)
        self.travelled = 0.0  # [m] odometry path length
        self.memory = LaserMemory(self.params.memory)
        self.tracker = TargetTracker(config.leader)

    # --- run state ---------------------------------------------------------------------

    def _go(self, stamp: float, after: RunState, reason: str) -> None:
        if after == self.state:
            return
        transition = Transition(stamp, self.state, after, reason)
        self.transitions.append(transition)
        log.info("t=%.3f s: %s -> %s (%s)", stamp, transition.before, after, reason)
        self.state = after

    def start(self, stamp: float, reason: str = "start") -> None:
        """Begin (or resume) driving; also clears an emergency stop."""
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
        histogram = self.histogrammer.histogram(scan)
        self._laser = _Stamped(scan.stamp, histogram)
        # every return in the odometry frame, once: the memory keeps those within reach
        # (less the target's, when following)
        valid = valid_beams(scan)
        points = self._odom_points(scan, valid)
        kept = scan.ranges[valid] <= self.params.memory.reach
        if self.mode == Mode.LEADER:
            kept &= ~self._track(scan, valid, points)[valid]
        self.memory.add(points[kept], scan.stamp, self.travelled)
        return histogram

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

    def _odom_points(self, scan: LaserScan, valid: BoolArray) -> FloatArray:
        """The ``valid`` returns of ``scan`` in the odometry frame, (n, 2), in beam order."""
        mount, pose = self.config.laser, self.odometry.pose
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
        """The remembered laser points, in ``base_link`` now, less those of ``target``."""
        points = self.memory.points()
        if target is not None and not target.lost:
            points = points[~self._near_target(points, target)]
        return base_from_world(self.odometry.pose, points)

    def on_vision(self, stamp: float, histogram: PolarHistogram | None) -> None:
        """The vision histogram of the frames taken at ``stamp``; None: no usable evidence."""
        self._vision = None if histogram is None else _Stamped(stamp, histogram)

    def on_encoders(self, reading: EncoderReading) -> None:
        """Encoder counts arrived (the motor controller is alive); dead-reckon with them."""
        if reading.stamp > self._encoder_stamp:
            before = self.odometry.pose
            after = self.odometry.update(reading).pose
            self.travelled += math.hypot(after.x - before.x, after.y - before.y)
        self._encoder_stamp = reading.stamp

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
        base = replace(base, laser=self._laser.histogram)
        if target is not None:
            return self._follow(base, target)
        laser = self._laser.histogram
        vision = (
            self._vision.histogram
            if self._vision is not None and camera_age <= p.camera_stale
            else None
        )
        fused = laser if vision is None else fuse_histograms(laser, vision)
        plan = self.planner.plan(fused)
        command = plan.command
        note = ""
        if vision is None and self.expect_cameras:
            note = f"camera stale ({camera_age:.2f} s): laser only, speed capped"
            if command.speed > p.degraded_speed:
                # Keep the arc: scale both, as the wheels' saturation does.
                scale = p.degraded_speed / command.speed
                command = SteeringCommand(command.speed * scale, command.turn_rate * scale)
        command, guarded = self._guarded(command, None)
        if guarded:
            note = (note + "; " if note else "") + GUARD_NOTE
        return replace(base, command=command, vision=vision, plan=plan, note=note, guarded=guarded)

    def _guarded(
        self, command: SteeringCommand, target: TargetEstimate | None
    ) -> tuple[SteeringCommand, bool]:
        """The footprint guard on ``command`` (the followed target's points left out)."""
        return guarded_command(
            command,
            self.guard_points(target),
            self.config.vehicle,
            self.params.guard,
            self.config.steering.max_turn_rate,
        )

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


@compiled
def _odom_from_scan(
    ranges: FloatArray,
    seen: BoolArray,
    angle_min: float,
    angle_increment: float,
    frames: FloatArray,
    out: FloatArray,
) -> None:
    """The ``seen`` returns in the odometry frame: through ``laser2base``, then the pose.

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
