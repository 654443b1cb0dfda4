from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from navigator.config import NavigatorConfig
from navigator.fusion.vfh import sector_layout
from navigator.geometry.grid import grid_from_params
from navigator.manager import ManagerParams, NavigationManager, RunState
from navigator.perception.odometry import OdometryError
from navigator.types import (
    EncoderReading,
    EvidenceGrid,
    LaserScan,
    PolarHistogram,
    SteeringCommand,
)

CONFIG = NavigatorConfig()
CENTRES = sector_layout(CONFIG.vfh).centres


def open_scan(stamp: float) -> LaserScan:
    return LaserScan(-math.pi / 2, math.pi / 360, 0.0, 8.0, np.full(361, np.inf), stamp)


def running(expect_cameras: bool = True) -> NavigationManager:
    manager = NavigationManager(CONFIG, expect_cameras=expect_cameras)
    manager.start(0.0)
    return manager


def test_idle_until_started_and_transitions_are_logged() -> None:
    manager = NavigationManager(CONFIG)
    manager.on_scan(open_scan(0.0))
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    assert manager.cycle(0.0).command.speed == 0.0
    manager.start(0.1)
    manager.emergency_stop(0.2, "bumper")
    assert manager.cycle(0.2).command.speed == 0.0
    manager.start(0.3, "cleared")
    manager.stop(0.4)
    assert [(t.before, t.after) for t in manager.transitions] == [
        (RunState.IDLE, RunState.RUNNING),
        (RunState.RUNNING, RunState.ESTOP),
        (RunState.ESTOP, RunState.RUNNING),
        (RunState.RUNNING, RunState.STOPPED),
    ]
    assert manager.transitions[1].reason == "bumper"


def test_fresh_laser_and_camera_drive_at_full_speed() -> None:
    manager = running()
    manager.on_scan(open_scan(1.0))
    manager.on_encoders(EncoderReading(1.0, 0, 0))
    manager.on_vision(1.0, PolarHistogram(CENTRES, np.zeros(91)))
    cycle = manager.cycle(1.05)
    assert cycle.command.speed == pytest.approx(CONFIG.vehicle.max_speed)
    assert cycle.vision is not None
    assert cycle.note == ""


def test_stale_camera_fuses_the_laser_alone_and_caps_the_speed() -> None:
    manager = running()
    manager.on_vision(0.0, PolarHistogram(CENTRES, np.full(91, 0.9)))  # would block everything
    manager.on_scan(open_scan(0.9))
    manager.on_encoders(EncoderReading(0.9, 0, 0))
    cycle = manager.cycle(0.9)  # camera 0.9 s old > 0.5 s
    assert cycle.vision is None
    assert cycle.command.speed == pytest.approx(ManagerParams().degraded_speed)
    assert "camera stale" in cycle.note


def test_camera_evidence_is_fused_while_fresh() -> None:
    manager = running()
    blocked = np.zeros(91)
    blocked[40:51] = 0.95  # a line across the front, seen only by the cameras
    manager.on_vision(0.8, PolarHistogram(CENTRES, blocked))
    manager.on_scan(open_scan(0.9))
    manager.on_encoders(EncoderReading(0.9, 0, 0))
    cycle = manager.cycle(0.9)
    assert cycle.plan is not None
    assert cycle.plan.pod[45] == pytest.approx(0.95)
    assert abs(cycle.command.turn_rate) > 0.0


def test_stale_laser_stops() -> None:
    manager = running(expect_cameras=False)
    manager.on_scan(open_scan(0.0))
    manager.on_encoders(EncoderReading(0.35, 0, 0))
    cycle = manager.cycle(0.35)
    assert cycle.command.speed == 0.0
    assert "laser stale" in cycle.note


def test_stale_encoders_stop() -> None:
    manager = running(expect_cameras=False)
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    manager.on_scan(open_scan(0.25))
    cycle = manager.cycle(0.25)
    assert cycle.command.speed == 0.0
    assert "encoders stale" in cycle.note


def test_no_laser_at_all_stops() -> None:
    manager = running(expect_cameras=False)
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    assert "laser stale" in manager.cycle(0.0).note


# --- leader mode -------------------------------------------------------------------------

PERIOD = 1.0 / 37.5  # [s] LMS-200 scans
LASER_X = CONFIG.laser.x  # the laser sits this far ahead of base_link's origin


def barrel_scan(
    scan_of: Callable[..., LaserScan], stamp: float, *centres: tuple[float, float, float]
) -> LaserScan:
    """An exact scan of circles given by their centre in base_link and radius."""
    circles = [(x - LASER_X, y, r) for x, y, r in centres]
    return dataclasses.replace(scan_of(circles=circles), stamp=stamp)


