"""Side clearance: how fast the vehicle may go past obstacles beside its path (ours).

Not in the paper, whose threshold (section 4.1) keeps obstacles out of the wheels' way but
says nothing of speed beside them. Here speed is capped so that the vehicle can stop before
a lateral error closes the clearance between its body and the obstacles along its path
(docs/navigation.md, "Side clearance", has the derivation and the numbers):

* the **stopping distance** of a command (speed v, turning rate w): one navigation cycle
  of latency at v, then the motor controller's stop, which ramps each wheel down at the
  deceleration limit ``a = vehicle.max_wheel_accel * wheel_radius`` (1.98 m/s^2 at the
  rim, :mod:`navigator.control.motor`). On an arc the inner wheel stops first, so the axle
  travels ``(v^2 + d^2) / (2 a)`` with ``d = |w| track / 2`` (``v d / a`` if ``d > v``):

      s(v) = v tau + beta v^2,  beta = (1 + q^2) / (2 a) (q <= 1) or q / a,  q = |k| track / 2

  for the arc's curvature k = w / v, which a cap keeps (speed and turning rate scale
  together);
* the **clearance** c(s) between the body footprint swept along the command's arc over a
  path length s and the obstacle points (0 if one is inside);
* a **heading error** of up to ``psi`` makes the vehicle drift sideways by ``s sin(psi)``
  while it covers s, so a speed is safe when ``s(v) sin(psi) <= c(s(v))``.

Because c(s) can only shrink as s grows and s(v) grows with v, the safe speeds form an
interval [0, v*]. The sweep is sampled at path lengths s_0 = 0 < s_1 < ... < s_N = s(v0)
(the planner's speed v0) with the clearance m_k of the body swept up to s_k; any v with
``s(v) <= min(s_k, m_k / sin(psi))`` is safe, so

    v* = s^-1( max_k min(s_k, m_k / sin(psi)) )

which needs one sweep, not a search over speeds. A command whose stopping distance stays
clear by its own drift is left alone.

The footprint is the guard's (:mod:`navigator.planning.guard`): the rectangle
``[-(length - axle_to_front), axle_to_front] x [-width / 2, width / 2]`` in ``base_link``.
A straight sweep is sampled exactly (the boxes overlap, so their union is the swept box);
on an arc the samples are at most ``angle_step_deg`` of heading apart, which leaves the
body's corners between two samples within a few millimetres of the sampled boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import ClearanceParams, VehicleParams
from navigator.jit import compiled
from navigator.types import FloatArray, SteeringCommand

_STRAIGHT = 1e-9  # [1/m] curvatures below this are a straight line


def deceleration(vehicle: VehicleParams) -> float:
    """The motor controller's deceleration limit at the rim [m/s^2]: 1.98 by default."""
    return vehicle.max_wheel_accel * vehicle.wheel_radius


def braking_coefficient(curvature: float, vehicle: VehicleParams) -> float:
    """The braking distance's coefficient beta [s^2/m] (``beta v^2``) on an arc of ``curvature``.

    Each wheel ramps down at the limit a on its own (module docstring): while both turn,
    the axle decelerates at a; once the inner wheel stands, at a / 2 (the outer one alone).
    With q = |k| track / 2 the wheel speeds are v (1 -+ q); for q <= 1 that gives
    ``(1 + q^2) v^2 / (2 a)``, for q > 1 (inner wheel backwards) ``q v^2 / a``.
    """
    a = deceleration(vehicle)
    q = abs(curvature) * vehicle.track / 2.0
    return (1.0 + q * q) / (2.0 * a) if q <= 1.0 else q / a


def stopping_distance(
    speed: float, curvature: float, vehicle: VehicleParams, params: ClearanceParams
) -> float:
    """Path length [m] of the axle from the command to standstill: ``|v| tau + beta v^2``."""
    v = abs(speed)
    return v * params.latency + braking_coefficient(curvature, vehicle) * v * v


def speed_from_stopping_distance(
    distance: float, curvature: float, vehicle: VehicleParams, params: ClearanceParams
) -> float:
    """The speed [m/s] whose :func:`stopping_distance` is ``distance`` (its inverse)."""
    if distance <= 0.0:
        return 0.0
    beta = braking_coefficient(curvature, vehicle)
    tau = params.latency
    # beta v^2 + tau v - s = 0, the positive root; written to stay exact as beta -> 0
    return 2.0 * distance / (tau + math.sqrt(tau * tau + 4.0 * beta * distance))


