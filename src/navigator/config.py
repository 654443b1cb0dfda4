"""Typed parameter sets, and loading them from YAML files that may override any entry.

Every parameter of the stack is a field of a frozen dataclass here, with the default
Navigator-like vehicle (docs/architecture.md, "Default vehicle"). A YAML file mirrors the
nesting of :class:`NavigatorConfig`; it may leave out anything (defaults apply) but every
key it names must exist: an unknown key is an error that names the file, the line and the
nearest known key. Degrees appear only in names ending in ``_deg``.

PyYAML is imported inside :func:`load_config` only, so that the pure core (fusion,
planning, control), which imports these dataclasses, never imports it.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from navigator.bounds import Bound
from navigator.config_bounds import CONFIG_BOUNDS, check_config_bounds, check_value
from navigator.errors import NavigatorError, did_you_mean, shown
from navigator.files import InputFileError, read_input_text

if TYPE_CHECKING:
    import yaml

T = TypeVar("T")


class ConfigError(NavigatorError):
    """A configuration file or value that cannot be used; the message says where and why."""


def _require_finite_positive_fields(params: object, section: str) -> None:
    """Raise ``ValueError`` naming ``section.field`` for the first numeric field not finite > 0.

    Flags (``enabled``) are left out.
    """
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        value = getattr(params, f.name)
        if f.name == "enabled":
            continue
        if not (math.isfinite(value) and value > 0.0):
            msg = f"{section}.{f.name} must be finite and > 0, got {value!r}"
            raise ValueError(msg)


def _require_finite_nonnegative_fields(params: object, section: str) -> None:
    """Raise ``ValueError`` naming ``section.field`` for the first field not finite >= 0."""
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        value = getattr(params, f.name)
        if not (math.isfinite(value) and value >= 0.0):
            msg = f"{section}.{f.name} must be finite and >= 0, got {value!r}"
            raise ValueError(msg)


def _require_above_zero(params: object, section: str, names: tuple[str, ...]) -> None:
    """Raise ``ValueError`` naming ``section.name`` for the first of ``names`` not > 0."""
    for name in names:
        if getattr(params, name) <= 0.0:
            msg = f"{section}.{name} must be > 0, got {getattr(params, name)!r}"
            raise ValueError(msg)


def _require_positive(section: str, **values: float) -> None:
    """Raise ``ConfigError`` naming ``section.key`` for the first value that is not > 0."""
    for key, value in values.items():
        if not value > 0.0:
            msg = f"{section}.{key} must be > 0, got {value!r}"
            raise ConfigError(msg)


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Geometry and drive limits of the differentially steered, 3-wheeled vehicle."""

    wheel_diameter: float = 0.660  # 26 in drive wheels (paper, section 2)
    max_wheel_rpm: float = 75.0  # gearmotor rating (paper, section 2)
    max_wheel_accel: float = 6.0  # [rad/s^2] at the wheel; assumed, ~2 m/s^2 at the rim
    track: float = 0.80  # wheel separation, assumed
    length: float = 1.35  # footprint, assumed
    width: float = 0.95  # footprint, outside of the wheels, assumed
    axle_to_front: float = 0.35  # the axle sits this far behind the front edge
    caster_offset: float = 1.00  # caster behind the axle

    def __post_init__(self) -> None:
        # Every length, speed and acceleration of the vehicle divides or scales something
        # (kinematics, footprint); zero or negative values give nonsense, not an error.
        _require_positive(
            "vehicle",
            wheel_diameter=self.wheel_diameter,
            max_wheel_rpm=self.max_wheel_rpm,
            max_wheel_accel=self.max_wheel_accel,
            track=self.track,
            length=self.length,
            width=self.width,
            caster_offset=self.caster_offset,
        )
        if not 0.0 <= self.axle_to_front < self.length:
            msg = (
                f"vehicle.axle_to_front must be >= 0 and < vehicle.length ({self.length:g} m), "
                f"got {self.axle_to_front!r}"
            )
            raise ValueError(msg)

    @property
    def wheel_radius(self) -> float:
        """Drive-wheel radius [m]."""
        return 0.5 * self.wheel_diameter

    @property
    def max_wheel_speed(self) -> float:
        """Top wheel angular speed [rad/s]."""
        return self.max_wheel_rpm * 2.0 * math.pi / 60.0

    @property
    def max_speed(self) -> float:
        """Top forward speed [m/s]: 2.59 m/s (5.8 mph) for the default vehicle."""
        return self.max_wheel_speed * self.wheel_radius


@dataclass(frozen=True, slots=True)
class LaserMount:
    """Where the laser sits in ``base_link`` (``base_from_laser``): position [m] and yaw [rad]."""

    x: float = 0.35
    y: float = 0.0
    z: float = 0.40
    yaw: float = 0.0


@dataclass(frozen=True, slots=True)
class VfhParams:
    """The polar histogram (paper, section 3.5).

    Sector k is centred at ``first_sector_deg + k * sector_step_deg`` and covers
    ``sector_width_deg`` around its centre; a width above the step makes sectors overlap.
    POD follows eq. 1 with a = 1 and b = 1 / look_ahead (see :mod:`navigator.fusion.vfh`).
    """

    sector_count: int = 91
    sector_step_deg: float = 2.0
    sector_width_deg: float = 2.0
    first_sector_deg: float = -90.0
    look_ahead: float = 5.0  # POD reaches 0 here (paper, section 3.2)
    pod_scale: float = 1.0  # k of eq. 1


@dataclass(frozen=True, slots=True)
class PassabilityParams:
    """Passability (eq. 2) and the alleyway filters (paper, section 4.2)."""

    threshold_margin: float = 0.10  # the threshold obstacle lies this far outside the wheels
    side_clearance: float = 0.10  # clearance wanted on each side when passing through an alley
    edge_jump: float = 0.10  # a passability step above this between sectors is an obstacle edge
    opening_lut_size: int = 256  # entries of the required-opening look-up table over [0, 1]
    corner_half_width: int = 3  # sectors on each side used by the corner-rounding filter
    edge_scale: float = 0.6  # orientation scaling at +-90 deg (1 at straight ahead, linear)


@dataclass(frozen=True, slots=True)
class SteeringParams:
    """Steering selection (paper, section 4.3)."""

    jump_limit: float = 0.12  # a passability step above this between sectors is a boundary
    drift_limit: float = 0.20  # so is a change of more than this from the alley's start
    free_passability: float = 0.02  # sectors at or below this are blocked, never part of an alley
    turn_gain: float = 1.2  # [1/s] turning rate per radian of alley-centroid bearing
    max_turn_rate: float = 1.5  # [rad/s]
    max_speed: float = VehicleParams().max_speed  # [m/s] at passability 1 (capped at the vehicle's)
    min_speed: float = 0.0  # [m/s] speed as the mean passability approaches 0
    unblock_turn_rate: float = 0.6  # [rad/s] turn on the spot when the corridor stops the vehicle


