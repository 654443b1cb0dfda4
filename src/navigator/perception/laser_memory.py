"""A short-term memory of laser returns in the odometry frame, for the footprint guard.

The laser sees only the half-plane ahead; a barrel being passed leaves its view while it is
still beside the vehicle's body. This memory keeps every return near the vehicle on a grid
of ``cell`` metres (one point per cell, the latest), in the odometry frame, and forgets a
cell once the vehicle has driven ``distance`` metres since it was last seen, or after
``max_age`` seconds. Forgetting by distance, not time, keeps a dead end's side walls in
memory while a stopped vehicle turns on the spot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.jit import compiled
from navigator.types import FloatArray, IntArray

# Cell indices are shifted to non-negative (+-839 km at 5 cm) to pack two into one int64.
_KEY_OFFSET = 1 << 24


@dataclass(frozen=True, slots=True)
class LaserMemoryParams:
    """Grid size and forgetting of the memory."""

    cell: float = 0.05  # [m]
    distance: float = 3.0  # [m] of driving after which a cell not seen again is forgotten
    max_age: float = 20.0  # [s] forgotten after this in any case (moving things, drift)
    reach: float = 4.0  # [m] only returns this close to the laser are kept


class LaserMemory:
    """Recent laser returns on a grid in the odometry frame (module docstring)."""

    def __init__(self, params: LaserMemoryParams | None = None) -> None:
        self.params = params if params is not None else LaserMemoryParams()
        self._keys = np.empty(0, np.int64)
        self._stamps = np.empty(0)
        self._travelled = np.empty(0)  # odometry path length when each cell was last seen
        # compile (or load from numba's cache) the kernels now, not in the first cycle
        _merged(
            np.zeros((0, 2)), 1.0, 0.0, 0.0, self._keys, self._stamps, self._travelled, 1.0, 1.0
        )
        _cell_centres(self._keys, 1.0, np.empty((0, 2)))

    def __len__(self) -> int:
        return int(self._keys.size)

    def add(self, points_odom: FloatArray, stamp: float, travelled: float) -> None:
        """Remember returns (already in the odometry frame) seen at ``stamp``.

        ``travelled`` is the odometry path length [m] so far, the clock of forgetting.
        """
        p = self.params
        self._keys, self._stamps, self._travelled = _merged(
            np.ascontiguousarray(points_odom, dtype=np.float64).reshape(-1, 2),
            p.cell,
            stamp,
            travelled,
            self._keys,
            self._stamps,
            self._travelled,
            p.distance,
            p.max_age,
        )

    def points(self) -> FloatArray:
        """The remembered points (cell centres) in the odometry frame, (n, 2)."""
        points = np.empty((self._keys.size, 2))
        _cell_centres(self._keys, self.params.cell, points)
        return points


@compiled
def _cell_centres(keys: IntArray, cell: float, out: FloatArray) -> None:
    for k in range(keys.size):
        out[k, 0] = ((keys[k] >> 32) - _KEY_OFFSET + 0.5) * cell
        out[k, 1] = ((keys[k] & 0xFFFFFFFF) - _KEY_OFFSET + 0.5) * cell


@compiled
def _merged(
    points: FloatArray,
    cell: float,
    stamp: float,
    travelled: float,
    keys: IntArray,
    stamps: FloatArray,
    paths: FloatArray,
    distance: float,
    max_age: float,
) -> tuple[IntArray, FloatArray, FloatArray]:
    """The memory (sorted keys, stamps, path lengths) after adding ``points`` (odom frame).

    The old entries not forgotten and the cells of the new points, sorted by key; a cell
    seen again takes the new stamp and path length.
    """
    new_keys = np.empty(points.shape[0], dtype=np.int64)
    for k in range(points.shape[0]):
        ix = np.int64(math.floor(points[k, 0] / cell)) + _KEY_OFFSET
        iy = np.int64(math.floor(points[k, 1] / cell)) + _KEY_OFFSET
        new_keys[k] = (ix << 32) | iy
    new_keys.sort()
    size = new_keys.size + keys.size
    out_keys = np.empty(size, dtype=np.int64)
    out_stamps = np.empty(size)
    out_paths = np.empty(size)
    i = j = n = 0
    while i < new_keys.size or j < keys.size:
        if j < keys.size and not (
            travelled - paths[j] <= distance and stamp - stamps[j] <= max_age
        ):
            j += 1  # forgotten
            continue
        if j == keys.size or (i < new_keys.size and new_keys[i] <= keys[j]):
            key = new_keys[i]
            while i < new_keys.size and new_keys[i] == key:
                i += 1  # several returns in one cell
            if j < keys.size and keys[j] == key:
                j += 1  # seen again: the old entry gives way
            out_keys[n], out_stamps[n], out_paths[n] = key, stamp, travelled
        else:
            out_keys[n], out_stamps[n], out_paths[n] = keys[j], stamps[j], paths[j]
            j += 1
        n += 1
    return out_keys[:n], out_stamps[:n], out_paths[:n]
