"""The local map: a rolling grid in the odometry frame with motion-compensated history.

The cameras see the ground from 0.85 m ahead of the axle to about 6 m; the laser sees the
half-plane ahead of itself. Whatever they saw leaves their view as the vehicle drives on,
while it is still ahead of the wheels or beside the body: a pothole passes under the
cameras' near edge 0.85 m before the drive wheels reach it, a barrel being passed leaves
the laser's view while the body's rear corner can still swing into it. The paper's evidence
grid has no history (its section 6 names "evidence with history" as future work); this map
is that history.

**Cells.** Square cells of ``cell_size`` (6 cm, the evidence grid's) in the odometry frame:
cell ``(i, j)`` covers ``[i c, (i + 1) c) x [j c, (j + 1) c)``. The map holds a window of
``cells x cells`` of them, stored *toroidally*: cell ``(i, j)`` lives in slot
``(i mod n, j mod n)`` and the slot remembers which cell it holds (its key), so that moving
the window costs nothing. A slot whose key is another cell's is empty for every cell but
that one; a write into a slot takes it over. With the window at least twice the sensors'
reach (14.4 m by default, for a 5 m look-ahead and 4 m of guard reach, any two cells in one
slot are ``n c`` apart, farther than anything the vehicle can sense or reach at once.

Each cell keeps, separately for each source, *when* it was last observed, as both the
odometry path length (``travelled``, the clock of forgetting) and the time:

* **camera**: the evidence of the latest camera grid that saw the cell (``EvidenceGrid``:
  fraction of the cell seen as line or obstacle), and that it was seen. A new observation
  replaces the old one: seeing grass where paint was remembered clears it.
* **laser**: the latest return in the cell, at its exact position (not the cell centre, so
  that the guard's 5 cm margin is not eaten by quantisation).
* **mark**: a cell marked blocked by the recovery's trap escape (the mouth of a trap).

A cell's camera or laser observation is forgotten once the vehicle has driven
``forget_distance`` since, or after ``max_age`` seconds in any case (moving things, drift);
marks after ``mark_distance``. Forgetting by distance, not time, keeps a dead end's walls in
memory while a stopped vehicle turns on the spot.

**Motion compensation.** Every observation is written at the pose the vehicle had when the
sensor sampled it (the caller passes that pose; the manager interpolates its odometry
history to the sample's stamp), so a camera grid that arrives 60 ms late is placed where it
was seen, not 15 cm further on.

**Reads.** All reads are given the vehicle's pose now:

* :meth:`LocalMap.base_grid` resamples the map into an :class:`EvidenceGrid` in
  ``base_link`` (the vision grid's geometry), from which the planner's vision histogram is
  computed by the paper's precomputed POD masks (section 3.5): evidence is the camera's,
  and 1 in cells with a remembered laser return or a mark; seen is "seen by a camera, or
  holding a return or mark".
* :meth:`LocalMap.obstacle_points` gives the remembered laser returns and marks, in
  ``base_link``, for the footprint guard's body check.
* :meth:`LocalMap.ground_points` gives the centres of cells whose remembered camera
  evidence is at least ``ground_evidence`` (paint, potholes, low debris: the cameras cannot
  tell them apart), for the guard's wheel and body checks.

The map is the only state here; every kernel is a plain loop compiled with numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from navigator.config import MapParams
from navigator.jit import compiled
from navigator.types import (
    BoolArray,
    EvidenceGrid,
    Float32Array,
    FloatArray,
    GridGeometry,
    IntArray,
    Pose2D,
    UInt8Array,
)

# A slot's key packs the cell's two indices, shifted to non-negative, into one int64
# (+-1006 km at 6 cm); _EMPTY is no cell's key.
_KEY_OFFSET = 1 << 24
_EMPTY = -1
# The fields of a slot's state (one float64 array, so that a kernel gets two arrays, not
# nine): when each source last observed the cell, as path length [m] and time [s]; the
# camera's evidence; the laser return's exact position.
SEEN_PATH, SEEN_STAMP, HIT_PATH, HIT_STAMP, MARK_PATH, EVIDENCE, HIT_X, HIT_Y = range(8)
_FIELDS = 8
# The flags of LocalMap.blocked_cells.
OBSTACLE = 1  # a remembered laser return or trap-mouth mark
GROUND = 2  # remembered camera evidence: paint, a pothole, low debris


class SectorCells(Protocol):
    """The cells of each sector on a base_link grid (``fusion.grid_vfh.GridSectorTable``).

    The cells of sector k are the flat indices ``indices[offsets[k]:offsets[k] +
    counts[k]]`` of ``geometry``; ``masked`` holds eq. 1 at evidence 1 for each of them.
    """

    @property
    def geometry(self) -> GridGeometry:
        """The grid the cells are on."""
        ...

    @property
    def indices(self) -> IntArray:
        """Flat cell indices, sector after sector."""
        ...

    @property
    def offsets(self) -> IntArray:
        """Where each sector's cells start in ``indices``."""
        ...

    @property
    def counts(self) -> IntArray:
        """How many cells each sector has."""
        ...

    @property
    def masked(self) -> FloatArray:
        """Eq. 1 at evidence 1, per entry of ``indices``."""
        ...


