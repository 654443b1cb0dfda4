"""The core benchmark: one laser scan -> steering command, timed scan by scan.

The issue's target is a median of 100 us or less on one core; this only measures and
returns the numbers (``navigator bench core`` prints them).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from navigator.config import NavigatorConfig
from navigator.pipeline import ScanPipeline
from navigator.types import LaserScan


def run_core_bench(
    scans: Sequence[LaserScan], config: NavigatorConfig, repeats: int, source: str
) -> dict[str, Any]:
    """Time ``ScanPipeline.decide`` on every scan, ``repeats`` passes after one warm-up pass.

    One thread: the pipeline starts none, and numpy's small array operations do not thread.
    """
    if repeats < 1 or not scans:
        msg = f"need scans and repeats >= 1, got {len(scans)} scans, {repeats} repeats"
        raise ValueError(msg)
    pipeline = ScanPipeline(config)
    for scan in scans:  # warm-up: tables built, caches filled, code paths touched
        pipeline.decide(scan)
    clock = time.perf_counter_ns
    samples = np.empty(repeats * len(scans))
    i = 0
    for _ in range(repeats):
        for scan in scans:
            start = clock()
            pipeline.decide(scan)
            samples[i] = clock() - start
            i += 1
    micros = samples / 1e3
    return {
        "benchmark": "core: scan -> laser VFH -> passability -> alleys -> command",
        "source": source,
        "scans": len(scans),
        "beams": int(scans[0].ranges.size),
        "samples": int(micros.size),
        "median_us": float(np.median(micros)),
        "p99_us": float(np.percentile(micros, 99)),
        "mean_us": float(micros.mean()),
        "threads": 1,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
    }
