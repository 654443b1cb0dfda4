from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from navigator.bench.perception import bench_frames
from navigator.config import LaserValidityParams, NavigatorConfig
from navigator.fusion.grid_vfh import grid_histogram
from navigator.pipeline import FusedPipeline, ScanPipeline, VisionFrontEnd
from navigator.planning.clearance import stopping_distance
from navigator.record.scan_files import iter_carmen_scans
from navigator.types import LaserScan

LMS_MIN, LMS_STEP = -math.pi / 2, math.pi / 360  # 361 beams, -90..+90 deg


def lms_scan(ranges: np.ndarray) -> LaserScan:
    return LaserScan(LMS_MIN, LMS_STEP, 0.0, 8.0, ranges)


def test_the_vision_histogram_follows_the_usable_cameras_from_cycle_to_cycle() -> None:
    config = NavigatorConfig()
    front = VisionFrontEnd(config)
    frames = bench_frames(config.cameras)
    # both cameras, one, both again, none: the seen fraction (memoised) must follow
    for subset in (frames, frames[:1], frames, frames[1:], []):
        output = front.process(subset)
        expected = grid_histogram(output.result.grid, front.table)
        np.testing.assert_array_equal(output.histogram.seen_fraction, expected.seen_fraction)
        np.testing.assert_array_equal(output.histogram.histogram.values, expected.histogram.values)
    assert front.process(frames[:1]).histogram.seen_fraction.sum() < (
        front.process(frames).histogram.seen_fraction.sum()
    )


# --- unknown is not free ------------------------------------------------------------------


def test_an_all_nan_scan_stops_and_says_why() -> None:
    decision = ScanPipeline(NavigatorConfig()).decide(lms_scan(np.full(361, np.nan)))
    # the planner alone would drive on: every sector blocked at 2 m is not a wall at the wheels
    assert decision.result.command.speed > 0.0
    assert (decision.command.speed, decision.command.turn_rate) == (0.0, 0.0)
    assert decision.reason.endswith("; laser: all beams invalid: stop")
    assert decision.analysis.unknown.all()


def test_a_scan_of_minus_90_to_minus_40_deg_only_caps_the_speed() -> None:
    config = dataclasses.replace(
        NavigatorConfig(), laser_validity=LaserValidityParams(narrow_fov_speed=0.5)
    )
    scan = lms_scan(np.full(101, np.inf))  # 101 beams of 0.5 deg from -90 deg: to -40 deg
    decision = ScanPipeline(config).decide(scan)
    planned = decision.result.command
    assert planned.speed > 0.5  # what the planner wants, in the part it can see
    assert decision.command.speed == pytest.approx(0.5)  # capped, not stopped
    assert decision.command.turn_rate == pytest.approx(planned.turn_rate * 0.5 / planned.speed)
    assert "field of view -90..-40 deg, narrower than the planner's -90..+90 deg" in (
        decision.reason
    )
    assert decision.result.heading < 0.0  # it steers towards what it sees, to the right


def test_no_return_is_free_where_a_nan_beam_is_unknown() -> None:
    ranges = np.full(361, np.inf)
    ranges[178:183] = np.nan  # the sector straight ahead (beams 178..182): no valid reading
    decision = ScanPipeline(NavigatorConfig()).decide(lms_scan(ranges))
    pod = decision.laser.values
    assert pod[45] == pytest.approx(0.6)  # unknown: eq. 1 at 2 m
    assert pod[44] == 0.0  # beam 178 is NaN, 174..177 have no return: free
    assert pod[[*range(44), *range(47, 91)]].max() == 0.0
    assert decision.caps == ()  # 356 of 361 beams valid, the full field of view


def test_the_fused_pipeline_applies_the_caps_too() -> None:
    config = NavigatorConfig()
    decision = FusedPipeline(config).decide(lms_scan(np.full(361, np.nan)), [])
    assert decision.command.speed == 0.0
    assert "laser: all beams invalid: stop" in decision.reason


def test_a_wall_beside_the_path_caps_decide_by_the_side_clearance() -> None:
    # The log case: a wall beside the path, 0.52 m to the left of the laser (the
    # body's side is at 0.475 m); the planner steers off it at 1.2 m/s, its rear swinging
    # towards the wall: 0.05 m of clearance
    angles = LMS_MIN + LMS_STEP * np.arange(361)
    with np.errstate(divide="ignore"):
        ranges = np.where(angles > 0.05, 0.52 / np.sin(angles), np.inf)
    ranges[ranges >= 8.0] = np.inf
    decision = ScanPipeline(NavigatorConfig()).decide(lms_scan(ranges))
    assert decision.result.command.speed > 1.0
    assert decision.command.speed < 1.0
    assert any(cap.reason.startswith("side clearance") for cap in decision.caps)


# --- the real logs: no fast decision brushes a return ---------------------------------------

CLEARANCE_TARGET = 0.05  # [m] the issue's: no decision above 1 m/s within 5 cm of a return
SPEED_TARGET = 1.0  # [m/s]


def _swept_clearance_oracle(
    points: np.ndarray, speed: float, turn_rate: float, distance: float, config: NavigatorConfig
) -> float:
    """Brute force: the footprint at poses 5 mm of path apart along the arc; numpy, no kernel."""
    vehicle = config.vehicle
    front, rear, half = vehicle.axle_to_front, vehicle.length - vehicle.axle_to_front, 0.475
    s = np.linspace(0.0, distance, max(2, math.ceil(distance / 0.005) + 1))[:, None]
    curvature = turn_rate / speed
    theta = curvature * s
    if abs(curvature) < 1e-9:
        x, y = s, np.zeros_like(s)
    else:
        x, y = np.sin(theta) / curvature, (1.0 - np.cos(theta)) / curvature
    if not points.size:
        return math.inf
    dx, dy = points[None, :, 0] - x, points[None, :, 1] - y
    along = np.cos(theta) * dx + np.sin(theta) * dy
    across = -np.sin(theta) * dx + np.cos(theta) * dy
    ex = np.maximum(np.maximum(along - front, -rear - along), 0.0)
    ey = np.maximum(np.abs(across) - half, 0.0)
    return float(np.hypot(ex, ey).min())


@pytest.mark.realdata
def test_no_real_scan_gives_a_fast_decision_that_passes_within_5_cm_of_a_return(
    shared_data: Path,
) -> None:
    """Every scan of ../shared/data/laser (SOURCE.txt): 7463 scans, 6 logs.

    The swept body is taken over the stopping distance at the decided speed (latency and
    the motor controller's deceleration, docs/navigation.md "Side clearance"), which is what
    the cap guarantees; the guard's 1 s horizon is the manager's business.
    """
    config = NavigatorConfig()
    pipeline = ScanPipeline(config)
    logs = sorted((shared_data / "laser").glob("*/*.log*"))
    assert len(logs) == 6
    scans = fast = 0
    for log in logs:
        for scan in iter_carmen_scans(log):
            scans += 1
            decision = pipeline.decide(scan)
            speed, turn_rate = decision.command.speed, decision.command.turn_rate
            if speed <= SPEED_TARGET:
                continue
            fast += 1
            distance = stopping_distance(speed, turn_rate / speed, config.vehicle, config.clearance)
            points = pipeline.returns(scan)
            near = points[np.hypot(points[:, 0], points[:, 1]) < distance + 1.2]
            clearance = _swept_clearance_oracle(near, speed, turn_rate, distance, config)
            assert clearance >= CLEARANCE_TARGET, (log.name, scans, speed, clearance)
    assert scans == 7463
    assert 0 < fast < scans  # the test bites: some decisions are fast, not all