def _check_bounds(section: str, params: object, bounds: dict[str, tuple[float, float]]) -> None:
    """Raise a one-line ``ValueError`` naming ``section.field`` outside its closed bounds."""
    for name, (lowest, highest) in bounds.items():
        value = getattr(params, name)
        if isinstance(value, bool) or not (math.isfinite(value) and lowest <= value <= highest):
            msg = f"{section}.{name} must lie in [{lowest:g}, {highest:g}], got {value!r}"
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class VfhPlannerParams:
    """The ``vfh`` baseline planner: Borenstein and Koren (1991); :mod:`navigator.planning.vfh`.

    Sector counts are sectors of the histogram's layout (2 deg by default); densities are in
    the units of the smoothed histogram h' (eq. 5 of the paper applied to our POD). The
    turning law and top speed are the vehicle's, shared with the alleyway planner
    (``steering.turn_gain``, ``max_turn_rate``, ``max_speed``).
    """

    smoothing: int = 5  # l of eq. 5, the paper's value (a window of 2 l - 1 = 9 sectors)
    # threshold on h' below which a sector is part of a candidate valley: a wall (wider than
    # the window) 3.24 m from the laser gives h' = (25 / 11) (1 - 3.24 / 5) = 0.8. Chosen on
    # the built-in `straight` course: 1.0 (2.8 m) ran into the gap between the second barrel
    # and the lane line and stuck there; 0.6 and 0.8 finished it (and `short`)
    threshold: float = 0.8
    wide_valley: int = 18  # s_max [sectors], the paper's value: more free sectors is "wide"
    # h_m of the speed rule V' = V_max (1 - min(h'_c, h_m) / h_m): speed 0 with a wall 1 m
    # ahead of the laser, h' = (25 / 11) (1 - 1 / 5) = 1.82
    speed_density: float = 1.82
    min_speed: float = 0.0  # [m/s] V_min of V = V' (1 - |omega| / omega_max) + V_min

    def __post_init__(self) -> None:
        _check_bounds(
            "vfh_planner",
            self,
            {
                "smoothing": (1, 45),
                "threshold": (1e-9, math.inf),
                "wide_valley": (1, 90),
                "speed_density": (1e-9, math.inf),
                "min_speed": (0.0, VehicleParams().max_speed),
            },
        )


@dataclass(frozen=True, slots=True)
class VfhPlusPlannerParams:
    """The ``vfh+`` baseline: Ulrich and Borenstein (1998); :mod:`navigator.planning.vfh_plus`.

    The robot radius r_r is half the vehicle's width (``vehicle.width``); thresholds are
    PODs (eq. 1 of Conner et al.), so each is a distance from the laser: POD p is an
    obstacle at ``vfh.look_ahead (1 - p / vfh.pod_scale)``. The weights are the paper's.
    """

    safety_distance: float = 0.10  # [m] d_s: r_r+s = r_r + d_s (as passability.side_clearance)
    tau_low: float = 0.5  # below: free (an obstacle beyond 2.5 m from the laser)
    tau_high: float = 0.6  # above: blocked (an obstacle within 2.0 m); between: as last cycle
    wide_opening: int = 16  # s_max [sectors], the paper's value
    mu_target: float = 5.0  # mu_1, the paper's value
    mu_heading: float = 2.0  # mu_2
    mu_previous: float = 2.0  # mu_3
    # VFH's speed rule (the 1998 paper leaves speed to the robot) on the primary histogram
    # straight ahead: speed 0 with an enlarged obstacle 1 m ahead of the laser (POD 0.8)
    speed_density: float = 0.8
    min_speed: float = 0.0  # [m/s]

    def __post_init__(self) -> None:
        _check_bounds(
            "vfh_plus_planner",
            self,
            {
                "safety_distance": (0.0, 5.0),
                "tau_low": (0.0, math.inf),
                "tau_high": (0.0, math.inf),
                "wide_opening": (1, 90),
                "mu_target": (0.0, math.inf),
                "mu_heading": (0.0, math.inf),
                "mu_previous": (0.0, math.inf),
                "speed_density": (1e-9, math.inf),
                "min_speed": (0.0, VehicleParams().max_speed),
            },
        )
        if self.tau_low > self.tau_high:
            msg = (
                f"vfh_plus_planner.tau_low must be <= tau_high ({self.tau_high!r}), "
                f"got {self.tau_low!r}"
            )
            raise ValueError(msg)
        if self.mu_target <= self.mu_heading + self.mu_previous:
            msg = (
                "vfh_plus_planner.mu_target must be > mu_heading + mu_previous "
                f"({self.mu_heading + self.mu_previous:g}: goal-oriented, the paper's condition), "
                f"got {self.mu_target!r}"
            )
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class PidParams:
    """Wheel-speed PID of the motor controller (see :mod:`navigator.control.pid`)."""

    kp: float = 8.0  # [V per rad/s]
    ki: float = 40.0  # [V per rad]
    kd: float = 0.0  # [V per rad/s^2]
    output_min: float = -24.0  # [V] the 24 V motor supply
    output_max: float = 24.0
    period: float = 0.01  # [s] the controller runs at 100 Hz


@dataclass(frozen=True, slots=True)
class OdometryParams:
    """Dead reckoning from the wheel encoders (paper, section 3.3)."""

    ticks_per_rev: int = 4096  # encoder counts per wheel revolution (after gearing)
    left_wheel_diameter: float = 0.660
    right_wheel_diameter: float = 0.660
    track: float = 0.80

    def __post_init__(self) -> None:
        _require_positive(
            "odometry",
            ticks_per_rev=self.ticks_per_rev,
            left_wheel_diameter=self.left_wheel_diameter,
            right_wheel_diameter=self.right_wheel_diameter,
            track=self.track,
        )


@dataclass(frozen=True, slots=True)
class CasterParams:
    """The caster's rolling encoder and swivel-angle sensor, and the slip test on them.

    The paper's section 6 proposes dead reckoning aided by the caster: an unpowered wheel
    carries no traction force, so it rolls with the ground where a drive wheel slips.
    docs/control.md ("Caster-aided dead reckoning") derives the test that uses it.
    """

    offset: float = 1.00  # [m] caster contact behind the drive axle (vehicle.caster_offset)
    wheel_diameter: float = 0.20  # [m] the caster's own wheel (8 in), assumed
    ticks_per_rev: int = 2048  # rolling encoder counts per caster wheel revolution
    swivel_counts_per_rev: int = 16384  # 14-bit absolute (magnetic) swivel encoder
    window: float = 0.10  # [s] of steps the consistency test sums its residuals over
    slip_fraction: float = 0.01  # the wheels slip when they lead the caster by this share ...
    slip_margin: float = 0.002  # [m] ... of the travel the caster predicts, plus this
    creep_fraction: float = 0.01  # sideways creep when the lateral residual exceeds this ...
    creep_margin: float = 0.002  # [m] ... share of the caster's travel, plus this

    def __post_init__(self) -> None:
        _require_positive(
            "caster",
            offset=self.offset,
            wheel_diameter=self.wheel_diameter,
            ticks_per_rev=self.ticks_per_rev,
            swivel_counts_per_rev=self.swivel_counts_per_rev,
            window=self.window,
            slip_fraction=self.slip_fraction,
            slip_margin=self.slip_margin,
            creep_fraction=self.creep_fraction,
            creep_margin=self.creep_margin,
        )

    @property
    def metres_per_tick(self) -> float:
        """Caster rolling distance [m] of one encoder count."""
        return math.pi * self.wheel_diameter / self.ticks_per_rev

    @property
    def radians_per_count(self) -> float:
        """Swivel angle [rad] of one count of the swivel sensor."""
        return 2.0 * math.pi / self.swivel_counts_per_rev


