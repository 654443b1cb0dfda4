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
vehicle turns on the spot, as a differentially steered vehicle can (section 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import NavigatorConfig, SteeringParams
from navigator.fusion.vfh import SectorLayout, distance_from_pod, sector_layout
from navigator.planning.base import PLANNERS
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
from navigator.types import FloatArray, PolarHistogram, SteeringCommand

_TIE_TOLERANCE = 1e-12


@dataclass(frozen=True, slots=True)
class Alley:
    """A run of sectors ``start..end`` (inclusive) found by the steering selection."""

    start: int
    end: int
    start_angle: float  # [rad] centre of the rightmost sector
    end_angle: float  # [rad] centre of the leftmost sector
    centroid: float  # [rad] passability-weighted mean bearing
    mean_passability: float

    @property
    def width(self) -> int:
        """Number of sectors."""
        return self.end - self.start + 1


@dataclass(frozen=True, slots=True)
class AlleywayResult:
    """Every intermediate of one planning cycle, for plots, logs and tests."""

    pod: FloatArray  # the fused histogram the planner was given
    raw: FloatArray  # eq. 2
    closed: FloatArray  # after closing too-narrow alleys
    filtered: FloatArray  # ... and rounding the corners
    scaled: FloatArray  # ... and orientation scaling: what the selection sees
    alleys: tuple[Alley, ...]  # in search order: centre, then left outwards, then right
    chosen: Alley | None
    tie_broken: bool  # the winner tied exactly with another alley (a symmetric scene)
    command: SteeringCommand
    heading: float  # [rad] bearing steered to (the chosen alley's centroid)
    reason: str


_Run = tuple[int, int, float, float]  # first and last sector (walk order), mass, moment


def _walk_outwards(
    values: list[float], moments: list[float], indices: range, params: SteeringParams
) -> list[_Run]:
    """Cut the sectors ``indices`` (walked from the centre outwards) into runs (section 4.3).

    A run ends before a blocked sector, a derivative discontinuity (a step above
    ``jump_limit``) or a drift of more than ``drift_limit`` from the run's first value.
    Each run carries its passability mass and first moment of bearing (``moments`` is
    passability x bearing per sector), summed in walk
    order: the mirrored walk sums the same numbers in the same order, so a mirrored scene
    gives exactly mirrored alleys.
    """
    jump, drift, blocked = params.jump_limit, params.drift_limit, params.free_passability
    runs: list[_Run] = []
    start = last = -1
    origin = previous = mass = moment = 0.0
    for k in indices:  # the hot loop of the planner: plain comparisons, no calls
        value = values[k]
        if value <= blocked:
            if start >= 0:
                runs.append((start, last, mass, moment))
                start = -1
            continue
        if start >= 0:
            step = value - previous
            change = value - origin
            if step > jump or step < -jump or change > drift or change < -drift:
                runs.append((start, last, mass, moment))
                start, origin, mass, moment = k, value, value, moments[k]
            else:
                mass += value
                moment += moments[k]
        else:
            start, origin, mass, moment = k, value, value, moments[k]
        last, previous = k, value
    if start >= 0:
        runs.append((start, last, mass, moment))
    return runs


def find_alleys(
    scaled: FloatArray, centres: FloatArray, centre: int, params: SteeringParams
) -> list[Alley]:
    """Search the scaled passability for alleys from the centre, left and right (4.3).

    The two walks start at the centre sector; where it is free, their first runs are the
    two halves of the centre alley, which grows both ways from the centre's value.
    Returned in search order: the centre alley, then leftwards, then rightwards.
    """
    values: list[float] = scaled.tolist()
    angles: list[float] = centres.tolist()
    moments: list[float] = (scaled * centres).tolist()
    lefts = _walk_outwards(values, moments, range(centre, len(values)), params)
    rights = _walk_outwards(values, moments, range(centre, -1, -1), params)
    runs: list[tuple[int, int, float, float]] = []  # lo, hi, mass, moment
    if values[centre] > params.free_passability:
        (_, hi, mass_l, moment_l), (_, lo, mass_r, moment_r) = lefts.pop(0), rights.pop(0)
        centre_value = values[centre]
        runs.append(
            (
                lo,
                hi,
                mass_l + mass_r - centre_value,
                moment_l + moment_r - moments[centre],
            )
        )
    runs.extend(lefts)
    runs.extend((hi, lo, mass, moment) for lo, hi, mass, moment in rights)
    return [
        Alley(lo, hi, angles[lo], angles[hi], moment / mass, mass / (hi - lo + 1))
        for lo, hi, mass, moment in runs
    ]


def choose_alley(alleys: list[Alley]) -> tuple[Alley | None, bool]:
    """The alley of largest mean passability; ties as the module docstring says."""
    if not alleys:
        return None, False
    best = max(alleys, key=lambda a: a.mean_passability)
    tied = [a for a in alleys if best.mean_passability - a.mean_passability <= _TIE_TOLERANCE]
    if len(tied) == 1:
        return best, False
    nearest = min(abs(a.centroid) for a in tied)
    tied = [a for a in tied if abs(a.centroid) - nearest <= _TIE_TOLERANCE]
    return max(tied, key=lambda a: a.centroid), len(tied) > 1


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
        steering = config.steering
        self._top_speed = min(steering.max_speed, config.vehicle.max_speed)
        self._sin_bearing = np.sin(np.abs(self.layout.centres))
        self._corridor = config.vehicle.width / 2.0

    def plan(self, histogram: PolarHistogram) -> AlleywayResult:
        """Run section 4 on one fused histogram."""
        if histogram.values.shape != self.layout.centres.shape:
            msg = f"histogram has {histogram.values.size} sectors, the planner {self.layout.count}"
            raise ValueError(msg)
        raw = passability_from_pod(histogram.values, self.pod_threshold)
        closed = close_narrow_alleys(
            raw, self.layout, self.openings, self.config.passability.edge_jump
        )
        filtered = round_corners(closed, self.corners)
        scaled = filtered * self.gains
        steering, vfh = self.config.steering, self.config.vfh
        alleys = find_alleys(scaled, self.layout.centres, self._centre, steering)
        chosen, tie = choose_alley(alleys)
        if chosen is None:
            command = SteeringCommand(0.0, 0.0)
            heading = 0.0
            reason = "stop: no free alley (every sector is blocked)"
        else:
            heading = chosen.centroid
            turn = max(
                -steering.max_turn_rate, min(steering.max_turn_rate, steering.turn_gain * heading)
            )
            alley_passability = float(filtered[chosen.start : chosen.end + 1].mean())
            in_corridor = (
                distance_from_pod(histogram.values, vfh) * self._sin_bearing < self._corridor
            )
            corridor = float(raw[in_corridor].min()) if in_corridor.any() else 1.0
            passability = min(alley_passability, corridor)
            speed = steering.min_speed + (self._top_speed - steering.min_speed) * passability
            command = SteeringCommand(
                min(speed, self._top_speed) if passability > 0.0 else 0.0, turn
            )
            reason = (
                f"alley {math.degrees(chosen.start_angle):+.0f}.."
                f"{math.degrees(chosen.end_angle):+.0f} deg, mean passability "
                f"{chosen.mean_passability:.2f}, steer {math.degrees(heading):+.1f} deg"
            )
            if corridor < alley_passability:
                reason += f"; slowed to passability {corridor:.2f} by an obstacle ahead"
        return AlleywayResult(
            pod=histogram.values,
            raw=raw,
            closed=closed,
            filtered=filtered,
            scaled=scaled,
            alleys=tuple(alleys),
            chosen=chosen,
            tie_broken=tie,
            command=command,
            heading=heading,
            reason=reason,
        )


PLANNERS.register("alleyway")(AlleywayPlanner)