def leading(
    scan_of: Callable[..., LaserScan], *others: tuple[float, float, float]
) -> NavigationManager:
    """A leader-mode manager, standing still, after 1 s of a leader driving away at 1 m/s.

    The leader (a 0.30 m barrel) starts 1.5 m ahead and ends 2.5 m ahead: the whole way it
    passed through the footprint guard's sweep, its remembered points would stop the vehicle.
    """
    manager = NavigationManager(CONFIG, mode="leader", expect_cameras=False)
    manager.start(0.0)
    for k in range(38):
        t = k * PERIOD
        manager.on_encoders(EncoderReading(t, 0, 0))
        manager.on_scan(barrel_scan(scan_of, t, (1.5 + t, 0.0, 0.30), *others))
    return manager


def test_leader_mode_follows_the_target_and_its_trail_does_not_block_the_guard(
    scan_of: Callable[..., LaserScan],
) -> None:
    manager = leading(scan_of)
    now = 37 * PERIOD
    cycle = manager.cycle(now)
    target = cycle.target
    assert target is not None
    assert not target.lost
    assert target.distance == pytest.approx(1.5 + now, abs=0.03)
    assert target.bearing == pytest.approx(0.0, abs=0.01)
    assert target.estimate is not None
    assert target.estimate.velocity[0] == pytest.approx(1.0, abs=0.1)
    # 1 m/s + 1/s x (2.49 - 2.0) m: the leader's speed plus closing the gap
    assert cycle.command.speed == pytest.approx(1.0 + (1.5 + now - 2.0), abs=0.1)
    assert not cycle.guarded
    assert manager.map.counts().returns == 0  # none of the leader's points were remembered
    assert cycle.plan is None
    assert cycle.note.startswith("leader: following")


def test_leader_mode_still_guards_against_other_obstacles(
    scan_of: Callable[..., LaserScan],
) -> None:
    # A thin post (too thin to be the target) 1.2 m ahead, in the straight sweep.
    manager = leading(scan_of, (1.2, -0.3, 0.03))
    cycle = manager.cycle(37 * PERIOD)
    assert cycle.target is not None
    assert not cycle.target.lost
    assert cycle.guarded
    assert manager.map.counts().returns > 0
    assert "footprint guard" in cycle.note


def test_leader_mode_stops_on_stale_laser_or_encoders(
    scan_of: Callable[..., LaserScan],
) -> None:
    manager = leading(scan_of)
    last = 37 * PERIOD
    stale_laser = manager.cycle(last + 0.35)
    assert stale_laser.command.speed == 0.0
    assert "laser stale" in stale_laser.note
    assert stale_laser.target is not None  # the track is still reported
    manager.on_scan(barrel_scan(scan_of, last + 0.35, (1.85 + last, 0.0, 0.30)))
    stale_encoders = manager.cycle(last + 0.35)
    assert stale_encoders.command.speed == 0.0
    assert "encoders stale" in stale_encoders.note
    manager.stop(last + 0.4)
    manager.on_encoders(EncoderReading(last + 0.4, 0, 0))
    assert manager.cycle(last + 0.4).note == "state stopped"


def test_leader_mode_stops_without_a_target_and_when_it_is_lost(
    scan_of: Callable[..., LaserScan],
) -> None:
    manager = NavigationManager(CONFIG, mode="leader")
    manager.start(0.0)
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    manager.on_scan(barrel_scan(scan_of, 0.0))  # nothing in view
    cycle = manager.cycle(0.0)
    assert cycle.command == SteeringCommand(0.0, 0.0)
    assert cycle.target is not None
    assert cycle.target.lost
    assert cycle.target.estimate is None
    assert cycle.target.distance == math.inf
    assert "target lost" in cycle.note
    manager.on_scan(barrel_scan(scan_of, 0.1, (3.0, 0.2, 0.30)))
    manager.on_encoders(EncoderReading(0.1, 0, 0))
    assert manager.cycle(0.1).command.speed > 0.0  # acquired: follows
    for k in range(1, 45):  # then gone for 1.2 s
        t = 0.1 + k * PERIOD
        manager.on_encoders(EncoderReading(t, 0, 0))
        manager.on_scan(barrel_scan(scan_of, t))
    t = 0.1 + 44 * PERIOD
    lost = manager.cycle(t)
    assert lost.target is not None
    assert lost.target.lost
    assert lost.command == SteeringCommand(0.0, 0.0)


def test_leader_mode_does_not_use_the_cameras(scan_of: Callable[..., LaserScan]) -> None:
    manager = NavigationManager(CONFIG, mode="leader", expect_cameras=True)
    manager.start(0.0)
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    manager.on_vision(0.0, PolarHistogram(CENTRES, np.full(91, 0.95)))  # would block all
    manager.on_scan(barrel_scan(scan_of, 0.0, (4.0, 0.0, 0.30)))
    cycle = manager.cycle(0.0)
    assert cycle.vision is None
    # The target is 4 m ahead at rest: (4 - 2) m x 1/s = 2 m/s, not capped to 1 m/s.
    assert cycle.command.speed == pytest.approx(2.0, abs=0.05)
    assert "camera" not in cycle.note


