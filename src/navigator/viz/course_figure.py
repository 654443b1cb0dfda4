"""Draw a course, and optionally a driven trajectory, with matplotlib (Agg, no display).

``save_course_png(course, "out/course.png", trajectory=xyv, outcome="finished")`` writes a
top view in world coordinates (x east, y north, equal axes): painted lines white on grass
green, the route dashed, barrels orange, boxes brown, walls grey, potholes white discs, the
start as an arrow, the leader's path dotted; a trajectory is coloured by speed with a
colour bar, and its end carries a marker labelled with the outcome.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")  # files only: never ask for a display

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, Polygon

from navigator.sim.course import Barrel, Box, Course

_GRASS = "#5f8f4e"
_PAINT = "#ffffff"
_BARREL = "#f47b20"
_BOX = "#8b5a2b"
_WALL = "#7f7f7f"


def _rectangle(rect: tuple[float, float, float, float, float]) -> npt.NDArray[np.float64]:
    cx, cy, half_length, half_width, yaw = rect
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) * (
        half_length,
        half_width,
    )
    corners: npt.NDArray[np.float64] = local @ np.array([[c, s], [-s, c]]) + (cx, cy)
    return corners


def draw_course(course: Course, ax: Axes) -> None:
    """Draw ``course`` on the matplotlib axes ``ax`` (world frame, equal aspect)."""
    ax.set_facecolor(_GRASS)
    for line in course.lines:
        xy = np.array(line)
        ax.plot(xy[:, 0], xy[:, 1], color=_PAINT, linewidth=1.2, solid_capstyle="butt", zorder=2)
    route = np.array(course.route)
    ax.plot(route[:, 0], route[:, 1], color="#d9d9d9", linewidth=0.8, linestyle="--", zorder=1)
    for pothole in course.potholes:
        ax.add_patch(Circle((pothole.x, pothole.y), pothole.radius, color=_PAINT, zorder=2))
    for obstacle in course.obstacles:
        if isinstance(obstacle, Barrel):
            ax.add_patch(
                Circle(
                    (obstacle.x, obstacle.y),
                    obstacle.radius,
                    facecolor=_BARREL,
                    edgecolor="black",
                    linewidth=0.5,
                    zorder=4,
                )
            )
        elif isinstance(obstacle, Box):
            corners = _rectangle(
                (obstacle.x, obstacle.y, obstacle.length / 2, obstacle.width / 2, obstacle.yaw)
            )
            ax.add_patch(
                Polygon(corners, facecolor=_BOX, edgecolor="black", linewidth=0.5, zorder=4)
            )
        else:
            for box in obstacle.segment_boxes():
                ax.add_patch(Polygon(_rectangle(box), facecolor=_WALL, edgecolor="black", zorder=4))
    if course.leader is not None:
        path = np.array(course.leader.path)
        ax.plot(path[:, 0], path[:, 1], color="#1f77b4", linewidth=1.0, linestyle=":", zorder=3)
        ax.add_patch(
            Circle(path[0], course.leader.radius, facecolor="#1f77b4", alpha=0.6, zorder=4)
        )
    start = course.start
    ax.annotate(
        "",
        xy=(start.x + 1.5 * math.cos(start.yaw), start.y + 1.5 * math.sin(start.yaw)),
        xytext=(start.x, start.y),
        arrowprops={"arrowstyle": "-|>", "color": "black", "linewidth": 1.5},
        zorder=5,
    )
    goal = course.goal
    ax.add_patch(
        Circle(goal, course.goal_tolerance, fill=False, edgecolor="black", linestyle="--", zorder=3)
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_trajectory(
    ax: Axes, trajectory: npt.ArrayLike, outcome: str | None
) -> LineCollection | None:
    xyv = np.asarray(trajectory, dtype=np.float64)
    if xyv.ndim != 2 or xyv.shape[1] not in {2, 3} or xyv.shape[0] == 0:
        msg = (
            f"trajectory must be a non-empty (n, 2) or (n, 3) array: x, y[, speed]; got {xyv.shape}"
        )
        raise ValueError(msg)
    mappable: LineCollection | None = None
    if xyv.shape[1] == 3 and xyv.shape[0] >= 2:
        segments = np.stack((xyv[:-1, :2], xyv[1:, :2]), axis=1)
        speed = 0.5 * (xyv[:-1, 2] + xyv[1:, 2])
        collection = LineCollection(list(segments), cmap="viridis", linewidth=2.0, zorder=6)
        collection.set_array(speed)
        ax.add_collection(collection)
        mappable = collection
    else:
        ax.plot(xyv[:, 0], xyv[:, 1], color="#1f1fff", linewidth=2.0, zorder=6)
    end = xyv[-1]
    ax.plot(
        end[0], end[1], marker="X", markersize=10, color="red", markeredgecolor="black", zorder=7
    )
    if outcome:
        # the label goes towards the middle of the drawing, so that it stays inside the axes
        (x0, x1), (y0, y1) = ax.dataLim.intervalx, ax.dataLim.intervaly
        right, top = end[0] > 0.5 * (x0 + x1), end[1] > 0.5 * (y0 + y1)
        ax.annotate(
            outcome,
            xy=(end[0], end[1]),
            xytext=(-8 if right else 8, -8 if top else 8),
            textcoords="offset points",
            ha="right" if right else "left",
            va="top" if top else "bottom",
            fontsize=10,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
            zorder=8,
        )
    return mappable


def save_course_png(
    course: Course,
    path: Path | str,
    trajectory: npt.ArrayLike | None = None,
    *,
    outcome: str | None = None,
    title: str | None = None,
    dpi: int = 120,
) -> Path:
    """Write a PNG of ``course``, with the trajectory driven on it if given.

    Args:
        course: what to draw.
        path: the PNG file to write (its folder must exist).
        trajectory: (n, 3) rows of x [m], y [m], speed [m/s] (coloured by speed, with a
            colour bar), or (n, 2) rows of x, y (one colour).
        outcome: label for the trajectory's end marker (e.g. ``"collision"``).
        title: figure title; default the course name and its description.
        dpi: resolution.

    Returns:
        The path written.
    """
    path = Path(path)
    route = np.array(course.route)
    span_x = float(np.ptp(route[:, 0])) + 6.0
    span_y = float(np.ptp(route[:, 1])) + 6.0
    width = min(16.0, max(6.0, 0.12 * span_x + 2.0))
    height = min(12.0, max(4.0, width * span_y / span_x + 1.0))
    figure, ax = plt.subplots(figsize=(width, height))
    try:
        draw_course(course, ax)
        if trajectory is not None:
            mappable = _draw_trajectory(ax, trajectory, outcome)
            if mappable is not None:
                figure.colorbar(mappable, ax=ax, label="speed [m/s]", shrink=0.8)
        ax.autoscale_view()
        if title is None:
            title = course.name
            if course.description:
                title += "\n" + textwrap.shorten(course.description, width=int(9 * width))
        ax.set_title(title, fontsize=10)
        figure.tight_layout()
        figure.savefig(path, dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(figure)
    return path
