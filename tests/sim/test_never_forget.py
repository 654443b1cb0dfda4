"""Closed loop, full fidelity (both cameras rendered, the vision pipeline, the laser): the
local map, the guard's ground marks and the recovery on the built-in courses they exist for.

Each test drives one whole course, so these are the suite's slowest tests (a few seconds
each). Their oracle is the judge (course-format.md): it rules on the true pose and the true
course, which the navigation side never sees.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from navigator.config import NavigatorConfig
from navigator.record import mcap_log
from navigator.record.mcap_log import McapRecorder
from navigator.sim.builtin import builtin_course
from navigator.sim.course import Box
from navigator.sim.judge import Outcome
from navigator.sim.runner import RunResult, run_course
from navigator.sim.vision_source import SimulatedCameras

pytestmark = pytest.mark.slow

LASER_HEIGHT = NavigatorConfig().laser.z  # [m] the scan plane: 0.40 m


def drive(name: str, recorders: tuple[McapRecorder, ...] = ()) -> RunResult:
    course = builtin_course(name)
    config = NavigatorConfig()
    cameras = SimulatedCameras(course, config, seed=0)
    try:
        return run_course(course, config, seed=0, vision=cameras, recorders=recorders)
    finally:
        cameras.close()


def test_potholes_are_remembered_past_the_cameras_near_edge() -> None:
    """Two potholes, one per side: each leaves the cameras' view 0.85 m ahead of the axle,
    before the wheels get there; the map keeps it and no wheel rolls over it."""
    result = drive("potholes")
    assert result.outcome == Outcome.FINISHED, result.detail


def test_debris_below_the_scan_plane_is_avoided() -> None:
    """Boxes the laser cannot see (lower than its 0.40 m scan plane): the cameras' marks in
    the map keep the body off them."""
    course = builtin_course("debris")
    low = [o for o in course.obstacles if isinstance(o, Box) and o.height < LASER_HEIGHT]
    assert len(low) >= 3  # the course is what this test is about
    result = drive("debris")
    assert result.outcome == Outcome.FINISHED, result.detail


def test_a_u_trap_open_towards_the_vehicle_is_escaped() -> None:
    result = drive("trap")
    assert result.outcome == Outcome.FINISHED, result.detail


def test_a_dead_end_ends_stuck_after_recovery_was_tried_and_logged(tmp_path: Path) -> None:
    """No way through: the honest outcome is `stuck`, never a collision, and the run's log
    shows the recovery's phases on /navigator/state before it (docs/logging.md)."""
    path = tmp_path / "dead-end.mcap"
    recorder = McapRecorder(path, NavigatorConfig(), expect_cameras=True, course="dead-end")
    result = drive("dead-end", (recorder,))
    assert result.outcome == Outcome.STUCK, result.detail
    afters = []
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, message in reader.iter_decoded_messages(topics=[mcap_log.STATE_TOPIC]):
            assert channel.topic == mcap_log.STATE_TOPIC
            afters.append(message.after)
    recovery = [after for after in afters if after.startswith(mcap_log.RECOVERY_PREFIX)]
    assert f"{mcap_log.RECOVERY_PREFIX}back_up" in recovery
    assert f"{mcap_log.RECOVERY_PREFIX}give_up" in recovery or len(recovery) >= 4
