from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.config import LaserMount, VfhParams
from navigator.fusion.vfh import (
    LaserHistogrammer,
    closest_range_per_sector,
    distance_from_pod,
    fuse_histograms,
    laser_sector_table,
    pod_from_distance,
    sector_layout,
)
from navigator.types import LaserScan, PolarHistogram

LMS_BEAMS = 361
LMS_MIN = -math.pi / 2
LMS_STEP = math.pi / 360


def lms_scan(ranges: np.ndarray) -> LaserScan:
    return LaserScan(LMS_MIN, LMS_STEP, 0.0, 8.0, ranges)


def test_eq1_hand_values() -> None:
    params = VfhParams()  # k = 1, L = 5 m: POD = e (1 - d / 5)
    assert pod_from_distance(2.0, 1.0, params) == pytest.approx(0.6)
    assert pod_from_distance(0.0, 1.0, params) == pytest.approx(1.0)
    assert pod_from_distance(2.0, 0.5, params) == pytest.approx(0.3)
    assert pod_from_distance(5.0, 1.0, params) == 0.0
    assert (
        pod_from_distance(7.0, 1.0, params) == 0.0
    )  # beyond the look-ahead: nothing, not negative
    scaled = VfhParams(pod_scale=2.0, look_ahead=4.0)
    assert pod_from_distance(1.0, 1.0, scaled) == pytest.approx(2.0 * 0.75)


@given(st.floats(0.0, 5.0))
def test_distance_from_pod_inverts_eq1(distance: float) -> None:
    params = VfhParams()
    assert float(
        distance_from_pod(pod_from_distance(distance, 1.0, params), params)
    ) == pytest.approx(distance, abs=1e-12)


def test_default_layout_is_91_sectors_of_2_deg() -> None:
    layout = sector_layout(VfhParams())
    assert layout.count == 91
    assert math.degrees(layout.centres[0]) == pytest.approx(-90.0)
    assert math.degrees(layout.centres[45]) == pytest.approx(0.0, abs=1e-12)
    assert math.degrees(layout.centres[90]) == pytest.approx(90.0)
    assert math.degrees(layout.half_width) == pytest.approx(1.0)


def test_layout_rejects_gaps_between_sectors() -> None:
    with pytest.raises(ValueError, match="sector_width_deg"):
        sector_layout(VfhParams(sector_width_deg=1.0))


def test_lms_beams_fall_in_their_sectors_edges_shared() -> None:
    layout = sector_layout(VfhParams())
    table = laser_sector_table(layout, LMS_BEAMS, LMS_MIN, LMS_STEP, LaserMount())
    # sector 45 covers [-1, +1] deg: beams 178..182; the edge beams are shared with 44 / 46
    assert (table.starts[45], table.stops[45]) == (178, 183)
    assert (table.starts[46], table.stops[46]) == (182, 187)
    assert (table.starts[0], table.stops[0]) == (0, 3)  # -90 deg: only the inner half exists
    assert (table.starts[90], table.stops[90]) == (358, 361)
    assert (table.stops > table.starts).all()


def test_closest_reading_per_sector() -> None:
    layout = sector_layout(VfhParams())
    table = laser_sector_table(layout, LMS_BEAMS, LMS_MIN, LMS_STEP, LaserMount())
    ranges = np.full(LMS_BEAMS, np.inf)
    ranges[180] = 2.0  # straight ahead
    ranges[179] = 3.0
    ranges[182] = 1.5  # +1 deg: on the edge between sectors 45 and 46
    closest = closest_range_per_sector(lms_scan(ranges), table)
    assert closest[45] == 1.5
    assert closest[46] == 1.5
    assert closest[44] == math.inf
    assert np.isinf(np.delete(closest, [45, 46])).all()


