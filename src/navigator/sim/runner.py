"""The closed loop: course, sensors, the Navigation Manager, the link, the motor controller.

Time advances in physics steps (100 Hz). At each step, in this order:

1. sensors whose sample time has come take it from the current pose (the LMS-200 at its
   scan rate; the cameras at theirs, when the run has them); each sample reaches the
   manager after its latency;
2. a scan reaching the manager triggers a navigation cycle (fuse the latest of everything,
   plan); its command reaches the motor controller after the link latency;
3. the motor controller runs one period on the encoder counts (100 Hz), the plant
   integrates one step with the controller's voltages, and the judge rules on the new pose.

Everything random draws from generators spawned from the run's seed, and nothing reads the
wall clock except to report timings, so the same course and seed give the same run, bit
for bit.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from navigator.config import NavigatorConfig
from navigator.control.motor import MotorController
from navigator.manager import ManagerParams, NavigationManager
from navigator.sim.course import Course
from navigator.sim.judge import Judge, Outcome
from navigator.sim.lidar import SimulatedLms200
from navigator.sim.vehicle import DiffDrivePlant, MotorPlantParams
from navigator.types import FloatArray, Pose2D, PolarHistogram, SteeringCommand

SUMMARY_FORMAT = "navigator-summary/1"


@dataclass(frozen=True, slots=True)
class SimParams:
    """Rates and latencies of the simulated system."""

    physics_rate: float = 100.0  # [Hz] plant, judge and motor controller
    laser_latency: float = 0.020  # [s] sweep and serial transfer of one scan
    camera_rate: float = 15.0  # [Hz]
    camera_latency: float = 0.060  # [s] exposure, grab and the vision pipeline
    link_latency: float = 0.005  # [s] PC -> motor controller
    watchdog: float = 0.25  # [s] motor controller interlock
    plant: MotorPlantParams = field(default_factory=MotorPlantParams)
    trajectory_every: int = 5  # record every n-th physics step (20 Hz at 100 Hz)


class VisionSource(Protocol):
    """The camera half of the loop: frames at a pose -> a vision histogram (or None)."""

    def histogram(self, pose: Pose2D, stamp: float) -> PolarHistogram | None:
        """Take both cameras' frames at ``pose`` and return their vision histogram."""
        ...


@dataclass(frozen=True, slots=True)
class RunResult:
    """A finished run: the summary (run-summary.md) and the trajectory driven."""

    summary: dict[str, Any]
    trajectory: FloatArray  # (n, 5): t, x, y, yaw, speed
    outcome: Outcome
    detail: str


