"""The local map: motion-compensated history, forgetting, the rolling window."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.config import MapParams
from navigator.geometry.frames import base_from_world, world_from_base
from navigator.mapping.local_map import LocalMap
from navigator.planning.guard import GuardParams
from navigator.types import EvidenceGrid, GridGeometry, Pose2D

# The vision grid's geometry: 90 x 168 cells of 6 cm, x in [0, 5.4], y in [-5.04, 5.04].
GEOMETRY = GridGeometry(rows=90, cols=168, cell_size=0.06, x_max=5.40, y_max=5.04)
HALF_DIAGONAL = 0.03 * math.sqrt(2.0) + 1e-9  # [m] of a 6 cm cell


def grid_with_mark(x: float, y: float, near: float = 0.85) -> EvidenceGrid:
    """A camera grid (base_link) that saw everything beyond ``near`` and one marked cell."""
    evidence = np.zeros(GEOMETRY.shape, np.float32)
    cell = GEOMETRY.cell_of(x, y)
    assert cell is not None
    evidence[cell] = 1.0
    xs, _ = GEOMETRY.cell_centres()
    seen = xs >= near
    return EvidenceGrid(GEOMETRY, evidence, seen.astype(np.float32), seen)


def arc_pose(length: float, radius: float) -> Pose2D:
    """Pose after driving ``length`` along a left arc of ``radius`` from the origin."""
    theta = length / radius
    return Pose2D(radius * math.sin(theta), radius * (1.0 - math.cos(theta)), theta)


def ground_marks_odom(local: LocalMap, pose: Pose2D, travelled: float) -> np.ndarray:
    points = local.ground_points(pose, 6.0, travelled, travelled)
    return world_from_base(pose, points)


def test_a_pothole_seen_3_m_ahead_stays_put_after_3_m_of_arc() -> None:
    """Seen once at (3.03, 0.21) ahead, then 3 m along an 8 m-radius arc, never seen again.

    The map must still hold it at its odometry position within one cell: seen from the
    origin, the map's cells line up with the grid's, so the one map cell is the grid cell.
    """
    local = LocalMap(MapParams(forget_distance=3.5))
    local.add_grid(grid_with_mark(3.03, 0.21), Pose2D(), stamp=0.0, travelled=0.0)
    # drive 3 m along the arc; the cameras now see nothing (as if blind: no more writes)
    pose = arc_pose(3.0, 8.0)
    marks = ground_marks_odom(local, pose, travelled=3.0)
    assert marks.shape == (1, 2)
    assert math.dist(marks[0], (3.03, 0.21)) <= HALF_DIAGONAL
    # 3 m on, it is just behind the axle; 2.5 m on, it is 0.42 m ahead of it, between the
    # axle and the cameras' near edge, and the base_link grid read from the map shows it
    pose = arc_pose(2.5, 8.0)
    expected = base_from_world(pose, np.array([3.03, 0.21]))
    assert 0.3 < expected[0] < 0.85
    grid = local.base_grid(GEOMETRY, pose, 2.5, 2.5)
    assert float(grid.evidence.max()) == 1.0
    row, col = np.unravel_index(int(np.argmax(grid.evidence)), GEOMETRY.shape)
    xs, ys = GEOMETRY.cell_centres()
    assert math.dist((xs[row, col], ys[row, col]), expected) <= 0.09  # two quantisations


def test_the_pothole_is_written_where_it_was_seen_not_where_the_vehicle_is_now() -> None:
    """Motion compensation: a grid seen at pose A is placed through A, whatever comes after."""
    local = LocalMap()
    seen_from = Pose2D(10.0, -4.0, math.radians(30.0))
    local.add_grid(grid_with_mark(2.01, -0.51), seen_from, stamp=1.0, travelled=5.0)
    marks = ground_marks_odom(local, Pose2D(11.0, -3.5, math.radians(35.0)), travelled=6.0)
    truth = world_from_base(seen_from, np.array([2.01, -0.51]))  # the grid cell's centre
    # A rotated 6 cm cell holds one or two map cell centres, each inside it: within half
    # its diagonal of its centre.
    assert 1 <= marks.shape[0] <= 2
    assert all(math.dist(mark, truth) <= HALF_DIAGONAL for mark in marks)


def test_forgotten_after_forget_distance_but_not_before() -> None:
    local = LocalMap(MapParams(forget_distance=3.0))
    local.add_grid(grid_with_mark(2.01, 0.03), Pose2D(), 0.0, 0.0)
    local.add_returns(np.array([[1.5, 1.0]]), 0.0, 0.0)
    assert local.counts().ground == 1
    assert local.obstacle_points(Pose2D(), 6.0, 1.0, 3.0).shape == (1, 2)  # exactly 3 m: kept
    assert local.ground_points(Pose2D(), 6.0, 1.0, 3.01).shape == (0, 2)
    assert local.obstacle_points(Pose2D(), 6.0, 1.0, 3.01).shape == (0, 2)


def test_forgotten_after_max_age_even_standing_still() -> None:
    local = LocalMap(MapParams(max_age=20.0))
    local.add_returns(np.array([[1.5, 1.0]]), 0.0, 0.0)
    assert local.obstacle_points(Pose2D(), 6.0, 20.0, 0.0).shape == (1, 2)
    assert local.obstacle_points(Pose2D(), 6.0, 20.5, 0.0).shape == (0, 2)


def test_turning_on_the_spot_keeps_walls() -> None:
    """Forgetting is by distance: a stopped vehicle turning for 10 s keeps what it saw."""
    local = LocalMap()
    local.add_returns(np.array([[2.0, 0.0], [2.0, 1.0]]), 0.0, 0.0)
    pose = Pose2D(0.0, 0.0, math.pi)  # turned around, no distance driven
    points = local.obstacle_points(pose, 6.0, 10.0, 0.0)
    assert points.shape == (2, 2)
    # behind it now: x = -2 in base_link
    assert np.allclose(np.sort(points[:, 0]), [-2.0, -2.0])


def test_a_new_observation_replaces_the_old_one() -> None:
    """Seeing grass where paint was remembered clears it (the latest view wins)."""
    local = LocalMap()
    local.add_grid(grid_with_mark(2.01, 0.03), Pose2D(), 0.0, 0.0)
    clean = grid_with_mark(4.05, 3.03)  # sees the same ground, now with no mark at (2, 0)
    local.add_grid(clean, Pose2D(), 0.1, 0.1)
    marks = ground_marks_odom(local, Pose2D(), 0.1)
    assert marks.shape == (1, 2)
    assert math.dist(marks[0], (4.05, 3.03)) <= HALF_DIAGONAL


def test_unseen_cells_are_not_reported_seen() -> None:
    """Unknown is not free: the base grid's seen is False where nothing was observed."""
    local = LocalMap()
    local.add_grid(grid_with_mark(2.0, 0.0, near=1.5), Pose2D(), 0.0, 0.0)
    grid = local.base_grid(GEOMETRY, Pose2D(), 0.0, 0.0)
    xs, _ = GEOMETRY.cell_centres()
    assert not grid.seen[xs < 1.44].any()
    assert grid.seen[xs > 1.56].all()


