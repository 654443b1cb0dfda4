"""The footprint guard: a last check of the planner's command against nearby obstacles.

Not in the paper, which relies on the passability threshold alone ("the threshold was
calculated to correspond to an obstacle outside of the wheel boundaries so that the
vehicle will never collide", section 4.1). That argument holds for the wheels, but the
footprint's corners reach past them (0.59 m from the axle at the front corners, 1.11 m at
the rear), and an obstacle beside the vehicle has left the laser's field of view: turning
towards an alley ahead can swing a corner into a barrel just passed. So every command is
checked before it is sent:

1. The footprint (inflated by ``margin``) is swept along the path the vehicle takes under
   the command for ``horizon`` seconds, in steps of ``step``, against the obstacle points
   the laser has seen recently (held, motion-compensated, by the manager). The path starts
   from the vehicle's velocity now, the wheels reaching the command's speeds at their
   acceleration limit (:func:`sweep_poses`); without a velocity, the command's arc
   (constant speed and turning rate). A point already inside the margin (the vehicle
   passing close beside a barrel) counts only if the motion brings it onto the footprint
   itself.
2. If the command touches nothing it is sent as it is. Otherwise the guard looks for the
   safe candidate nearest to it: turning rates spread over the vehicle's range, each at
   the command's speed and at 1/2, 1/4 and 0 of it; the nearest is the one that keeps the
   most speed, then the one that turns least differently. A vehicle brushing past a
   barrel thus keeps clear of it for the moment it takes, and goes on.
3. With no safe candidate the vehicle stops: the hardest braking there is, whether or not
   the stop itself still touches something (at speed it may); a vehicle boxed in stops
   rather than scraping its way out, and the judge then calls it stuck, honestly. One
   exception: when only ground marks near a wheel block every candidate (a wheel that has
   come onto a line), those marks are left out and slow arcs are tried too, so that the
   wheel can drive off (:func:`_escape`); obstacles are never left out.

Two kinds of points are checked (both remembered by the local map,
:mod:`navigator.mapping.local_map`):

* **obstacles**, the laser's returns (and trap mouths marked blocked): against the body;
* **ground marks**, cells of camera evidence (paint, potholes, debris lower than the
  laser's scan plane: the cameras cannot tell them apart). Against the *wheels*: the two
  drive wheels' and the caster's contact points, each a square of one map cell (a mark is
  a cell centre, so a contact point touches the cell when within half a cell of it) grown
  by the margin; a wheel must not touch a line or a pothole (course-format.md's judge
  rules). And against the *body*, so that low debris is not driven into: the front
  against every mark ahead of it at t = 0, the whole body (sides and rear corners on a
  turn) against the wide patches (:class:`GroundMarks`), never against marks already
  under it at t = 0: a line the body stands over is not an obstacle to it, and blocking
  every motion then would freeze the vehicle where only moving on helps. The body may
  cross paint by the judge's rules (only the wheels count), but the cameras cannot tell
  paint from a box lower than the laser: ahead the guard keeps the front off both, and a
  vehicle squeezed against a line by a turn on the spot is then left to the recovery
  (docs/navigation.md); beside the body, a patch wider than a line is taken for a box.
  A mark already within a wheel's reach at t = 0 (the wheel beside a line, or on one: a
  line is a chain of cells, each a few centimetres from the next) counts only if the
  motion brings the wheel closer to it: the wheel may move off or along it, never further
  onto it. Without that, a wheel that had come to a line's edge froze the vehicle, every
  motion touching some cell of the line (generated autonomous seed 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.config import VehicleParams
from navigator.jit import compiled
from navigator.types import FloatArray, IntArray, SteeringCommand, Twist


@dataclass(frozen=True, slots=True)
class GuardParams:
    """How far ahead, how finely, and with what margin the footprint is swept."""

    horizon: float = 1.0  # [s]
    step: float = 0.1  # [s]
    margin: float = 0.05  # [m] added to the footprint on every side
    reach: float = 4.0  # [m] points farther than this from the axle are not checked
    turn_candidates: int = 9  # turning rates tried across +-max_turn_rate when one is needed
    mark_half_size: float = 0.03  # [m] half a map cell: a ground mark is a cell centre
    wheel_mark_evidence: float = 0.6  # marks the wheels keep off: cells mostly paint
    caster_neighbours: int = 16  # of 25: a pothole's patch, which a 7.6 cm line never fills
    body_neighbours: int = 0  # of 25 cells mostly paint (0: every mark); 12 let small boxes through
    escape_radius: float = 0.2  # [m] marks this near a wheel are left out to drive off them
    escape_speed: float = 0.3  # [m/s] of the slow arcs tried then
    # [s] the wheels hold their speeds this long before a command takes effect (one
    # navigation cycle, as planning.clearance's stopping distance)
    latency: float = 1.0 / 37.5


@dataclass(frozen=True, slots=True)
class GroundMarks:
    """Remembered camera marks near the vehicle, (n, 2) cell centres in ``base_link``.

    ``wheels``: cells of evidence at least ``GuardParams.wheel_mark_evidence`` (mostly
    paint: a contact point within one is on the line or in the pothole), for the drive
    wheels; ``caster``: those of them in a wide patch (within the 5 x 5 cells of one with
    ``GuardParams.caster_neighbours`` of the 25 about it marked, so with the patch's rim):
    a pothole, not a line, for the caster, which may cross a line but not a pothole (the
    judge's rules); ``patches``: every mark of those wide patches (a third of the cell
    marked, as ``body``, so with a box's corners that only clip a cell), for the whole
    body, which must not swing its side into a low box beside it on a turn (generated
    debris seed 31) nor slide along one whose corner reaches the side (seed 20). ``body``:
    remembered marks (the map's ``ground_evidence``, a third of the cell), for the front,
    which must not run into low debris. The front may cross paint by the judge's rules,
    and ``GuardParams.body_neighbours`` = 12 (marks with 12 of the 25 cells about them
    marked: a line has 10 at most) would let it; but it let small boxes' edges through too
    (2 of 4 debris courses tried ended in a collision), so by default every mark counts.
    """

    wheels: FloatArray
    body: FloatArray
    caster: FloatArray  # the wide ones among ``wheels``: a pothole, not a line
    patches: FloatArray  # every mark of a wide patch: a box or a pothole, not a line


def first_contact(
    points: FloatArray,
    command: SteeringCommand,
    vehicle: VehicleParams,
    params: GuardParams,
    ground: GroundMarks | None = None,
    current: Twist | None = None,
) -> float:
    """Time [s] at which the swept vehicle first touches a point; inf within the horizon.

    ``points`` are (n, 2) obstacle points in ``base_link`` (checked against the body);
    ``ground`` the ground marks (checked against the wheels, and the body's front; module
    docstring); ``current`` the vehicle's velocity now (odometry), from which the wheels
    reach the command's speeds at their acceleration limit (:func:`sweep_poses`); None:
    the command's arc from t = 0.
    """
    poses = sweep_poses(command, current, vehicle, params)
    # No point farther from the axle than the axle ever gets plus the footprint's own
    # radius can be touched: skip those.
    front = vehicle.axle_to_front + params.margin
    rear = vehicle.length - vehicle.axle_to_front + params.margin
    radius_bound = float(np.hypot(poses[:, 0], poses[:, 1]).max()) + math.hypot(
        max(front, rear), vehicle.width / 2.0 + params.margin
    )
    body = np.array(
        [vehicle.axle_to_front, vehicle.length - vehicle.axle_to_front, vehicle.width / 2.0]
    )
    hit = _first_contact_step(
        np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
        poses,
        radius_bound,
        body[0],
        body[1],
        body[2],
        params.margin,
    )
    if ground is not None:
        contact = _contact_points(vehicle)
        checks = (
            # the wheels, not the body: a contact point must not enter a cell of paint
            (ground.wheels, contact[:2], math.inf, 0.0, False),
            (ground.caster, contact[2:], math.inf, 0.0, False),
            # the front, with the margin: low debris
            (
                ground.body,
                _NO_WHEELS,
                vehicle.axle_to_front + params.mark_half_size,
                params.margin,
                False,
            ),
            # the whole body, with the margin: a low box beside it (its edge cells may
            # overlap the body already), not a line
            (ground.patches, _NO_WHEELS, -math.inf, params.margin, True),
        )
        for marks, wheels, body_from, margin, deeper in checks:
            if not marks.size:
                continue
            ground_hit = _first_ground_contact_step(
                np.ascontiguousarray(marks, dtype=np.float64).reshape(-1, 2),
                poses,
                radius_bound,
                body,
                wheels,
                params.mark_half_size,
                margin,
                body_from,
                deeper,
            )
            if ground_hit >= 0 and (hit < 0 or ground_hit < hit):
                hit = ground_hit
    return params.step * hit if hit >= 0 else math.inf


def _contact_points(vehicle: VehicleParams) -> FloatArray:
    """Where the drive wheels and the caster touch the ground, in ``base_link`` (3, 2)."""
    half_track = vehicle.track / 2.0
    return np.array([[0.0, half_track], [0.0, -half_track], [-vehicle.caster_offset, 0.0]])


_NO_WHEELS = np.zeros((0, 2))
_CLOSER = 0.01  # [m] a wheel within reach of a mark may not come closer to it than this


def sweep_poses(
    command: SteeringCommand,
    current: Twist | None,
    vehicle: VehicleParams,
    params: GuardParams,
) -> FloatArray:
    """The axle's pose (x, y, heading) in ``base_link`` at t = k step, k = 0..steps (steps + 1, 3).

    With ``current`` None, or equal to the command, the command's arc (constant speed and
    turning rate). Otherwise the vehicle the command meets is moving: its wheels keep
    their speeds (``current``'s, v -+ omega track / 2) for ``params.latency``, then each
    wheel's rim speed goes to the command's at the wheel's acceleration limit
    (``max_wheel_accel`` x wheel radius: 1.98 m/s^2), as the motor controller ramps them
    (control.motor) and the simulated motors follow (sim.vehicle). A stop at 2.5 m/s thus
    still sweeps 2.5 x 0.027 + 2.5^2 / (2 x 1.98) = 1.65 m ahead, which the command's own
    arc (no motion at all) said nothing about (generated debris seed 33: a box hit while
    the guard, stopping, took the vehicle for standing).
    """
    steps = round(params.horizon / params.step)
    if current is None or (
        current.linear == command.speed and current.angular == command.turn_rate
    ):
        return _arc_poses(command.speed, command.turn_rate, params.step, steps)
    return _ramp_poses(
        np.array([current.linear, current.angular, command.speed, command.turn_rate]),
        vehicle.track / 2.0,
        vehicle.max_wheel_accel * vehicle.wheel_radius,
        params.latency,
        params.step,
        steps,
    )


@compiled
def _arc_poses(speed: float, turn_rate: float, step: float, steps: int) -> FloatArray:
    poses = np.empty((steps + 1, 3))
    for k in range(steps + 1):
        x, y, theta = _pose_at(speed, turn_rate, step * k)
        poses[k, 0], poses[k, 1], poses[k, 2] = x, y, theta
    return poses


_RAMP_SUBSTEPS = 8  # per guard step: the wheels' ramps integrated in 12.5 ms pieces


@compiled
def _ramp_poses(
    speeds: FloatArray, half_track: float, accel: float, latency: float, step: float, steps: int
) -> FloatArray:
    """:func:`sweep_poses` for a moving vehicle: ``speeds`` = (v now, omega now, v, omega)."""
    left, right = speeds[0] - speeds[1] * half_track, speeds[0] + speeds[1] * half_track
    left_to = speeds[2] - speeds[3] * half_track
    right_to = speeds[2] + speeds[3] * half_track
    poses = np.zeros((steps + 1, 3))
    x = y = theta = 0.0
    dt = step / _RAMP_SUBSTEPS
    t = 0.0
    for k in range(1, steps + 1):
        for _ in range(_RAMP_SUBSTEPS):
            # each wheel: its speed at the piece's end (held until the latency has passed,
            # then ramped at the limit); the piece is the arc of the mean speeds
            reach = accel * max(0.0, t + dt - max(t, latency))
            left_end = left + max(-reach, min(reach, left_to - left))
            right_end = right + max(-reach, min(reach, right_to - right))
            v = 0.25 * (left + left_end + right + right_end)
            w = 0.25 * (right + right_end - left - left_end) / half_track
            if abs(w) < 1e-9:
                x += v * dt * math.cos(theta)
                y += v * dt * math.sin(theta)
            else:
                x += v / w * (math.sin(theta + w * dt) - math.sin(theta))
                y += v / w * (math.cos(theta) - math.cos(theta + w * dt))
            theta += w * dt
            left, right = left_end, right_end
            t += dt
        poses[k, 0], poses[k, 1], poses[k, 2] = x, y, theta
    return poses


@compiled
def _pose_at(speed: float, turn_rate: float, t: float) -> tuple[float, float, float]:
    """Axle position and heading after ``t`` seconds on the command's arc from the origin."""
    theta = turn_rate * t
    if abs(turn_rate) < 1e-9:
        return speed * t, 0.0, theta
    radius = speed / turn_rate
    return radius * math.sin(theta), radius * (1.0 - math.cos(theta)), theta


@compiled
def _in_box(along: float, across: float, front: float, rear: float, half: float) -> bool:
    return along <= front and along >= -rear and abs(across) <= half


@compiled
def _depth(along: float, across: float, front: float, rear: float, half: float) -> float:
    """How far a point lies inside the box (its distance to the nearest edge); < 0: outside."""
    return min(front - along, along + rear, half - abs(across))


@compiled
def _ground_margins(
    points: FloatArray,
    radius_bound: float,
    body: FloatArray,
    wheels: FloatArray,
    mark_half: float,
    margin: float,
    body_from: float,
    deeper: bool,
) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:
    """The marks within reach: how far each reaches against the body, depth, wheel gaps.

    A mark is a cell: it touches the body when its centre is within half a cell of it,
    and the margin comes on top. Already touching the body at t = 0: not checked against
    it (-1), or with ``deeper`` only against going deeper (its depth at t = 0 is kept; -1
    for the others); grazing, within the margin at t = 0: exact contact only (half a
    cell); else half a cell plus the margin. Against each wheel the mark's gap at t = 0 is
    kept: the Chebyshev distance from the contact point (module docstring).
    """
    front, rear, half_width = body[0], body[1], body[2]
    touch = mark_half + margin
    near = np.empty(points.shape[0], dtype=np.intp)
    body_grow = np.empty(points.shape[0])
    depth = np.full(points.shape[0], -1.0)
    wheel_gap = np.empty((points.shape[0], wheels.shape[0]))
    count = 0
    bound2 = radius_bound * radius_bound
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        if px * px + py * py > bound2:
            continue
        near[count] = i
        if px <= body_from:
            body_grow[count] = -1.0
        elif _in_box(px, py, front + mark_half, rear + mark_half, half_width + mark_half):
            body_grow[count] = -1.0
            if deeper:
                depth[count] = _depth(
                    px, py, front + mark_half, rear + mark_half, half_width + mark_half
                )
        elif _in_box(px, py, front + touch, rear + touch, half_width + touch):
            body_grow[count] = mark_half
        else:
            body_grow[count] = touch
        for w in range(wheels.shape[0]):
            wheel_gap[count, w] = max(abs(px - wheels[w, 0]), abs(py - wheels[w, 1]))
        count += 1
    return near[:count], body_grow[:count], depth[:count], wheel_gap[:count]


@compiled
def _first_ground_contact_step(
    points: FloatArray,
    poses: FloatArray,
    radius_bound: float,
    body: FloatArray,
    wheels: FloatArray,
    mark_half: float,
    margin: float,
    body_from: float,
    deeper: bool,
) -> int:
    """The first time step at which a ground mark touches a wheel or the body; -1: none.

    ``body`` holds the footprint's front, rear and half width; ``wheels`` the contact
    points (n, 2) in base_link; marks at or behind ``body_from`` (x in base_link) at t = 0
    are not checked against the body. Against the body, grazing marks (within the margin at
    t = 0) count only on exact contact, as for obstacles, and marks under it at t = 0 not
    at all, or with ``deeper`` (a box's edge, not a line) only if the motion takes the
    body deeper onto them, by more than ``_CLOSER``: along or off it, not into it. Against
    a wheel, a mark farther than half a cell plus the margin at t = 0
    counts once it comes within that; a mark already within it (the wheel beside a line,
    or on one) counts only if the motion brings the wheel closer to it, by more than
    ``_CLOSER`` (module docstring): the wheel may move off or along it, not onto it.
    """
    front, rear, half_width = body[0], body[1], body[2]
    touch = mark_half + margin
    n_wheels = wheels.shape[0]
    near, body_grow, depth, wheel_gap = _ground_margins(
        points, radius_bound, body, wheels, mark_half, margin, body_from, deeper
    )
    count = near.size
    for k in range(1, poses.shape[0]):
        x, y, theta = poses[k, 0], poses[k, 1], poses[k, 2]
        c, s = math.cos(theta), math.sin(theta)
        for j in range(count):
            dx, dy = points[near[j], 0] - x, points[near[j], 1] - y
            along = c * dx + s * dy  # the mark in the moved vehicle's frame
            across = -s * dx + c * dy
            grow = body_grow[j]
            if grow >= 0.0 and _in_box(along, across, front + grow, rear + grow, half_width + grow):
                return k
            if depth[j] >= 0.0 and (
                _depth(along, across, front + mark_half, rear + mark_half, half_width + mark_half)
                > depth[j] + _CLOSER
            ):
                return k
            for w in range(n_wheels):
                gap = max(abs(along - wheels[w, 0]), abs(across - wheels[w, 1]))
                before = wheel_gap[j, w]
                if gap <= touch and (before > touch or gap < before - _CLOSER):
                    return k
    return -1


@compiled
def _first_contact_step(
    points: FloatArray,
    poses: FloatArray,
    radius_bound: float,
    front: float,
    rear: float,
    half_width: float,
    margin: float,
) -> int:
    """The first time step (0..steps) at which the swept footprint touches a point; -1: none.

    At time step k (t = k step) the axle has moved to ``poses[k]`` (x, y), turned by theta;
    a point is on the footprint, inflated by ``margin``, when its coordinates in the moved
    footprint's frame lie within the box. A point already within the margin at t = 0
    (passing close beside a barrel) must not freeze the vehicle: it blocks only if the
    motion brings it onto the footprint itself.
    """
    near = np.empty(points.shape[0], dtype=np.intp)
    grazing = np.empty(points.shape[0], dtype=np.bool_)
    count = 0
    bound2 = radius_bound * radius_bound
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        if px * px + py * py <= bound2:
            near[count] = i
            grazing[count] = (
                px <= front + margin and px >= -(rear + margin) and abs(py) <= half_width + margin
            )
            count += 1
    for k in range(poses.shape[0]):
        x, y, theta = poses[k, 0], poses[k, 1], poses[k, 2]
        c, s = math.cos(theta), math.sin(theta)
        for j in range(count):
            dx, dy = points[near[j], 0] - x, points[near[j], 1] - y
            along = c * dx + s * dy  # the point in the footprint's frame at this step
            across = -s * dx + c * dy
            grow = 0.0 if grazing[j] else margin
            if (
                along <= front + grow
                and along >= -(rear + grow)
                and abs(across) <= half_width + grow
            ):
                return k
    return -1


def guarded_command(
    command: SteeringCommand,
    points: FloatArray,
    vehicle: VehicleParams,
    params: GuardParams,
    max_turn_rate: float,
    ground: GroundMarks | None = None,
    current: Twist | None = None,
) -> tuple[SteeringCommand, bool]:
    """The command if it is safe, else the nearest safe candidate (module docstring).

    ``points``: obstacles, (n, 2) in base_link; ``ground``: the ground marks; ``current``:
    the vehicle's velocity (:func:`first_contact`). Returns the command to send and
    whether the guard changed it.
    """
    if command.speed == 0.0 and command.turn_rate == 0.0:
        return command, False
    reach2 = params.reach * params.reach
    near = points[np.einsum("ij,ij->i", points, points) <= reach2]
    marks = None
    if ground is not None:
        marks = GroundMarks(
            *(
                m[np.einsum("ij,ij->i", m, m) <= reach2]
                for m in (ground.wheels, ground.body, ground.caster, ground.patches)
            )
        )
    if first_contact(near, command, vehicle, params, marks, current) == math.inf:
        return command, False
    turn_rates = np.linspace(-max_turn_rate, max_turn_rate, params.turn_candidates)
    candidates = [
        SteeringCommand(command.speed * fraction, float(w))
        for fraction in (1.0, 0.5, 0.25, 0.0)
        for w in sorted(turn_rates, key=lambda w: abs(w - command.turn_rate))
    ]
    for candidate in candidates:
        if candidate.speed == 0.0 and candidate.turn_rate == 0.0:
            continue
        if first_contact(near, candidate, vehicle, params, marks, current) == math.inf:
            return candidate, True
    if marks is not None and marks.wheels.size:
        escape = _escape(command, near, marks, vehicle, params, turn_rates, candidates, current)
        if escape is not None:
            return escape, True
    return SteeringCommand(0.0, 0.0), True


def _escape(
    command: SteeringCommand,
    near: FloatArray,
    marks: GroundMarks,
    vehicle: VehicleParams,
    params: GuardParams,
    turn_rates: FloatArray,
    candidates: list[SteeringCommand],
    current: Twist | None,
) -> SteeringCommand | None:
    """A way off the marks a wheel stands among, when every candidate touched some mark.

    A wheel that has come onto a line (or into a cluster of marks) touches some cell of it
    whatever it does; frozen there, the vehicle would never leave. So the marks within
    ``escape_radius`` of a contact point are left out, and the candidates are tried again,
    with slow arcs forwards and backwards added: the first that touches nothing else (no
    obstacle, no mark farther out) drives the wheel off. Obstacles are never left out.
    """
    wheels = _contact_points(vehicle)
    gaps = np.abs(marks.wheels[:, None, :] - wheels[None, :, :]).max(axis=2).min(axis=1)
    if not (gaps <= params.escape_radius).any():
        return None
    away = gaps > params.escape_radius
    caster_gaps = np.abs(marks.caster[:, None, :] - wheels[None, :, :]).max(axis=2).min(axis=1)
    farther = GroundMarks(
        marks.wheels[away],
        marks.body,
        marks.caster[caster_gaps > params.escape_radius],
        marks.patches,
    )
    slow = [
        SteeringCommand(sign * params.escape_speed, float(w))
        for sign in (1.0, -1.0)
        for w in sorted(turn_rates, key=lambda w: abs(w - command.turn_rate))
    ]
    for candidate in (*candidates, *slow):
        if candidate.speed == 0.0 and candidate.turn_rate == 0.0:
            continue
        if first_contact(near, candidate, vehicle, params, farther, current) == math.inf:
            return candidate
    return None


def load_kernels() -> None:
    """Compile (or load from numba's cache) the sweep now, not in the first guarded cycle."""
    poses = _arc_poses(1.0, 0.0, 0.1, 1)
    _ramp_poses(np.array([1.0, 0.0, 0.5, 0.1]), 0.4, 2.0, 0.03, 0.1, 1)
    _first_contact_step(np.zeros((1, 2)), poses, 1.0, 0.5, 0.5, 0.5, 0.05)
    for wheels in (np.zeros((2, 2)), np.zeros((1, 2)), _NO_WHEELS):
        _first_ground_contact_step(
            np.zeros((1, 2)), poses, 1.0, np.ones(3), wheels, 0.03, 0.05, 0.0, True
        )
