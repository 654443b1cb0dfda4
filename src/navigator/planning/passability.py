"""Passability and the alleyway filters (paper, sections 4.1 and 4.2).

Eq. 2 turns the fused polar obstacle density into a passability in [0, 1]::

    pass = (POD_threshold - POD) / POD_threshold,  clipped to [0, 1]

**Threshold.** POD is measured from the laser (section 4.1), so the threshold is the POD of
an obstacle at the distance, from the laser, of the outer edge of a drive wheel plus a
margin: with the laser at (x_l, y_l) in ``base_link`` and the wheels' outer edges at
(0, +-W/2), ``d_T = hypot(x_l, W/2 + |y_l|) + margin`` and ``POD_T = k (1 - d_T / L)``
(eq. 1 with a = 1, b = 1/L). An obstacle at the threshold therefore lies outside the wheel
boundaries in every direction the laser sees: the vehicle can still turn on the spot
without touching it. For the default vehicle d_T = hypot(0.35, 0.475) + 0.10 = 0.690 m and
POD_T = 0.862.

**Required opening.** An alley is bounded on each side by an obstacle whose sector has
passability p. Inverting eq. 2 and then eq. 1 (e = 1) gives that obstacle's distance::

    POD(p) = POD_T (1 - p),    d(p) = L (1 - POD(p) / k)

To pass it, the direction of travel must clear the obstacle by the vehicle's half width
plus a side clearance, c = W/2 + s; an obstacle at distance d and bearing phi off the
direction of travel is cleared when d sin(phi) >= c, that is when::

    phi >= h(p) = asin(min(1, c / d(p)))

so an alley whose walls have passabilities p_l and p_r needs the angular opening
``h(p_l) + h(p_r)`` (2 asin(c / d) for equal walls: the chord of the paper's "width of the
vehicle"). h depends on p only, so it is tabulated once, at start-up, over [0, 1] (section
4.2's look-up table); look-ups round p down, towards the nearer obstacle and the larger
opening. For the default vehicle h(1) = 6.6 deg and h(0) = 56.4 deg.

**Closing narrow alleys.** The passability histogram is cut at its discontinuities (a step
between neighbouring sectors above ``edge_jump``): they mark the edges of obstacles. A
segment that stands higher than the sectors on both sides of it is a candidate alley
between two obstacles (a valley of the VFH); the sectors just across its edges are its
walls. Its opening is the angle that its n sectors' coverage spans, ``(n - 1) step +
width``; if that is less than ``h(p_l) + h(p_r)``, the alley is "marked as closed at the
obstacle's passability" (section 4.2): lowered to its higher wall's passability, where it
joins that neighbour, and the search runs again on the result, so a narrow gap next to a
wide one is judged as part of the wider alley it now belongs to. At the edges of the field
of view, where nothing is known beyond, a missing wall is taken at the alley's own level.

**Rounding the corners.** Each sector becomes a weighted mean over a triangular window of
neighbours in which any neighbour larger than the sector (or beyond the field of view)
counts at the sector's own value: only smaller adjacent values shade it (section 4.2), so
passability falls off towards obstacle edges and never rises.

**Orientation scaling.** Passabilities are scaled by a gain that falls linearly from 1 at
straight ahead to ``edge_scale`` at +-90 deg: a cost on large steering angles that biases
the vehicle to continue straight ahead (section 4.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import LaserMount, PassabilityParams, VehicleParams, VfhParams
from navigator.fusion.vfh import SectorLayout, distance_from_pod, pod_from_distance
from navigator.jit import compiled
from navigator.types import FloatArray, IntArray

# Openings and half openings are sums of rounded angles: compare them with this slack so
# that an alley exactly as wide as required is not closed by a rounding error.
_OPENING_SLACK_RAD = 1e-9


def threshold_distance(
    vehicle: VehicleParams, laser: LaserMount, params: PassabilityParams
) -> float:
    """Distance [m] from the laser of an obstacle at the threshold POD (module docstring)."""
    return math.hypot(laser.x, vehicle.width / 2.0 + abs(laser.y)) + params.threshold_margin


def threshold_pod(
    vehicle: VehicleParams, laser: LaserMount, vfh: VfhParams, params: PassabilityParams
) -> float:
    """POD_threshold of eq. 2: the POD of an obstacle just outside the wheel boundaries."""
    d_threshold = threshold_distance(vehicle, laser, params)
    if d_threshold >= vfh.look_ahead:
        msg = (
            f"the threshold obstacle distance {d_threshold:.3f} m must be inside the "
            f"look-ahead {vfh.look_ahead} m"
        )
        raise ValueError(msg)
    return float(pod_from_distance(d_threshold, 1.0, vfh))


def passability_from_pod(pod: FloatArray, pod_threshold: float) -> FloatArray:
    """Eq. 2, clipped to [0, 1]: 1 where nothing is seen, 0 at and above the threshold."""
    passability = np.maximum(1.0 - pod * (1.0 / pod_threshold), 0.0)
    return np.minimum(passability, 1.0, out=passability)  # POD < 0 is not made, but be safe


@dataclass(frozen=True, slots=True)
class OpeningTable:
    """The required half opening h(p) [rad] tabulated over p in [0, 1] (section 4.2)."""

    lut: FloatArray  # h(i / (size - 1)) for i = 0 .. size - 1; decreasing in p

    def half_opening(self, passability: float) -> float:
        """h(p), rounding p down to the table's grid (the conservative side)."""
        last = self.lut.size - 1
        return float(self.lut[min(last, max(0, int(passability * last)))])