# --- cameras, vision and the evidence grid (paper, sections 3.1 and 3.4) -----------------
# Not yet fields of NavigatorConfig: the integration adds `cameras: CameraRigParams`,
# `vision: VisionParams` and `grid: GridParams`.


@dataclass(frozen=True, slots=True)
class CameraMount:
    """``base_from_camera`` of a camera's body frame (REP-103: x forward, y left, z up).

    Position [m] in ``base_link`` (whose z = 0 is the ground plane) and roll, pitch, yaw
    [deg] applied as in URDF (about the fixed x, then y, then z axes); a positive pitch
    turns the nose down. The optical frame (z forward, x right, y down) is the body frame
    turned by the standard ROS rotation; see :mod:`navigator.geometry.camera`.
    """

    x: float = 0.0
    y: float = 0.0
    z: float = 1.80  # on the mast (paper, figure 2); assumed height
    roll_deg: float = 0.0
    pitch_deg: float = 40.0  # nose down: the image spans ~0.85 m to ~6 m ahead at 1.8 m
    yaw_deg: float = 0.0


@dataclass(frozen=True, slots=True)
class CameraParams:
    """One camera: its intrinsics (pinhole, optional plumb-bob distortion) and mounting.

    When ``calibration_file`` names a ROS ``camera_info`` YAML file, its image size, camera
    matrix and distortion replace ``width`` .. ``distortion`` (a relative path is taken
    relative to the directory given to the loader, usually the config file's). Pixel
    centres are at integer coordinates (OpenCV): the centre of a 640 x 480 image is
    (319.5, 239.5).
    """

    camera_id: str = "camera"
    enabled: bool = True
    calibration_file: str = ""
    width: int = 640
    height: int = 480
    fx: float = 554.2563  # 60 deg horizontal field of view: 320 / tan(30 deg)
    fy: float = 554.2563  # square pixels: 46.8 deg vertical field of view
    cx: float = 319.5
    cy: float = 239.5
    distortion: tuple[float, ...] = ()  # plumb_bob k1, k2, p1, p2, k3 (empty: none)
    mount: CameraMount = field(default_factory=CameraMount)
    # optional valid-pixel mask (one of the two): pixels outside it are unseen, not empty
    # (a rectified image's black borders); docs/vision.md, "Valid-pixel masks"
    valid_mask_file: str = ""  # an image of the camera's size, non-zero = valid; relative
    # paths as calibration_file
    valid_polygon: tuple[tuple[float, ...], ...] = ()  # corners [u, v] in pixels


def _default_left_camera() -> CameraParams:
    return CameraParams(camera_id="left", mount=CameraMount(y=0.15, yaw_deg=20.0))


def _default_right_camera() -> CameraParams:
    return CameraParams(camera_id="right", mount=CameraMount(y=-0.15, yaw_deg=-20.0))


@dataclass(frozen=True, slots=True)
class CameraRigParams:
    """The two cameras on the mast, yawed apart so that their ground views overlap ahead."""

    left: CameraParams = field(default_factory=_default_left_camera)
    right: CameraParams = field(default_factory=_default_right_camera)


@dataclass(frozen=True, slots=True)
class GridParams:
    """Extent and resolution of the evidence grid in ``base_link`` (paper, section 3.4).

    The default covers the 5 m look-ahead ahead of the laser (x = 0.35 m) and 5.04 m to each
    side: 90 x 168 cells of 6 cm. Extents must be whole multiples of ``cell_size``.
    """

    cell_size: float = 0.06  # "approximately 6 cm square" (paper, section 3.4)
    x_min: float = 0.0
    x_max: float = 5.40
    half_width: float = 5.04
    min_coverage: float = 0.5  # a cell counts as seen when at least this fraction of it is


@dataclass(frozen=True, slots=True)
class VisionParams:
    """Segmentation, ground projection and despeckling of the camera images (section 3.1).

    Hue angles are in degrees (0..360); saturation and value are 0..255 (OpenCV's 8-bit HSV,
    whose hue is degrees / 2). "Spread" is a robust standard deviation (IQR / 1.349) of the
    frame's grass pixels. See :mod:`navigator.perception.vision` and docs/vision.md.
    """

    downsample: int = 2  # segment at 1/2 resolution (320 x 240): >= 2 pixels across a line at 5 m
    subcells: int = 3  # warp to ground at cell_size / 3, then area-average: evidence in ninths
    threads: int = 1  # worker threads for the per-camera stages (docs/vision.md, timings)
    # a frame is unusable (no evidence, its ground unknown) when this fraction of its pixels
    # is black (every channel below dark_value) or blown out (every channel >= saturated_value)
    dark_value: int = 25
    saturated_value: int = 250
    max_unusable_fraction: float = 0.9
    # the grass model: pixels inside this prior box are the candidates; their medians and
    # spreads are what grass looks like in this frame
    grass_hue_min_deg: float = 50.0
    grass_hue_max_deg: float = 170.0
    grass_min_saturation: int = 20
    grass_min_value: int = 30
    min_grass_fraction: float = 0.05  # fewer candidates than this: the prior box stands in
    sample_step: int = 4  # the model is estimated from every 4th pixel of every 4th row
    # hue test: a hue this far from the grass hue is not grass ...
    grass_hue_sigmas: float = 3.0
    grass_hue_margin_deg: float = 8.0
    # ... where hue means something: saturated enough, and not much darker than the grass
    # (shadows are darker grass of a bluer hue): V at least hue_min_value, and at least the
    # higher of (grass V - shadow_sigmas spreads) and shadow_value_fraction of the grass V.
    # The fraction holds where a large shadow (the vehicle's own) widens the spread of V in
    # its frame so far that the spread test reaches down into the shadow's brighter pixels
    # (autonomous seed 4: value 122, spread 21, cut at 69 among shadowed grass of V ~63 +-
    # texture): a shadow keeps 0.2-0.6 of the sunlit brightness (the simulator's: 0.52 of
    # green), while sunlit grass texture rarely falls below 0.7 of its median.
    hue_min_saturation: int = 50
    hue_min_value: int = 60
    shadow_sigmas: float = 2.5
    shadow_value_fraction: float = 0.7
    # In the dark (below the shadow level, above hue_min_value) a warm hue still counts: a
    # shadow turns grass bluer (hue 100 -> 116 deg in the simulator), never redder, while
    # the faces of a cardboard box or a barrel turned from the sun are a dark brown or
    # orange (hue 26-30 deg, V 61-81: debris seed 14), and without them only the lit top
    # of a low box is seen, which the ground projection puts 1.25 x farther than its foot.
    dark_warm_hue_max_deg: float = 50.0
    # bright-white tests (paint, white stripes) on the whiteness W = V - S (bright and
    # unsaturated), at saturations up to white_max_saturation:
    # global: W above the grass's median by white_sigmas spreads, clamped to fixed bounds
    white_sigmas: float = 2.5
    white_floor: float = 120.0
    white_ceiling: float = 200.0
    white_max_saturation: int = 60
    # local: W above its own mean over a window (a lane-marking top-hat: faint, worn paint
    # is whiter than the grass around it even where brighter grass far away is not) by
    # white_local_sigmas spreads of that contrast on grass, and W above the grass median by
    # white_local_min_sigmas spreads (so that lit grass beside a shadow is not "white")
    white_local_window: int = 25  # [pixels at the segmentation resolution], > 2 line widths
    white_local_smooth: int = 3  # [pixels] W is first averaged over this (< a line's width)
    white_local_sigmas: float = 3.0
    white_local_floor: float = 10.0
    white_local_min_sigmas: float = 1.0
    # orange test (construction barrels), independent of the grass model
    orange_hue_min_deg: float = 0.0
    orange_hue_max_deg: float = 45.0
    orange_min_saturation: int = 110
    orange_min_value: int = 90
    # despeckling: 8-connected blobs of evidence with less marked ground area are removed
    min_blob_area: float = 0.004  # [m^2], e.g. a 6 x 6 cm glare spot