def speed_from_clearance(
    clearance: float, curvature: float, vehicle: VehicleParams, params: ClearanceParams
) -> float:
    """The fastest speed [m/s] whose drift while stopping fits ``clearance`` [m].

    ``s(v) sin(psi) <= clearance``: :func:`speed_from_stopping_distance` of
    ``clearance / sin(psi)``.
    """
    drift = math.sin(math.radians(params.heading_error_deg))
    return speed_from_stopping_distance(clearance / drift, curvature, vehicle, params)


def swept_clearances(
    points: FloatArray,
    curvature: float,
    stations: FloatArray,
    vehicle: VehicleParams,
    cutoff: float = math.inf,
) -> FloatArray:
    """Clearance [m] of the body swept along an arc from path length 0 to each station.

    Args:
        points: (n, 2) obstacle points in ``base_link``.
        curvature: [1/m] of the arc, left positive (0: straight ahead).
        stations: increasing path lengths [m] of the axle, the first 0 (negative: backwards).
        vehicle: the footprint.
        cutoff: clearances are not resolved above this [m]: a point farther than it from
            the whole sweep is skipped, and the result is at most ``cutoff``.

    Returns:
        ``m[k]``: the smallest distance between a point and the footprint at any sampled
        pose up to ``stations[k]``; 0 where a point is inside; non-increasing in k.
    """
    out = np.empty(stations.size)
    _swept_clearances(
        np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
        curvature,
        np.ascontiguousarray(stations, dtype=np.float64),
        vehicle.axle_to_front,
        vehicle.length - vehicle.axle_to_front,
        vehicle.width / 2.0,
        cutoff,
        out,
    )
    return out


def station_count(distance: float, curvature: float, params: ClearanceParams) -> int:
    """Steps that sample a path of ``distance`` [m] (at least one).

    They are at most ``step`` of path and ``angle_step_deg`` of heading apart.
    """
    spacing = params.step
    if abs(curvature) > _STRAIGHT:
        spacing = min(spacing, math.radians(params.angle_step_deg) / abs(curvature))
    return max(1, math.ceil(distance / spacing - 1e-9))


def path_stations(
    distance: float, curvature: float, params: ClearanceParams, direction: float = 1.0
) -> FloatArray:
    """Path lengths 0..``distance`` [m] in :func:`station_count` equal steps.

    ``direction`` -1 gives them backwards (negative), for a reversing command.
    """
    count = station_count(distance, curvature, params)
    return math.copysign(1.0, direction) * distance * np.arange(count + 1) / count


def swept_clearance(
    points: FloatArray,
    command: SteeringCommand,
    distance: float,
    vehicle: VehicleParams,
    params: ClearanceParams,
) -> float:
    """Clearance [m] of the body swept along ``command``'s arc over ``distance`` [m] of path.

    A command without speed has no arc (a turn on the spot sweeps nothing along a path):
    the clearance of the footprint where it stands.
    """
    curvature = 0.0 if command.speed == 0.0 else command.turn_rate / command.speed
    stations = path_stations(distance if command.speed else 0.0, curvature, params, command.speed)
    return float(swept_clearances(points, curvature, stations, vehicle)[-1])


@dataclass(frozen=True, slots=True)
class ClearanceLimit:
    """The side-clearance speed limit of one command (module docstring).

    ``speed`` [m/s] is v* (never above the command's own speed); ``clearance`` [m] the
    clearance of the body swept over the stopping distance at ``speed`` (inf: nothing within
    ``cutoff`` of it); ``distance`` [m] that stopping distance.
    """

    speed: float
    clearance: float
    distance: float


def clearance_limit(
    points: FloatArray,
    command: SteeringCommand,
    vehicle: VehicleParams,
    params: ClearanceParams,
) -> ClearanceLimit:
    """v* for ``command`` among ``points`` ((n, 2), ``base_link``): module docstring."""
    speed = abs(command.speed)
    if speed == 0.0:
        return ClearanceLimit(0.0, math.inf, 0.0)
    curvature = command.turn_rate / command.speed
    full = stopping_distance(speed, curvature, vehicle, params)
    drift = math.sin(math.radians(params.heading_error_deg))
    # Clearances above the drift of the full stop do not limit anything: not resolved.
    cutoff = full * drift
    result = np.empty(2)
    _admissible_stop(
        np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
        curvature,
        math.copysign(full, command.speed),
        station_count(full, curvature, params),
        vehicle.axle_to_front,
        vehicle.length - vehicle.axle_to_front,
        vehicle.width / 2.0,
        drift,
        result,
    )
    allowed, clearance = float(result[0]), float(result[1])
    if allowed >= full:
        return ClearanceLimit(speed, math.inf if clearance >= cutoff else clearance, full)
    limited = speed_from_stopping_distance(allowed, curvature, vehicle, params)
    return ClearanceLimit(min(limited, speed), clearance, allowed)


