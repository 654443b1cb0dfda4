from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navigator.config import LaserValidityParams, NavigatorConfig
from navigator.fusion.vfh import LaserHistogram, LaserHistogrammer
from navigator.planning.caps import SpeedCap, capped, history_free_caps, laser_caps
from navigator.types import LaserScan, SteeringCommand

CONFIG = NavigatorConfig()
NO_POINTS = np.empty((0, 2))


def analysed(ranges: np.ndarray, angle_min: float = -math.pi / 2) -> LaserHistogram:
    histogrammer = LaserHistogrammer(CONFIG.vfh, CONFIG.laser, CONFIG.laser_validity)
    return histogrammer.analyse(LaserScan(angle_min, math.pi / 360, 0.0, 8.0, ranges))


def test_the_lowest_cap_applies_keeping_the_arc_and_every_cap_is_named() -> None:
    caps = (SpeedCap(1.5, "first"), SpeedCap(1.0, "second"), SpeedCap(2.0, "third"))
    command, reasons = capped(SteeringCommand(2.0, 0.4), caps)
    assert command == SteeringCommand(1.0, 0.2)  # halved, both: the same curvature
    assert reasons == ("first", "second", "third")
    slow, reasons = capped(SteeringCommand(0.5, 0.3), caps)
    assert slow == SteeringCommand(0.5, 0.3)  # already slower: unchanged, still named
    assert reasons == ("first", "second", "third")
    back, _ = capped(SteeringCommand(-2.0, 0.4), caps)
    assert back == SteeringCommand(-1.0, 0.2)  # a reverse speed counts by its size
    assert capped(SteeringCommand(2.0, 0.4), ()) == (SteeringCommand(2.0, 0.4), ())


def test_a_zero_cap_stops_turning_on_the_spot_too() -> None:
    command, reasons = capped(SteeringCommand(0.0, 0.6), (SpeedCap(0.0, "stop"),))
    assert command == SteeringCommand(0.0, 0.0)
    assert reasons == ("stop",)


@given(
    st.floats(-3.0, 3.0),
    st.floats(-2.0, 2.0),
    st.lists(st.floats(0.0, 3.0), min_size=1, max_size=4),
)
def test_capped_never_exceeds_a_limit_nor_bends_the_arc(
    speed: float, turn_rate: float, limits: list[float]
) -> None:
    command, _ = capped(SteeringCommand(speed, turn_rate), [SpeedCap(x, "") for x in limits])
    assert abs(command.speed) <= max(min(limits), 0.0) + 1e-12
    assert abs(command.speed) <= abs(speed)
    if command.speed != 0.0:
        assert command.turn_rate * speed == pytest.approx(turn_rate * command.speed, abs=1e-12)


def test_a_cap_must_be_a_speed() -> None:
    with pytest.raises(ValueError, match="a speed cap must be finite and >= 0"):
        SpeedCap(-1.0, "bad")
    with pytest.raises(ValueError, match="nan"):
        SpeedCap(math.nan, "bad")


def test_an_all_invalid_scan_is_a_stop_named_as_such() -> None:
    caps = history_free_caps(
        analysed(np.full(361, np.nan)), SteeringCommand(2.0, 0.0), NO_POINTS, CONFIG
    )
    assert [(c.limit, c.reason) for c in caps] == [(0.0, "laser: all beams invalid: stop")]


def test_few_valid_beams_cap_the_speed_and_say_how_few() -> None:
    ranges = np.full(361, np.nan)
    ranges[::10] = np.inf  # 37 of 361 beams valid: 10 %
    (cap,) = laser_caps(analysed(ranges), CONFIG)
    assert cap.limit == CONFIG.laser_validity.sparse_speed
    assert cap.reason == ("laser: 10% valid beams (fewer than 50%): speed capped to 1.00 m/s")


def test_a_narrow_field_of_view_caps_the_speed() -> None:
    narrow = analysed(np.full(101, np.inf))  # -90..-40 deg
    (cap,) = laser_caps(narrow, CONFIG)
    assert cap.limit == CONFIG.laser_validity.narrow_fov_speed
    assert cap.reason == (
        "laser: field of view -90..-40 deg, narrower than the planner's -90..+90 deg: "
        "speed capped to 1.00 m/s"
    )
    assert laser_caps(analysed(np.full(361, np.inf)), CONFIG) == ()  # the full 180 deg


def test_the_thresholds_come_from_the_config() -> None:
    ranges = np.full(361, np.inf)
    ranges[:200] = np.nan  # 161 of 361 valid: 45 %
    assert len(laser_caps(analysed(ranges), CONFIG)) == 1
    lenient = dataclasses.replace(
        CONFIG, laser_validity=LaserValidityParams(min_valid_fraction=0.4)
    )
    assert laser_caps(analysed(ranges), lenient) == ()


def test_the_side_clearance_cap_binds_only_below_the_command() -> None:
    wall = np.column_stack((np.linspace(0.35, 5.0, 200), np.full(200, 0.48)))
    laser = analysed(np.full(361, np.inf))
    (cap,) = history_free_caps(laser, SteeringCommand(2.5, 0.0), wall, CONFIG)
    assert cap.reason.startswith("side clearance 0.01 m within the stopping distance: ")
    assert 0.0 < cap.limit < 0.3
    # a command already that slow is not capped
    assert history_free_caps(laser, SteeringCommand(cap.limit, 0.0), wall, CONFIG) == ()
    # and a turn on the spot has no path to clear
    assert history_free_caps(laser, SteeringCommand(0.0, 1.0), wall, CONFIG) == ()
