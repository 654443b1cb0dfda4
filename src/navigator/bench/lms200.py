"""The LMS-200 driver benchmark: serial bytes -> verified telegrams -> ``LaserScan``.

The issue's target is >= 2000 telegrams per second on one core. This measures the
driver's whole receive path as :class:`~navigator.drivers.lms200.Lms200` runs it per read:
``TelegramParser.feed`` on a chunk, the host stamp (one ``time.monotonic()`` per chunk),
and :func:`~navigator.drivers.lms200.scan_from_measurements` for every ``0xB0`` telegram,
over a byte stream built ahead of time so no I/O is timed.

The stream is what a 180 deg / 0.5 deg scanner in mm mode sends in continuous output
(732-byte telegrams of 361 values): rooms of walls and posts at 0.3..8 m with 1 cm noise
and no-return gaps, drawn from a seeded generator, with faults mixed in: a burst of random
garbage (false STX bytes possible) before every 10th telegram, a corrupted CRC on every
50th, a telegram cut short before every 100th. It is fed in fixed-size chunks, as reads of
what a UART has buffered deliver it. Each pass runs a fresh parser over the whole stream;
the result is the median rate of the passes. Also reported: the per-telegram time of the
table CRC against the plain routine of the spec, the part the table was made to cut.
"""

from __future__ import annotations

import math
import platform
import time
from typing import Any

import numpy as np

from navigator.drivers.lms200 import (
    REPLY_MEASUREMENTS,
    UNIT_MM,
    ScanGeometry,
    TelegramParser,
    codes_from_ranges,
    crc16,
    crc16_reference,
    measurement_telegram,
    scan_from_measurements,
    transfer_time,
)
from navigator.types import FloatArray

GARBAGE_EVERY = 10
CORRUPT_EVERY = 50
TRUNCATE_EVERY = 100
BENCH_BAUD = 500000


def _room_ranges(rng: np.random.Generator, geometry: ScanGeometry) -> FloatArray:
    """One scan of a random room: a wall polygon seen from inside, posts, no-return gaps."""
    angles = geometry.angle_min + geometry.angle_increment * np.arange(geometry.count)
    # Walls: the distance to a line at normal angle phi and distance d is d / cos(a - phi).
    ranges = np.full(geometry.count, math.inf)
    for phi in np.linspace(-math.pi / 2, math.pi / 2, 4) + rng.uniform(-0.3, 0.3, 4):
        distance = rng.uniform(2.0, 9.0)
        cos = np.cos(angles - phi)
        with np.errstate(divide="ignore"):
            wall = np.where(cos > 0.05, distance / cos, math.inf)
        ranges = np.minimum(ranges, wall)
    for _ in range(int(rng.integers(2, 8))):  # posts
        bearing, distance = rng.uniform(-1.5, 1.5), rng.uniform(0.3, 6.0)
        half_width = math.atan2(rng.uniform(0.05, 0.3), distance)
        ranges[np.abs(angles - bearing) < half_width] = distance
    ranges = ranges + rng.normal(0.0, 0.01, geometry.count)
    gap = int(rng.integers(0, geometry.count - 10))
    ranges[gap : gap + int(rng.integers(0, 10))] = math.inf  # dark or glossy: no return
    ranges[ranges > 8.0] = math.inf
    result: FloatArray = np.maximum(ranges, 0.0)
    return result


def lms200_stream(telegrams: int, seed: int = 0) -> tuple[bytes, dict[str, int]]:
    """The benchmark's byte stream and what is in it (see the module docstring).

    Args:
        telegrams: How many scan telegrams to send (intact, corrupted or cut short).
        seed: Seed of the generator of rooms, noise and garbage.

    Returns:
        The bytes, and counts: ``intact``, ``corrupted``, ``truncated``, ``garbage_bytes``.
    """
    rng = np.random.default_rng(seed)
    geometry = ScanGeometry()
    parts: list[bytes] = []
    counts = {"intact": 0, "corrupted": 0, "truncated": 0, "garbage_bytes": 0}
    for k in range(1, telegrams + 1):
        if k % GARBAGE_EVERY == 0:
            garbage = rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8).tobytes()
            parts.append(garbage)
            counts["garbage_bytes"] += len(garbage)
        telegram = measurement_telegram(codes_from_ranges(_room_ranges(rng, geometry)), UNIT_MM)
        if k % TRUNCATE_EVERY == 0:
            parts.append(telegram[: int(rng.integers(5, len(telegram) - 1))])
            counts["truncated"] += 1
        elif k % CORRUPT_EVERY == 0:
            parts.append(telegram[:-2] + bytes((telegram[-2] ^ 0x5A, telegram[-1])))
            counts["corrupted"] += 1
        else:
            parts.append(telegram)
            counts["intact"] += 1
    return b"".join(parts), counts


