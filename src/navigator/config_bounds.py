"""The bound of every number of the parameter sets (docs/configuration.md, issue #16).

One table, keyed by the dotted path of the field as a config file names it
(``vehicle.track``; ``cameras.*`` for either camera). :func:`check_config_bounds` runs
when a :class:`navigator.config.NavigatorConfig` is built, so that a config file, a
``--set`` and a run log's recorded config are all refused when read, with the field, its
line and its range, rather than when the manager is built later (a ``ZeroDivisionError``
in ``sim`` for ``vehicle.track: 0``, a traceback for ``vfh.sector_count: 0``).

The ranges are physical (a vehicle's wheel between 5 cm and 5 m, a speed up to 20 m/s),
or what keeps an array within memory (sector counts, table sizes, grids of cells); where
the parameter set's own ``__post_init__`` checks a narrower range, that check stands. The
tests check that every numeric field has an entry here, and that every configuration
within the bounds builds the navigation stack. The manager's own parameters
(:class:`navigator.manager.ManagerParams`, recorded in run logs) are in
:data:`MANAGER_BOUNDS`.

Standard library only (the pure core imports :mod:`navigator.config`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterator, Mapping

from navigator.bounds import Bound, BoundsError, check_order

_M = "m"
_DEG = "deg"
_MPS = "m/s"
_RADPS = "rad/s"
_S = "s"

_FRACTION = Bound(0.0, 1.0)
_POSITIVE_FRACTION = Bound(0.0, 1.0, low_open=True)
_SPEED = Bound(0.0, 20.0, _MPS)  # [m/s] 72 km/h: above any IGVC vehicle's
_TURN_RATE = Bound(0.0, 20.0, _RADPS)
_GAIN = Bound(0.0, 100.0)
_SIGMAS = Bound(0.0, 100.0)
_BYTE = Bound(0, 255, whole=True)  # an 8-bit channel value
_HUE = Bound(0.0, 360.0, _DEG)
_MOUNT = Bound(-10.0, 10.0, _M)  # a sensor on the vehicle: within 10 m of base_link
_ANGLE_DEG = Bound(-360.0, 360.0, _DEG)
_DISTANCE = Bound(0.0, 100.0, _M, low_open=True)
_DURATION = Bound(0.0, 600.0, _S, low_open=True)

CONFIG_BOUNDS: dict[str, Bound] = {
    # the vehicle (docs/architecture.md, "Default vehicle")
    "vehicle.wheel_diameter": Bound(0.05, 5.0, _M),
    "vehicle.max_wheel_rpm": Bound(1.0, 10_000.0, "rpm"),
    "vehicle.max_wheel_accel": Bound(0.1, 1000.0, "rad/s^2"),
    "vehicle.track": Bound(0.1, 10.0, _M),
    "vehicle.length": Bound(0.1, 20.0, _M),
    "vehicle.width": Bound(0.1, 10.0, _M),
    "vehicle.axle_to_front": Bound(0.0, 20.0, _M),
    "vehicle.caster_offset": Bound(0.01, 20.0, _M),
    "laser.x": _MOUNT,
    "laser.y": _MOUNT,
    "laser.z": _MOUNT,
    "laser.yaw": Bound(-math.pi, math.pi, "rad"),
    # the histogram (paper, section 3.5): at most 0.1 deg sectors over a full turn
    "vfh.sector_count": Bound(2, 3600, whole=True),
    "vfh.sector_step_deg": Bound(0.1, 180.0, _DEG),
    "vfh.sector_width_deg": Bound(0.1, 360.0, _DEG),
    "vfh.first_sector_deg": Bound(-360.0, 360.0, _DEG),
    "vfh.look_ahead": Bound(0.5, 100.0, _M),
    "vfh.pod_scale": Bound(0.0, 1000.0, low_open=True),
    "passability.threshold_margin": Bound(0.0, 5.0, _M),
    "passability.side_clearance": Bound(0.0, 5.0, _M),
    "passability.edge_jump": _FRACTION,
    "passability.opening_lut_size": Bound(2, 1_000_000, whole=True),
    "passability.corner_half_width": Bound(0, 1800, whole=True),
    "passability.edge_scale": _POSITIVE_FRACTION,
    "steering.jump_limit": _FRACTION,
    "steering.drift_limit": _FRACTION,
    "steering.free_passability": _FRACTION,
    "steering.turn_gain": _GAIN,
    "steering.max_turn_rate": Bound(0.0, 20.0, _RADPS, low_open=True),
    "steering.max_speed": Bound(0.0, 20.0, _MPS, low_open=True),
    "steering.min_speed": _SPEED,
    "steering.unblock_turn_rate": _TURN_RATE,
    "vfh_planner.smoothing": Bound(1, 45, whole=True),
    "vfh_planner.threshold": Bound(1e-9, 1e3),
    "vfh_planner.wide_valley": Bound(1, 90, whole=True),
    "vfh_planner.speed_density": Bound(1e-9, 1e3),
    "vfh_planner.min_speed": _SPEED,
    "vfh_plus_planner.safety_distance": Bound(0.0, 5.0, _M),
    "vfh_plus_planner.tau_low": Bound(0.0, 1e3),
    "vfh_plus_planner.tau_high": Bound(0.0, 1e3),
    "vfh_plus_planner.wide_opening": Bound(1, 90, whole=True),
    "vfh_plus_planner.mu_target": Bound(0.0, 1e3),
    "vfh_plus_planner.mu_heading": Bound(0.0, 1e3),
    "vfh_plus_planner.mu_previous": Bound(0.0, 1e3),
    "vfh_plus_planner.speed_density": Bound(1e-9, 1e3),
    "vfh_plus_planner.min_speed": _SPEED,
    # the wheel loops: gains in V per rad/s (and per rad, per rad/s^2), a 24 V supply
    "pid.kp": Bound(0.0, 1e4),
    "pid.ki": Bound(0.0, 1e4),
    "pid.kd": Bound(0.0, 1e4),
    "pid.output_min": Bound(-1000.0, 0.0, "V"),
    "pid.output_max": Bound(0.0, 1000.0, "V", low_open=True),
    "pid.period": Bound(1e-4, 1.0, _S),
    "odometry.ticks_per_rev": Bound(1, 1 << 24, whole=True),
    "odometry.left_wheel_diameter": Bound(0.05, 5.0, _M),
    "odometry.right_wheel_diameter": Bound(0.05, 5.0, _M),
    "odometry.track": Bound(0.1, 10.0, _M),
    # the cameras (either of them): an image up to 16384 pixels a side
    "cameras.*.width": Bound(1, 16384, whole=True),
    "cameras.*.height": Bound(1, 16384, whole=True),
    "cameras.*.fx": Bound(0.0, 1e5, "px", low_open=True),
    "cameras.*.fy": Bound(0.0, 1e5, "px", low_open=True),
    "cameras.*.cx": Bound(-1e5, 1e5, "px"),
    "cameras.*.cy": Bound(-1e5, 1e5, "px"),
    "cameras.*.distortion[]": Bound(-1e3, 1e3),
    "cameras.*.valid_polygon[][]": Bound(-1e5, 1e5, "px"),
    "cameras.*.mount.x": _MOUNT,
    "cameras.*.mount.y": _MOUNT,
    "cameras.*.mount.z": _MOUNT,
    "cameras.*.mount.roll_deg": _ANGLE_DEG,
    "cameras.*.mount.pitch_deg": _ANGLE_DEG,
    "cameras.*.mount.yaw_deg": _ANGLE_DEG,
    "grid.cell_size": Bound(0.005, 1.0, _M),
    "grid.x_min": Bound(-50.0, 50.0, _M),
    "grid.x_max": Bound(-50.0, 50.0, _M),
    "grid.half_width": Bound(0.0, 50.0, _M, low_open=True),
    "grid.min_coverage": _POSITIVE_FRACTION,
    "vision.downsample": Bound(1, 16, whole=True),
    "vision.subcells": Bound(1, 16, whole=True),
    "vision.threads": Bound(1, 64, whole=True),
    "vision.dark_value": _BYTE,
    "vision.saturated_value": _BYTE,
    "vision.max_unusable_fraction": _FRACTION,
    "vision.grass_hue_min_deg": _HUE,
    "vision.grass_hue_max_deg": _HUE,
    "vision.grass_min_saturation": _BYTE,
    "vision.grass_min_value": _BYTE,
    "vision.min_grass_fraction": _FRACTION,
    "vision.sample_step": Bound(1, 64, whole=True),
    "vision.grass_hue_sigmas": _SIGMAS,
    "vision.grass_hue_margin_deg": Bound(0.0, 180.0, _DEG),
    "vision.hue_min_saturation": _BYTE,
    "vision.hue_min_value": _BYTE,
    "vision.shadow_sigmas": _SIGMAS,
    "vision.white_sigmas": _SIGMAS,
    "vision.white_floor": Bound(0.0, 255.0),
    "vision.white_ceiling": Bound(0.0, 255.0),
    "vision.white_max_saturation": _BYTE,
    "vision.white_local_window": Bound(1, 1001, "px", whole=True),
    "vision.white_local_smooth": Bound(1, 101, "px", whole=True),
    "vision.white_local_sigmas": _SIGMAS,
    "vision.white_local_floor": Bound(0.0, 255.0),
    "vision.white_local_min_sigmas": _SIGMAS,
    "vision.orange_hue_min_deg": _HUE,
    "vision.orange_hue_max_deg": _HUE,
    "vision.orange_min_saturation": _BYTE,
    "vision.orange_min_value": _BYTE,
    "vision.min_blob_area": Bound(0.0, 100.0, "m^2"),
    "leader.jump": Bound(0.0, 10.0, _M, low_open=True),
    "leader.min_width": Bound(0.0, 10.0, _M),
    "leader.max_width": Bound(0.0, 10.0, _M, low_open=True),
    "leader.acquire_range": Bound(0.0, 100.0, _M),
    "leader.acquire_half_angle_deg": Bound(0.0, 90.0, _DEG),
    "leader.measurement_noise": Bound(0.0, 10.0, _M, low_open=True),
    "leader.acceleration_noise": Bound(0.0, 100.0, "m/s^2"),
    "leader.gate_sigmas": Bound(0.0, 100.0, low_open=True),
    "leader.gate_radius": Bound(0.0, 10.0, _M, low_open=True),
    "leader.max_target_speed": _SPEED,
    "leader.lost_timeout": _DURATION,
    "leader.exclusion_margin": Bound(0.0, 5.0, _M),
    "leader.follow_distance": Bound(0.0, 100.0, _M),
    "leader.turn_gain": _GAIN,
    "leader.speed_gain": _GAIN,
    "leader.max_speed": _SPEED,
    "laser_validity.unknown_distance": _DISTANCE,
    "laser_validity.min_valid_fraction": _FRACTION,
    "laser_validity.sparse_speed": _SPEED,
    "laser_validity.narrow_fov_speed": _SPEED,
    "clearance.heading_error_deg": Bound(0.0, 90.0, _DEG, low_open=True, high_open=True),
    "clearance.latency": Bound(0.0, 10.0, _S),
    "clearance.step": Bound(0.001, 1.0, _M),  # the swept body's samples: memory and time
    "clearance.angle_step_deg": Bound(0.01, 10.0, _DEG),
    # the lead's tuned sets: bounds only, their defaults as they are
    "recovery.progress_window": _DURATION,
    "recovery.min_progress": _DISTANCE,
    "recovery.oscillation_flips": Bound(2, 1000, whole=True),
    "recovery.oscillation_min_turn_rate": Bound(0.0, 20.0, _RADPS, low_open=True),
    "recovery.oscillation_max_progress": _DISTANCE,
    "recovery.max_cycle_gap": _DURATION,
    "recovery.travel_distance": _DISTANCE,
    "recovery.trail_spacing": Bound(0.001, 10.0, _M),  # the trail's points: memory
    "recovery.trail_length": Bound(0.0, 1000.0, _M, low_open=True),
    "recovery.back_angle_deg": Bound(90.0, 180.0, _DEG),
    "recovery.backup_distance": _DISTANCE,
    "recovery.backup_speed": Bound(0.0, 20.0, _MPS, low_open=True),
    "recovery.backup_lookahead": _DISTANCE,
    "recovery.opening_passability": _POSITIVE_FRACTION,
    "recovery.turn_rate": Bound(0.0, 20.0, _RADPS, low_open=True),
    "recovery.turn_gain": Bound(0.0, 100.0, low_open=True),
    "recovery.turn_tolerance_deg": Bound(0.0, 45.0, _DEG, low_open=True),
    "recovery.go_on_distance": _DISTANCE,
    "recovery.go_on_speed": Bound(0.0, 20.0, _MPS, low_open=True),
    "recovery.go_on_way_distance": _DISTANCE,
    "recovery.phase_timeout": _DURATION,
    "recovery.trap_radius": _DISTANCE,
    "recovery.mouth_attempt": Bound(1, 100, whole=True),
    "recovery.mouth_setback": _DISTANCE,
    "recovery.mouth_band": _DISTANCE,
    "recovery.mouth_clearance": _DISTANCE,
    "recovery.max_mouth_width": _DISTANCE,
    "recovery.max_attempts": Bound(1, 100, whole=True),
    "mapping.cell_size": Bound(0.01, 1.0, _M),
    "mapping.size": Bound(12.0, 1000.0, _M),
    "mapping.forget_distance": Bound(0.0, 1000.0, _M, low_open=True),
    "mapping.max_age": Bound(0.0, 3600.0, _S, low_open=True),
    "mapping.mark_distance": Bound(0.0, 1000.0, _M, low_open=True),
    "mapping.laser_reach": _DISTANCE,
    "mapping.ground_evidence": _POSITIVE_FRACTION,
    "pockets.period": _DURATION,
    "pockets.cell_size": Bound(0.01, 2.0, _M),
    "pockets.ahead": _DISTANCE,
    "pockets.behind": _DISTANCE,
    "pockets.half_width": _DISTANCE,
    "pockets.goal_band": _DISTANCE,
    "pockets.inflation": Bound(0.0, 10.0, _M, low_open=True),
    "pockets.ground_inflation": Bound(0.0, 10.0, _M, low_open=True),
    "pockets.min_backtrack": _DISTANCE,
    "pockets.clear_radius": Bound(0.0, 10.0, _M, low_open=True),
    "pockets.camera_evidence": _POSITIVE_FRACTION,
    "vision.shadow_value_fraction": _POSITIVE_FRACTION,
    "vision.dark_warm_hue_max_deg": Bound(0.0, 180.0, _DEG),
    "recovery.careful_speed": Bound(0.0, 20.0, _MPS, low_open=True),
    "recovery.careful_distance": _DISTANCE,
    "caster.offset": Bound(0.01, 20.0, _M),
    "caster.wheel_diameter": Bound(0.01, 5.0, _M),
    "caster.ticks_per_rev": Bound(1, 1_000_000, whole=True),
    "caster.swivel_counts_per_rev": Bound(4, 1_000_000, whole=True),
    "caster.window": _DURATION,
    "caster.slip_fraction": _FRACTION,
    "caster.slip_margin": Bound(0.0, 1.0, _M),
    "caster.creep_fraction": _FRACTION,
    "caster.creep_margin": Bound(0.0, 1.0, _M),
    "global_map.resolution": Bound(0.01, 10.0, _M),
    "global_map.initial_size": Bound(1.0, 10_000.0, _M),
    "global_map.grow_step": Bound(0.1, 10_000.0, _M),
    "global_map.max_size": Bound(1.0, 10_000.0, _M),
    "global_map.period": _DURATION,
    "global_map.publish_period": _DURATION,
    "global_map.hit_probability": Bound(0.5, 1.0, high_open=True),
    "global_map.miss_probability": Bound(0.0, 0.5, low_open=True),
    "global_map.camera_mark_probability": Bound(0.5, 1.0, high_open=True),
    "global_map.camera_clear_probability": Bound(0.0, 0.5, low_open=True),
    "global_map.clamp_min_probability": Bound(0.0, 0.5, low_open=True),
    "global_map.clamp_max_probability": Bound(0.5, 1.0, high_open=True),
    "global_map.visit_radius": Bound(0.0, 100.0, _M),
    "coverage.detector_width": Bound(0.01, 100.0, _M),
    "coverage.detector_offset": Bound(0.0, 100.0, _M),
    "coverage.row_overlap": Bound(0.0, 1.0, high_open=True),
    "coverage.speed": Bound(0.0, 20.0, _MPS, low_open=True),
    "coverage.transit_speed": Bound(0.0, 20.0, _MPS, low_open=True),
    "coverage.turn_gain": _GAIN,
    "coverage.lookahead": _DISTANCE,
    "coverage.along_clearance": Bound(0.0, 10.0, _M),
    "coverage.across_clearance": Bound(0.0, 10.0, _M),
    "coverage.axle_clearance": Bound(0.0, 10.0, _M),
    "coverage.cell_size": Bound(0.01, 10.0, _M),
    "coverage.min_hits": Bound(1, 1000, whole=True),
    "coverage.replan_period": _DURATION,
    "coverage.min_segment": Bound(0.0, 100.0, _M),
    "coverage.arrive_tolerance": Bound(0.0, 10.0, _M, low_open=True),
    "coverage.heading_tolerance_deg": Bound(0.0, 180.0, _DEG, low_open=True),
    "coverage.give_up_time": _DURATION,
}

_STALE = Bound(0.0, 60.0, _S, low_open=True)
MANAGER_BOUNDS: dict[str, Bound] = {
    "laser_stale": _STALE,
    "camera_stale": _STALE,
    "encoder_stale": _STALE,
    "degraded_speed": _SPEED,
    "pose_history": _STALE,
    "guard.horizon": Bound(0.0, 10.0, _S, low_open=True),
    "guard.step": Bound(0.001, 1.0, _S),  # horizon / step sweeps: <= 10 000 of them
    "guard.margin": Bound(0.0, 1.0, _M),
    "guard.reach": _DISTANCE,
    "guard.turn_candidates": Bound(1, 101, whole=True),
    "guard.mark_half_size": Bound(0.0, 1.0, _M, low_open=True),
    "guard.wheel_mark_evidence": _FRACTION,
    "guard.caster_neighbours": Bound(0, 25, whole=True),
    "guard.body_neighbours": Bound(0, 25, whole=True),
    "guard.escape_radius": Bound(0.0, 5.0, _M),
    "guard.escape_speed": _SPEED,
    "guard.latency": Bound(0.0, 1.0, _S),
}

# A numeric field the tables above do not name (a new parameter): finite and this large
# at most, until it gets its own bound (tests/test_config_bounds.py asks for one).
FALLBACK = Bound(-1e6, 1e6)


_INDEX = re.compile(r"\[\d+\]")


def table_key(dotted: str) -> str:
    """The table's key for a field path: either camera is ``cameras.*``; items ``[]``."""
    parts = dotted.split(".")
    if "cameras" in parts[:-2]:  # robot.yaml's navigator.cameras.left... too
        parts[parts.index("cameras") + 1] = "*"
    return _INDEX.sub("[]", ".".join(parts))  # distortion[3] -> distortion[]