@dataclass(frozen=True, slots=True)
class MapCounts:
    """How many cells the map remembers now, per source (for logs and tests)."""

    seen: int  # cells a camera saw (within the forgetting limits)
    ground: int  # of those, cells with evidence >= ground_evidence
    returns: int  # cells holding a laser return
    marks: int  # cells marked blocked


class LocalMap:
    """The rolling local map in the odometry frame (module docstring)."""

    def __init__(self, params: MapParams | None = None) -> None:
        self.params = params if params is not None else MapParams()
        n = self.params.cells
        self._keys = np.full((n, n), _EMPTY, dtype=np.int64)
        self._state = np.zeros((n, n, _FIELDS))
        self.travelled = 0.0  # [m] the path length of the latest write or read
        self.stamp = -math.inf  # [s] the time of the latest write or read
        # the sector table last read through, and its (cell, sector, mask) in cell order
        self._pairs: tuple[SectorCells, FloatArray, IntArray, FloatArray] | None = None
        self._load_kernels()

    def _load_kernels(self) -> None:
        """Compile (or load from numba's cache) every kernel now, not in the first cycle."""
        geometry = GridGeometry(1, 1, self.params.cell_size, 0.03, 0.03)
        zeros = np.zeros((1, 1), np.float32)
        grid = EvidenceGrid(geometry, zeros, zeros, np.zeros((1, 1), np.bool_))
        pose = Pose2D()
        self.add_grid(grid, pose, 0.0, 0.0)
        self.add_returns(np.zeros((0, 2)), 0.0, 0.0)
        self.mark_segment((0.0, 0.0), (0.0, 0.0), 0.0)
        self.base_grid(geometry, pose, 0.0, 0.0)
        self.obstacle_points(pose, 1.0, 0.0, 0.0)
        self.ground_points(pose, 1.0, 0.0, 0.0)
        self.blocked_cells(pose, (1, 1), 0.12, 0.5, 0.0, 0.0)
        _sector_pod(
            self._keys,
            self._state,
            self._limits(),
            np.zeros(3),
            1.0,
            np.zeros((1, 2)),
            np.zeros(1, np.intp),
            np.zeros(1),
            1,
        )
        self.clear()

    def clear(self) -> None:
        """Forget everything."""
        self._keys.fill(_EMPTY)
        self.travelled, self.stamp = 0.0, -math.inf

    # --- writes ---------------------------------------------------------------------

    def add_grid(self, grid: EvidenceGrid, pose: Pose2D, stamp: float, travelled: float) -> None:
        """Write a camera evidence grid seen from ``pose`` (odom) at ``stamp``.

        Every map cell whose centre falls on a seen cell of ``grid`` takes that cell's
        evidence (nearest cell: the map and the grid have the same cell size, so each grid
        cell lands on one or two map cells and every map cell under the grid gets a value).
        """
        self._now(stamp, travelled)
        g = grid.geometry
        _write_grid(
            self._keys,
            self._state,
            grid.evidence,
            grid.seen,
            np.array([g.cell_size, g.x_max, g.y_max, pose.x, pose.y, pose.yaw]),
            self.params.cell_size,
            stamp,
            travelled,
        )

    def add_returns(self, points_odom: FloatArray, stamp: float, travelled: float) -> None:
        """Remember laser returns (already in the odometry frame) seen at ``stamp``."""
        self._now(stamp, travelled)
        _write_returns(
            self._keys,
            self._state,
            np.ascontiguousarray(points_odom, dtype=np.float64).reshape(-1, 2),
            self.params.cell_size,
            stamp,
            travelled,
        )

    def mark_segment(
        self, start: tuple[float, float], end: tuple[float, float], travelled: float
    ) -> int:
        """Mark the cells along the segment ``start``-``end`` (odom) blocked; returns how many.

        The segment is drawn at half-cell steps, so the marked cells form an unbroken,
        8-connected line that no footprint can slip through.
        """
        self.travelled = max(self.travelled, travelled)
        length = math.hypot(end[0] - start[0], end[1] - start[1])
        steps = max(1, math.ceil(2.0 * length / self.params.cell_size))
        t = np.linspace(0.0, 1.0, steps + 1)
        points = np.stack(
            (start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1])), axis=-1
        )
        return int(_write_marks(self._keys, self._state, points, self.params.cell_size, travelled))

    def _now(self, stamp: float, travelled: float) -> None:
        self.stamp = max(self.stamp, stamp)
        self.travelled = max(self.travelled, travelled)

    # --- reads ------------------------------------------------------------------------

    def _limits(self) -> FloatArray:
        p = self.params
        return np.array([self.travelled, self.stamp, p.forget_distance, p.max_age, p.mark_distance])

    def base_grid(
        self, geometry: GridGeometry, pose: Pose2D, stamp: float, travelled: float
    ) -> EvidenceGrid:
        """The map resampled into ``base_link`` at ``pose``, on ``geometry`` (docstring)."""
        self._now(stamp, travelled)
        evidence = np.zeros(geometry.shape, dtype=np.float32)
        seen = np.zeros(geometry.shape, dtype=np.bool_)
        _read_grid(
            self._keys,
            self._state,
            self._limits(),
            np.array(
                [geometry.cell_size, geometry.x_max, geometry.y_max, pose.x, pose.y, pose.yaw]
            ),
            self.params.cell_size,
            evidence,
            seen,
        )
        return EvidenceGrid(geometry, evidence, seen.astype(np.float32), seen, stamp)

    def sector_pod(
        self, table: SectorCells, pose: Pose2D, stamp: float, travelled: float
    ) -> FloatArray:
        """POD per sector of the map seen from ``pose``: ``grid_pod`` of :meth:`base_grid`.

        The same numbers (eq. 1 through the precomputed masks of section 3.5), read
        straight from the map at the sector table's cells only (those within the
        look-ahead), without building the grid: this runs every navigation cycle.
        """
        self._now(stamp, travelled)
        if self._pairs is None or self._pairs[0] is not table:
            # (cell, sector) pairs in the grid's storage order: one pass that walks the map
            # slots nearly in order, instead of sector by sector across the rows
            sectors = np.repeat(np.arange(table.counts.size), table.counts)
            order = np.argsort(table.indices, kind="stable")
            xs, ys = table.geometry.cell_centres()
            cells = table.indices[order]
            centres = np.column_stack((xs.ravel()[cells], ys.ravel()[cells]))
            self._pairs = (table, centres, sectors[order], table.masked[order])
        _, centres, sectors, masked = self._pairs
        return _sector_pod(
            self._keys,
            self._state,
            self._limits(),
            np.array([pose.x, pose.y, pose.yaw]),
            self.params.cell_size,
            centres,
            sectors,
            masked,
            table.counts.size,
        )

    def obstacle_points(
        self, pose: Pose2D, reach: float, stamp: float, travelled: float
    ) -> FloatArray:
        """Remembered laser returns and marks within ``reach`` of ``pose``, in base_link (n, 2).

        A return is its exact position; a marked cell is its centre.
        """
        return self._points(pose, reach, stamp, travelled)

    def ground_points(
        self,
        pose: Pose2D,
        reach: float,
        stamp: float,
        travelled: float,
        min_evidence: float | None = None,
        min_neighbours: int = 0,
    ) -> FloatArray:
        """Cell centres of remembered camera evidence within ``reach``, in base_link (n, 2).

        ``min_evidence``: the least evidence a cell needs (default ``ground_evidence``);
        ``min_neighbours``: with more than 0, only cells with that many such cells in the
        5 x 5 block about them (wide patches, a pothole; not a 7.6 cm line, which covers
        at most about 10 of the 25).
        """
        least = self.params.ground_evidence if min_evidence is None else min_evidence
        points, _, neighbours, _ = self.ground_marks(
            pose, reach, stamp, travelled, least, least, max(min_neighbours, 1)
        )
        return points if min_neighbours <= 0 else points[neighbours >= min_neighbours]

    def ground_marks(
        self,
        pose: Pose2D,
        reach: float,
        stamp: float,
        travelled: float,
        least: float,
        wide_least: float,
        wide_count: int,
    ) -> tuple[FloatArray, Float32Array, IntArray, BoolArray]:
        """Every remembered camera mark of evidence >= ``least`` within ``reach``, in one read.

        Returns the cell centres in base_link (n, 2), each cell's evidence, and, for the
        cells of evidence >= ``wide_least``, how many such cells lie in the 5 x 5 block
        about it (0 for the others), and whether it lies in the 5 x 5 block of one with
        ``wide_count`` or more (a wide cell: a pothole's inner cells): what the
        guard's kinds of marks are told apart by, without reading the map once for each.
        The last takes in a patch's rim, whose cells have fewer marked about them than its
        inner cells (about 14 of 25 on a 0.30 m disc) and which the caster must keep off
        too (tests/mapping/test_local_map.py).
        """
        self._now(stamp, travelled)
        side = 2 * math.ceil(reach / self.params.cell_size) + 2
        points = np.empty((side * side, 2))
        evidence = np.empty(side * side, dtype=np.float32)
        neighbours = np.empty(side * side, dtype=np.intp)
        cells = np.empty((side * side, 2), dtype=np.intp)
        count = _read_marks(
            self._keys,
            self._state,
            self._limits(),
            np.array([pose.x, pose.y, pose.yaw, reach]),
            self.params.cell_size,
            least,
            wide_least,
            points,
            evidence,
            neighbours,
            cells,
        )
        neighbours = neighbours[:count]
        by_wide = _by_wide(cells[:count], neighbours >= wide_count)
        return points[:count], evidence[:count], neighbours, by_wide

    def _points(self, pose: Pose2D, reach: float, stamp: float, travelled: float) -> FloatArray:
        self._now(stamp, travelled)
        side = 2 * math.ceil(reach / self.params.cell_size) + 2
        out = np.empty((side * side, 2))
        count = _read_points(
            self._keys,
            self._state,
            self._limits(),
            np.array([pose.x, pose.y, pose.yaw, reach]),
            self.params.cell_size,
            out,
        )
        return out[:count]

    def blocked_cells(
        self,
        frame: Pose2D,
        shape: tuple[int, int],
        cell: float,
        camera_least: float,
        stamp: float,
        travelled: float,
    ) -> UInt8Array:
        """What each cell of a grid laid in ``frame`` (odom) holds: bit flags.

        Cell ``(r, c)`` of the ``shape`` grid covers ``[r cell, (r + 1) cell)`` along
        ``frame``'s heading and ``[c cell, (c + 1) cell)`` to its left, from ``frame``'s
        position. Sampling the map at ``cell / cell_size`` points a side, a cell gets
        :data:`OBSTACLE` where a map cell under it holds a remembered laser return or mark,
        and :data:`GROUND` where one holds camera evidence of at least ``camera_least``
        (paint, a pothole).
        """
        self._now(stamp, travelled)
        out = np.zeros(shape, dtype=np.uint8)
        _read_blocked(
            self._keys,
            self._state,
            self._limits(),
            np.array([frame.x, frame.y, frame.yaw, cell, camera_least]),
            max(1, round(cell / self.params.cell_size)),
            self.params.cell_size,
            out,
        )
        return out

    def counts(self) -> MapCounts:
        """How many cells are remembered now, per source."""
        travelled, now, distance, max_age, mark_distance = self._limits()
        state = self._state
        held = self._keys != _EMPTY

        def fresh(path: int, stamp: int) -> BoolArray:
            kept: BoolArray = (
                held
                & (travelled - state[..., path] <= distance)
                & (now - state[..., stamp] <= max_age)
            )
            return kept

        seen = fresh(SEEN_PATH, SEEN_STAMP)
        hits = fresh(HIT_PATH, HIT_STAMP)
        marks = held & (travelled - state[..., MARK_PATH] <= mark_distance)
        ground = seen & (state[..., EVIDENCE] >= self.params.ground_evidence)
        return MapCounts(
            int(np.count_nonzero(seen)),
            int(np.count_nonzero(ground)),
            int(np.count_nonzero(hits)),
            int(np.count_nonzero(marks)),
        )