def _one_pass(chunks: list[bytes], geometry: ScanGeometry) -> tuple[float, int, TelegramParser]:
    clock = time.perf_counter
    monotonic = time.monotonic
    parser = TelegramParser()
    scans = 0
    start = clock()
    for chunk in chunks:
        now = monotonic()
        for telegram in parser.feed(chunk):
            if telegram.command == REPLY_MEASUREMENTS:
                stamp = now - transfer_time(telegram.end_offset + telegram.size, BENCH_BAUD)
                scan_from_measurements(telegram.data, stamp, geometry)
                scans += 1
    return clock() - start, scans, parser


def _crc_times_us(body: bytes, loops: int) -> tuple[float, float]:
    clock = time.perf_counter
    times = []
    for crc in (crc16, crc16_reference):
        best = math.inf
        for _ in range(3):
            start = clock()
            for _ in range(loops):
                crc(body)
            best = min(best, (clock() - start) / loops)
        times.append(best * 1e6)
    return times[0], times[1]


def run_lms200_bench(
    telegrams: int = 2000, passes: int = 5, chunk_bytes: int = 256, seed: int = 0
) -> dict[str, Any]:
    """Time the driver's receive path, ``passes`` passes over one stream after a warm-up.

    Args:
        telegrams: Scan telegrams in the stream.
        passes: Timed passes; the reported rate is their median.
        chunk_bytes: Bytes per ``feed`` (per serial read).
        seed: Seed of the stream.

    Returns:
        The measured numbers (``telegrams_per_s`` is the headline) and what was measured.
    """
    if telegrams < 1 or passes < 1 or chunk_bytes < 1:
        msg = f"need telegrams, passes, chunk_bytes >= 1, got {telegrams}, {passes}, {chunk_bytes}"
        raise ValueError(msg)
    stream, counts = lms200_stream(telegrams, seed)
    chunks = [stream[i : i + chunk_bytes] for i in range(0, len(stream), chunk_bytes)]
    geometry = ScanGeometry()
    _one_pass(chunks[: max(1, len(chunks) // 10)], geometry)  # warm-up
    seconds = []
    scans = 0
    parser = TelegramParser()
    for _ in range(passes):
        elapsed, scans, parser = _one_pass(chunks, geometry)
        seconds.append(elapsed)
    rates = telegrams / np.array(seconds)
    body = measurement_telegram(np.zeros(geometry.count, dtype=np.uint16))[:-2]
    crc_table_us, crc_loop_us = _crc_times_us(body, loops=max(5, min(200, telegrams // 10)))
    return {
        "benchmark": "lms200: serial bytes -> TelegramParser -> LaserScan, one thread",
        "telegrams": telegrams,
        "telegram_bytes": len(body) + 2,
        "stream_bytes": len(stream),
        "chunk_bytes": chunk_bytes,
        **counts,
        "scans_decoded": scans,
        "bad_crc": parser.bad_crc,
        "discarded_bytes": parser.discarded_bytes,
        "passes": passes,
        "telegrams_per_s": float(np.median(rates)),
        "telegrams_per_s_min": float(rates.min()),
        "telegrams_per_s_max": float(rates.max()),
        "scans_per_s": float(np.median(scans / np.array(seconds))),
        "mbytes_per_s": float(np.median(len(stream) / np.array(seconds)) / 1e6),
        "crc_table_us": crc_table_us,
        "crc_loop_us": crc_loop_us,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
    }