def test_readings_below_range_min_are_not_obstacles() -> None:
    layout = sector_layout(VfhParams())
    table = laser_sector_table(layout, LMS_BEAMS, LMS_MIN, LMS_STEP, LaserMount())
    ranges = np.full(LMS_BEAMS, np.inf)
    ranges[180] = 0.01
    scan = LaserScan(LMS_MIN, LMS_STEP, 0.05, 8.0, ranges)
    assert np.isinf(closest_range_per_sector(scan, table)).all()


def test_overlapping_sectors_spread_one_reading() -> None:
    params = VfhParams(sector_width_deg=6.0)
    histogrammer = LaserHistogrammer(params, LaserMount())
    ranges = np.full(LMS_BEAMS, np.inf)
    ranges[180] = 2.5
    pod = histogrammer.histogram(lms_scan(ranges)).values
    assert np.flatnonzero(pod).tolist() == [44, 45, 46]  # each sector spans +-3 deg
    assert pod[45] == pytest.approx(0.5)


def test_mount_yaw_rotates_beams_into_sectors() -> None:
    histogrammer = LaserHistogrammer(VfhParams(), LaserMount(yaw=math.radians(10.0)))
    ranges = np.full(LMS_BEAMS, np.inf)
    ranges[180] = 2.5  # laser's straight ahead = vehicle's +10 deg = sector 50
    pod = histogrammer.histogram(lms_scan(ranges)).values
    assert pod[50] == pytest.approx(0.5)
    assert pod[45] == 0.0


def test_sectors_no_beam_reaches_are_empty_not_free_of_error() -> None:
    # a 90-deg scanner leaves the outer sectors unseen: POD 0 there, no exception
    scan = LaserScan(-math.pi / 4, math.pi / 180, 0.0, 8.0, np.full(91, 1.0))
    pod = LaserHistogrammer(VfhParams(), LaserMount()).histogram(scan).values
    assert pod[0] == 0.0
    assert pod[45] == pytest.approx(0.8)


def test_wrong_beam_count_for_table_is_an_error() -> None:
    layout = sector_layout(VfhParams())
    table = laser_sector_table(layout, LMS_BEAMS, LMS_MIN, LMS_STEP, LaserMount())
    with pytest.raises(ValueError, match="361"):
        closest_range_per_sector(lms_scan(np.ones(180)), table)


@settings(max_examples=50)
@given(st.lists(st.floats(0.05, 10.0) | st.just(math.inf), min_size=LMS_BEAMS, max_size=LMS_BEAMS))
def test_histogram_matches_brute_force(ranges_list: list[float]) -> None:
    params = VfhParams(sector_width_deg=4.0)
    ranges = np.array(ranges_list)
    scan = lms_scan(ranges)
    pod = LaserHistogrammer(params, LaserMount()).histogram(scan).values
    layout = sector_layout(params)
    angles = scan.angles()
    for k, centre in enumerate(layout.centres):
        inside = np.abs(angles - centre) <= layout.half_width + 1e-9
        expected = max(0.0, 1.0 - ranges[inside].min() / params.look_ahead)
        assert pod[k] == pytest.approx(expected, abs=1e-12)


def test_fusion_is_per_sector_max() -> None:
    centres = np.array([-0.1, 0.0, 0.1])
    a = PolarHistogram(centres, np.array([0.1, 0.5, 0.0]))
    b = PolarHistogram(centres, np.array([0.3, 0.2, 0.0]))
    c = PolarHistogram(centres, np.array([0.0, 0.0, 0.9]))
    assert fuse_histograms(a, b, c).values.tolist() == [0.3, 0.5, 0.9]
    assert fuse_histograms(a).values.tolist() == a.values.tolist()
    with pytest.raises(ValueError, match="layout"):
        fuse_histograms(a, PolarHistogram(centres + 0.01, b.values))
    with pytest.raises(ValueError, match="at least one"):
        fuse_histograms()


def test_histogram_values_are_read_only() -> None:
    histogram = PolarHistogram(np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="read-only"):
        histogram.values[0] = 1.0