# --- kernels ----------------------------------------------------------------------------
# Slots are addressed by (i mod n, j mod n); a slot is taken over by a write to another
# cell (its observations of the old cell are dropped), and read only for its own cell.
# The slot logic is written out in each kernel: numba did not inline a compiled helper
# taking the arrays (they are passed field by field). With nine arrays the calls cost 90 %
# of a read; one helper taking the two arrays and returning flags still made the reads
# 10-100 % slower (measured 2026-12-17, alternating, 4 rounds), so the near-copies stay.


@compiled
def _write_grid(
    keys: IntArray,
    state: FloatArray,
    grid_evidence: Float32Array,
    grid_seen: BoolArray,
    frames: FloatArray,
    cell: float,
    stamp: float,
    travelled: float,
) -> None:
    """Pull: every map cell whose centre lies on a seen grid cell takes its evidence.

    ``frames``: the grid's cell size, x_max, y_max (base_link) and the pose (x, y, yaw) in
    odom at which it was seen.
    """
    size, x_max, y_max, px, py, yaw = (
        frames[0],
        frames[1],
        frames[2],
        frames[3],
        frames[4],
        frames[5],
    )
    mask = keys.shape[0] - 1  # a power of two: i & mask is i mod n, negatives too
    inv = 1.0 / cell
    rows, cols = grid_evidence.shape
    c, s = math.cos(yaw), math.sin(yaw)
    x_min, y_min = x_max - rows * size, y_max - cols * size
    # the grid's corners in odom bound the map cells to visit
    lo_x = lo_y = np.inf
    hi_x = hi_y = -np.inf
    for bx in (x_min, x_max):
        for by in (y_min, y_max):
            ox, oy = px + c * bx - s * by, py + s * bx + c * by
            lo_x, hi_x = min(lo_x, ox), max(hi_x, ox)
            lo_y, hi_y = min(lo_y, oy), max(hi_y, oy)
    for i in range(math.floor(lo_x * inv), math.floor(hi_x * inv) + 1):
        cx = (i + 0.5) * cell - px
        a = i & mask
        for j in range(math.floor(lo_y * inv), math.floor(hi_y * inv) + 1):
            cy = (j + 0.5) * cell - py
            bx, by = c * cx + s * cy, -s * cx + c * cy  # the map cell's centre in base_link
            row = math.floor((x_max - bx) / size)
            col = math.floor((y_max - by) / size)
            if 0 <= row < rows and 0 <= col < cols and grid_seen[row, col]:
                b = j & mask
                key = ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET)
                if keys[a, b] != key:  # take the slot over
                    keys[a, b] = key
                    state[a, b, : MARK_PATH + 1] = -np.inf
                state[a, b, EVIDENCE] = grid_evidence[row, col]
                state[a, b, SEEN_PATH] = travelled
                state[a, b, SEEN_STAMP] = stamp


