"""The polar obstacle-density histogram (paper, section 3.5).

Eq. 1 gives the polar obstacle density of an obstacle at distance d with evidence e::

    POD = k e (a - b d)

The paper leaves a and b as "positive constants". Only their ratio matters for where POD
vanishes and only their product with k for its scale, so we fix a = 1 and b = 1 / L with L
the look-ahead distance (5 m): POD falls linearly from k at the sensor to 0 at L, and an
obstacle beyond L contributes nothing (POD is clipped at 0, never negative). Distances are
measured from the laser, as the paper does (section 4.1), so the threshold of eq. 2 is set
relative to the laser too (:mod:`navigator.planning.passability`).

The laser histogram takes, in each sector, the closest reading (paper, section 3.5); the
beams that fall in each sector are found once per scan geometry (a beam range per sector),
and the per-sector minimum is one compiled pass over those ranges. Sectors may overlap
(width > step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import LaserMount, VfhParams
from navigator.jit import compiled
from navigator.types import FloatArray, IntArray, LaserScan, PolarHistogram

# Beam angles (and grid cell bearings) are compared with sector edges with this slack, so
# that one lying exactly on an edge (as every 4th LMS-200 beam does with 2-deg sectors) is
# counted in both sectors whatever the rounding of angle_min + i * angle_increment.
EDGE_SLACK_RAD = 1e-9


def pod_from_distance(
    distance: FloatArray | float, evidence: FloatArray | float, params: VfhParams
) -> FloatArray:
    """Eq. 1 with a = 1, b = 1/L: ``k e (1 - d / L)``, clipped to >= 0 beyond the look-ahead."""
    d = np.asarray(distance, dtype=np.float64)
    return np.asarray(
        params.pod_scale * np.asarray(evidence) * np.maximum(0.0, 1.0 - d / params.look_ahead),
        dtype=np.float64,
    )


def distance_from_pod(pod: FloatArray | float, params: VfhParams) -> FloatArray:
    """Inverse of eq. 1 for full evidence (e = 1): the distance [m] that gives this POD."""
    return np.asarray(
        params.look_ahead * (1.0 - np.asarray(pod, dtype=np.float64) / params.pod_scale),
        dtype=np.float64,
    )


@dataclass(frozen=True, slots=True)
class SectorLayout:
    """Where the histogram's sectors point: centres [rad] and the half width each covers."""

    centres: FloatArray
    half_width: float
    step: float

    @property
    def count(self) -> int:
        """Number of sectors."""
        return int(self.centres.size)


def sector_layout(params: VfhParams) -> SectorLayout:
    """The sector centres of ``params``: by default 91 sectors of 2 deg from -90 to +90 deg."""
    if params.sector_count < 2:
        msg = f"vfh.sector_count must be >= 2, got {params.sector_count}"
        raise ValueError(msg)
    if params.sector_step_deg <= 0.0 or params.sector_width_deg < params.sector_step_deg:
        msg = (
            "vfh.sector_width_deg must be >= vfh.sector_step_deg > 0 (sectors may overlap, "
            f"not leave gaps), got width {params.sector_width_deg}, step {params.sector_step_deg}"
        )
        raise ValueError(msg)
    centres_deg = params.first_sector_deg + params.sector_step_deg * np.arange(params.sector_count)
    centres = np.radians(centres_deg)
    centres.setflags(write=False)
    return SectorLayout(
        centres=centres,
        half_width=math.radians(params.sector_width_deg) / 2.0,
        step=math.radians(params.sector_step_deg),
    )


@dataclass(frozen=True, slots=True)
class LaserSectorTable:
    """Which beams of a scan geometry fall in each sector: beams ``starts[k]:stops[k]``.

    A sector no beam reaches has ``starts[k] >= stops[k]``; its POD is 0 (nothing seen).
    """

    beam_count: int
    starts: IntArray
    stops: IntArray


