from __future__ import annotations

import numpy as np

from navigator.bench.perception import bench_frames
from navigator.config import NavigatorConfig
from navigator.fusion.grid_vfh import grid_histogram
from navigator.pipeline import VisionFrontEnd


def test_the_vision_histogram_follows_the_usable_cameras_from_cycle_to_cycle() -> None:
    config = NavigatorConfig()
    front = VisionFrontEnd(config)
    frames = bench_frames(config.cameras)
    # both cameras, one, both again, none: the seen fraction (memoised) must follow
    for subset in (frames, frames[:1], frames, frames[1:], []):
        output = front.process(subset)
        expected = grid_histogram(output.result.grid, front.table)
        np.testing.assert_array_equal(output.histogram.seen_fraction, expected.seen_fraction)
        np.testing.assert_array_equal(output.histogram.histogram.values, expected.histogram.values)
    assert front.process(frames[:1]).histogram.seen_fraction.sum() < (
        front.process(frames).histogram.seen_fraction.sum()
    )