@compiled
def _write_returns(
    keys: IntArray,
    state: FloatArray,
    points: FloatArray,
    cell: float,
    stamp: float,
    travelled: float,
) -> None:
    mask = keys.shape[0] - 1  # a power of two: i & mask is i mod n, negatives too
    inv = 1.0 / cell
    for k in range(points.shape[0]):
        x, y = points[k, 0], points[k, 1]
        i, j = math.floor(x * inv), math.floor(y * inv)
        a, b = i & mask, j & mask
        key = ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET)
        if keys[a, b] != key:
            keys[a, b] = key
            state[a, b, : MARK_PATH + 1] = -np.inf
        state[a, b, HIT_PATH] = travelled
        state[a, b, HIT_STAMP] = stamp
        state[a, b, HIT_X] = x
        state[a, b, HIT_Y] = y


@compiled
def _write_marks(
    keys: IntArray, state: FloatArray, points: FloatArray, cell: float, travelled: float
) -> int:
    mask = keys.shape[0] - 1  # a power of two: i & mask is i mod n, negatives too
    inv = 1.0 / cell
    marked = 0
    for k in range(points.shape[0]):
        i, j = math.floor(points[k, 0] * inv), math.floor(points[k, 1] * inv)
        a, b = i & mask, j & mask
        key = ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET)
        if keys[a, b] != key:
            keys[a, b] = key
            state[a, b, : MARK_PATH + 1] = -np.inf
        if state[a, b, MARK_PATH] != travelled:
            marked += 1
        state[a, b, MARK_PATH] = travelled
    return marked