@dataclass(frozen=True, slots=True)
class MapParams:
    """The local map: a rolling grid in the odometry frame (:mod:`navigator.mapping.local_map`).

    ``size`` is the least side of the square window around the vehicle; it must hold the
    sensors' reach twice over (the look-ahead and the guard's reach, both ahead and behind),
    so that two cells sharing one storage slot are never both in view. The window has a
    power of two of cells (a slot is then a cell index's low bits): 256 x 6 cm = 15.36 m.
    """

    cell_size: float = 0.06  # [m] the evidence grid's cells (paper, section 3.4)
    size: float = 14.4  # [m] at least: 256 x 256 cells of 6 cm
    forget_distance: float = 3.0  # [m] driven since a cell was last observed: forgotten
    max_age: float = 20.0  # [s] forgotten after this in any case (moving things, drift)
    mark_distance: float = 10.0  # [m] driven since a trap mouth was marked: forgotten
    laser_reach: float = 5.0  # [m] returns this close to the laser are remembered
    ground_evidence: float = 0.3  # camera evidence at or above this (3 of 9 sub-cells) is a mark

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value > 0.0):
                msg = f"mapping.{f.name} must be finite and > 0, got {value!r}"
                raise ValueError(msg)
        if self.size < 12.0:
            msg = f"mapping.size must be >= 12 m (the sensors' reach both ways), got {self.size}"
            raise ValueError(msg)
        if self.size / self.cell_size > 4096:
            msg = f"mapping.size / cell_size must be <= 4096 cells, got {self.cells}"
            raise ValueError(msg)
        if self.ground_evidence > 1.0:
            msg = f"mapping.ground_evidence must lie in (0, 1], got {self.ground_evidence}"
            raise ValueError(msg)

    @property
    def cells(self) -> int:
        """Cells along each side of the window: the least power of two that covers ``size``."""
        least = math.ceil(self.size / self.cell_size - 1e-9)
        return 1 << max(0, least - 1).bit_length()