def numeric_fields(params: object, prefix: str = "") -> Iterator[tuple[str, object]]:
    """Every number of a (nested) frozen dataclass by its dotted path, list items too."""
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        value = getattr(params, f.name)
        dotted = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            yield from numeric_fields(value, f"{dotted}.")
        else:
            yield from numbers_in(value, dotted)


def numbers_in(value: object, dotted: str) -> Iterator[tuple[str, object]]:
    """The numbers of one field's value (itself, or the items of a tuple) by their paths."""
    if isinstance(value, tuple):
        for i, item in enumerate(value):
            yield from numbers_in(item, f"{dotted}[{i}]")
    elif isinstance(value, int | float) and not isinstance(value, bool):
        yield dotted, value


def check_value(value: object, dotted: str, table: Mapping[str, Bound]) -> None:
    """The numbers of one field's value within their bounds of ``table``.

    Raises:
        BoundsError: the first out of its bound, named by its dotted path.
    """
    for name, number in numbers_in(value, dotted):
        table.get(table_key(name), FALLBACK).check(number, name)


def check_table(params: object, table: Mapping[str, Bound], prefix: str = "") -> None:
    """Every number of ``params`` within its bound of ``table`` (or :data:`FALLBACK`).

    Raises:
        BoundsError: the first number out of its bound, named by its dotted path.
    """
    for dotted, value in numeric_fields(params):
        bound = table.get(table_key(dotted), FALLBACK)
        bound.check(value, f"{prefix}{dotted}")


