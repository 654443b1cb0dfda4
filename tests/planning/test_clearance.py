from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.config import ClearanceParams, VehicleParams
from navigator.planning.clearance import (
    braking_coefficient,
    clearance_limit,
    deceleration,
    path_stations,
    speed_from_clearance,
    speed_from_stopping_distance,
    stopping_distance,
    swept_clearance,
    swept_clearances,
)
from navigator.types import SteeringCommand

VEHICLE = VehicleParams()  # footprint x in [-1.00, 0.35], |y| <= 0.475 in base_link
PARAMS = ClearanceParams()  # psi = 11 deg, tau = 1/37.5 s
A = 6.0 * 0.33  # max_wheel_accel [rad/s^2] x wheel radius [m]: 1.98 m/s^2
TAU = 1.0 / 37.5
SIN_PSI = math.sin(math.radians(11.0))


def test_the_deceleration_is_the_motor_controllers_limit() -> None:
    assert deceleration(VEHICLE) == pytest.approx(1.98)


def test_stopping_distance_straight_and_on_arcs_by_hand() -> None:
    # straight, 1 m/s: 1/37.5 s of latency, then v^2 / 2a = 1 / 3.96
    assert stopping_distance(1.0, 0.0, VEHICLE, PARAMS) == pytest.approx(TAU + 1.0 / 3.96)
    # an arc of curvature 1/m: q = 0.4 (track 0.8): wheels at 0.6 and 1.4 m/s; the axle
    # decelerates at a until the inner wheel stops (0.6 / a s), then at a / 2:
    # 1 * 0.303 - a 0.303^2 / 2 + (0.8)^2 / (4 a) = (1 + 0.16) / (2 a)
    assert braking_coefficient(1.0, VEHICLE) == pytest.approx(1.16 / 3.96)
    # q = 2 (curvature 5/m): the inner wheel runs backwards; v d / a with d = 2 v
    assert braking_coefficient(-5.0, VEHICLE) == pytest.approx(2.0 / 1.98)
    # continuous where the inner wheel's speed passes 0 (q = 1)
    assert braking_coefficient(2.5, VEHICLE) == pytest.approx(1.0 / 1.98)
    assert stopping_distance(-1.0, 0.0, VEHICLE, PARAMS) == stopping_distance(
        1.0, 0.0, VEHICLE, PARAMS
    )


@given(st.floats(0.0, 5.0), st.floats(-3.0, 3.0))
def test_speed_from_stopping_distance_inverts_it(speed: float, curvature: float) -> None:
    distance = stopping_distance(speed, curvature, VEHICLE, PARAMS)
    back = speed_from_stopping_distance(distance, curvature, VEHICLE, PARAMS)
    assert back == pytest.approx(speed, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(
    ("clearance", "speed"),
    [
        # v^2 / 3.96 + v / 37.5 = c / sin(11 deg), solved by hand:
        (0.05, 0.967237),  # 0.26204 m of stopping distance: the issue's <= 1.0 m/s
        (0.10, 1.388783),  # 0.52408 m
        (0.30, 2.442978),  # 1.57225 m: a barrel passed at 0.3 m barely slows the vehicle
    ],
)
def test_speed_from_clearance_hand_values(clearance: float, speed: float) -> None:
    assert speed_from_clearance(clearance, 0.0, VEHICLE, PARAMS) == pytest.approx(speed, abs=1e-6)
    # and it is the speed whose drift while stopping just fills the clearance
    drift = stopping_distance(speed, 0.0, VEHICLE, PARAMS) * SIN_PSI
    assert drift == pytest.approx(clearance, abs=1e-6)


@settings(max_examples=200)
@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(-2.0, 2.0))
def test_the_cap_is_monotone_in_the_clearance(a: float, b: float, curvature: float) -> None:
    low, high = sorted((a, b))
    assert speed_from_clearance(low, curvature, VEHICLE, PARAMS) <= speed_from_clearance(
        high, curvature, VEHICLE, PARAMS
    )
    # and no faster on a tighter arc (the inner wheel stops first: longer braking)
    assert speed_from_clearance(high, 2.0 * curvature, VEHICLE, PARAMS) <= (
        speed_from_clearance(high, curvature, VEHICLE, PARAMS) + 1e-12
    )