def laser_sector_table(
    layout: SectorLayout,
    beam_count: int,
    angle_min: float,
    angle_increment: float,
    mount: LaserMount,
) -> LaserSectorTable:
    """Assign the beams of a scan geometry to sectors (once per geometry, not per scan).

    A beam at laser angle phi points at ``phi + mount.yaw`` in the vehicle's frame; it
    belongs to every sector whose closed interval ``[centre - w/2, centre + w/2]`` holds it.
    """
    beam_angles = mount.yaw + angle_min + angle_increment * np.arange(beam_count)
    lower = layout.centres - layout.half_width - EDGE_SLACK_RAD
    upper = layout.centres + layout.half_width + EDGE_SLACK_RAD
    starts = np.searchsorted(beam_angles, lower, side="left").astype(np.intp)
    stops = np.searchsorted(beam_angles, upper, side="right").astype(np.intp)
    starts.setflags(write=False)
    stops.setflags(write=False)
    return LaserSectorTable(beam_count, starts, stops)


def closest_range_per_sector(scan: LaserScan, table: LaserSectorTable) -> FloatArray:
    """The closest valid reading in each sector [m]; inf where a sector has none.

    Readings below ``range_min`` are not ranges (the LMS-200 reports dazzle and near-field
    errors as small values) and count as no return.
    """
    if scan.ranges.size != table.beam_count:
        msg = (
            f"scan has {scan.ranges.size} beams, the sector table was built for {table.beam_count}"
        )
        raise ValueError(msg)
    return _closest_per_sector(scan.ranges, table.starts, table.stops, scan.range_min)


@compiled
def _closest_per_sector(
    ranges: FloatArray, starts: IntArray, stops: IntArray, range_min: float
) -> FloatArray:
    closest = np.full(starts.size, np.inf)
    for k in range(starts.size):
        for i in range(starts[k], stops[k]):
            r = ranges[i]
            if range_min <= r < closest[k]:
                closest[k] = r
    return closest


def laser_histogram(
    scan: LaserScan, table: LaserSectorTable, layout: SectorLayout, params: VfhParams
) -> PolarHistogram:
    """The laser VFH: eq. 1 (e = 1) of the closest reading in each sector (section 3.5)."""
    closest = closest_range_per_sector(scan, table)
    # eq. 1 with e = 1, as pod_from_distance, in three array operations: this is per scan
    pod = np.maximum(params.pod_scale - (params.pod_scale / params.look_ahead) * closest, 0.0)
    return PolarHistogram(layout.centres, pod)


def fuse_histograms(*histograms: PolarHistogram) -> PolarHistogram:
    """Per-sector maximum of any number of histograms on one layout (section 3.5).

    The maximum POD is the closest obstacle, so the obstacle of greatest concern dominates.
    """
    if not histograms:
        msg = "fuse_histograms needs at least one histogram"
        raise ValueError(msg)
    first = histograms[0]
    for other in histograms[1:]:
        if other.centres.shape != first.centres.shape or not np.array_equal(
            other.centres, first.centres
        ):
            msg = "histograms to fuse must share one sector layout"
            raise ValueError(msg)
    values = (
        first.values if len(histograms) == 1 else np.maximum.reduce([h.values for h in histograms])
    )
    return PolarHistogram(first.centres, values)


class LaserHistogrammer:
    """Laser histograms for a fixed layout, caching the beam table per scan geometry.

    The cache is a memo of :func:`laser_sector_table` (scans of one sensor share one
    geometry), not state that changes any result.
    """

    def __init__(self, params: VfhParams, mount: LaserMount) -> None:
        self.params = params
        self.mount = mount
        self.layout = sector_layout(params)
        self._tables: dict[tuple[int, float, float], LaserSectorTable] = {}
        # Compile (or load from numba's cache) the kernel now, at start-up, not mid-run, for
        # the read-only arrays it gets (a LaserScan's ranges, a sector table's bounds).
        ranges, starts, stops = np.ones(1), np.zeros(1, np.intp), np.ones(1, np.intp)
        for array in (ranges, starts, stops):
            array.setflags(write=False)
        _closest_per_sector(ranges, starts, stops, 0.0)

    def histogram(self, scan: LaserScan) -> PolarHistogram:
        """The laser VFH of ``scan`` (section 3.5)."""
        key = (scan.ranges.size, scan.angle_min, scan.angle_increment)
        table = self._tables.get(key)
        if table is None:
            table = laser_sector_table(self.layout, *key, self.mount)
            self._tables[key] = table
        return laser_histogram(scan, table, self.layout, self.params)
