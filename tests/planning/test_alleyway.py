from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from navigator.config import NavigatorConfig
from navigator.fusion.vfh import LaserHistogrammer
from navigator.planning import PLANNERS, make_planner
from navigator.planning.alleyway import AlleywayPlanner, AlleywayResult
from navigator.registry import Registry, RegistryError
from navigator.types import LaserScan, PolarHistogram

CONFIG = NavigatorConfig()
HISTOGRAMMER = LaserHistogrammer(CONFIG.vfh, CONFIG.laser)
PLANNER = AlleywayPlanner(CONFIG)
ScanOf = Callable[..., LaserScan]


def decide(scan: LaserScan) -> AlleywayResult:
    return PLANNER.plan(HISTOGRAMMER.histogram(scan))


def bearing_deg(x: float, y: float) -> float:
    return math.degrees(math.atan2(y, x))


def test_open_scan_goes_straight_at_top_speed(scan_of: ScanOf) -> None:
    result = decide(scan_of())
    assert result.command.turn_rate == pytest.approx(0.0, abs=1e-12)
    assert result.command.speed == pytest.approx(CONFIG.vehicle.max_speed)
    assert result.command.speed == pytest.approx(2.59, abs=0.01)
    assert result.chosen is not None
    assert result.chosen.start < 45 < result.chosen.end


def test_wall_across_the_path_gives_speed_zero(scan_of: ScanOf) -> None:
    # a wall 0.5 m ahead of the laser, inside the threshold, wide across the path
    result = decide(scan_of(segments=[(0.5, -4.0, 0.5, 4.0)]))
    assert result.command.speed == 0.0
    assert "obstacle ahead" in result.reason


def test_boxed_in_stops_and_says_so(scan_of: ScanOf) -> None:
    ring = [(0.6 * math.cos(a), 0.6 * math.sin(a), 0.05) for a in np.linspace(-1.7, 1.7, 120)]
    result = decide(scan_of(circles=ring))
    assert result.chosen is None
    assert result.command.speed == 0.0
    assert result.command.turn_rate == 0.0
    assert "no free alley" in result.reason


def box_with_gaps(gaps: list[tuple[float, float]]) -> list[tuple[float, float, float, float]]:
    """A wall 2 m ahead from y = -3 to 3, side walls at y = +-3, openings ``gaps`` (y ranges)."""
    edges = [-3.0]
    for lo, hi in sorted(gaps):
        edges += [lo, hi]
    edges.append(3.0)
    front = [(2.0, edges[i], 2.0, edges[i + 1]) for i in range(0, len(edges), 2)]
    return [*front, (-1.0, 3.0, 2.0, 3.0), (-1.0, -3.0, 2.0, -3.0)]


def test_narrow_gap_never_chosen_while_a_wide_one_is(scan_of: ScanOf) -> None:
    # straight ahead a 0.6 m gap (narrower than the 0.95 m vehicle); to the left a 2 m gap
    result = decide(scan_of(segments=box_with_gaps([(-0.3, 0.3), (0.8, 2.8)])))
    heading = math.degrees(result.heading)
    assert bearing_deg(2.0, 0.8) < heading < bearing_deg(2.0, 2.8)
    assert result.command.turn_rate > 0.0
    assert result.command.speed > 0.0
    narrow = slice(45 - 3, 45 + 4)  # +-6 deg: inside the 0.6 m gap seen from 2 m
    assert result.raw[narrow].max() == 1.0
    assert result.closed[narrow].max() < 0.5  # closed at the wall's passability


def test_narrow_gap_alone_is_not_driven_through(scan_of: ScanOf) -> None:
    # a dead end whose only opening is too narrow: it is judged at the walls' passability,
    # so the vehicle approaches it no faster than it would approach the wall
    result = decide(scan_of(segments=box_with_gaps([(-0.3, 0.3)])))
    assert result.raw[42:49].max() == 1.0
    walls = max(result.raw[40], result.raw[50])
    assert result.closed[42:49].max() <= walls + 1e-12
    assert result.command.speed <= CONFIG.vehicle.max_speed * walls + 1e-9


def test_wide_gap_straight_ahead_is_driven_through(scan_of: ScanOf) -> None:
    result = decide(scan_of(segments=box_with_gaps([(-1.2, 1.2)])))
    assert abs(math.degrees(result.heading)) < 3.0
    assert result.command.speed > 0.5 * CONFIG.vehicle.max_speed


def test_barrel_ahead_is_avoided_and_slows(scan_of: ScanOf) -> None:
    result = decide(scan_of(circles=[(2.0, -0.1, 0.3)]))  # slightly right of centre
    barrel_left_edge = bearing_deg(2.0, -0.1 + 0.3)
    assert math.degrees(result.heading) > barrel_left_edge  # steers left, around it
    assert result.command.turn_rate > 0.0
    assert 0.0 < result.command.speed < CONFIG.vehicle.max_speed


def test_turn_rate_and_speed_within_limits_for_a_hard_turn(scan_of: ScanOf) -> None:
    # walls ahead and on the right: only the left, beyond +14 deg, is open
    result = decide(scan_of(segments=[(2.0, -1.0, 2.0, 0.5), (-1.0, -1.0, 2.0, -1.0)]))
    assert 0.0 < result.command.turn_rate <= CONFIG.steering.max_turn_rate
    assert 0.0 <= result.command.speed <= CONFIG.vehicle.max_speed