@compiled
def _read_grid(
    keys: IntArray,
    state: FloatArray,
    limits: FloatArray,
    frames: FloatArray,
    cell: float,
    out_evidence: Float32Array,
    out_seen: BoolArray,
) -> None:
    """Each base_link grid cell takes the map cell under its centre (nearest)."""
    size, x_max, y_max, px, py, yaw = (
        frames[0],
        frames[1],
        frames[2],
        frames[3],
        frames[4],
        frames[5],
    )
    travelled, now, distance, max_age, mark_distance = (
        limits[0],
        limits[1],
        limits[2],
        limits[3],
        limits[4],
    )
    mask = keys.shape[0] - 1  # a power of two: i & mask is i mod n, negatives too
    inv = 1.0 / cell
    rows, cols = out_evidence.shape
    c, s = math.cos(yaw), math.sin(yaw)
    for row in range(rows):
        bx = x_max - (row + 0.5) * size
        for col in range(cols):
            by = y_max - (col + 0.5) * size
            i = math.floor((px + c * bx - s * by) * inv)
            j = math.floor((py + s * bx + c * by) * inv)
            a, b = i & mask, j & mask
            if keys[a, b] != ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET):
                continue
            if (
                travelled - state[a, b, HIT_PATH] <= distance
                and now - state[a, b, HIT_STAMP] <= max_age
            ) or travelled - state[a, b, MARK_PATH] <= mark_distance:
                out_evidence[row, col] = 1.0
                out_seen[row, col] = True
            elif (
                travelled - state[a, b, SEEN_PATH] <= distance
                and now - state[a, b, SEEN_STAMP] <= max_age
            ):
                out_evidence[row, col] = state[a, b, EVIDENCE]
                out_seen[row, col] = True


