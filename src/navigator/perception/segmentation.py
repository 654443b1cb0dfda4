"""Laser obstacles by the first derivative of range (paper, section 3.2).

"The system detects obstacles based on the first derivative approximation of the range
data. This enables specific obstacles to be identified." The paper gives no more; this is
what we do:

- The derivative is the backward difference ``r[i+1] - r[i]`` per beam step (the beams are
  ``angle_increment`` apart, so a threshold on ``|dr/dtheta|`` is the same as one on
  ``|r[i+1] - r[i]|``; we state it in metres, ``LeaderParams.jump``, 0.20 m). Where it
  exceeds the threshold, one object ends and another, nearer or farther, begins: the
  silhouette edges of a barrel against the background are jumps of metres, while the
  surface of one object changes by millimetres to centimetres per 0.5 deg beam.
- A beam without a return (``inf``, or below ``range_min``) belongs to no segment and
  always separates its neighbours: nothing is known to join them.
- A segment is a maximal run of neighbouring valid beams without a jump. Every valid beam
  is in exactly one segment; single-beam segments are kept (their width is 0) and left to
  the consumer to discard.

For each segment, in ``base_link`` (through the laser mount):

- ``centroid``: the mean of its points;
- ``width``: the chord from its first to its last point;
- ``nearest``: its smallest range (from the laser);
- ``radius`` and ``centre``: the radius and centre of a round object (a barrel, the leader)
  showing this segment. The laser sees the near side of a cylinder of radius ``R`` whose
  centre is ``D`` away; its beams sample that side nearly uniformly across the chord (the
  object is small against its distance), and the mean depth of a semicircle sampled
  uniformly across its diameter is ``pi R / 4``: the centre lies ``pi R / 4`` beyond the
  centroid along the line of sight from the laser, ``D = c + pi R / 4`` with ``c`` the
  centroid's range. The silhouette spans the half-angle ``alpha`` with ``sin alpha = R / D``;
  we take ``alpha`` as half the segment's beam span plus half a beam on each side (the true
  edges lie, on average, half a beam beyond the last beams that hit), so
  ``R = c sin alpha / (1 - pi / 4 sin alpha)``. The chord width is not used for ``R``: the
  beams nearest the edges hit the surface well inside the silhouette, so ``width / 2``
  underestimates ``R`` by 2-5 cm at 2-4 m. Against exact ray casting of a 0.30 m barrel
  at 1.5-5 m with 1 cm range noise (tests/perception/test_segmentation.py) the centre is
  within about 1 cm (about 1 cm short, on average) and the radius within 1.5 cm. The centre
  is what the follow-the-leader tracker measures (the course's ``follow_distance`` is to
  the leader's centre); building it on the mean of the points, not on the nearest range,
  keeps it free of the bias that the minimum of noisy ranges has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import LaserMount
from navigator.types import BoolArray, FloatArray, LaserScan


@dataclass(frozen=True, slots=True)
class Segment:
    """One object seen by the laser: beams ``first..last`` (inclusive), in ``base_link``."""

    first: int
    last: int
    centroid: tuple[float, float]  # [m] mean of the points
    width: float  # [m] chord from the first point to the last
    nearest: float  # [m] smallest range, from the laser
    radius: float  # [m] of a round object showing this segment (module docstring)
    centre: tuple[float, float]  # [m] and its centre

    @property
    def beams(self) -> int:
        """Number of beams in the segment."""
        return self.last - self.first + 1

    @property
    def centre_distance(self) -> float:
        """Distance [m] from ``base_link``'s origin to :attr:`centre`."""
        return math.hypot(*self.centre)

    @property
    def centre_bearing(self) -> float:
        """Bearing [rad] of :attr:`centre` from ``base_link`` (left positive)."""
        return math.atan2(self.centre[1], self.centre[0])


def valid_beams(scan: LaserScan) -> BoolArray:
    """The beams with a return: finite and at least ``range_min``."""
    ranges = scan.ranges
    valid: BoolArray = np.isfinite(ranges) & (ranges >= scan.range_min)
    return valid


def scan_points(scan: LaserScan, mount: LaserMount) -> FloatArray:
    """Every beam's return (n, 2) in ``base_link``; NaN where the beam has none."""
    valid = valid_beams(scan)
    ranges = np.where(valid, scan.ranges, np.nan)
    angles = scan.angles() + mount.yaw
    return np.column_stack((mount.x + ranges * np.cos(angles), mount.y + ranges * np.sin(angles)))


def segment_scan(scan: LaserScan, mount: LaserMount, jump: float) -> tuple[Segment, ...]:
    """The scan's segments, in beam order (module docstring).

    Args:
        scan: the scan, in the laser frame.
        mount: ``laser2base``, to give the segments in ``base_link``.
        jump: [m] a range difference between neighbouring beams above this separates them.
    """
    valid = valid_beams(scan)
    ranges = np.where(valid, scan.ranges, 0.0)
    joined = valid[:-1] & valid[1:] & (np.abs(np.diff(ranges)) <= jump)
    # A segment starts at a valid beam not joined to its left neighbour, ends at one not
    # joined to its right neighbour.
    starts = np.flatnonzero(valid & ~np.concatenate(([False], joined)))
    ends = np.flatnonzero(valid & ~np.concatenate((joined, [False])))
    if starts.size == 0:
        return ()
    points = scan_points(scan, mount)
    zeroed = np.where(valid[:, None], points, 0.0)
    cumulative = np.vstack((np.zeros((1, 2)), np.cumsum(zeroed, axis=0)))
    counts = (ends - starts + 1).astype(np.float64)
    centroids = (cumulative[ends + 1] - cumulative[starts]) / counts[:, None]
    widths = np.hypot(*(points[ends] - points[starts]).T)
    # Line of sight from the laser (not base_link's origin) through each centroid.
    sight = centroids - np.array([mount.x, mount.y])
    norms = np.hypot(sight[:, 0], sight[:, 1])
    unit = sight / np.where(norms > 0.0, norms, 1.0)[:, None]
    sin_half = np.sin(np.minimum(counts * scan.angle_increment / 2.0, math.pi / 2))
    radii = norms * sin_half / (1.0 - math.pi / 4.0 * sin_half)
    centres = centroids + unit * (math.pi / 4.0 * radii)[:, None]
    # reduceat runs each minimum on to the next start; past a segment's end lie only beams
    # without a return (inf here), which do not lower it.
    nearest = np.minimum.reduceat(np.where(valid, scan.ranges, np.inf), starts)
    return tuple(
        Segment(
            first=int(starts[k]),
            last=int(ends[k]),
            centroid=(float(centroids[k, 0]), float(centroids[k, 1])),
            width=float(widths[k]),
            nearest=float(nearest[k]),
            radius=float(radii[k]),
            centre=(float(centres[k, 0]), float(centres[k, 1])),
        )
        for k in range(starts.size)
    )