def test_the_rolling_window_keeps_cells_in_reach_and_drops_the_far_behind() -> None:
    """The window is 14.4 m: after driving 7 m on, a return 2 m ahead of the start (now
    5 m behind) is still there, and one slot's old cell gives way to a new cell 14.4 m on.
    """
    params = MapParams(forget_distance=100.0, max_age=1000.0)
    local = LocalMap(params)
    local.add_returns(np.array([[2.01, 0.01]]), 0.0, 0.0)
    pose = Pose2D(7.0, 0.0, 0.0)
    kept = local.obstacle_points(pose, 6.0, 1.0, 7.0)
    assert np.allclose(kept, [[2.01 - 7.0, 0.01]])
    # a return in the cell exactly one window (240 cells) further on takes over the slot
    local.add_returns(np.array([[2.01 + params.cells * params.cell_size, 0.01]]), 2.0, 14.0)
    far = Pose2D(14.0, 0.0, 0.0)
    assert local.obstacle_points(far, 6.0, 2.0, 14.0).shape == (1, 2)
    assert local.obstacle_points(pose, 6.0, 2.0, 14.0).shape == (0, 2)  # the old one is gone


def test_marks_form_an_unbroken_line_and_outlast_ordinary_forgetting() -> None:
    local = LocalMap(MapParams(forget_distance=3.0, mark_distance=10.0))
    count = local.mark_segment((2.0, -1.0), (2.0, 1.0), 0.0)
    assert 33 <= count <= 35  # 2 m of 6 cm cells: 34 (give or take the end cells)
    points = local.obstacle_points(Pose2D(), 6.0, 0.0, 5.0)  # 5 m driven: marks still there
    assert points.shape[0] == count
    ys = np.sort(points[:, 1])
    assert np.max(np.diff(ys)) <= 0.06 + 1e-9  # no gap
    assert local.obstacle_points(Pose2D(), 6.0, 0.0, 10.5).shape == (0, 2)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-50.0, 50.0),
    st.floats(-50.0, 50.0),
    st.floats(-math.pi, math.pi),
    st.floats(1.0, 5.0),
    st.floats(-4.0, 4.0),
)
def test_a_return_reads_back_at_its_place_from_any_pose(
    x: float, y: float, yaw: float, ahead: float, left: float
) -> None:
    """Property: a return written in odom reads back in base_link as base_from_world says."""
    local = LocalMap()
    pose = Pose2D(x, y, yaw)
    point = world_from_base(pose, np.array([ahead, left]))
    local.add_returns(point.reshape(1, 2), 0.0, 0.0)
    read = local.obstacle_points(pose, 6.5, 0.0, 0.0)  # reach: hypot(5, 4) = 6.4 m at most
    assert read.shape == (1, 2)
    assert np.allclose(read[0], [ahead, left], atol=1e-9)


