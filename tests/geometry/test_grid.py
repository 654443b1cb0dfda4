from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navigator.config import GridParams
from navigator.geometry.grid import (
    GridConfigError,
    base_from_grid_pixel,
    grid_from_params,
    grid_pixel_from_base,
)
from navigator.types import GridGeometry


def test_default_grid_covers_the_look_ahead_ahead_of_the_laser() -> None:
    geometry = grid_from_params(GridParams())
    assert geometry.shape == (90, 168)
    assert geometry.cell_size == 0.06
    assert (geometry.x_min, geometry.x_max) == pytest.approx((0.0, 5.40))
    assert (geometry.y_min, geometry.y_max) == pytest.approx((-5.04, 5.04))
    # the laser sits at x = 0.35; 5 m ahead of it is inside the grid, as are +-5 m sideways
    assert geometry.cell_of(5.35, 0.0) is not None
    assert geometry.cell_of(0.36, 5.0) is not None
    assert geometry.cell_of(0.36, -5.0) is not None


def test_cells_are_laid_out_like_a_map_with_forward_up_and_left_left() -> None:
    geometry = GridGeometry(rows=3, cols=4, cell_size=0.5, x_max=1.5, y_max=1.0)
    x, y = geometry.cell_centres()
    assert x[0, 0] == 1.25  # row 0: farthest ahead
    assert y[0, 0] == 0.75  # column 0: leftmost
    assert x[2, 3] == 0.25
    assert y[2, 3] == -0.75
    assert geometry.cell_of(1.25, 0.75) == (0, 0)
    assert geometry.cell_of(0.01, -0.99) == (2, 3)
    assert geometry.cell_of(1.6, 0.0) is None
    assert geometry.cell_of(0.5, -1.01) is None


@given(st.integers(1, 5), st.integers(0, 20), st.integers(0, 30))
def test_grid_pixel_mapping_puts_sub_cell_centres_inside_their_cells(
    subcells: int, row: int, col: int
) -> None:
    geometry = GridGeometry(rows=21, cols=31, cell_size=0.06, x_max=1.26, y_max=0.93)
    fine_row, fine_col = row * subcells + subcells // 2, col * subcells + subcells // 2
    x, y, _ = base_from_grid_pixel(geometry, subcells) @ [fine_col, fine_row, 1.0]
    assert geometry.cell_of(x, y) == (row, col)
    back = grid_pixel_from_base(geometry, subcells) @ [x, y, 1.0]
    np.testing.assert_allclose(back[:2], [fine_col, fine_row], atol=1e-9)
    if subcells == 1:
        xs, ys = geometry.cell_centres()
        assert (x, y) == pytest.approx((xs[row, col], ys[row, col]))


@pytest.mark.parametrize(
    ("params", "match"),
    [
        (GridParams(x_max=5.41), "x_max - x_min"),
        (GridParams(half_width=5.05), "half_width"),
        (GridParams(x_min=5.4), "x_max - x_min"),
        (GridParams(cell_size=0.0), "cell_size"),
        (GridParams(min_coverage=0.0), "min_coverage"),
    ],
)
def test_grid_params_that_are_not_whole_cells_are_rejected(params: GridParams, match: str) -> None:
    with pytest.raises(GridConfigError, match=match):
        grid_from_params(params)
    assert issubclass(GridConfigError, ValueError)