@dataclass(frozen=True, slots=True)
class GlobalMapParams:
    """The global map: a log-odds occupancy grid in the odometry frame (``mapping.global_map``).

    Probabilities, not log-odds, so that the file reads as what it means; the log-odds
    ``log(p / (1 - p))`` of each is what the update adds (Thrun, Burgard and Fox,
    *Probabilistic Robotics*, eq. 9.7). The clamp bounds are OctoMap's defaults (Hornung et
    al. 2013): a cell stays able to change its mind after being seen many times.
    """

    enabled: bool = True
    resolution: float = 0.10  # [m] cell side: the barrels' 0.3 m in three cells
    initial_size: float = 40.0  # [m] side of the square first laid about the start
    grow_step: float = 10.0  # [m] the grid grows by at least this on a side it must cover
    max_size: float = 500.0  # [m] it never grows beyond this on either side (drift)
    period: float = 0.25  # [s] updated at 4 Hz: the latest scan and camera grid
    publish_period: float = 1.0  # [s] /map (nav_msgs/OccupancyGrid) at 1 Hz
    hit_probability: float = 0.7  # p(occupied | a return in the cell)
    miss_probability: float = 0.4  # p(occupied | a beam through the cell)
    camera_mark_probability: float = 0.7  # p(occupied | camera evidence >= mapping.ground_evidence)
    camera_clear_probability: float = 0.4  # p(occupied | the cameras saw grass there)
    clamp_min_probability: float = 0.12
    clamp_max_probability: float = 0.97
    visit_radius: float = 0.40  # [m] cells this close to the axle's path are visited (half track)

    def __post_init__(self) -> None:
        _require_finite_positive_fields(self, "global_map")
        for name in ("hit_probability", "camera_mark_probability", "clamp_max_probability"):
            if not 0.5 < getattr(self, name) < 1.0:
                msg = f"global_map.{name} must lie in (0.5, 1), got {getattr(self, name)}"
                raise ValueError(msg)
        for name in ("miss_probability", "camera_clear_probability", "clamp_min_probability"):
            if not 0.0 < getattr(self, name) < 0.5:
                msg = f"global_map.{name} must lie in (0, 0.5), got {getattr(self, name)}"
                raise ValueError(msg)
        if not self.resolution <= self.initial_size <= self.max_size:
            msg = "global_map: need resolution <= initial_size <= max_size"
            raise ValueError(msg)
        if self.max_size / self.resolution > 20_000:
            cells = self.max_size / self.resolution
            msg = f"global_map.max_size / resolution must be <= 20000 cells a side, got {cells:g}"
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class PocketParams:
    """Dead-end pockets ahead, blocked before the vehicle drives in (``planning.pockets``).

    A grid of ``cell_size`` cells aligned with the direction of travel, from ``behind``
    to ``ahead`` of the axle and ``half_width`` to each side, is read from the local map
    and the latest scan; obstacles are grown by ``inflation`` (less than the vehicle's
    half width, so that every way the vehicle fits through stays open), camera marks by
    ``ground_inflation`` (a line stays a wall; a speck of noise stays a speck). A free cell
    whose shortest way to the grid's far end leads back ``min_backtrack`` farther than the
    vehicle's own is a pocket (docs/navigation.md, "Pockets").
    """

    enabled: bool = True
    period: float = 0.2  # [s] searched at 5 Hz; the pockets found hold in odom in between
    cell_size: float = 0.12  # [m] two map cells
    ahead: float = 8.0  # [m] the LMS-200's reach: a trap is seen whole from its approach
    behind: float = 2.0  # [m]
    half_width: float = 5.0  # [m]
    goal_band: float = 0.5  # [m] the far end's depth: the cells the ways lead to
    inflation: float = 0.40  # [m] obstacles grown by this (the vehicle: 0.475 m half width)
    ground_inflation: float = 0.12  # [m] paint grown by this: a wall, not a noise blob
    min_backtrack: float = 0.8  # [m] a pocket's way on leads back this much more than the vehicle's
    clear_radius: float = 1.0  # [m] no pocket this close to the axle (the vehicle's own cells)
    camera_evidence: float = 0.5  # camera marks (paint, potholes) this strong are walls

    def __post_init__(self) -> None:
        _require_finite_positive_fields(self, "pockets")
        if self.camera_evidence > 1.0:
            msg = f"pockets.camera_evidence must lie in (0, 1], got {self.camera_evidence}"
            raise ValueError(msg)
        if self.goal_band >= self.ahead:
            msg = f"pockets.goal_band must be < pockets.ahead ({self.ahead}), got {self.goal_band}"
            raise ValueError(msg)
        if (self.ahead + self.behind) * 2 * self.half_width / self.cell_size**2 > 250_000:
            msg = "pockets: the grid must have at most 250000 cells (ahead, behind, half_width)"
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class LeaderParams:
    """Follow the leader (paper, section 3.2): segmentation, target tracking, the controller.

    See :mod:`navigator.perception.laser_segments`, :mod:`navigator.perception.tracking`,
    :mod:`navigator.planning.leader` and docs/navigation.md, "Follow the leader".
    """

    # segmentation by the first derivative of range
    jump: float = 0.20  # [m] |r[i+1] - r[i]| above this between neighbour beams starts a segment
    # the target: a barrel-sized segment, acquired nearest straight ahead
    min_width: float = 0.15  # [m] segment chord accepted as the target
    max_width: float = 1.0
    acquire_range: float = 6.0  # [m] from base_link, for the first acquisition
    acquire_half_angle_deg: float = 30.0  # acquisition cone about straight ahead
    # the constant-velocity Kalman filter and its gate
    measurement_noise: float = 0.05  # [m] standard deviation of one centre measurement
    acceleration_noise: float = 1.0  # [m/s^2] standard deviation of the white acceleration
    gate_sigmas: float = 3.0  # Mahalanobis gate on the innovation ...
    gate_radius: float = 0.75  # [m] ... and never wider than this
    max_target_speed: float = 3.0  # [m/s] the velocity estimate is clamped to this
    lost_timeout: float = 1.0  # [s] without a gated measurement: the target is lost
    exclusion_margin: float = 0.15  # [m] around the target: not an obstacle for the guard
    # the controller
    follow_distance: float = 2.0  # [m] base_link to the target's centre
    turn_gain: float = 1.5  # [1/s] turning rate per radian of target bearing
    speed_gain: float = 1.0  # [1/s] speed per metre of distance beyond follow_distance
    max_speed: float = 2.0  # [m/s] (turning rates are capped by steering.max_turn_rate)

    def __post_init__(self) -> None:
        _require_finite_nonnegative_fields(self, "leader")
        positive = ("jump", "max_width", "measurement_noise", "gate_sigmas", "gate_radius")
        _require_above_zero(self, "leader", (*positive, "lost_timeout"))
        if self.min_width > self.max_width:
            msg = f"leader needs min_width <= max_width, got {self.min_width} > {self.max_width}"
            raise ValueError(msg)
        if self.acquire_half_angle_deg > 90.0:
            msg = f"leader.acquire_half_angle_deg must be <= 90, got {self.acquire_half_angle_deg}"
            raise ValueError(msg)


# The recovery steps :mod:`navigator.planning.recovery` implements, in their default order.
RECOVERY_STEPS = ("back_up", "mark_mouth", "turn", "go_on")


@dataclass(frozen=True, slots=True)
class RecoveryParams:
    """Progress monitor, recovery sequence, trap escape and direction of travel.

    See :mod:`navigator.planning.recovery` and docs/navigation.md, "Recovery", for what
    each number does and why its default.
    """

    enabled: bool = True  # False: the monitor never fires (the direction of travel is kept)
    sequence: tuple[str, ...] = RECOVERY_STEPS  # the steps run, in order, when it fires
    # the progress monitor (after Nav2's progress checker)
    progress_window: float = 4.0  # [s] a fifth of the judge's 20 s stuck window
    min_progress: float = 0.5  # [m] along the direction of travel within the window
    oscillation_flips: int = 4  # turn-rate sign flips within the window ...
    oscillation_min_turn_rate: float = 0.15  # [rad/s] ... of turns at least this fast ...
    oscillation_max_progress: float = 1.0  # [m] ... while progressing less than this
    max_cycle_gap: float = 0.5  # [s] a longer gap between cycles (not running) restarts it
    # the direction of travel and the path driven
    travel_distance: float = 3.0  # [m] its bearing is that of the last 3 m driven forwards
    trail_spacing: float = 0.05  # [m] between recorded positions
    trail_length: float = 10.0  # [m] of path driven kept for backing up
    back_angle_deg: float = 100.0  # bearings farther than this from it lead back
    # the sequence
    backup_distance: float = 1.0  # [m] reversed along the path driven
    backup_speed: float = 0.5  # [m/s]
    backup_lookahead: float = 0.6  # [m] pure pursuit on the path behind
    opening_passability: float = 0.3  # a sector is open at this eq. 2 passability or more
    turn_rate: float = 1.0  # [rad/s] most turning rate of the recovery's steps
    turn_gain: float = 2.0  # [1/s] turning rate per radian of heading error
    turn_tolerance_deg: float = 5.0  # TURN ends this close to the opening's bearing
    go_on_distance: float = 1.5  # [m]
    go_on_speed: float = 0.8  # [m/s]
    go_on_way_distance: float = 3.0  # [m] following the map's way on (a dead end's exit)
    phase_timeout: float = 2.0  # [s] past its expected duration, a step gives way to the next
    # after a recovery, near where it started: the planner drives, at most this fast
    careful_speed: float = 1.0  # [m/s]
    careful_distance: float = 5.0  # [m] from the stuck point
    # trap escape
    trap_radius: float = 3.0  # [m] recoveries starting this close are at one place
    mouth_attempt: int = 2  # from this attempt at one place on, its mouth is marked (once)
    mouth_setback: float = 1.5  # [m] along the path driven, before the stuck point
    mouth_band: float = 1.0  # [m] obstacles this far ahead of or behind the mouth bound it
    mouth_clearance: float = 0.3  # [m] the front stops this far behind the mouth
    max_mouth_width: float = 2.5  # [m]
    max_attempts: int = 3  # recoveries at one place; the next firing gives up

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool | tuple):
                continue
            if not (math.isfinite(value) and value > 0.0):
                msg = f"recovery.{f.name} must be finite and > 0, got {value!r}"
                raise ValueError(msg)
        unknown = [step for step in self.sequence if step not in RECOVERY_STEPS]
        if unknown or len(set(self.sequence)) != len(self.sequence):
            msg = (
                f"recovery.sequence must name distinct steps of {', '.join(RECOVERY_STEPS)}, "
                f"got {list(self.sequence)}"
            )
            raise ValueError(msg)
        bounds = {  # name: (lowest, highest) allowed, inclusive
            "oscillation_flips": (2, math.inf),
            "back_angle_deg": (90.0, 180.0),
            "opening_passability": (0.0, 1.0),
            "turn_tolerance_deg": (0.0, 45.0),
            "mouth_attempt": (1, self.max_attempts),
        }
        for name, (lowest, highest) in bounds.items():
            value = getattr(self, name)
            if not lowest <= value <= highest:
                msg = f"recovery.{name} must lie in [{lowest}, {highest}], got {value!r}"
                raise ValueError(msg)
        if self.trail_spacing >= self.backup_lookahead:
            msg = (
                f"recovery.trail_spacing must be < backup_lookahead ({self.backup_lookahead}), "
                f"got {self.trail_spacing}"
            )
            raise ValueError(msg)
        needed = max(self.backup_distance, self.mouth_setback) + self.backup_lookahead
        if self.trail_length < needed:
            msg = (
                f"recovery.trail_length must hold the back-up and its look-ahead (>= {needed:g} m)"
                f", got {self.trail_length}"
            )
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class LaserValidityParams:
    """Unknown is not free: what the laser's invalid beams and narrow scans cost.

    See :mod:`navigator.fusion.vfh` (the unknown sectors) and
    :mod:`navigator.planning.caps` (the speed caps); docs/navigation.md, "Unknown is not free".
    """

    # a sector with no valid reading (every beam NaN) or no beam at all counts as blocked
    # this far from the laser: beyond the stopping distance at top speed (1.75 m), so that
    # it slows and turns the vehicle away but never stops it on its own
    unknown_distance: float = 2.0  # [m], below vfh.look_ahead (else unknown would be free)
    min_valid_fraction: float = 0.5  # fewer of the scan's beams valid than this ...
    sparse_speed: float = 1.0  # [m/s] ... caps the speed here
    narrow_fov_speed: float = 1.0  # [m/s] cap for a scan narrower than the sector layout

    def __post_init__(self) -> None:
        _require_finite_nonnegative_fields(self, "laser_validity")
        _require_above_zero(self, "laser_validity", ("unknown_distance",))
        if self.min_valid_fraction > 1.0:
            msg = (
                f"laser_validity.min_valid_fraction must lie in [0, 1], "
                f"got {self.min_valid_fraction!r}"
            )
            raise ValueError(msg)


