from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navigator.config import LaserMount, PassabilityParams, VehicleParams, VfhParams
from navigator.fusion.vfh import sector_layout
from navigator.planning.passability import (
    close_narrow_alleys,
    corner_kernel,
    half_opening_exact,
    opening_table,
    orientation_gains,
    passability_from_pod,
    round_corners,
    threshold_distance,
    threshold_pod,
)

VEHICLE, LASER, VFH, PASS = VehicleParams(), LaserMount(), VfhParams(), PassabilityParams()
LAYOUT = sector_layout(VFH)
TABLE = opening_table(VEHICLE, LASER, VFH, PASS)
POD_T = threshold_pod(VEHICLE, LASER, VFH, PASS)


def test_threshold_lies_outside_the_wheels() -> None:
    # laser 0.35 m ahead of the axle, wheel outer edges 0.475 m to each side, 0.10 m margin
    assert threshold_distance(VEHICLE, LASER, PASS) == pytest.approx(math.sqrt(0.348125) + 0.10)
    assert threshold_distance(VEHICLE, LASER, PASS) == pytest.approx(0.69002, abs=1e-5)
    assert pytest.approx(1.0 - 0.69002 / 5.0, abs=1e-5) == POD_T


def test_threshold_beyond_look_ahead_is_refused() -> None:
    with pytest.raises(ValueError, match="look-ahead"):
        threshold_pod(VEHICLE, LASER, VfhParams(look_ahead=0.5), PASS)


def test_eq2_hand_values() -> None:
    pod = np.array([0.0, POD_T / 2, POD_T, 0.95, 0.25 * POD_T])
    assert passability_from_pod(pod, POD_T).tolist() == pytest.approx([1.0, 0.5, 0.0, 0.0, 0.75])


def test_required_half_opening_hand_values() -> None:
    clearance = 0.475 + 0.10
    # p = 1: the obstacle at the look-ahead, 5 m
    assert math.degrees(half_opening_exact(1.0, POD_T, clearance, VFH)) == pytest.approx(
        math.degrees(math.asin(0.575 / 5.0))
    )
    assert math.degrees(half_opening_exact(1.0, POD_T, clearance, VFH)) == pytest.approx(
        6.603, abs=1e-3
    )
    # p = 0: at the threshold, 0.690 m
    assert math.degrees(half_opening_exact(0.0, POD_T, clearance, VFH)) == pytest.approx(
        56.44, abs=0.01
    )
    # p = 0.5: POD = 0.431, d = 5 (1 - 0.431) = 2.845 m
    assert math.degrees(half_opening_exact(0.5, POD_T, clearance, VFH)) == pytest.approx(
        math.degrees(math.asin(0.575 / (5.0 * (1.0 - POD_T / 2)))), abs=1e-9
    )
    assert math.degrees(half_opening_exact(0.5, POD_T, clearance, VFH)) == pytest.approx(
        11.66, abs=0.01
    )


@given(st.floats(0.0, 1.0))
def test_table_look_up_never_understates_the_opening(p: float) -> None:
    assert TABLE.half_opening(p) >= half_opening_exact(p, POD_T, 0.575, VFH) - 1e-12


def wall_with_gap(level: float, gap: range) -> np.ndarray:
    p = np.full(91, level)
    p[list(gap)] = 1.0
    return p


def test_narrow_alley_closed_at_the_obstacle_passability() -> None:
    # 3 sectors (6 deg) of free space in a wall at passability 0.3: h(0.3) = 16.9 deg a side
    p = wall_with_gap(0.3, range(44, 47))
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    assert closed.tolist() == pytest.approx([0.3] * 91)


def test_wide_alley_kept() -> None:
    p = wall_with_gap(0.3, range(35, 56))  # 21 sectors: 42 deg > 2 h(0.3) = 33.7 deg
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    assert closed.tolist() == p.tolist()


def test_alley_exactly_at_the_required_opening() -> None:
    wall = 0.3
    required = 2 * TABLE.half_opening(wall)
    sectors = math.ceil((required - 2 * LAYOUT.half_width) / LAYOUT.step) + 1
    wide_enough = close_narrow_alleys(
        wall_with_gap(wall, range(10, 10 + sectors)), LAYOUT, TABLE, 0.1
    )
    too_narrow = close_narrow_alleys(
        wall_with_gap(wall, range(10, 9 + sectors)), LAYOUT, TABLE, 0.1
    )
    assert wide_enough.max() == 1.0
    assert too_narrow.max() == pytest.approx(wall)