@compiled
def _read_points(
    keys: IntArray,
    state: FloatArray,
    limits: FloatArray,
    where: FloatArray,
    cell: float,
    out: FloatArray,
) -> int:
    """Remembered laser returns (exact) and marks (cell centres) within reach, in base_link."""
    px, py, yaw, reach = where[0], where[1], where[2], where[3]
    travelled, now, distance, max_age, mark_distance = (
        limits[0],
        limits[1],
        limits[2],
        limits[3],
        limits[4],
    )
    mask = keys.shape[0] - 1  # a power of two: i & mask is i mod n, negatives too
    inv = 1.0 / cell
    c, s = math.cos(yaw), math.sin(yaw)
    count = 0
    reach2 = reach * reach
    for i in range(math.floor((px - reach) * inv), math.floor((px + reach) * inv) + 1):
        a = i & mask
        for j in range(math.floor((py - reach) * inv), math.floor((py + reach) * inv) + 1):
            b = j & mask
            if keys[a, b] != ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET):
                continue
            if (
                travelled - state[a, b, HIT_PATH] <= distance
                and now - state[a, b, HIT_STAMP] <= max_age
            ):
                ox, oy = state[a, b, HIT_X], state[a, b, HIT_Y]
            elif travelled - state[a, b, MARK_PATH] <= mark_distance:
                ox, oy = (i + 0.5) * cell, (j + 0.5) * cell
            else:
                continue
            dx, dy = ox - px, oy - py
            if dx * dx + dy * dy > reach2:
                continue
            out[count, 0] = c * dx + s * dy
            out[count, 1] = -s * dx + c * dy
            count += 1
    return count