@dataclass(frozen=True, slots=True)
class ClearanceParams:
    """The side-clearance speed cap (:mod:`navigator.planning.clearance`).

    The deceleration is the motor controller's own limit, ``vehicle.max_wheel_accel`` at
    the rim (1.98 m/s^2); docs/navigation.md, "Side clearance", derives the rest.
    """

    # heading error bound while stopping: 11 deg gives <= 1.0 m/s at 0.05 m of clearance
    heading_error_deg: float = 11.0
    latency: float = 1.0 / 37.5  # [s] one navigation cycle before a stop is commanded
    # the swept body is sampled this often along the path and in heading: within 2.4 mm of
    # the continuous sweep (tests/planning/test_clearance.py)
    step: float = 0.01  # [m]
    angle_step_deg: float = 0.5

    def __post_init__(self) -> None:
        _require_finite_nonnegative_fields(self, "clearance")
        if not 0.0 < self.heading_error_deg < 90.0:
            msg = f"clearance.heading_error_deg must lie in (0, 90), got {self.heading_error_deg!r}"
            raise ValueError(msg)
        _require_above_zero(self, "clearance", ("step", "angle_step_deg"))


@dataclass(frozen=True, slots=True)
class CoverageParams:
    """Coverage mode (landmine search, issue #17): the detector, the rows, the row follower.

    See :mod:`navigator.planning.coverage` (the rows), :mod:`navigator.planning.sweep` (the
    driver) and docs/navigation.md, "Coverage". A course's ``field`` section gives the
    detector the simulator's judge scores with; ``navigator sim`` drives with those values.
    """

    detector_width: float = 1.0  # [m] swath, centred on the vehicle's x axis
    detector_offset: float = 0.5  # [m] ahead of the axle
    row_overlap: float = 0.03  # share of the swath neighbouring rows share (spacing 0.97 m)
    speed: float = 1.0  # [m/s] along the rows (the ideal time is area / (width x speed))
    transit_speed: float = 1.0  # [m/s] between rows
    turn_gain: float = 2.5  # [1/s] turning rate per radian of bearing error
    lookahead: float = 1.0  # [m] the row follower's carrot, ahead of the axle's projection
    along_clearance: float = 0.35  # [m] the detector's centre stops this short of a return
    across_clearance: float = 0.7  # [m] a row passing nearer a return is cut (body 0.475)
    axle_clearance: float = 1.3  # [m] turning on the spot: the rear corners clear by ~0.2 m
    cell_size: float = 0.25  # [m] cells of the obstacle memory (laser returns, odom frame)
    min_hits: int = 3  # returns in a cell before it is an obstacle (noise is never 3 alike)
    replan_period: float = 0.5  # [s] at most one replanning of the rows this often
    min_segment: float = 0.3  # [m] shorter pieces of a row are not driven
    arrive_tolerance: float = 0.15  # [m] the axle reached its target
    heading_tolerance_deg: float = 6.0  # turned to a row's heading
    give_up_time: float = 15.0  # [s] a target not reached in this long is given up

    def __post_init__(self) -> None:
        _require_finite_nonnegative_fields(self, "coverage")
        positive = ("detector_width", "speed", "transit_speed", "turn_gain", "lookahead")
        _require_above_zero(
            self, "coverage", (*positive, "cell_size", "arrive_tolerance", "give_up_time")
        )
        if self.row_overlap >= 1.0:
            msg = f"coverage.row_overlap must be < 1, got {self.row_overlap!r}"
            raise ValueError(msg)

    @property
    def row_spacing(self) -> float:
        """[m] between neighbouring rows' centre lines."""
        return self.detector_width * (1.0 - self.row_overlap)


