from __future__ import annotations

from collections.abc import Callable

import pytest

from navigator.bench.core import run_core_bench
from navigator.config import NavigatorConfig
from navigator.types import LaserScan


def test_reports_measured_numbers(scan_of: Callable[..., LaserScan]) -> None:
    scans = [scan_of(), scan_of(circles=[(2.0, 0.0, 0.3)]), scan_of(circles=[(1.5, 0.5, 0.3)])]
    report = run_core_bench(scans, NavigatorConfig(), repeats=2, source="test scenes")
    assert report["samples"] == 6
    assert report["scans"] == 3
    assert report["beams"] == 361
    assert 0.0 < report["median_us"] <= report["p99_us"]


def test_refuses_nothing_to_time() -> None:
    with pytest.raises(ValueError, match="repeats"):
        run_core_bench([], NavigatorConfig(), repeats=1, source="none")
