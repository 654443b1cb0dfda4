"""The paper's figures 3, 6 and 7, drawn from one planning cycle.

* Figure 3: the laser scan in polar form (range in metres), with the 5 m look-ahead.
* Figure 6: the composite VFH: the laser and vision histograms superimposed, and their
  per-sector maximum (the fused POD).
* Figure 7: the polar passability: raw (eq. 2), filtered (alleys closed, corners rounded)
  and scaled (orientation scaling), with the chosen alley and the steering direction.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")  # files only; no display is assumed anywhere

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.projections.polar import PolarAxes

from navigator.planning.base import PlanResult
from navigator.types import FloatArray, LaserScan, PolarHistogram


def _polar(ax: Axes) -> PolarAxes:
    if not isinstance(ax, PolarAxes):
        msg = "this figure needs polar axes (subplot_kw={'projection': 'polar'})"
        raise TypeError(msg)
    ax.set_theta_zero_location("N")  # straight ahead is up, left is left (REP-103)
    ax.set_thetamin(-90)
    ax.set_thetamax(90)
    return ax


def draw_laser_scan(ax: Axes, scan: LaserScan, look_ahead: float, yaw: float = 0.0) -> None:
    """Figure 3: the scan's ranges in polar form; no-return beams are left out."""
    polar = _polar(ax)
    angles = scan.angles() + yaw
    ranges = scan.ranges
    seen = np.isfinite(ranges)
    r_max = float(
        min(scan.range_max, max(look_ahead * 1.6, ranges[seen].max() if seen.any() else 0))
    )
    polar.plot(
        angles[seen], np.minimum(ranges[seen], r_max), ".", ms=2.5, color="tab:blue", label="range"
    )
    polar.plot(
        np.linspace(-math.pi / 2, math.pi / 2, 181),
        np.full(181, look_ahead),
        "--",
        color="tab:gray",
        lw=0.8,
        label=f"look-ahead {look_ahead:g} m",
    )
    polar.set_rmax(r_max)
    polar.set_title("Fig. 3  Laser rangefinder data (range in metres)", fontsize=10)
    polar.legend(loc="lower left", fontsize=7, bbox_to_anchor=(0.0, -0.12))


def draw_composite_vfh(
    ax: Axes, laser: PolarHistogram, vision: PolarHistogram | None, fused: PolarHistogram
) -> None:
    """Figure 6: the laser and vision histograms superimposed, and the fused POD."""
    degrees = np.degrees(fused.centres)
    width = float(degrees[1] - degrees[0]) if degrees.size > 1 else 2.0
    ax.bar(degrees, laser.values, width=width, color="tab:blue", alpha=0.55, label="laser")
    if vision is not None:
        ax.bar(degrees, vision.values, width=width, color="tab:orange", alpha=0.55, label="vision")
    ax.step(degrees, fused.values, where="mid", color="black", lw=1.0, label="fused (max)")
    ax.set_xlim(degrees[-1] + width, degrees[0] - width)  # left on the left, as seen from above
    ax.set_xlabel("sector bearing [deg] (left positive)")
    ax.set_ylabel("POD")
    ax.set_title("Fig. 6  Composite VFH using range and visual data", fontsize=10)
    ax.legend(fontsize=7)


def draw_polar_passability(ax: Axes, result: PlanResult, centres: FloatArray) -> None:
    """Figure 7: raw, filtered and scaled passability in polar form, and the choice."""
    polar = _polar(ax)
    polar.plot(centres, result.raw, color="tab:gray", lw=1.0, label="raw")
    polar.plot(centres, result.filtered, color="tab:blue", lw=1.2, label="filtered")
    polar.plot(centres, result.scaled, color="tab:green", lw=1.6, label="scaled")
    if result.chosen is not None:
        alley = slice(result.chosen.start, result.chosen.end + 1)
        polar.fill_between(centres[alley], 0.0, result.scaled[alley], color="tab:green", alpha=0.25)
        polar.annotate(
            "",
            xy=(result.heading, 1.05),
            xytext=(0.0, 0.0),
            arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.5},
        )
    polar.set_rmax(1.1)
    polar.set_title("Fig. 7  Polar passability: raw, filtered, scaled", fontsize=10)
    polar.legend(loc="lower left", fontsize=7, bbox_to_anchor=(0.0, -0.12))


def _save(figure: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(figure)
    return path


def save_figure_3(path: Path, scan: LaserScan, look_ahead: float, yaw: float = 0.0) -> Path:
    """Write figure 3 as a PNG."""
    figure, ax = plt.subplots(figsize=(6, 3.8), subplot_kw={"projection": "polar"})
    draw_laser_scan(ax, scan, look_ahead, yaw)
    return _save(figure, path)


def save_figure_6(
    path: Path, laser: PolarHistogram, vision: PolarHistogram | None, fused: PolarHistogram
) -> Path:
    """Write figure 6 as a PNG."""
    figure, ax = plt.subplots(figsize=(7, 3.2))
    draw_composite_vfh(ax, laser, vision, fused)
    return _save(figure, path)


def save_figure_7(path: Path, result: PlanResult, centres: FloatArray) -> Path:
    """Write figure 7 as a PNG."""
    figure, ax = plt.subplots(figsize=(6, 3.8), subplot_kw={"projection": "polar"})
    draw_polar_passability(ax, result, centres)
    return _save(figure, path)


def save_decision(
    path: Path,
    scan: LaserScan,
    laser: PolarHistogram,
    vision: PolarHistogram | None,
    result: PlanResult,
    look_ahead: float,
) -> Path:
    """One PNG with figures 3, 6 and 7 of a single decision, and the command as a title."""
    figure = plt.figure(figsize=(15, 4.2))
    draw_laser_scan(figure.add_subplot(1, 3, 1, projection="polar"), scan, look_ahead)
    fused = PolarHistogram(laser.centres, result.pod)
    draw_composite_vfh(figure.add_subplot(1, 3, 2), laser, vision, fused)
    draw_polar_passability(figure.add_subplot(1, 3, 3, projection="polar"), result, laser.centres)
    command = result.command
    figure.suptitle(
        f"speed {command.speed:.2f} m/s, turn {command.turn_rate:+.2f} rad/s: {result.reason}",
        fontsize=10,
    )
    return _save(figure, path)