def test_params_out_of_range_are_refused() -> None:
    with pytest.raises(ValueError, match=r"mapping\.size must be >= 12"):
        MapParams(size=10.0)
    with pytest.raises(ValueError, match=r"mapping\.forget_distance must be finite and > 0"):
        MapParams(forget_distance=-1.0)
    with pytest.raises(ValueError, match=r"mapping\.ground_evidence must lie in"):
        MapParams(ground_evidence=1.5)


def test_sector_pod_equals_the_vision_histogram_of_the_resampled_grid() -> None:
    """The per-cycle POD read straight from the map is grid_pod of base_grid, exactly."""
    from navigator.config import NavigatorConfig  # noqa: PLC0415
    from navigator.fusion.grid_vfh import grid_pod, grid_sector_table  # noqa: PLC0415
    from navigator.fusion.vfh import sector_layout  # noqa: PLC0415

    config = NavigatorConfig()
    table = grid_sector_table(GEOMETRY, sector_layout(config.vfh), config.laser, config.vfh)
    rng = np.random.default_rng(3)
    local = LocalMap()
    evidence = (rng.integers(0, 10, GEOMETRY.shape) / 9.0).astype(np.float32)
    seen = rng.random(GEOMETRY.shape) < 0.7
    local.add_grid(
        EvidenceGrid(GEOMETRY, evidence, seen.astype(np.float32), seen), Pose2D(), 0.0, 0.0
    )
    local.add_returns(rng.uniform(-1.0, 5.0, (40, 2)), 0.0, 0.0)
    pose = Pose2D(0.7, -0.3, math.radians(12.0))
    expected = grid_pod(local.base_grid(GEOMETRY, pose, 0.1, 0.8), table)
    assert np.array_equal(local.sector_pod(table, pose, 0.1, 0.8), expected)
    assert expected.max() > 0.5  # the test sees something


def test_wide_patches_are_told_from_lines() -> None:
    """A 0.6 m pothole fills the 5 x 5 cells about its inner cells; a 7.6 cm line (here 2
    cells wide, its most) fills at most 2 x 5 = 10 of them, below 16."""
    local = LocalMap()
    evidence = np.zeros(GEOMETRY.shape, np.float32)
    xs, ys = GEOMETRY.cell_centres()
    evidence[np.hypot(xs - 3.0, ys - 1.0) <= 0.3] = 1.0  # the pothole
    evidence[(np.abs(ys + 1.5) <= 0.06) & (xs > 1.0)] = 1.0  # a line 2 cells wide
    seen = np.ones(GEOMETRY.shape, np.bool_)
    local.add_grid(EvidenceGrid(GEOMETRY, evidence, seen.astype(np.float32), seen), Pose2D(), 0, 0)
    every = local.ground_points(Pose2D(), 6.0, 0.0, 0.0)
    wide = local.ground_points(Pose2D(), 6.0, 0.0, 0.0, 0.5, 16)
    assert np.any(np.abs(every[:, 1] + 1.5) < 0.1)  # the line is a mark
    assert not np.any(np.abs(wide[:, 1] + 1.5) < 0.1)  # but not a wide one
    inner = np.hypot(wide[:, 0] - 3.0, wide[:, 1] - 1.0)
    assert wide.shape[0] > 40
    assert np.all(inner <= 0.3)
    assert np.any(inner <= 0.1)  # the pothole's middle is wide


