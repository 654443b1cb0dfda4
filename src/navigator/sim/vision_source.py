"""The simulated camera rig in the loop: render both cameras, run the vision pipeline.

Each camera of the configured rig gets a :class:`~navigator.sim.camera.CourseRenderer`
(sharing one world-fixed ground texture); a frame pair at a pose goes through the same
:class:`~navigator.pipeline.VisionFrontEnd` the real vehicle runs, to a vision histogram.
"""

from __future__ import annotations

import time

from navigator.config import NavigatorConfig
from navigator.geometry.camera import rig_from_params
from navigator.pipeline import VisionFrontEnd, VisionOutput
from navigator.record.recorder import VisionSample
from navigator.sim.camera import CourseRenderer, GroundTexture, RenderParams
from navigator.sim.course import Course
from navigator.sim.runner import sensor_rngs
from navigator.types import CameraFrame, Pose2D


class SimulatedCameras:
    """Cameras and vision pipeline for the loop (a :class:`~navigator.sim.runner.VisionSource`)."""

    def __init__(
        self,
        course: Course,
        config: NavigatorConfig,
        seed: int,
        params: RenderParams | None = None,
    ) -> None:
        render_params = params if params is not None else RenderParams()
        cameras = rig_from_params(config.cameras)
        texture = GroundTexture(course, render_params, seed)
        self.renderers = [
            CourseRenderer(course, camera, render_params, seed, texture) for camera in cameras
        ]
        self.front = VisionFrontEnd(config)
        # Glare spots are drawn per frame from this stream: seeded, so runs repeat exactly.
        _, self.rng = sensor_rngs(seed)
        self.last: VisionOutput | None = None
        self._render_seconds = 0.0
        self._vision_seconds = 0.0

    def frames(self, pose: Pose2D, stamp: float) -> list[CameraFrame]:
        """Both cameras' frames at ``pose``."""
        return [
            CameraFrame(stamp, r.camera.camera_id, r.render(pose, stamp, self.rng))
            for r in self.renderers
        ]

    def sample(self, pose: Pose2D, stamp: float) -> VisionSample:
        """The frames at ``pose`` and their vision histogram (None when no camera was usable)."""
        began = time.perf_counter()
        frames = tuple(self.frames(pose, stamp))
        rendered = time.perf_counter()
        self.last = self.front.process(frames)
        self._render_seconds += rendered - began
        self._vision_seconds += time.perf_counter() - rendered
        histogram = self.last.histogram.histogram if self.last.result.usable else None
        return VisionSample(stamp, frames, histogram, self.last)

    def stage_seconds(self) -> dict[str, float]:
        """Wall time [s] spent so far rendering frames and running the vision pipeline."""
        return {"render": self._render_seconds, "vision": self._vision_seconds}

    def close(self) -> None:
        """Stop the vision pipeline's worker threads, if any."""
        self.front.close()