@dataclass(frozen=True, slots=True)
class NavigatorConfig:
    """Every parameter of the stack, one section per concern."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    laser: LaserMount = field(default_factory=LaserMount)
    vfh: VfhParams = field(default_factory=VfhParams)
    passability: PassabilityParams = field(default_factory=PassabilityParams)
    steering: SteeringParams = field(default_factory=SteeringParams)
    vfh_planner: VfhPlannerParams = field(default_factory=VfhPlannerParams)
    vfh_plus_planner: VfhPlusPlannerParams = field(default_factory=VfhPlusPlannerParams)
    pid: PidParams = field(default_factory=PidParams)
    odometry: OdometryParams = field(default_factory=OdometryParams)
    caster: CasterParams = field(default_factory=CasterParams)
    cameras: CameraRigParams = field(default_factory=CameraRigParams)
    grid: GridParams = field(default_factory=GridParams)
    vision: VisionParams = field(default_factory=VisionParams)
    leader: LeaderParams = field(default_factory=LeaderParams)
    laser_validity: LaserValidityParams = field(default_factory=LaserValidityParams)
    clearance: ClearanceParams = field(default_factory=ClearanceParams)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)
    mapping: MapParams = field(default_factory=MapParams)
    pockets: PocketParams = field(default_factory=PocketParams)
    coverage: CoverageParams = field(default_factory=CoverageParams)
    global_map: GlobalMapParams = field(default_factory=GlobalMapParams)

    def __post_init__(self) -> None:
        # every number within its stated range, and the cross-field rules, when the file is
        # read (navigator.config_bounds; docs/configuration.md)
        check_config_bounds(self)
        if self.laser_validity.unknown_distance >= self.vfh.look_ahead:
            msg = (
                "laser_validity.unknown_distance must be < vfh.look_ahead "
                f"({self.vfh.look_ahead} m; beyond it unknown would count as free), "
                f"got {self.laser_validity.unknown_distance}"
            )
            raise ValueError(msg)
        top = self.vehicle.max_speed
        for name in ("backup_speed", "go_on_speed"):
            if getattr(self.recovery, name) > top:
                msg = f"recovery.{name} must be <= the vehicle's top speed {top:.2f} m/s"
                raise ValueError(msg)
        recovery = self.recovery
        trap_backup = recovery.mouth_setback + self.vehicle.axle_to_front + recovery.mouth_clearance
        if recovery.trail_length < trap_backup + recovery.backup_lookahead:
            msg = (
                f"recovery.trail_length must hold the trap back-up (mouth_setback + the "
                f"front + mouth_clearance + backup_lookahead = "
                f"{trap_backup + recovery.backup_lookahead:g} m), got {recovery.trail_length}"
            )
            raise ValueError(msg)
        reach = self.vfh.look_ahead + self.laser.x
        if self.mapping.size < 2.0 * reach:
            msg = (
                f"mapping.size must be >= twice the look-ahead from the axle "
                f"(2 x {reach:g} m: what the sensors reach, ahead and behind), "
                f"got {self.mapping.size}"
            )
            raise ValueError(msg)


# --- loading ---------------------------------------------------------------------------


def load_config(path: Path) -> NavigatorConfig:
    """Read a YAML file of overrides onto the defaults.

    Raises:
        ConfigError: the file is missing, is not YAML, names an unknown key, or gives a
            value of the wrong type; the message names the file and the line.
    """
    return load_overrides(path, NavigatorConfig(), CONFIG_BOUNDS)


def load_overrides(path: Path, default: T, bounds: Mapping[str, Bound] | None = None) -> T:
    """Read a YAML file of overrides onto ``default``, any (nested) frozen dataclass.

    Args:
        path: The YAML file.
        default: The values the file overrides.
        bounds: The bound of each number by its dotted path (``vehicle.track``), checked
            as each value is read so that the message names its line; None: only the
            parameter sets' own checks.

    Raises:
        ConfigError: as :func:`load_config`.
    """
    # kept out of the pure core's import graph (module docstring): it imports PyYAML
    from navigator.yaml_input import YamlInputError, compose_yaml, new_constructor  # noqa: PLC0415

    try:
        # An empty file is valid: no overrides.
        text = read_input_text(path, "config file (YAML)", allow_empty=True)
    except InputFileError as error:
        raise ConfigError(str(error)) from None
    try:
        node = compose_yaml(text)
    except YamlInputError as error:
        msg = f"{error.where(path)}: {error.detail}"
        raise ConfigError(msg) from None
    if node is None:
        return default
    return _build_from_node(default, node, path, "", _Context(new_constructor(), bounds))


@dataclass(frozen=True, slots=True)
class _Context:
    """What every level of one file's walk shares."""

    constructor: yaml.SafeLoader
    bounds: Mapping[str, Bound] | None


def _build_from_node(default: T, node: yaml.Node, path: Path, prefix: str, context: _Context) -> T:
    """``default`` with the entries of the mapping ``node`` replaced (recursively)."""
    import yaml  # noqa: PLC0415 -- see load_config

    from navigator.yaml_input import (  # noqa: PLC0415 -- as yaml
        YamlInputError,
        construct_yaml,
        plain_number,
    )

    line = node.start_mark.line + 1
    section = prefix.rstrip(".") or "top level"
    if not isinstance(node, yaml.MappingNode):
        msg = f"{path}:{line}: {section} must be a mapping of keys to values"
        raise ConfigError(msg)
    hints = typing.get_type_hints(type(default))
    known = [f.name for f in dataclasses.fields(default)]  # type: ignore[arg-type]
    values: dict[str, Any] = {}
    for key_node, value_node in node.value:
        key = str(key_node.value)
        key_line = key_node.start_mark.line + 1
        if key not in known:
            suggestion = did_you_mean(key, known)
            hint = f" ({suggestion})" if suggestion else ""
            msg = f"{path}:{key_line}: unknown key '{prefix}{key}' in {section}{hint}"
            raise ConfigError(msg)
        if key in values:
            msg = f"{path}:{key_line}: key '{prefix}{key}' given twice"
            raise ConfigError(msg)
        current = getattr(default, key)
        if dataclasses.is_dataclass(current):
            values[key] = _build_from_node(current, value_node, path, f"{prefix}{key}.", context)
            continue
        try:
            raw = construct_yaml(value_node, context.constructor)
            if hints[key] is float or hints[key] == float | None:  # an unquoted 1e3 too
                raw = plain_number(value_node, raw)
        except YamlInputError as error:
            msg = f"{path}:{error.line}: '{prefix}{key}': {error.detail}"
            raise ConfigError(msg) from None
        values[key] = _coerce(raw, hints[key], f"{path}:{key_line}: '{prefix}{key}'")
        if context.bounds is not None:
            try:
                check_value(values[key], f"{prefix}{key}", context.bounds)
            except ValueError as error:
                msg = f"{path}:{key_line}: {error}"
                raise ConfigError(msg) from None
    try:
        return dataclasses.replace(default, **values)  # type: ignore[type-var]
    except (ValueError, ArithmeticError) as error:  # a parameter set's own check
        where = _line_named(node, prefix, str(error))
        msg = f"{path}:{where or line}: {section}: {error}"
        raise ConfigError(msg) from error


