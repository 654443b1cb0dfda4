from __future__ import annotations

import numpy as np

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