def test_a_point_beside_a_straight_path() -> None:
    straight = SteeringCommand(1.0, 0.0)
    # beside the body's flank (x within [-1, 0.35 + 1]): its distance to the side, 0.6 - 0.475
    assert swept_clearance(np.array([[1.0, 0.6]]), straight, 1.0, VEHICLE, PARAMS) == (
        pytest.approx(0.125)
    )
    # ahead and to the side of where the front stops (x = 1.35): to the front corner
    assert swept_clearance(np.array([[1.5, 0.6]]), straight, 1.0, VEHICLE, PARAMS) == (
        pytest.approx(math.hypot(0.15, 0.125))
    )
    # straight ahead, 2 m: the front stops at 1.35 m
    assert swept_clearance(np.array([[2.0, 0.0]]), straight, 1.0, VEHICLE, PARAMS) == (
        pytest.approx(0.65)
    )
    # on the path: inside the sweep
    assert swept_clearance(np.array([[1.0, 0.0]]), straight, 1.0, VEHICLE, PARAMS) == 0.0
    # backwards the rear (x = -1) leads: a point 0.5 m behind it at -1.5 m is reached
    assert swept_clearance(
        np.array([[-2.0, 0.0]]), SteeringCommand(-1.0, 0.0), 0.6, VEHICLE, PARAMS
    ) == pytest.approx(0.4)


def test_a_point_on_an_arc() -> None:
    # Turning left on a 2 m radius (turn centre (0, 2)); a point at 1.425 m from the centre,
    # 45 deg round the turn: 0.1 m inside the body's inner side (at 2 - 0.475 = 1.525 m).
    radius = 2.0
    point = np.array([[1.425 * math.sin(math.pi / 4), radius - 1.425 * math.cos(math.pi / 4)]])
    arc = SteeringCommand(1.0, 1.0 / radius)
    # swept past 45 deg: the inner side passes it at 0.1 m
    swept = swept_clearance(point, arc, math.pi / 4 * radius + 0.3, VEHICLE, PARAMS)
    assert swept == pytest.approx(0.1, abs=1e-4)  # samples 1 deg apart: within 1.525 (1 - cos)
    # stopped at 30 deg: the point is 15 deg ahead, (0.3688, 0.6236) in the body's frame,
    # beyond its front inner corner (0.35, 0.475)
    ahead = (1.425 * math.sin(math.pi / 12), radius - 1.425 * math.cos(math.pi / 12))
    expected = math.hypot(ahead[0] - 0.35, ahead[1] - 0.475)
    assert swept_clearance(point, arc, math.pi / 6 * radius, VEHICLE, PARAMS) == pytest.approx(
        expected
    )
    # the turn centre stays 1.525 m from the body whatever the sweep
    centre = np.array([[0.0, radius]])
    assert swept_clearance(centre, arc, math.pi * radius, VEHICLE, PARAMS) == pytest.approx(1.525)


def test_swept_clearances_never_grow_and_the_cutoff_bounds_them() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-3.0, 3.0, (200, 2))
    stations = path_stations(2.0, 0.4, PARAMS)
    cleared = swept_clearances(points, 0.4, stations, VEHICLE)
    assert (np.diff(cleared) <= 0.0).all()
    assert (swept_clearances(points, 0.4, stations, VEHICLE, cutoff=0.05) <= 0.05).all()
    near = cleared < 0.05  # below the cutoff, the cutoff changes nothing
    np.testing.assert_array_equal(
        swept_clearances(points, 0.4, stations, VEHICLE, cutoff=0.05)[near], cleared[near]
    )