def test_the_casters_marks_take_in_the_rim_that_the_wide_test_leaves_out() -> None:
    """The judge ends a run with the caster anywhere inside the 0.30 m disc, so the caster
    must keep off every cell of it that the drive wheels keep off. The wide test (16 of
    25) drops the rim: a cell at 0.27 m on an axis has 14 of the 25 cells about it inside
    (columns at 0.15 and 0.21 m: 5 each; at 0.27 m: 4; at 0.33 and 0.39 m: none), so the
    wide cells alone leave a ring, which the caster met on generated autonomous seeds 13,
    90 and 181. Every mark in the 5 x 5 block of a wide cell is the whole disc; a line
    (2 cells wide: 10 of 25 at most) has no wide cell and stays out."""
    local = LocalMap()
    evidence = np.zeros(GEOMETRY.shape, np.float32)
    xs, ys = GEOMETRY.cell_centres()
    centre = (3.0, 1.0)
    disc = np.hypot(xs - centre[0], ys - centre[1]) <= 0.3
    evidence[disc] = 1.0
    evidence[(np.abs(ys + 1.5) <= 0.06) & (xs > 1.0)] = 1.0
    seen = np.ones(GEOMETRY.shape, np.bool_)
    local.add_grid(EvidenceGrid(GEOMETRY, evidence, seen.astype(np.float32), seen), Pose2D(), 0, 0)
    guard = GuardParams()
    paint = guard.wheel_mark_evidence
    points, _, neighbours, by_wide = local.ground_marks(
        Pose2D(), 6.0, 0.0, 0.0, paint, paint, guard.caster_neighbours
    )

    def cells(marks: np.ndarray) -> set[tuple[float, float]]:
        return {(round(x, 2), round(y, 2)) for x, y in marks}

    pothole = {(round(x, 2), round(y, 2)) for x, y in zip(xs[disc], ys[disc], strict=True)}
    wide = cells(points[neighbours >= guard.caster_neighbours])
    assert wide < pothole
    assert (3.27, 0.99) in pothole - wide  # the rim cell on the +x axis
    assert cells(points[by_wide]) == pothole


def test_blocked_cells_flag_returns_marks_and_paint_in_a_rotated_frame() -> None:
    local = LocalMap()
    # A return at the centre of its 6 cm map cell, so that the 2 x 2 samples of a 12 cm
    # grid cell (at 1/4 and 3/4 of its side) land in it: (0.99, 0.51) is cell (16, 8).
    local.add_returns(np.array([[0.99, 0.51]]), 0.0, 0.0)
    # A frame at (2, 0) facing +y: u = y, v = 2 - x (to the left of +y is -x).
    frame = Pose2D(2.0, 0.0, math.pi / 2)
    blocked = local.blocked_cells(frame, (20, 20), 0.12, 0.5, 0.0, 0.0)
    # u = 0.51 -> row 4 (0.48..0.60); v = 1.01 -> col 8 (0.96..1.08): an obstacle, alone.
    assert blocked[4, 8] == 1
    assert np.count_nonzero(blocked) == 1
    # Paint: a camera mark 3 m ahead of the vehicle at the origin, in the map cell at
    # x in [3.0, 3.06), y in [0, 0.06) (or its neighbour: the grid and the map both have
    # 6 cm cells). From (2, 1) facing -y: u = 1 - y in (0.94, 1.0], v = x - 2 in [1.0,
    # 1.06): rows 7 or 8, col 8; flagged as paint, not as an obstacle.
    local.add_grid(grid_with_mark(3.0, 0.0), Pose2D(), 0.0, 0.0)
    paint = local.blocked_cells(Pose2D(2.0, 1.0, -math.pi / 2), (20, 20), 0.12, 0.5, 0.0, 0.0)
    rows, cols = np.nonzero(paint)
    assert set(rows) <= {7, 8}
    assert set(cols) == {8}
    assert (paint[rows, cols] == 2).all()
    # A trap mouth marked from (0.5, -0.5) to (0.5, 0.5), seen from (0, -1) facing +x:
    # u = 0.5 -> row 4, v = y + 1 in [0.5, 1.5] -> cols 4..12, obstacles.
    local.mark_segment((0.5, -0.5), (0.5, 0.5), 0.0)
    marks = local.blocked_cells(Pose2D(0.0, -1.0, 0.0), (20, 20), 0.12, 0.5, 0.0, 0.0)
    assert (marks[4, 5:12] & 1).all()