def test_autonomous_mode_reports_no_target_and_unknown_modes_are_refused() -> None:
    manager = running(expect_cameras=False)
    manager.on_scan(open_scan(0.0))
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    assert manager.cycle(0.0).target is None
    with pytest.raises(ValueError, match="unknown navigation mode 'follow'"):
        NavigationManager(CONFIG, mode="follow")


# --- the local map, unknown laser readings -------------------------------------------


def _grid_with_pothole(x: float, y: float) -> EvidenceGrid:
    """The vision grid (base_link, 90 x 168 cells of 6 cm) seen from 0.85 m on, one mark."""
    geometry = grid_from_params(CONFIG.grid)
    evidence = np.zeros(geometry.shape, np.float32)
    cell = geometry.cell_of(x, y)
    assert cell is not None
    evidence[cell] = 1.0
    xs, _ = geometry.cell_centres()
    seen = xs >= 0.85
    return EvidenceGrid(geometry, evidence, seen.astype(np.float32), seen)


def test_a_pothole_behind_the_cameras_near_edge_still_counts() -> None:
    """Seen 2.0 m ahead at the start; after 1.5 m of driving it is 0.5 m ahead of the axle,
    below the cameras' 0.85 m near edge, and the vision histogram the cycle fuses still has
    it: its sector's POD is eq. 1 of its distance from the laser (x = 0.35 m)."""
    manager = running()
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    manager.on_scan(open_scan(0.0))
    manager.on_vision(0.0, PolarHistogram(CENTRES, np.zeros(91)), _grid_with_pothole(2.01, 0.21))
    # both wheels 1.5 m on: 1.5 / (pi 0.66) revolutions of 4096 ticks
    ticks = round(1.5 / (math.pi * 0.66) * 4096)
    manager.on_encoders(EncoderReading(1.0, ticks, ticks))
    manager.on_scan(open_scan(1.0))
    cycle = manager.cycle(1.0)
    assert cycle.vision is not None
    pose = manager.odometry.pose
    ahead = 2.01 - pose.x  # [m] from the axle, about 0.51
    assert 0.35 < ahead < 0.85
    # the cell centre is within a cell of the pothole; its sector is the one holding it
    distance = math.hypot(ahead - CONFIG.laser.x, 0.21)
    k = int(np.argmax(cycle.vision.values))
    assert abs(CENTRES[k] - math.atan2(0.21, ahead - CONFIG.laser.x)) <= math.radians(3.0)
    assert cycle.vision.values[k] == pytest.approx(1.0 - distance / 5.0, abs=0.06 / 5.0 * 2)


def test_an_all_invalid_scan_stops_and_says_why() -> None:
    manager = running()
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    nan = LaserScan(-math.pi / 2, math.pi / 360, 0.0, 8.0, np.full(361, np.nan), 0.0)
    manager.on_scan(nan)
    cycle = manager.cycle(0.0)
    assert cycle.command == SteeringCommand(0.0, 0.0)
    assert "all beams invalid" in cycle.note


def test_a_scan_of_the_right_50_deg_only_caps_the_speed() -> None:
    manager = running(expect_cameras=False)
    manager.on_encoders(EncoderReading(0.0, 0, 0))
    # -90..-40 deg in 0.5 deg steps: 101 beams, nothing in range
    narrow = LaserScan(-math.pi / 2, math.pi / 360, 0.0, 8.0, np.full(101, np.inf), 0.0)
    manager.on_scan(narrow)
    cycle = manager.cycle(0.0)
    limit = CONFIG.laser_validity.narrow_fov_speed
    assert 0.0 < cycle.command.speed <= limit + 1e-9
    assert "field of view" in cycle.note


def test_encoder_stamps_that_go_back_are_left_out_and_nan_is_refused() -> None:
    # equal counts on both wheels drive straight ahead (+x). A reading older than the last
    # moves nothing and leaves the encoders' age as it was (0.5 s at 2.5 s after the one
    # at 2.0 s; the older reading at 1.5 s kept would have made it 1.0 s). NaN is an error,
    # not a reading that freezes every later one (nothing compares greater than NaN).
    manager = running()
    manager.on_encoders(EncoderReading(1.0, 0, 0))
    manager.on_encoders(EncoderReading(2.0, 100, 100))
    moved = manager.odometry.pose
    assert moved.x > 0.0
    manager.on_encoders(EncoderReading(1.5, 500, 500))
    assert manager.odometry.pose == moved
    assert manager.cycle(2.5).encoder_age == pytest.approx(0.5)
    with pytest.raises(OdometryError, match="finite"):
        manager.on_encoders(EncoderReading(math.nan, 200, 200))
    manager.on_encoders(EncoderReading(3.0, 200, 200))
    assert manager.odometry.pose.x > moved.x