@pytest.mark.parametrize("curvature", [0.0, 0.3, 0.6, 1.0, 2.0, 4.0])
def test_sampling_stays_within_its_stated_error_of_the_continuous_sweep(
    curvature: float,
) -> None:
    # the union of sampled boxes lies inside the continuous sweep: never closer, and
    # (config.ClearanceParams) at most 2.4 mm farther than a sweep sampled 20x finer
    fine = ClearanceParams(step=0.0005, angle_step_deg=0.025)
    distance = 1.8 if curvature == 0.0 else min(1.8, math.pi / curvature)
    coarse_stations = path_stations(distance, curvature, PARAMS)
    fine_stations = path_stations(distance, curvature, fine)
    rng = np.random.default_rng(11)
    for point in rng.uniform(-3.0, 3.0, (150, 2)):
        coarse = swept_clearances(point[None], curvature, coarse_stations, VEHICLE)[-1]
        exact = swept_clearances(point[None], curvature, fine_stations, VEHICLE)[-1]
        assert exact - 1e-6 <= coarse <= exact + 0.0025  # 1e-6: the fine samples' own error


def test_stations_respect_the_path_and_heading_steps() -> None:
    straight = path_stations(1.0, 0.0, PARAMS)
    assert straight[0] == 0.0
    assert straight[-1] == pytest.approx(1.0)
    assert np.diff(straight).max() <= PARAMS.step + 1e-12
    sharp = path_stations(1.0, 4.0, PARAMS)  # 4 rad/m: 1 deg of heading every 4.4 mm
    assert (np.diff(sharp) * 4.0).max() <= math.radians(PARAMS.angle_step_deg) + 1e-12
    assert path_stations(1.0, 0.0, PARAMS, direction=-1.0)[-1] == pytest.approx(-1.0)


def test_a_wall_close_beside_the_path_slows_the_vehicle_to_its_drift() -> None:
    # the case: a wall 0.48 m beside the laser (centreline), 0.005 m off the body
    wall = np.column_stack((np.linspace(0.35, 5.0, 200), np.full(200, 0.48)))
    limit = clearance_limit(wall, SteeringCommand(2.5, 0.0), VEHICLE, PARAMS)
    assert limit.clearance == pytest.approx(0.005)
    assert limit.speed == pytest.approx(speed_from_clearance(0.005, 0.0, VEHICLE, PARAMS))
    assert limit.speed < 0.3
    # the slower speed's own stop drifts no more than the clearance
    assert stopping_distance(limit.speed, 0.0, VEHICLE, PARAMS) * SIN_PSI <= 0.005 + 1e-9


def test_open_space_and_far_obstacles_do_not_cap() -> None:
    command = SteeringCommand(2.5, 0.2)
    assert clearance_limit(np.empty((0, 2)), command, VEHICLE, PARAMS).speed == 2.5
    far = np.array([[0.0, 3.0], [6.0, 0.0], [-4.0, 0.0]])
    limit = clearance_limit(far, command, VEHICLE, PARAMS)
    assert limit.speed == 2.5
    assert limit.clearance == math.inf
    assert clearance_limit(far, SteeringCommand(0.0, 1.0), VEHICLE, PARAMS).speed == 0.0


def test_an_obstacle_beyond_the_capped_stop_does_not_cap_further() -> None:
    # A point on the path 1.5 m ahead (1.15 m beyond the front): the full stop from 2.5 m/s
    # (1.64 m) would reach it; any speed whose stop ends short of it by its own drift is safe.
    point = np.array([[1.5, 0.0]])
    limit = clearance_limit(point, SteeringCommand(2.5, 0.0), VEHICLE, PARAMS)
    assert 0.0 < limit.speed < 2.5
    reach = stopping_distance(limit.speed, 0.0, VEHICLE, PARAMS)
    assert reach <= 1.15
    clear = swept_clearance(point, SteeringCommand(limit.speed, 0.0), reach, VEHICLE, PARAMS)
    assert clear >= reach * SIN_PSI - 1e-9
    # and it is not far below the best: 5 cm more of stop would break the rule
    beyond = reach + 2.0 * PARAMS.step
    assert 1.15 - beyond < beyond * SIN_PSI