@compiled
def _read_marks(
    keys: IntArray,
    state: FloatArray,
    limits: FloatArray,
    where: FloatArray,
    cell: float,
    least: float,
    wide_least: float,
    out: FloatArray,
    out_evidence: Float32Array,
    out_neighbours: IntArray,
    out_cells: IntArray,
) -> int:
    """Camera marks of evidence >= ``least`` within reach: centres, evidence, neighbours."""
    px, py, yaw, reach = where[0], where[1], where[2], where[3]
    travelled, now, distance, max_age = limits[0], limits[1], limits[2], limits[3]
    mask = keys.shape[0] - 1
    inv = 1.0 / cell
    c, s = math.cos(yaw), math.sin(yaw)
    count = 0
    reach2 = reach * reach
    for i in range(math.floor((px - reach) * inv), math.floor((px + reach) * inv) + 1):
        a = i & mask
        for j in range(math.floor((py - reach) * inv), math.floor((py + reach) * inv) + 1):
            b = j & mask
            if keys[a, b] != ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET):
                continue
            evidence = state[a, b, EVIDENCE]
            if not (
                travelled - state[a, b, SEEN_PATH] <= distance
                and now - state[a, b, SEEN_STAMP] <= max_age
                and evidence >= least
            ):
                continue
            dx, dy = (i + 0.5) * cell - px, (j + 0.5) * cell - py
            if dx * dx + dy * dy > reach2:
                continue
            out[count, 0] = c * dx + s * dy
            out[count, 1] = -s * dx + c * dy
            out_evidence[count] = evidence
            out_neighbours[count] = (
                _marks_around(keys, state, limits, i, j, wide_least)
                if evidence >= wide_least
                else 0
            )
            out_cells[count, 0], out_cells[count, 1] = i, j
            count += 1
    return count


@compiled
def _by_wide(cells: IntArray, wide: BoolArray) -> BoolArray:
    """Whether each cell (n, 2 indices) lies in the 5 x 5 block about a ``wide`` one."""
    n = cells.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    if n == 0:
        return out
    low_i, low_j = cells[:, 0].min() - 2, cells[:, 1].min() - 2
    window = np.zeros(
        (cells[:, 0].max() - low_i + 3, cells[:, 1].max() - low_j + 3), dtype=np.bool_
    )
    for k in range(n):
        if wide[k]:
            window[cells[k, 0] - low_i, cells[k, 1] - low_j] = True
    for k in range(n):
        a, b = cells[k, 0] - low_i, cells[k, 1] - low_j
        out[k] = window[a - 2 : a + 3, b - 2 : b + 3].any()
    return out


@compiled
def _marks_around(
    keys: IntArray, state: FloatArray, limits: FloatArray, i: int, j: int, least: float
) -> int:
    """How many remembered marks of evidence >= ``least`` lie in the 5 x 5 cells about (i, j)."""
    travelled, now, distance, max_age = limits[0], limits[1], limits[2], limits[3]
    mask = keys.shape[0] - 1
    count = 0
    for u in range(i - 2, i + 3):
        for v in range(j - 2, j + 3):
            a, b = u & mask, v & mask
            if (
                keys[a, b] == ((u + _KEY_OFFSET) << 32) | (v + _KEY_OFFSET)
                and travelled - state[a, b, SEEN_PATH] <= distance
                and now - state[a, b, SEEN_STAMP] <= max_age
                and state[a, b, EVIDENCE] >= least
            ):
                count += 1
    return count


