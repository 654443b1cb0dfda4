"""``navigator lms200 scan`` and ``navigator bench lms200``: the SICK LMS-200 driver.

``lms200 scan`` connects (9600 baud, then the ``--baud`` switch), starts continuous output
and prints ``--count`` scans: with ``--json`` one JSON object per line in the scan layout
``navigator decide --scan`` reads (:func:`navigator.record.scan_files.scan_to_json_dict`),
so ``navigator lms200 scan --port /dev/ttyUSB0 --json > scan.json`` makes a file to decide
on; otherwise one line per scan. What the driver had to skip (garbage, bad CRCs) goes to
stderr at the end. A missing, silent or NAKing scanner is an ``Lms200Error`` naming the
device: one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from navigator.drivers.lms200 import BAUD_MODES, Lms200, Lms200Params
from navigator.record.scan_files import scan_to_json_dict
from navigator.types import LaserScan

DEFAULT_BAUD = 38400
DEFAULT_SCAN_TIMEOUT = Lms200Params().scan_timeout  # [s]


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        msg = f"{text!r} is not an integer"
        raise argparse.ArgumentTypeError(msg) from None
    if value < 1:
        msg = f"{value} must be >= 1"
        raise argparse.ArgumentTypeError(msg)
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        msg = f"{text!r} is not a number"
        raise argparse.ArgumentTypeError(msg) from None
    if not (math.isfinite(value) and value > 0.0):
        msg = f"{text} must be a number > 0"
        raise argparse.ArgumentTypeError(msg)
    return value


def describe_scan(index: int, scan: LaserScan) -> str:
    """One line: stamp, beams, nearest return, how many beams saw nothing or were invalid."""
    finite = np.isfinite(scan.ranges)
    invalid = int(np.isnan(scan.ranges).sum())
    head = (
        f"scan {index + 1}: stamp {scan.stamp:.3f} s, {scan.ranges.size} beams "
        f"{math.degrees(scan.angle_min):+.1f}..{math.degrees(scan.angle_max):+.1f} deg"
    )
    if not finite.any():
        return f"{head}, no returns"
    nearest = int(np.argmin(np.where(finite, scan.ranges, np.inf)))
    return (
        f"{head}, nearest {scan.ranges[nearest]:.3f} m at "
        f"{math.degrees(scan.angles()[nearest]):+.1f} deg, "
        f"{int(np.isposinf(scan.ranges).sum())} without return, {invalid} invalid"
    )


def lms200_scan(
    port: str,
    *,
    baud: int = DEFAULT_BAUD,
    count: int = 1,
    as_json: bool = False,
    timeout: float = DEFAULT_SCAN_TIMEOUT,
) -> int:
    """``navigator lms200 scan``: print ``count`` scans from the scanner on ``port``."""
    params = Lms200Params(baud=baud, scan_timeout=timeout)
    laser = Lms200(port, params)
    with laser:
        for index, scan in enumerate(laser.scans(count)):
            if as_json:
                print(json.dumps(scan_to_json_dict(scan), allow_nan=False), flush=True)
            else:
                print(describe_scan(index, scan), flush=True)
        stats = laser.stats
    print(f"lms200: {port} at {baud} baud: {stats.describe()}", file=sys.stderr)
    if laser.close_error is not None:
        print(f"lms200: warning: {laser.close_error}", file=sys.stderr)
    return 0


def bench_lms200(
    *, as_json: bool = False, telegrams: int = 2000, passes: int = 5, chunk_bytes: int = 256
) -> int:
    """``navigator bench lms200``: telegrams per second through the driver's receive path."""
    from navigator.bench.lms200 import run_lms200_bench  # noqa: PLC0415 -- only when asked

    report = run_lms200_bench(telegrams=telegrams, passes=passes, chunk_bytes=chunk_bytes)
    if as_json:
        print(json.dumps(report))
        return 0
    print(
        f"lms200 benchmark: {report['telegrams']} telegrams of {report['telegram_bytes']} bytes "
        f"({report['stream_bytes']} bytes with {report['garbage_bytes']} garbage bytes, "
        f"{report['corrupted']} bad CRCs, {report['truncated']} cut short), "
        f"fed in {report['chunk_bytes']}-byte reads"
    )
    print(
        f"  bytes -> LaserScan: median {report['telegrams_per_s']:.0f} telegrams/s "
        f"(min {report['telegrams_per_s_min']:.0f}, max {report['telegrams_per_s_max']:.0f}) "
        f"over {report['passes']} passes, one thread; {report['scans_decoded']} scans decoded "
        f"per pass"
    )
    print(
        f"  CRC of one telegram: {report['crc_table_us']:.1f} us by table, "
        f"{report['crc_loop_us']:.1f} us by the spec's loop"
    )
    return 0


def add_lms200_commands(
    sub: argparse._SubParsersAction[argparse.ArgumentParser],
    bench_sub: argparse._SubParsersAction[argparse.ArgumentParser],
) -> None:
    """Register ``lms200 scan`` and ``bench lms200``."""
    lms200 = sub.add_parser("lms200", help="the SICK LMS-200 laser scanner on a serial port")
    lms200_sub = lms200.add_subparsers(dest="lms200_command", required=True, metavar="ACTION")
    scan = lms200_sub.add_parser("scan", help="print scans from the scanner")
    scan.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    scan.add_argument(
        "--baud",
        type=int,
        choices=sorted(BAUD_MODES),
        default=DEFAULT_BAUD,
        help=f"baud to switch to after connecting at 9600 (default {DEFAULT_BAUD})",
    )
    scan.add_argument("--count", type=positive_int, default=1, help="scans to print (default 1)")
    scan.add_argument("--json", action="store_true", help="one JSON scan per line")
    scan.add_argument(
        "--timeout",
        type=positive_float,
        default=DEFAULT_SCAN_TIMEOUT,
        help=f"longest wait for a scan [s] (default {DEFAULT_SCAN_TIMEOUT:g})",
    )
    scan.set_defaults(
        run=lambda a: lms200_scan(
            a.port, baud=a.baud, count=a.count, as_json=a.json, timeout=a.timeout
        )
    )

    bench = bench_sub.add_parser("lms200", help="LMS-200 driver: telegrams/s, bytes -> scans")
    bench.add_argument("--json", action="store_true", help="print the report as JSON")
    bench.add_argument(
        "--telegrams", type=positive_int, default=2000, help="telegrams per pass (default 2000)"
    )
    bench.add_argument("--passes", type=positive_int, default=5, help="timed passes (default 5)")
    bench.add_argument(
        "--chunk", type=positive_int, default=256, help="bytes per read (default 256)"
    )
    bench.set_defaults(
        run=lambda a: bench_lms200(
            as_json=a.json, telegrams=a.telegrams, passes=a.passes, chunk_bytes=a.chunk
        )
    )
