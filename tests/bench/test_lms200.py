from __future__ import annotations

import pytest

from navigator.bench.lms200 import CORRUPT_EVERY, TRUNCATE_EVERY, lms200_stream, run_lms200_bench
from navigator.drivers.lms200 import TelegramParser, scan_from_measurements


def test_stream_holds_what_it_says() -> None:
    stream, counts = lms200_stream(2 * TRUNCATE_EVERY + 1, seed=3)
    assert counts["truncated"] == 2
    assert counts["corrupted"] == 2 * TRUNCATE_EVERY // CORRUPT_EVERY - 2
    assert counts["intact"] == 2 * TRUNCATE_EVERY + 1 - 2 - counts["corrupted"]
    parser = TelegramParser()
    found = parser.feed(stream)
    assert len(found) == counts["intact"]
    scans = [scan_from_measurements(t.data, 0.0) for t in found]
    assert all(scan.ranges.size == 361 for scan in scans)
    assert parser.bad_crc >= counts["corrupted"] + counts["truncated"]


def test_reports_measured_numbers() -> None:
    report = run_lms200_bench(telegrams=30, passes=2, chunk_bytes=100)
    assert report["telegrams"] == 30
    assert report["passes"] == 2
    assert report["scans_decoded"] == report["intact"] == 30 - report["corrupted"]
    assert report["telegram_bytes"] == 732
    assert report["stream_bytes"] == 30 * 732 + report["garbage_bytes"]
    assert 0.0 < report["telegrams_per_s_min"] <= report["telegrams_per_s"]
    assert report["telegrams_per_s"] <= report["telegrams_per_s_max"]
    assert report["crc_table_us"] > 0.0
    assert report["crc_loop_us"] > 0.0


def test_refuses_nothing_to_time() -> None:
    with pytest.raises(ValueError, match="passes"):
        run_lms200_bench(telegrams=10, passes=0)