@compiled
def _admissible_stop(
    points: FloatArray,
    curvature: float,
    length: float,
    count: int,
    front: float,
    rear: float,
    half_width: float,
    drift: float,
    result: FloatArray,
) -> None:
    """``result`` = (max_k min(|s_k|, m_k / drift), m_k there): module docstring.

    Stations ``s_k = length k / count`` (k = 0..count; ``length`` < 0: backwards); the
    clearances are resolved up to the full stop's drift, ``|length| drift``.
    """
    stations = np.empty(count + 1)
    for k in range(count + 1):
        stations[k] = length * k / count
    cleared = np.empty(count + 1)
    _swept_clearances(
        points, curvature, stations, front, rear, half_width, abs(length) * drift, cleared
    )
    best, best_k = -1.0, 0
    for k in range(count + 1):
        admissible = min(abs(stations[k]), cleared[k] / drift)  # s(v) <= this is safe
        if admissible > best:
            best, best_k = admissible, k
    result[0] = best
    result[1] = cleared[best_k]


@compiled
def _swept_clearances(
    points: FloatArray,
    curvature: float,
    stations: FloatArray,
    front: float,
    rear: float,
    half_width: float,
    cutoff: float,
    out: FloatArray,
) -> None:
    """Fill ``out[k]`` with the clearance of the footprint swept over ``stations[:k + 1]``.

    At path length s the axle is at (sin(k s) / k, (1 - cos(k s)) / k), turned by k s (the
    limit (s, 0) for k -> 0); a point's distance to the footprint is that to the box in the
    moved frame. Points that cannot come within ``cutoff`` of the sweep are skipped: those
    farther from the annulus the footprint sweeps about the turn centre (on an arc), or
    from the strip it sweeps (straight), and those farther from the start than the path
    length plus the footprint's radius.
    """
    n = stations.size
    length = abs(stations[n - 1])
    radius = math.sqrt(max(front, rear) ** 2 + half_width * half_width)
    straight = abs(curvature) < 1e-9
    # the footprint's nearest and farthest distances from the turn centre (0, 1 / k)
    turn = 0.0 if straight else 1.0 / curvature
    inner = max(abs(turn) - half_width, 0.0)
    outer = math.sqrt(max(front, rear) ** 2 + (abs(turn) + half_width) ** 2)
    cosines = np.empty(n)
    sines = np.empty(n)
    xs = np.empty(n)
    ys = np.empty(n)
    for k in range(n):
        s = stations[k]
        if straight:
            cosines[k], sines[k], xs[k], ys[k] = 1.0, 0.0, s, 0.0
        else:
            theta = curvature * s
            cosines[k], sines[k] = math.cos(theta), math.sin(theta)
            xs[k], ys[k] = turn * sines[k], turn * (1.0 - cosines[k])
    per_station = np.full(n, cutoff * cutoff)  # squared distances: one root per station
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        if math.sqrt(px * px + py * py) - length - radius >= cutoff:
            continue
        if straight:
            if abs(py) - half_width >= cutoff:
                continue
        else:
            rho = math.sqrt(px * px + (py - turn) ** 2)
            if max(inner - rho, rho - outer) >= cutoff:
                continue
        for k in range(n):
            dx, dy = px - xs[k], py - ys[k]
            along = cosines[k] * dx + sines[k] * dy  # the point in the moved footprint's frame
            across = -sines[k] * dx + cosines[k] * dy
            ex = max(along - front, -rear - along, 0.0)
            ey = max(abs(across) - half_width, 0.0)
            per_station[k] = min(per_station[k], ex * ex + ey * ey)
    lowest = cutoff * cutoff
    for k in range(n):
        lowest = min(lowest, per_station[k])
        out[k] = math.sqrt(lowest)


def load_kernels() -> None:
    """Compile (or load from numba's cache) the sweep now, not in the first cycle."""
    _swept_clearances(np.zeros((1, 2)), 0.0, np.zeros(2), 0.35, 1.0, 0.475, 1.0, np.empty(2))
    _admissible_stop(np.zeros((1, 2)), 0.0, 1.0, 2, 0.35, 1.0, 0.475, 0.2, np.empty(2))