def half_opening_exact(
    passability: float, pod_threshold: float, clearance: float, vfh: VfhParams
) -> float:
    """h(p) = asin(min(1, c / d(p))) with d(p) from eqs. 1 and 2 inverted (module docstring)."""
    distance = float(distance_from_pod(pod_threshold * (1.0 - passability), vfh))
    return math.asin(min(1.0, clearance / distance))


def opening_table(
    vehicle: VehicleParams, laser: LaserMount, vfh: VfhParams, params: PassabilityParams
) -> OpeningTable:
    """Build the look-up table of required half openings, once, at start-up."""
    if params.opening_lut_size < 2:
        msg = f"passability.opening_lut_size must be >= 2, got {params.opening_lut_size}"
        raise ValueError(msg)
    pod_t = threshold_pod(vehicle, laser, vfh, params)
    clearance = vehicle.width / 2.0 + params.side_clearance
    levels = np.linspace(0.0, 1.0, params.opening_lut_size)
    lut = np.array([half_opening_exact(float(p), pod_t, clearance, vfh) for p in levels])
    lut.setflags(write=False)
    return OpeningTable(lut)


def close_narrow_alleys(
    passability: FloatArray, layout: SectorLayout, table: OpeningTable, edge_jump: float
) -> FloatArray:
    """Close every alley too narrow for the vehicle at its obstacle's passability (4.2).

    Alleys are the segments between passability discontinuities (steps above
    ``edge_jump``) that stand higher than the obstacle on each side. A narrow one is
    lowered to the passability of its higher wall, where it joins that neighbour; the
    joined segment and its neighbours are checked again, until every remaining alley is
    wide enough.
    """
    return _close_narrow_alleys(
        np.ascontiguousarray(passability, dtype=np.float64),
        layout.step,
        2.0 * layout.half_width,
        table.lut,
        edge_jump,
    )


