from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.config import NavigatorConfig
from navigator.fusion.vfh import sector_layout
from navigator.manager import ManagerParams, NavigationManager, RunState
from navigator.types import EncoderReading, LaserScan, PolarHistogram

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
