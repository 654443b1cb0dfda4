"""One navigation cycle outside the Navigation Manager: for ``decide``, figures, benchmarks.

* :class:`ScanPipeline`: scan -> laser VFH -> planner (the laser half of the data flow).
* :class:`VisionFrontEnd`: camera frames -> evidence grid -> vision VFH (the vision half).
* :class:`FusedPipeline`: both, fused per sector (max) and planned.

The Navigation Manager runs the same pieces with timing and staleness rules around them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navigator.config import NavigatorConfig
from navigator.fusion.grid_vfh import (
    GridSectorTable,
    VisionHistogram,
    grid_histogram,
    grid_sector_table,
    sector_seen_fraction,
)
from navigator.fusion.vfh import LaserHistogrammer, fuse_histograms, sector_layout
from navigator.perception.vision import VisionPipeline, VisionResult
from navigator.planning import PlanResult, make_planner
from navigator.types import BoolArray, CameraFrame, FloatArray, LaserScan, PolarHistogram


@dataclass(frozen=True, slots=True)
class LaserDecision:
    """The laser histogram of one scan and the planner's result on it."""

    laser: PolarHistogram
    result: PlanResult


class ScanPipeline:
    """Builds the histogrammer and the planner once; then one call per scan."""

    def __init__(self, config: NavigatorConfig, planner: str = "alleyway") -> None:
        self.config = config
        self.histogrammer = LaserHistogrammer(config.vfh, config.laser)
        self.planner = make_planner(planner, config)

    def decide(self, scan: LaserScan) -> LaserDecision:
        """Scan -> laser VFH (section 3.5) -> passability and alleyway planner (section 4)."""
        laser = self.histogrammer.histogram(scan)
        return LaserDecision(laser, self.planner.plan(laser))


@dataclass(frozen=True, slots=True)
class VisionOutput:
    """One vision cycle: the grid and camera reports, and the grid's histogram."""

    result: VisionResult
    histogram: VisionHistogram


class VisionFrontEnd:
    """The configured cameras -> evidence grid -> vision VFH (sections 3.1, 3.4, 3.5)."""

    def __init__(self, config: NavigatorConfig, base_dir: Path | None = None) -> None:
        self.pipeline = VisionPipeline.from_config(
            config.cameras, config.grid, config.vision, base_dir
        )
        self.table: GridSectorTable = grid_sector_table(
            self.pipeline.geometry, sector_layout(config.vfh), config.laser, config.vfh
        )
        self._seen: tuple[BoolArray, FloatArray] | None = None  # memo: seen cells, fraction

    @property
    def camera_ids(self) -> tuple[str, ...]:
        """The enabled cameras, in rig order."""
        return self.pipeline.camera_ids

    def process(self, frames: Sequence[CameraFrame], keep_masks: bool = False) -> VisionOutput:
        """Frames (any subset of the cameras) -> grid -> histogram."""
        result = self.pipeline.process(frames, keep_masks=keep_masks)
        seen = result.grid.seen
        # The seen fraction depends on which cameras were usable only: it is the same cycle
        # after cycle, and comparing the seen cells costs a seventh of recounting them.
        if self._seen is None or not np.array_equal(self._seen[0], seen):
            self._seen = (seen, sector_seen_fraction(result.grid, self.table))
        return VisionOutput(result, grid_histogram(result.grid, self.table, self._seen[1]))

    def close(self) -> None:
        """Stop the pipeline's worker threads, if any."""
        self.pipeline.close()


@dataclass(frozen=True, slots=True)
class FusedDecision:
    """One fused cycle: both histograms, what vision saw, and the planner's result."""

    laser: PolarHistogram
    vision: VisionOutput | None  # None: no frames given
    result: PlanResult


class FusedPipeline:
    """Scan and frames -> laser and vision VFH -> per-sector max -> planner (figure 6)."""

    def __init__(
        self, config: NavigatorConfig, planner: str = "alleyway", base_dir: Path | None = None
    ) -> None:
        self.laser = ScanPipeline(config, planner)
        self.vision = VisionFrontEnd(config, base_dir)

    def decide(
        self, scan: LaserScan, frames: Sequence[CameraFrame], keep_masks: bool = False
    ) -> FusedDecision:
        """One cycle. A camera that gave no usable evidence adds nothing (and is reported)."""
        laser = self.laser.histogrammer.histogram(scan)
        vision = self.vision.process(frames, keep_masks) if frames else None
        fused = laser
        if vision is not None and vision.result.usable:
            fused = fuse_histograms(laser, vision.histogram.histogram)
        return FusedDecision(laser, vision, self.laser.planner.plan(fused))