@compiled
def _sector_pod(
    keys: IntArray,
    state: FloatArray,
    limits: FloatArray,
    pose: FloatArray,
    cell: float,
    centres: FloatArray,
    sectors: IntArray,
    masked: FloatArray,
    sector_count: int,
) -> FloatArray:
    """Max over each sector's cells of mask x evidence, the cells' evidence read in the map.

    The cell centred at ``centres[m]`` (base_link) belongs to sector ``sectors[m]`` with
    mask ``masked[m]``. A cell's evidence is what :func:`_read_grid` would give it (1 for a
    remembered return or mark, the camera's where seen, else 0), so the POD equals
    ``grid_pod`` of the grid.
    """
    px, py, yaw = pose[0], pose[1], pose[2]
    travelled, now, distance, max_age, mark_distance = (
        limits[0],
        limits[1],
        limits[2],
        limits[3],
        limits[4],
    )
    mask = keys.shape[0] - 1
    inv = 1.0 / cell
    c, s = math.cos(yaw), math.sin(yaw)
    pod = np.zeros(sector_count)
    for m in range(centres.shape[0]):
        bx, by = centres[m, 0], centres[m, 1]
        i = math.floor((px + c * bx - s * by) * inv)
        j = math.floor((py + s * bx + c * by) * inv)
        a, b = i & mask, j & mask
        if keys[a, b] != ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET):
            continue
        if (
            travelled - state[a, b, HIT_PATH] <= distance
            and now - state[a, b, HIT_STAMP] <= max_age
        ) or travelled - state[a, b, MARK_PATH] <= mark_distance:
            evidence = 1.0
        elif (
            travelled - state[a, b, SEEN_PATH] <= distance
            and now - state[a, b, SEEN_STAMP] <= max_age
        ):
            evidence = state[a, b, EVIDENCE]
        else:
            continue
        # float32 evidence times the mask, as grid_pod multiplies the grid's float32
        value = np.float32(evidence) * masked[m]
        k = sectors[m]
        pod[k] = max(pod[k], value)
    return pod


@compiled
def _read_blocked(
    keys: IntArray,
    state: FloatArray,
    limits: FloatArray,
    frame: FloatArray,
    samples: int,
    cell: float,
    out: UInt8Array,
) -> None:
    """``LocalMap.blocked_cells``: ``samples`` x ``samples`` map look-ups per grid cell."""
    px, py, yaw, size, least = frame[0], frame[1], frame[2], frame[3], frame[4]
    travelled, now, distance, max_age, mark_distance = (
        limits[0],
        limits[1],
        limits[2],
        limits[3],
        limits[4],
    )
    mask = keys.shape[0] - 1
    inv = 1.0 / cell
    c, s = math.cos(yaw), math.sin(yaw)
    rows, cols = out.shape
    step = size / samples
    for row in range(rows):
        for col in range(cols):
            for su in range(samples):
                u = row * size + (su + 0.5) * step
                for sv in range(samples):
                    v = col * size + (sv + 0.5) * step
                    i = math.floor((px + c * u - s * v) * inv)
                    j = math.floor((py + s * u + c * v) * inv)
                    a, b = i & mask, j & mask
                    if keys[a, b] != ((i + _KEY_OFFSET) << 32) | (j + _KEY_OFFSET):
                        continue
                    if (
                        travelled - state[a, b, HIT_PATH] <= distance
                        and now - state[a, b, HIT_STAMP] <= max_age
                    ) or travelled - state[a, b, MARK_PATH] <= mark_distance:
                        out[row, col] |= OBSTACLE
                    if (
                        travelled - state[a, b, SEEN_PATH] <= distance
                        and now - state[a, b, SEEN_STAMP] <= max_age
                        and state[a, b, EVIDENCE] >= least
                    ):
                        out[row, col] |= GROUND