def run_course(
    course: Course,
    config: NavigatorConfig,
    *,
    seed: int,
    planner: str = "alleyway",
    vision: VisionSource | None = None,
    params: SimParams | None = None,
    manager_params: ManagerParams | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> RunResult:
    """Drive ``course`` closed-loop until the judge ends the run.

    Args:
        course: the world.
        config: every parameter of the stack.
        seed: the simulator seed (sensor noise, camera distractors).
        planner: registry name of the planner.
        vision: the cameras and vision pipeline; None for a laser-only run.
        params: rates and latencies.
        manager_params: the manager's staleness rules.
        progress: called now and then with (simulated time, progress along the route).
    """
    p = params if params is not None else SimParams()
    rngs = np.random.default_rng(seed).spawn(2)
    laser_rng = rngs[0]
    lidar = SimulatedLms200(course, config.laser)
    manager = NavigationManager(config, planner, manager_params, expect_cameras=vision is not None)
    start = Pose2D(course.start.x, course.start.y, course.start.yaw)
    plant = DiffDrivePlant(config.vehicle, config.pid, config.odometry, start, p.plant)
    motor = MotorController(config.vehicle, config.pid, config.odometry, p.watchdog)
    judge = Judge(course, config.vehicle)

    dt = 1.0 / p.physics_rate
    scan_period = lidar.period
    camera_period = 1.0 / p.camera_rate
    scans: deque[tuple[float, Any]] = deque()  # (arrival, scan)
    visions: deque[tuple[float, float, PolarHistogram | None]] = deque()  # (arrival, stamp, h)
    commands: deque[tuple[float, SteeringCommand]] = deque()  # (arrival, command)
    n_scans = n_frames = 0
    cycle_times: list[float] = []
    vision_times: list[float] = []
    rows: list[tuple[float, float, float, float, float]] = []
    path_length = 0.0
    wall_start = time.perf_counter()
    manager.start(0.0, "simulation start")
    step = 0
    outcome: Outcome | None = None
    t = 0.0
    while outcome is None:
        t = step * dt
        while n_scans * scan_period <= t + 1e-9:
            stamp = n_scans * scan_period
            scans.append((stamp + p.laser_latency, lidar.scan(plant.pose, stamp, laser_rng)))
            n_scans += 1
        if vision is not None:
            while n_frames * camera_period <= t + 1e-9:
                stamp = n_frames * camera_period
                began = time.perf_counter()
                histogram = vision.histogram(plant.pose, stamp)
                vision_times.append(time.perf_counter() - began)
                visions.append((stamp + p.camera_latency, stamp, histogram))
                n_frames += 1
        while visions and visions[0][0] <= t + 1e-9:
            _, stamp, histogram = visions.popleft()
            manager.on_vision(stamp, histogram)
        encoders = plant.encoders(t)
        manager.on_encoders(encoders)
        while scans and scans[0][0] <= t + 1e-9:
            _, scan = scans.popleft()
            began = time.perf_counter()
            manager.on_scan(scan)
            cycle = manager.cycle(t)
            cycle_times.append(time.perf_counter() - began)
            commands.append((t + p.link_latency, cycle.command))
        while commands and commands[0][0] <= t + 1e-9:
            _, command = commands.popleft()
            motor.command(command, t)
        output = motor.step(t, encoders)
        before = plant.pose
        plant.step(dt, output.left_voltage, output.right_voltage)
        step += 1
        t = step * dt
        path_length += math.hypot(plant.pose.x - before.x, plant.pose.y - before.y)
        if step % p.trajectory_every == 0:
            pose = plant.pose
            rows.append((t, pose.x, pose.y, pose.yaw, plant.twist.linear))
        outcome = judge.step(t, plant.pose)
        if progress is not None and step % 500 == 0:
            progress(t, judge.progress_m)
    pose = plant.pose
    rows.append((t, pose.x, pose.y, pose.yaw, plant.twist.linear))
    wall = time.perf_counter() - wall_start
    cycle_ms = np.array(cycle_times) * 1e3 if cycle_times else np.zeros(1)
    summary: dict[str, Any] = {
        "format": SUMMARY_FORMAT,
        "course": course.name,
        "seed": seed,
        "planner": planner,
        "outcome": str(outcome),
        "progress_m": judge.progress_m,
        "route_length_m": judge.route_length_m,
        "sim_time_s": t,
        "wall_time_s": wall,
        "mean_speed_mps": path_length / t if t > 0 else 0.0,
        "min_clearance_m": judge.min_clearance_m if math.isfinite(judge.min_clearance_m) else None,
        "cycles": len(cycle_times),
        "cycle_time_ms": {
            "median": float(np.median(cycle_ms)),
            "p99": float(np.percentile(cycle_ms, 99)),
        },
        "detail": judge.detail,
        "cameras": vision is not None,
        "path_length_m": path_length,
        "real_time_factor": t / wall if wall > 0 else math.inf,
    }
    if vision_times:
        frames_ms = np.array(vision_times) * 1e3
        summary["vision_time_ms"] = {
            "median": float(np.median(frames_ms)),
            "p99": float(np.percentile(frames_ms, 99)),
        }
    return RunResult(summary, np.array(rows), outcome, judge.detail)
