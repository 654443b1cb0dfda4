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

Unknown is not free (ours; the paper's laser always answers). A beam holds a return (a
finite range >= ``range_min``), no return (``inf``: nothing within ``range_max``) or no
valid reading (NaN, or a value below ``range_min``: dazzle, an error code); see
:class:`~navigator.types.LaserScan`. Per sector, the same pass tells apart:

(a) some return: eq. 1 of the closest one, as the paper does (other beams' NaN ignored);
(b) beams, none with a return, at least one with no return: free (POD 0);
(c) no valid reading at all, or no beam (outside the scan's field of view): *unknown*,
    counted as an obstacle at ``laser_validity.unknown_distance`` (eq. 1 there).

:class:`LaserHistogram` holds the histogram with that blocking, the unknown mask and the
closest return per sector (so that a caller who knows better, the local map, can lift the
blocking), the share of valid beams and the field of view, which the speed caps of
:mod:`navigator.planning.caps` read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import LaserMount, LaserValidityParams, VfhParams
from navigator.jit import compiled
from navigator.types import BoolArray, FloatArray, IntArray, LaserScan, PolarHistogram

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

    A sector no beam reaches has ``starts[k] >= stops[k]``: it is unknown. ``outside[k]``
    marks those whose centre lies beyond the first or last beam (outside the field of
    view, rather than between two beams of a coarse scanner). ``field_of_view`` holds the
    bearings [rad] of the first and last beam in the vehicle's frame.
    """

    beam_count: int
    starts: IntArray
    stops: IntArray
    outside: BoolArray
    field_of_view: tuple[float, float]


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
    first, last = float(beam_angles[0]), float(beam_angles[-1])
    outside = (starts >= stops) & (
        (layout.centres < first - EDGE_SLACK_RAD) | (layout.centres > last + EDGE_SLACK_RAD)
    )
    for array in (starts, stops, outside):
        array.setflags(write=False)
    return LaserSectorTable(beam_count, starts, stops, outside, (first, last))


@dataclass(frozen=True, slots=True)
class LaserHistogram:
    """The laser VFH of one scan and what it rests on (module docstring, cases a to c).

    ``histogram`` is what the planner is given: eq. 1 of the closest return per sector,
    unknown sectors blocked at ``unknown_distance``. ``closest`` [m] is the closest return
    per sector (inf: none, whether free or unknown); :attr:`returns` is its histogram
    without the blocking. ``valid_fraction`` is the share of the scan's beams with a valid
    reading (a return or no return); ``field_of_view`` the bearings [rad] of its first and
    last beam; ``outside`` the sectors beyond them.
    """

    histogram: PolarHistogram
    closest: FloatArray
    unknown: BoolArray
    outside: BoolArray
    valid_fraction: float
    field_of_view: tuple[float, float]

    @property
    def narrow(self) -> bool:
        """Whether the scan leaves some sector of the layout outside its field of view."""
        return bool(self.outside.any())

    @property
    def returns(self) -> PolarHistogram:
        """Eq. 1 of the returns alone: unknown sectors 0, as free ones (made on demand).

        Every other sector's POD is already that (eq. 1 of its closest return, or 0).
        """
        pod = np.where(self.unknown, 0.0, self.histogram.values)
        return PolarHistogram(self.histogram.centres, pod)


def closest_range_per_sector(scan: LaserScan, table: LaserSectorTable) -> FloatArray:
    """The closest return in each sector [m]; inf where a sector has none.

    NaN and readings below ``range_min`` are no valid reading (the LMS-200 reports dazzle
    and near-field errors as error codes and small values), not returns.
    """
    return _sectors(scan, table, 0.0, 1.0, 0.0)[1]


def laser_histogram(
    scan: LaserScan,
    table: LaserSectorTable,
    layout: SectorLayout,
    params: VfhParams,
    validity: LaserValidityParams | None = None,
) -> PolarHistogram:
    """The laser VFH: eq. 1 (e = 1) of the closest return in each sector (section 3.5).

    Unknown sectors are blocked at ``validity.unknown_distance``: :func:`analyse_scan`'s
    histogram.
    """
    return analyse_scan(scan, table, layout, params, validity).histogram


def analyse_scan(
    scan: LaserScan,
    table: LaserSectorTable,
    layout: SectorLayout,
    params: VfhParams,
    validity: LaserValidityParams | None = None,
) -> LaserHistogram:
    """The laser VFH of ``scan`` and what it rests on (:class:`LaserHistogram`)."""
    validity = validity if validity is not None else LaserValidityParams()
    unknown_pod = params.pod_scale * max(0.0, 1.0 - validity.unknown_distance / params.look_ahead)
    pod, closest, unknown, valid = _sectors(
        scan, table, params.pod_scale, params.look_ahead, unknown_pod
    )
    for array in (closest, unknown):
        array.setflags(write=False)
    return LaserHistogram(
        histogram=PolarHistogram(layout.centres, pod),
        closest=closest,
        unknown=unknown,
        outside=table.outside,
        valid_fraction=valid / scan.ranges.size,
        field_of_view=table.field_of_view,
    )


def _sectors(
    scan: LaserScan,
    table: LaserSectorTable,
    pod_scale: float,
    look_ahead: float,
    unknown_pod: float,
) -> tuple[FloatArray, FloatArray, BoolArray, int]:
    """One compiled pass: POD (unknown blocked), closest return, unknown mask, valid beams."""
    if scan.ranges.size != table.beam_count:
        msg = (
            f"scan has {scan.ranges.size} beams, the sector table was built for {table.beam_count}"
        )
        raise ValueError(msg)
    count = table.starts.size
    pod, closest = np.empty(count), np.empty(count)
    unknown = np.empty(count, dtype=np.bool_)
    valid = _sector_readings(
        scan.ranges,
        table.starts,
        table.stops,
        scan.range_min,
        pod_scale,
        look_ahead,
        unknown_pod,
        pod,
        closest,
        unknown,
    )
    return pod, closest, unknown, valid


@compiled
def _sector_readings(
    ranges: FloatArray,
    starts: IntArray,
    stops: IntArray,
    range_min: float,
    pod_scale: float,
    look_ahead: float,
    unknown_pod: float,
    pod: FloatArray,
    closest: FloatArray,
    unknown: BoolArray,
) -> int:
    """Fill ``pod``, ``closest`` and ``unknown`` per sector; return the valid beams' count.

    ``r >= range_min`` is False for NaN: NaN and too-near readings are invalid alike.
    """
    for k in range(starts.size):
        nearest = np.inf
        free = False
        for i in range(starts[k], stops[k]):
            r = ranges[i]
            if r >= range_min:
                if r < nearest:
                    nearest = r
                elif r == np.inf:
                    free = True  # no return within range_max
        closest[k] = nearest
        if nearest < np.inf:  # (a) a return: eq. 1, as pod_from_distance
            unknown[k] = False
            pod[k] = max(pod_scale - (pod_scale / look_ahead) * nearest, 0.0)
        elif free:  # (b) no return: free
            unknown[k] = False
            pod[k] = 0.0
        else:  # (c) no valid reading, or no beam at all
            unknown[k] = True
            pod[k] = unknown_pod
    valid = 0
    for i in range(ranges.size):
        if ranges[i] >= range_min:
            valid += 1
    return valid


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

    def __init__(
        self,
        params: VfhParams,
        mount: LaserMount,
        validity: LaserValidityParams | None = None,
    ) -> None:
        self.params = params
        self.mount = mount
        self.validity = validity if validity is not None else LaserValidityParams()
        if self.validity.unknown_distance >= params.look_ahead:
            msg = (
                "laser_validity.unknown_distance must be < vfh.look_ahead "
                f"({params.look_ahead} m; beyond it unknown would count as free), "
                f"got {self.validity.unknown_distance}"
            )
            raise ValueError(msg)
        self.layout = sector_layout(params)
        self._tables: dict[tuple[int, float, float], LaserSectorTable] = {}
        # Compile (or load from numba's cache) the kernel now, at start-up, not mid-run, for
        # the read-only arrays it gets (a LaserScan's ranges, a sector table's bounds).
        ranges, starts, stops = np.ones(1), np.zeros(1, np.intp), np.ones(1, np.intp)
        for array in (ranges, starts, stops):
            array.setflags(write=False)
        out = np.empty(1)
        _sector_readings(
            ranges, starts, stops, 0.0, 1.0, 1.0, 0.0, out, out.copy(), np.empty(1, np.bool_)
        )

    def analyse(self, scan: LaserScan) -> LaserHistogram:
        """The laser VFH of ``scan`` (section 3.5), its unknown sectors, valid share and view."""
        key = (scan.ranges.size, scan.angle_min, scan.angle_increment)
        table = self._tables.get(key)
        if table is None:
            table = laser_sector_table(self.layout, *key, self.mount)
            self._tables[key] = table
        return analyse_scan(scan, table, self.layout, self.params, self.validity)

    def histogram(self, scan: LaserScan) -> PolarHistogram:
        """The laser VFH of ``scan``, unknown sectors blocked (:meth:`analyse`'s histogram)."""
        return self.analyse(scan).histogram
