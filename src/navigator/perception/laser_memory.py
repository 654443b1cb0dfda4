"""A short-term memory of laser returns in the odometry frame, for the footprint guard.

The laser sees only the half-plane ahead; a barrel being passed leaves its view while it is
still beside the vehicle's body. This memory keeps every return near the vehicle on a grid
of ``cell`` metres (one point per cell, the latest), in the odometry frame, and forgets a
cell once the vehicle has driven ``distance`` metres since it was last seen, or after
``max_age`` seconds. Forgetting by distance, not time, keeps a dead end's side walls in
memory while a stopped vehicle turns on the spot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navigator.types import FloatArray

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

    def __len__(self) -> int:
        return int(self._keys.size)

    def add(self, points_odom: FloatArray, stamp: float, travelled: float) -> None:
        """Remember returns (already in the odometry frame) seen at ``stamp``.

        ``travelled`` is the odometry path length [m] so far, the clock of forgetting.
        """
        p = self.params
        cells = np.floor(points_odom / p.cell).astype(np.int64) + _KEY_OFFSET
        keys = (cells[:, 0] << 32) | cells[:, 1]
        keep = (travelled - self._travelled <= p.distance) & (stamp - self._stamps <= p.max_age)
        all_keys = np.concatenate((keys, self._keys[keep]))
        # np.unique keeps the first occurrence: the new points come first, so a cell seen
        # again takes the new stamp and path length.
        unique, first = np.unique(all_keys, return_index=True)
        stamps = np.concatenate((np.full(keys.size, stamp), self._stamps[keep]))
        paths = np.concatenate((np.full(keys.size, travelled), self._travelled[keep]))
        self._keys, self._stamps, self._travelled = unique, stamps[first], paths[first]

    def points(self) -> FloatArray:
        """The remembered points (cell centres) in the odometry frame, (n, 2)."""
        cell = self.params.cell
        ix = (self._keys >> 32) - _KEY_OFFSET
        iy = (self._keys & 0xFFFFFFFF) - _KEY_OFFSET
        return np.column_stack(((ix + 0.5) * cell, (iy + 0.5) * cell))
