"""One laser-only navigation cycle: scan -> laser VFH -> planner -> command.

The laser half of the paper's data flow, shared by ``navigator decide``, the figures and
the core benchmark. The vision half and the fused cycle build on it.
"""

from __future__ import annotations

from dataclasses import dataclass

from navigator.config import NavigatorConfig
from navigator.fusion.vfh import LaserHistogrammer
from navigator.planning import PlanResult, make_planner
from navigator.types import LaserScan, PolarHistogram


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
