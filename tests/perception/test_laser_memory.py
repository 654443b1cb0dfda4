from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.perception.laser_memory import LaserMemory, LaserMemoryParams


def test_points_land_on_cell_centres_once_per_cell() -> None:
    memory = LaserMemory(LaserMemoryParams(cell=0.05))
    memory.add(np.array([[1.01, 0.51], [1.02, 0.52], [-2.3, -0.7]]), 0.0, 0.0)
    assert len(memory) == 2
    assert sorted(map(tuple, memory.points().round(6))) == [(-2.275, -0.675), (1.025, 0.525)]


def test_forgets_by_distance_driven_not_by_time_alone() -> None:
    memory = LaserMemory(LaserMemoryParams(distance=3.0, max_age=20.0))
    memory.add(np.array([[5.0, 0.0]]), 0.0, travelled=0.0)
    memory.add(np.array([[6.0, 0.0]]), 10.0, travelled=0.5)  # stood nearly still for 10 s
    assert len(memory) == 2
    memory.add(np.array([[7.0, 0.0]]), 11.0, travelled=3.2)  # drove on: the first is forgotten
    assert sorted(memory.points()[:, 0].round(3)) == [6.025, 7.025]
    memory.add(np.empty((0, 2)), 40.0, travelled=3.2)  # and everything after max_age
    assert len(memory) == 0


def test_a_cell_seen_again_is_kept_longer() -> None:
    memory = LaserMemory(LaserMemoryParams(distance=1.0))
    memory.add(np.array([[5.0, 0.0]]), 0.0, 0.0)
    memory.add(np.array([[5.0, 0.0]]), 1.0, 0.9)
    memory.add(np.empty((0, 2)), 2.0, 1.5)
    assert len(memory) == 1


class ReferenceMemory:
    """The numpy formulation the compiled merge replaced (np.unique, new points first)."""

    def __init__(self, params: LaserMemoryParams) -> None:
        self.p = params
        self.keys = np.empty(0, np.int64)
        self.stamps = np.empty(0)
        self.paths = np.empty(0)

    def add(self, points: np.ndarray, stamp: float, travelled: float) -> None:
        cells = np.floor(points / self.p.cell).astype(np.int64) + (1 << 24)
        keys = (cells[:, 0] << 32) | cells[:, 1]
        keep = (travelled - self.paths <= self.p.distance) & (stamp - self.stamps <= self.p.max_age)
        unique, first = np.unique(np.concatenate((keys, self.keys[keep])), return_index=True)
        stamps = np.concatenate((np.full(keys.size, stamp), self.stamps[keep]))
        paths = np.concatenate((np.full(keys.size, travelled), self.paths[keep]))
        self.keys, self.stamps, self.paths = unique, stamps[first], paths[first]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), max_size=30),
        min_size=1,
        max_size=8,
    )
)
def test_adding_is_the_union_with_the_new_entries_first(
    scans: list[list[tuple[float, float]]],
) -> None:
    # binary fractions, so that an entry's age and distance hit the limits exactly
    params = LaserMemoryParams(cell=0.1, distance=0.5, max_age=0.5)
    memory, reference = LaserMemory(params), ReferenceMemory(params)
    for k, scan in enumerate(scans):
        points = np.array(scan, dtype=np.float64).reshape(-1, 2)
        stamp, travelled = 0.125 * k * (k % 3), 0.25 * k  # forgotten within a few scans
        memory.add(points, stamp, travelled)
        reference.add(points, stamp, travelled)
        np.testing.assert_array_equal(memory._keys, reference.keys)
        np.testing.assert_array_equal(memory._stamps, reference.stamps)
        np.testing.assert_array_equal(memory._travelled, reference.paths)
