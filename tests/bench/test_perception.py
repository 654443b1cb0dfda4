from __future__ import annotations

import math

import pytest

from navigator.bench.perception import BENCH_SCENE, bench_scan, run_perception_bench
from navigator.config import LaserMount


def test_bench_returns_numbers_and_prints_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    result = run_perception_bench(repeats=3, threads=2)
    assert capsys.readouterr().out == ""
    assert set(result["stages"]) == {"segment", "to_ground", "despeckle_decimate", "histogram"}
    for stage in result["stages"].values():
        assert 0.0 < stage["median_ms"] <= stage["p99_ms"] + 1e-9
    assert set(result["cycle"]) == {"threads=1", "threads=2"}
    assert result["config"]["frame_size"] == [640, 480]
    assert result["config"]["beams"] == 361
    assert result["evidence_cells"] > 100  # the scene's lines and barrel are seen
    assert math.isfinite(result["speedup"])
    assert isinstance(result["meets_target"], bool)


def test_bench_scan_sees_the_barrel_where_it_stands() -> None:
    scan = bench_scan(LaserMount())
    (barrel,) = BENCH_SCENE.barrels
    hits = scan.ranges < scan.range_max
    assert hits.any()
    beam = int(scan.ranges.argmin())
    angle = scan.angle_min + beam * scan.angle_increment
    nearest = math.hypot(barrel.x - 0.35, barrel.y) - barrel.radius
    assert scan.ranges[beam] == pytest.approx(nearest, abs=0.01)
    assert angle == pytest.approx(math.atan2(barrel.y, barrel.x - 0.35), abs=0.01)


def test_bench_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="repeats and threads"):
        run_perception_bench(repeats=0, threads=1)