@compiled
def _close_narrow_alleys(  # noqa: PLR0912, PLR0915 -- one compiled loop reads best as one function
    passability: FloatArray, step: float, sector_width: float, lut: FloatArray, edge_jump: float
) -> FloatArray:
    # Segments between discontinuities live in a doubly linked list (prev / nxt), each
    # with its first and last sector's value; a closing lowers one segment and joins it to
    # the neighbour it then meets without a discontinuity (always at least one: it is
    # lowered to a wall's value), so there are fewer closings than segments.
    closed = passability.copy()
    n = closed.size
    lo = np.empty(n, np.int64)
    hi = np.empty(n, np.int64)
    count = 0
    lo[0] = 0
    for k in range(1, n):
        if abs(closed[k] - closed[k - 1]) > edge_jump:
            hi[count] = k - 1
            count += 1
            lo[count] = k
    hi[count] = n - 1
    count += 1
    if count == 1:
        return closed  # one smooth alley across the whole field of view
    first = np.empty(count)
    last = np.empty(count)
    prev = np.empty(count, np.int64)
    nxt = np.empty(count, np.int64)
    alive = np.ones(count, np.bool_)
    for i in range(count):
        first[i] = closed[lo[i]]
        last[i] = closed[hi[i]]
        prev[i] = i - 1
        nxt[i] = i + 1
    nxt[count - 1] = -1
    top = lut.size - 1  # h(p) = lut[int(p * top)]: p in [0, 1] rounded down (conservative)
    widest_needed = 2.0 * lut[0]  # no alley wider than this is ever too narrow
    pending = np.empty(4 * count + 4, np.int64)
    waiting = 0
    for i in range(count):  # only alleys (segments above both walls) can be closed
        if (i == 0 or last[i - 1] < first[i]) and (i == count - 1 or first[i + 1] < last[i]):
            pending[waiting] = i
            waiting += 1
    while waiting > 0:
        waiting -= 1
        i = pending[waiting]
        if not alive[i]:
            continue
        left = prev[i]
        right = nxt[i]
        if left < 0 and right < 0:
            break  # one segment is left: nothing bounds it
        # A missing wall (the edge of the field of view) is taken at the alley's level.
        wall_lo = last[left] if left >= 0 else first[i]
        wall_hi = first[right] if right >= 0 else last[i]
        if wall_lo > first[i] or wall_hi > last[i]:
            continue  # a slope or an obstacle, not an alley between two lower walls
        opening = (hi[i] - lo[i]) * step + sector_width  # the coverage of its sectors
        if opening >= widest_needed:
            continue
        if opening + _OPENING_SLACK_RAD >= lut[int(wall_lo * top)] + lut[int(wall_hi * top)]:
            continue
        level = max(wall_lo if left >= 0 else -1.0, wall_hi if right >= 0 else -1.0)
        for k in range(lo[i], hi[i] + 1):
            closed[k] = min(closed[k], level)
        first[i] = min(first[i], level)
        last[i] = min(last[i], level)
        if left >= 0 and abs(first[i] - last[left]) <= edge_jump:
            hi[left] = hi[i]
            last[left] = last[i]
            nxt[left] = right
            alive[i] = False
            if right >= 0:
                prev[right] = left
            i = left
        right = nxt[i]
        if right >= 0 and abs(first[right] - last[i]) <= edge_jump:
            after = nxt[right]
            hi[i] = hi[right]
            last[i] = last[right]
            nxt[i] = after
            alive[right] = False
            if after >= 0:
                prev[after] = i
        pending[waiting] = i
        waiting += 1
        if prev[i] >= 0:
            pending[waiting] = prev[i]
            waiting += 1
        if nxt[i] >= 0:
            pending[waiting] = nxt[i]
            waiting += 1
    return closed


@dataclass(frozen=True, slots=True)
class CornerKernel:
    """Neighbour indices and weights of the corner-rounding filter, built once."""

    neighbours: IntArray  # (sectors, window) sector indices; beyond an edge, the sector itself
    weights: FloatArray  # (window,) triangular weights summing to 1


def corner_kernel(sector_count: int, half_width: int) -> CornerKernel:
    """The corner-rounding window: triangular, ``2 half_width + 1`` sectors wide.

    Beyond the edges of the field of view nothing is known; a neighbour there counts at
    the sector's own value, so it neither shades nor raises the sector.
    """
    if half_width < 0:
        msg = f"passability.corner_half_width must be >= 0, got {half_width}"
        raise ValueError(msg)
    offsets = np.arange(-half_width, half_width + 1)
    own = np.arange(sector_count)[:, None]
    index = own + offsets[None, :]
    neighbours = np.where((index >= 0) & (index < sector_count), index, own)
    weights = (half_width + 1.0) - np.abs(offsets).astype(np.float64)
    weights /= weights.sum()
    neighbours.setflags(write=False)
    weights.setflags(write=False)
    return CornerKernel(neighbours, weights)


def round_corners(passability: FloatArray, kernel: CornerKernel) -> FloatArray:
    """Shade passability away from obstacle edges using only smaller neighbours (section 4.2).

    A neighbour larger than the sector counts at the sector's own value, so no value rises.
    """
    shaded = np.minimum(passability[kernel.neighbours], passability[:, None])
    rounded: FloatArray = shaded @ kernel.weights
    return rounded


def orientation_gains(layout: SectorLayout, params: PassabilityParams) -> FloatArray:
    """Per-sector scale: 1 straight ahead, falling linearly to ``edge_scale`` at +-90 deg."""
    if not 0.0 < params.edge_scale <= 1.0:
        msg = f"passability.edge_scale must be in (0, 1], got {params.edge_scale}"
        raise ValueError(msg)
    bearing = np.minimum(np.abs(layout.centres), math.pi / 2.0)
    gains: FloatArray = 1.0 - (1.0 - params.edge_scale) * bearing / (math.pi / 2.0)
    gains.setflags(write=False)
    return gains