def check_config_bounds(config: object) -> None:
    """The bounds and cross-field checks of a ``NavigatorConfig`` (module docstring).

    Raises:
        BoundsError: a field out of its bound, or two fields out of order.
    """
    check_table(config, CONFIG_BOUNDS)
    c: dict[str, float] = {}
    for dotted, value in numeric_fields(config):
        if isinstance(value, int | float):
            c[dotted] = float(value)
    check_order(
        "steering.min_speed", c["steering.min_speed"], "steering.max_speed", c["steering.max_speed"]
    )
    check_order("pid.output_min", c["pid.output_min"], "pid.output_max", c["pid.output_max"])
    check_order("grid.x_min", c["grid.x_min"], "grid.x_max", c["grid.x_max"])
    check_order(
        "vision.white_floor",
        c["vision.white_floor"],
        "vision.white_ceiling",
        c["vision.white_ceiling"],
    )
    if c["vfh.sector_width_deg"] < c["vfh.sector_step_deg"]:
        raise BoundsError(
            "vfh.sector_width_deg",
            f"must be >= vfh.sector_step_deg ({c['vfh.sector_step_deg']:g}; sectors may "
            f"overlap, not leave gaps), got {c['vfh.sector_width_deg']:g}",
        )
    span = (c["vfh.sector_count"] - 1) * c["vfh.sector_step_deg"]
    if span > 360.0:
        raise BoundsError(
            "vfh.sector_count",
            f"times vfh.sector_step_deg must span at most 360 deg, got {span:g} deg",
        )
    # the grid's extents are whole numbers of cells (navigator.geometry.grid, which checks
    # the same when the grid is built; here it is refused when the file is read)
    rows = (c["grid.x_max"] - c["grid.x_min"]) / c["grid.cell_size"]
    cols = 2.0 * c["grid.half_width"] / c["grid.cell_size"]
    for name, count in (("grid.x_max - grid.x_min", rows), ("2 * grid.half_width", cols)):
        if count < 1.0 - 1e-6 or abs(count - round(count)) > 1e-6:
            raise BoundsError(
                name,
                f"must be a positive whole multiple of grid.cell_size "
                f"({c['grid.cell_size']:g} m), got {count:.6g} cells",
            )
    if rows * cols > 4_000_000:
        raise BoundsError("grid.cell_size", f"gives {rows * cols:.3g} cells; at most 4e6 (memory)")
    # eq. 2's threshold obstacle (just outside the wheels) must lie within the look-ahead
    threshold = (
        math.hypot(c["laser.x"], c["vehicle.width"] / 2.0 + abs(c["laser.y"]))
        + c["passability.threshold_margin"]
    )
    if threshold >= c["vfh.look_ahead"]:
        raise BoundsError(
            "vfh.look_ahead",
            f"must exceed the threshold obstacle's distance from the laser (the wheels' "
            f"edge plus passability.threshold_margin: {threshold:.3f} m), got "
            f"{c['vfh.look_ahead']:g}",
        )
    # the follower must stay clear of the leader (its half width) with its front corners
    reach = math.hypot(c["vehicle.axle_to_front"], c["vehicle.width"] / 2.0)
    least = reach + c["leader.max_width"] / 2.0
    if c["leader.follow_distance"] <= least:
        raise BoundsError(
            "leader.follow_distance",
            f"must be > the vehicle's front corners from base_link plus half of "
            f"leader.max_width ({least:.3f} m), got {c['leader.follow_distance']:g}",
        )


def check_manager_bounds(params: object) -> None:
    """The bounds of a ``ManagerParams`` (a run log's recorded manager parameters).

    Raises:
        BoundsError: a field out of its bound, or the guard's step above its horizon.
    """
    check_table(params, MANAGER_BOUNDS)
    guard = getattr(params, "guard", None)
    if guard is not None and guard.step > guard.horizon:
        raise BoundsError("guard.step", f"must be <= guard.horizon ({guard.horizon:g} s)")


def bounds_markdown(table: Mapping[str, Bound], prefix: str = "") -> str:
    """The table as Markdown rows (docs/configuration.md is checked against it)."""
    rows = ["| field | range | unit |", "|---|---|---|"]
    for name, bound in table.items():
        text = str(bound)
        if bound.unit:
            text = text[: -len(bound.unit) - 1]
        whole = " (whole)" if bound.whole else ""
        rows.append(f"| `{prefix}{name}` | {text}{whole} | {bound.unit or '-'} |")
    return "\n".join(rows) + "\n"
