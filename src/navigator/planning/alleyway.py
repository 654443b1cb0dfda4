"""The paper's planner: passability, alleyway processing and steering selection (section 4).

Per cycle: eq. 2 -> close too-narrow alleys -> round the corners -> orientation scaling
(:mod:`navigator.planning.passability`), then the steering selection of section 4.3,
implemented here:

1. Alleys are searched from the centre sector outwards, to the left and to the right. The
   centre alley grows both ways from the centre sector; each further alley starts at the
   first free sector beyond the last one and grows outwards.
2. An alley ends where the passability derivative is discontinuous (a step between
   neighbours above ``jump_limit``), where the value has drifted more than ``drift_limit``
   from the alley's first sector although the derivative is smooth (this subdivides large
   alleys), or at a blocked sector (passability <= ``free_passability``).
3. The sub-alley of largest mean passability wins. Exact ties (within 1e-12, as a mirrored
   scene gives) go to the alley whose centroid is nearer straight ahead, then to the left.
4. The vehicle steers toward the winner's passability-weighted centroid: turning rate
   ``clip(turn_gain * centroid, +-max_turn_rate)``; speed
   ``min_speed + (max_speed - min_speed) * P``, never above the vehicle's top speed, where P
   is the alley's mean passability before orientation scaling (the scaling is a cost on
   steering, not an obstacle: an open field gives top speed), capped by the corridor
   passability below. With no free alley the command is a stop, and the result says so.

The corridor cap is ours; the paper is silent on it. Selection may pick an alley off to
the side while something stands right in front; driving forward at that alley's speed
could hit it before the turn takes effect. So the speed is also capped by the lowest raw
passability among the sectors whose obstacle lies inside the vehicle's forward corridor
(lateral offset ``d sin|theta|`` below the vehicle's half width, ``d`` from
eq. 1 inverted): an obstacle at the threshold straight ahead gives speed 0, and the
vehicle turns on the spot, as a differentially steered vehicle can (section 2). While the
corridor caps the speed the turn is also pushed away from the blocking side, by
``unblock_turn_rate`` times how far the cap lies below the alley's passability: otherwise
an alley straight ahead past a barrel or a box at the front corner would let the vehicle
creep up to it with nothing to turn it, and stop there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import NavigatorConfig, PassabilityParams, SteeringParams
from navigator.fusion.vfh import SectorLayout, sector_layout
from navigator.jit import compiled
from navigator.planning.base import PLANNERS, Alley
from navigator.planning.passability import (
    OpeningTable,
    close_narrow_alleys,
    corner_kernel,
    opening_table,
    orientation_gains,
    passability_from_pod,
    round_corners,
    threshold_pod,
)
from navigator.types import FloatArray, IntArray, PolarHistogram, SteeringCommand

_TIE_TOLERANCE = 1e-12


@dataclass(frozen=True, slots=True)
class AlleywayResult:
    """Every intermediate of one planning cycle, for plots, logs and tests."""

    pod: FloatArray  # the fused histogram the planner was given
    raw: FloatArray  # eq. 2
    closed: FloatArray  # after closing too-narrow alleys
    filtered: FloatArray  # ... and rounding the corners
    scaled: FloatArray  # ... and orientation scaling: what the selection sees
    alley_set: AlleySet  # every alley, in search order: centre, left outwards, right outwards
    centres: FloatArray  # [rad] the sector centres
    chosen: Alley | None
    tie_broken: bool  # the winner tied exactly with another alley (a symmetric scene)
    alley_passability: float  # the chosen alley's mean filtered passability (0 if none)
    corridor_passability: float  # the corridor cap on speed (module docstring)
    command: SteeringCommand
    heading: float  # [rad] bearing steered to (the chosen alley's centroid)

    @property
    def alleys(self) -> tuple[Alley, ...]:
        """Every alley as a value (made on demand: not per cycle)."""
        return tuple(self.alley_set.alley(i, self.centres) for i in range(self.alley_set.lo.size))

    @property
    def reason(self) -> str:
        """What was chosen, or why the vehicle stops (made on demand: not per cycle)."""
        chosen = self.chosen
        if chosen is None:
            return "stop: no free alley (every sector is blocked)"
        text = (
            f"alley {math.degrees(chosen.start_angle):+.0f}.."
            f"{math.degrees(chosen.end_angle):+.0f} deg, mean passability "
            f"{chosen.mean_passability:.2f}, steer {math.degrees(self.heading):+.1f} deg"
        )
        if self.corridor_passability < self.alley_passability:
            text += f"; slowed to passability {self.corridor_passability:.2f} by an obstacle ahead"
        return text


@dataclass(frozen=True, slots=True)
class AlleySet:
    """The alleys of one cycle as arrays, in search order (centre, leftwards, rightwards)."""

    lo: IntArray  # rightmost sector
    hi: IntArray  # leftmost sector
    centroid: FloatArray  # [rad]
    mean_passability: FloatArray

    def alley(self, i: int, centres: FloatArray) -> Alley:
        """Alley ``i`` as a value."""
        lo, hi = int(self.lo[i]), int(self.hi[i])
        return Alley(
            lo,
            hi,
            float(centres[lo]),
            float(centres[hi]),
            float(self.centroid[i]),
            float(self.mean_passability[i]),
        )


def find_alleys(
    scaled: FloatArray, centres: FloatArray, centre: int, params: SteeringParams
) -> AlleySet:
    """Search the scaled passability for alleys from the centre, left and right (4.3).

    The two walks start at the centre sector; where it is free, their first runs are the
    two halves of the centre alley, which grows both ways from the centre's value.
    """
    scaled = np.ascontiguousarray(scaled, dtype=np.float64)
    lo, hi, mass, moment = _find_alleys(
        scaled,
        scaled * centres,
        centre,
        params.jump_limit,
        params.drift_limit,
        params.free_passability,
    )
    return AlleySet(lo, hi, moment / mass, mass / (hi - lo + 1))


@compiled
def _find_alleys(  # noqa: PLR0915 -- one compiled loop reads best as one function
    values: FloatArray,
    moments: FloatArray,
    centre: int,
    jump: float,
    drift: float,
    blocked: float,
) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    # Walk outwards from the centre, left (+1) then right (-1). A run ends before a
    # blocked sector, a step above `jump` (a derivative discontinuity) or a drift of more
    # than `drift` from the run's first value. Each run carries its passability mass and
    # first moment of bearing (`moments` = passability x bearing), summed in walk order:
    # a mirrored scene sums the same numbers in the same order, so its alleys mirror exactly.
    n = values.size
    first = np.empty(n + 1, np.int64)
    final = np.empty(n + 1, np.int64)
    mass = np.empty(n + 1)
    moment = np.empty(n + 1)
    count = 0
    for direction in (1, -1):
        start = -1
        origin = 0.0
        previous = 0.0
        k = centre
        while 0 <= k < n:
            value = values[k]
            if start >= 0 and (
                value <= blocked or abs(value - previous) > jump or abs(value - origin) > drift
            ):
                count += 1
                start = -1
            if value > blocked:
                if start < 0:
                    start = k
                    origin = value
                    first[count] = k
                    mass[count] = 0.0
                    moment[count] = 0.0
                mass[count] += value
                moment[count] += moments[k]
                final[count] = k
                previous = value
            k += direction
        if start >= 0:
            count += 1
        if direction == 1:
            lefts = count
    # In search order: the centre alley (both walks' first runs), left runs, right runs;
    # as sector ranges lo..hi.
    lo = np.empty(count, np.int64)
    hi = np.empty(count, np.int64)
    out_mass = np.empty(count)
    out_moment = np.empty(count)
    j = 0
    skip_left = 0
    skip_right = lefts
    if values[centre] > blocked:
        lo[0] = final[lefts]
        hi[0] = final[0]
        out_mass[0] = mass[0] + mass[lefts] - values[centre]
        out_moment[0] = moment[0] + moment[lefts] - moments[centre]
        j = 1
        skip_left = 1
        skip_right = lefts + 1
    for i in range(skip_left, lefts):
        lo[j] = first[i]
        hi[j] = final[i]
        out_mass[j] = mass[i]
        out_moment[j] = moment[i]
        j += 1
    for i in range(skip_right, count):
        lo[j] = final[i]
        hi[j] = first[i]
        out_mass[j] = mass[i]
        out_moment[j] = moment[i]
        j += 1
    return lo[:j], hi[:j], out_mass[:j], out_moment[:j]


def choose_alley(alleys: AlleySet) -> tuple[int, bool]:
    """Index of the alley of largest mean passability (-1: none), and whether it was a tie.

    Exact ties (within 1e-12, as a mirrored scene gives) go to the alley whose centroid is
    nearer straight ahead, then to the left (the larger centroid).
    """
    means: list[float] = alleys.mean_passability.tolist()
    if not means:
        return -1, False
    best = max(means)
    tied = [i for i, m in enumerate(means) if best - m <= _TIE_TOLERANCE]
    if len(tied) == 1:
        return tied[0], False
    centroids: list[float] = alleys.centroid.tolist()
    nearest = min(abs(centroids[i]) for i in tied)
    tied = [i for i in tied if abs(centroids[i]) - nearest <= _TIE_TOLERANCE]
    return max(tied, key=centroids.__getitem__), len(tied) > 1


class AlleywayPlanner:
    """The paper's planner (section 4); tables and gains are built once, here."""

    name = "alleyway"

    def __init__(self, config: NavigatorConfig) -> None:
        self.config = config
        self.layout: SectorLayout = sector_layout(config.vfh)
        self.pod_threshold = threshold_pod(
            config.vehicle, config.laser, config.vfh, config.passability
        )
        self.openings: OpeningTable = opening_table(
            config.vehicle, config.laser, config.vfh, config.passability
        )
        self.gains = orientation_gains(self.layout, config.passability)
        self.corners = corner_kernel(self.layout.count, config.passability.corner_half_width)
        self._centre = int(np.argmin(np.abs(self.layout.centres)))
        self._top_speed = min(config.steering.max_speed, config.vehicle.max_speed)
        # Corridor cap: an obstacle at distance d in sector k is in the forward corridor
        # when d sin|theta_k| < W / 2; with d from eq. 1 inverted, that is when the POD
        # exceeds k (1 - W / (2 L sin|theta_k|)), a per-sector bound computed once.
        vfh = config.vfh
        with np.errstate(divide="ignore"):
            reach = (config.vehicle.width / 2.0) / (
                vfh.look_ahead * np.sin(np.abs(self.layout.centres))
            )
        self._corridor_pod = vfh.pod_scale * (1.0 - np.minimum(reach, 1.0))
        # Compile (or load from numba's cache) the kernels now, at start-up, not mid-run.
        self.plan(PolarHistogram(self.layout.centres, np.zeros(self.layout.count)))

    def plan(self, histogram: PolarHistogram, goal: float | None = None) -> AlleywayResult:
        """Run section 4 on one fused histogram.

        Args:
            histogram: the fused POD.
            goal: [rad] a bearing to steer towards (coverage mode's next waypoint), or None
                (the paper's planner: straight ahead is preferred). With a goal, the
                orientation scaling is centred on it, the alley search starts from its
                sector, and the vehicle steers straight at the goal when its sector lies in
                the chosen alley (else to the alley's centroid, as without a goal).
        """
        if goal is None:
            gains, centre = self.gains, self._centre
        else:
            gains = goal_gains(self.layout, self.config.passability, goal)
            centre = int(np.argmin(np.abs(self.layout.centres - goal)))
        pod = histogram.values
        if pod.shape != self.layout.centres.shape:
            msg = f"histogram has {pod.size} sectors, the planner {self.layout.count}"
            raise ValueError(msg)
        raw = passability_from_pod(pod, self.pod_threshold)
        closed = close_narrow_alleys(
            raw, self.layout, self.openings, self.config.passability.edge_jump
        )
        filtered = round_corners(closed, self.corners)
        scaled = filtered * gains
        steering = self.config.steering
        alleys = find_alleys(scaled, self.layout.centres, centre, steering)
        index, tie = choose_alley(alleys)
        chosen = None if index < 0 else alleys.alley(index, self.layout.centres)
        in_corridor = pod > self._corridor_pod
        corridor = float(raw[in_corridor].min(initial=1.0))
        if chosen is None:
            command = SteeringCommand(0.0, 0.0)
            heading = alley_passability = 0.0
        else:
            heading = chosen.centroid
            if goal is not None and chosen.start <= centre <= chosen.end:
                heading = goal
            alley_passability = float(filtered[chosen.start : chosen.end + 1].sum()) / chosen.width
            limit = steering.max_turn_rate
            turn = max(-limit, min(limit, steering.turn_gain * heading))
            passability = min(alley_passability, corridor)
            if corridor < alley_passability:
                # Slowed by something in the corridor: turn away from it (the blockage-
                # weighted bearing of the corridor's sectors: a sum, so that a mirrored
                # scene turns the mirrored way), by up to ``unblock_turn_rate`` as the
                # corridor closes, so that the vehicle steers clear while it slows rather
                # than creeping up to it; stopped with the alley straight on, it turns on
                # the spot at that rate.
                side = float(np.sum((1.0 - raw[in_corridor]) * self.layout.centres[in_corridor]))
                if abs(side) > 1e-9:
                    push = steering.unblock_turn_rate * (1.0 - corridor / alley_passability)
                    turn = max(-limit, min(limit, turn - math.copysign(push, side)))
            speed = steering.min_speed + (self._top_speed - steering.min_speed) * passability
            command = SteeringCommand(
                min(speed, self._top_speed) if passability > 0.0 else 0.0, turn
            )
        return AlleywayResult(
            pod=pod,
            raw=raw,
            closed=closed,
            filtered=filtered,
            scaled=scaled,
            alley_set=alleys,
            centres=self.layout.centres,
            chosen=chosen,
            tie_broken=tie,
            alley_passability=alley_passability,
            corridor_passability=corridor,
            command=command,
            heading=heading,
        )


def goal_gains(layout: SectorLayout, params: PassabilityParams, goal: float) -> FloatArray:
    """The orientation scaling centred on ``goal`` [rad]: 1 there, ``edge_scale`` 90 deg off.

    Beyond 90 deg from the goal it stays at ``edge_scale`` (as the paper's scaling does at
    the edges of its field of view).
    """
    off = np.minimum(np.abs(layout.centres - goal), math.pi / 2.0)
    gains: FloatArray = 1.0 - (1.0 - params.edge_scale) * off / (math.pi / 2.0)
    return gains


PLANNERS.register("alleyway")(AlleywayPlanner)