def test_narrow_alley_joins_its_higher_wall_and_is_judged_with_it() -> None:
    # a narrow 1.0 spike on a wide 0.8 plateau inside a 0.2 wall: the spike is lowered to 0.8
    # (its higher wall), and the plateau it joined is wide enough, so it stays at 0.8
    p = np.full(91, 0.2)
    p[30:61] = 0.8
    p[44:46] = 1.0
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    assert closed[44] == pytest.approx(0.8)
    assert closed[30:61].tolist() == pytest.approx([0.8] * 31)
    assert closed[:30].tolist() == pytest.approx([0.2] * 30)


def test_cascade_when_the_joined_alley_is_still_too_narrow() -> None:
    p = np.full(91, 0.1)
    p[40:50] = 0.5  # 10 sectors: 20 deg < 2 h(0.1)
    p[44:46] = 1.0
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    assert closed.tolist() == pytest.approx([0.1] * 91)


def test_alley_at_the_edge_of_the_field_of_view() -> None:
    p = np.full(91, 0.3)
    p[88:] = 1.0  # 3 sectors at +86..+90 deg: the wall on one side only
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    assert closed[88:].tolist() == pytest.approx([0.3] * 3)
    p[70:] = 1.0  # 21 sectors: wide enough for the wall plus the unknown edge
    assert close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)[70:].min() == 1.0


@given(st.lists(st.floats(0.0, 1.0), min_size=91, max_size=91))
def test_closing_never_raises_and_is_a_fixed_point(values: list[float]) -> None:
    p = np.array(values)
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    assert (closed <= p).all()
    assert (closed >= 0.0).all()
    again = close_narrow_alleys(closed, LAYOUT, TABLE, PASS.edge_jump)
    assert again.tolist() == closed.tolist()


@given(st.lists(st.floats(0.0, 1.0), min_size=91, max_size=91))
def test_closing_is_mirror_symmetric(values: list[float]) -> None:
    p = np.array(values)
    closed = close_narrow_alleys(p, LAYOUT, TABLE, PASS.edge_jump)
    mirrored = close_narrow_alleys(p[::-1].copy(), LAYOUT, TABLE, PASS.edge_jump)
    assert mirrored[::-1].tolist() == closed.tolist()


def test_round_corners_hand_value() -> None:
    kernel = corner_kernel(7, 1)  # weights 1, 2, 1
    p = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    rounded = round_corners(p, kernel)
    # sector 3: neighbours 0 (smaller, counts), 1 (self), 1 (larger -> own value 1)
    assert rounded[3] == pytest.approx((0.0 * 1 + 1.0 * 2 + 1.0 * 1) / 4)
    assert rounded[2] == 0.0  # a larger neighbour never raises a value
    assert rounded[4] == 1.0
    assert rounded[6] == 1.0  # beyond the edge counts at the sector's own value
    q = np.array([1.0, 0.0, 0.0])
    assert round_corners(q, corner_kernel(3, 1))[0] == pytest.approx((1.0 * 1 + 1.0 * 2 + 0.0) / 4)


@given(st.lists(st.floats(0.0, 1.0), min_size=91, max_size=91), st.integers(0, 6))
def test_round_corners_never_raises_a_value(values: list[float], half_width: int) -> None:
    p = np.array(values)
    rounded = round_corners(p, corner_kernel(91, half_width))
    assert (rounded <= p + 1e-12).all()
    assert (rounded >= p.min() - 1e-12).all()


def test_round_corners_keeps_a_flat_histogram() -> None:
    p = np.full(91, 0.7)
    assert round_corners(p, corner_kernel(91, 3)).tolist() == pytest.approx(p.tolist())


def test_orientation_gains_hand_values() -> None:
    gains = orientation_gains(LAYOUT, PassabilityParams(edge_scale=0.6))
    assert gains[45] == pytest.approx(1.0)
    assert gains[0] == pytest.approx(0.6)
    assert gains[90] == pytest.approx(0.6)
    assert gains[45 + 22] == pytest.approx(1.0 - 0.4 * 44 / 90)
    with pytest.raises(ValueError, match="edge_scale"):
        orientation_gains(LAYOUT, PassabilityParams(edge_scale=0.0))