def _line_named(node: yaml.Node, prefix: str, message: str) -> int | None:
    """The line of the first key of ``node`` (a mapping at ``prefix``) that ``message`` names.

    A check across sections (``NavigatorConfig.__post_init__``) names its fields by their
    dotted paths (``recovery.backup_speed``); the file's line of that key is where to look.
    """
    import yaml  # noqa: PLC0415 -- see load_config

    found: list[tuple[int, int]] = []  # (position in the message, line)

    def visit(mapping: yaml.Node, dotted: str) -> None:
        if not isinstance(mapping, yaml.MappingNode):
            return
        for key_node, value_node in mapping.value:
            name = f"{dotted}{key_node.value}"
            at = message.find(name)
            if at >= 0 and not isinstance(value_node, yaml.MappingNode):
                found.append((at, key_node.start_mark.line + 1))
            visit(value_node, f"{name}.")

    visit(node, prefix)
    return min(found)[1] if found else None


def _coerce_float(raw: object, where: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        msg = f"{where} must be a number, got {shown(raw)}"
        raise ConfigError(msg)
    try:
        number = float(raw)
    except OverflowError:  # an integer of hundreds of digits
        number = math.inf
    if not math.isfinite(number):
        what = repr(raw) if isinstance(raw, float) else "an integer beyond any float"
        msg = f"{where} must be finite, got {what}"
        raise ConfigError(msg)
    return number


def _coerce_int(raw: object, where: str) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int):
        msg = f"{where} must be a whole number, got {shown(raw)}"
        raise ConfigError(msg)
    return raw


def _coerce_bool(raw: object, where: str) -> bool:
    if not isinstance(raw, bool):
        msg = f"{where} must be true or false, got {shown(raw)}"
        raise ConfigError(msg)
    return raw


def _coerce_str(raw: object, where: str) -> str:
    if not isinstance(raw, str):
        msg = f"{where} must be a string, got {shown(raw)}"
        raise ConfigError(msg)
    return raw


_SCALARS: dict[object, Callable[[object, str], object]] = {
    float: _coerce_float,
    int: _coerce_int,
    bool: _coerce_bool,
    str: _coerce_str,
}


def _coerce(raw: object, wanted: object, where: str) -> object:
    origin = typing.get_origin(wanted)
    if origin is types.UnionType or origin is typing.Union:
        options = typing.get_args(wanted)
        if raw is None and type(None) in options:
            return None
        wanted = next(o for o in options if o is not type(None))
        origin = typing.get_origin(wanted)
    scalar = _SCALARS.get(wanted)
    if scalar is not None:
        return scalar(raw, where)
    if origin is tuple:
        if not isinstance(raw, list):
            msg = f"{where} must be a list, got {shown(raw)}"
            raise ConfigError(msg)
        item_type = typing.get_args(wanted)[0]
        return tuple(_coerce(item, item_type, f"{where}[{i}]") for i, item in enumerate(raw))
    msg = f"{where}: unsupported parameter type {wanted!r}"
    raise ConfigError(msg)


# --- overrides on the command line (``--set section.field=value``) ----------------------


def field_type(config: NavigatorConfig, dotted: str, where: str) -> object:
    """The declared type of the field at ``dotted`` (``passability.edge_scale``).

    Raises:
        ConfigError: a part of the path names no field (the message names the nearest one),
            or the path ends at a section rather than a parameter.
    """
    node: object = config
    wanted: object = type(config)
    done = ""
    for part in dotted.split("."):
        if not dataclasses.is_dataclass(node):
            msg = f"{where}: '{done.rstrip('.')}' is a parameter, not a section"
            raise ConfigError(msg)
        known = [f.name for f in dataclasses.fields(node)]
        if part not in known:
            suggestion = did_you_mean(done + part, [done + name for name in known])
            hint = f" ({suggestion})" if suggestion else ""
            section = done.rstrip(".") or "top level"
            msg = f"{where}: unknown key '{done}{part}' in {section}{hint}"
            raise ConfigError(msg)
        wanted = typing.get_type_hints(type(node))[part]
        node = getattr(node, part)
        done += f"{part}."
    if dataclasses.is_dataclass(node):
        msg = f"{where}: '{dotted}' is a section; name one of its fields"
        raise ConfigError(msg)
    return wanted


def config_with_value(
    config: NavigatorConfig, dotted: str, value: object, where: str
) -> NavigatorConfig:
    """``config`` with the field at ``dotted`` set to ``value`` (coerced to its type).

    The value goes through the same type checks as a config file's, and every parameter
    set's own checks (``__post_init__``) run again on the result.

    Raises:
        ConfigError: an unknown field, a value of the wrong type, or a check that fails;
            the message starts with ``where``.
    """
    wanted = field_type(config, dotted, where)
    coerced = _coerce(value, wanted, f"{where}: '{dotted}'")
    parts = dotted.split(".")

    def replaced(node: T, depth: int) -> T:
        name = parts[depth]
        inner = coerced if depth == len(parts) - 1 else replaced(getattr(node, name), depth + 1)
        return dataclasses.replace(node, **{name: inner})  # type: ignore[type-var]

    try:
        check_value(coerced, dotted, CONFIG_BOUNDS)
        result = replaced(config, 0)
    except (ValueError, ArithmeticError) as error:  # a bound or a parameter set's own check
        msg = f"{where}: {error}"
        raise ConfigError(msg) from error
    assert isinstance(result, NavigatorConfig)
    return result


def config_with_overrides(config: NavigatorConfig, overrides: str) -> NavigatorConfig:
    """``config`` with ``overrides`` applied: ``field=value`` pairs separated by commas.

    ``field`` is a dotted path (``passability.edge_scale``); ``value`` is read as a YAML
    scalar or flow list (``0.5``, ``3``, ``true``, ``[1, 2]``: no commas outside brackets)
    and checked as a config file's value is.

    Raises:
        ConfigError: a malformed pair, an unknown field, a bad value; the message names the
            ``--set`` text.
    """
    from navigator.yaml_input import YamlInputError, load_yaml  # noqa: PLC0415 -- see load_config

    where = f"--set {overrides}"
    result = config
    for pair in _split_top_level(overrides):
        name, equals, text = pair.partition("=")
        if not equals or not name.strip() or not text.strip():
            msg = f"{where}: '{pair}' is not field=value (e.g. passability.edge_scale=0.5)"
            raise ConfigError(msg)
        try:
            value = load_yaml(text)
        except YamlInputError as error:
            msg = f"{where}: '{text.strip()}' is not a value: {error.detail}"
            raise ConfigError(msg) from None
        result = config_with_value(result, name.strip(), value, where)
    return result


def _split_top_level(text: str) -> list[str]:
    """``text`` split at the commas outside brackets."""
    parts: list[str] = []
    depth = 0
    current = ""
    for char in text:
        depth += {"[": 1, "]": -1}.get(char, 0)
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    parts.append(current)
    return parts


def yaml_text_from_values(values: Mapping[str, object]) -> str:
    """A config file (YAML) that sets the dotted fields of ``values``; ``load_config`` reads it."""
    import yaml  # noqa: PLC0415 -- see load_config

    nested: dict[str, Any] = {}
    for dotted, value in sorted(values.items()):
        *sections, name = dotted.split(".")
        node = nested
        for section in sections:
            node = node.setdefault(section, {})
        node[name] = list(value) if isinstance(value, tuple) else value
    return str(yaml.safe_dump(nested, sort_keys=True))