def test_result_exposes_every_stage(scan_of: ScanOf) -> None:
    result = decide(scan_of(circles=[(2.0, 0.0, 0.3)]))
    for stage in (result.pod, result.raw, result.closed, result.filtered, result.scaled):
        assert stage.shape == (91,)
    assert (result.filtered <= result.closed + 1e-12).all()
    assert (result.closed <= result.raw).all()
    assert result.chosen in result.alleys
    assert result.alleys[0].start <= 45 <= result.alleys[0].end or result.scaled[45] <= 0.02


def test_histogram_of_another_layout_is_refused() -> None:
    from navigator.types import PolarHistogram  # noqa: PLC0415

    with pytest.raises(ValueError, match="sectors"):
        PLANNER.plan(PolarHistogram(np.zeros(10), np.zeros(10)))


barrels = st.lists(
    st.tuples(st.floats(0.8, 6.0), st.floats(-4.0, 4.0), st.floats(0.1, 0.6)), max_size=6
)


@settings(max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(barrels)
def test_mirrored_scene_mirrors_the_decision(
    scan_of: ScanOf, circles: list[tuple[float, float, float]]
) -> None:
    scan = scan_of(circles=circles)
    result = decide(scan)
    mirrored = decide(scan.mirrored())
    assume(not result.tie_broken)  # an exactly symmetric scene: documented tie-break to the left
    assert mirrored.command.turn_rate == pytest.approx(-result.command.turn_rate, abs=1e-9)
    assert mirrored.command.speed == pytest.approx(result.command.speed, abs=1e-9)
    assert mirrored.heading == pytest.approx(-result.heading, abs=1e-9)


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(barrels)
def test_outputs_always_bounded(scan_of: ScanOf, circles: list[tuple[float, float, float]]) -> None:
    result = decide(scan_of(circles=circles))
    assert 0.0 <= result.command.speed <= CONFIG.vehicle.max_speed
    assert abs(result.command.turn_rate) <= CONFIG.steering.max_turn_rate
    for stage in (result.raw, result.closed, result.filtered, result.scaled):
        assert ((stage >= 0.0) & (stage <= 1.0)).all()


def test_symmetric_scene_breaks_the_tie_to_the_left(scan_of: ScanOf) -> None:
    result = decide(scan_of(circles=[(2.0, 0.0, 0.4)]))
    assert result.tie_broken
    assert result.command.turn_rate > 0.0


def test_planner_registry() -> None:
    assert "alleyway" in PLANNERS.names()
    assert isinstance(make_planner("alleyway", CONFIG), AlleywayPlanner)
    with pytest.raises(RegistryError, match="did you mean 'alleyway'"):
        make_planner("alleyways", CONFIG)
    with pytest.raises(RegistryError, match="already registered"):
        PLANNERS.register("alleyway")(AlleywayPlanner)


def test_registry_lists_and_refuses_duplicates() -> None:
    registry: Registry[int] = Registry("thing")
    registry.register("b")(2)
    registry.register("a")(1)
    assert list(registry) == ["a", "b"]
    assert registry.get("a") == 1
    with pytest.raises(RegistryError, match="unknown thing 'c'"):
        registry.get("c")


def test_an_obstacle_in_the_corridor_slows_the_vehicle_and_turns_it_away() -> None:
    # One sector at -16 deg (index 37) holds an obstacle 1.5 m from the laser: POD
    # 1 - 1.5 / 5 = 0.7 (eq. 1, k = 1, L = 5 m). Its lateral offset 1.5 sin 16 deg = 0.41 m
    # is below the half width 0.475 m: in the forward corridor, whose cap is its eq. 2
    # passability 1 - 0.7 / tau. The turn is the alley's (turn_gain x heading) pushed away
    # from it, to the left, by unblock_turn_rate (1 - cap / alley passability); the mirror
    # scene pushes to the right. At -40 deg (1.5 sin 40 deg = 0.96 m) it is outside the
    # corridor: no cap, no push.
    steering = CONFIG.steering
    centres = PLANNER.layout.centres
    assert math.degrees(centres[37]) == pytest.approx(-16.0)
    for index, side in ((37, 1.0), (90 - 37, -1.0)):
        pod = np.zeros(centres.size)
        pod[index] = 0.7
        result = PLANNER.plan(PolarHistogram(centres, pod))
        cap = 1.0 - 0.7 / PLANNER.pod_threshold
        assert result.corridor_passability == pytest.approx(cap)
        push = steering.unblock_turn_rate * (1.0 - cap / result.alley_passability)
        assert push > 0.4  # the alley is nearly free (0.99): most of the 0.6 rad/s
        expected = steering.turn_gain * result.heading + side * push
        assert result.command.turn_rate == pytest.approx(expected)
        assert math.copysign(1.0, result.command.turn_rate) == side
        assert result.command.speed == pytest.approx(CONFIG.vehicle.max_speed * cap)
    pod = np.zeros(centres.size)
    pod[25] = 0.7
    assert math.degrees(centres[25]) == pytest.approx(-40.0)
    result = PLANNER.plan(PolarHistogram(centres, pod))
    assert result.corridor_passability == 1.0
    assert result.command.turn_rate == pytest.approx(steering.turn_gain * result.heading)
