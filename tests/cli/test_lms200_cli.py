from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from tests.drivers.lms200_emulator import Lms200Emulator

from navigator.cli.main import main
from navigator.record.scan_files import load_scan_json, scan_from_json_dict


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def ranges(index: int) -> np.ndarray:
    metres = np.full(361, 3.0 + 0.001 * index)
    metres[180] = 1.25  # straight ahead
    metres[:10] = math.inf
    return metres


@pytest.fixture
def emulator() -> Iterator[Lms200Emulator]:
    with Lms200Emulator(ranges, rate_hz=150.0) as emu:
        yield emu


def test_scan_json_lines(emulator: Lms200Emulator, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        capsys, "lms200", "scan", "--port", emulator.port, "--count", "3", "--json"
    )
    assert code == 0, err
    lines = out.splitlines()
    assert len(lines) == 3
    scans = [scan_from_json_dict(json.loads(line)) for line in lines]
    for scan in scans:
        assert scan.ranges.size == 361
        assert scan.angle_min == -math.pi / 2
        assert scan.angle_increment == math.pi / 360
        assert scan.ranges[180] == float(np.float32(1.25))
        assert np.isinf(scan.ranges[:10]).all()
    assert json.loads(lines[0])["ranges"][:10] == [8.0] * 10  # no return: range_max
    assert scans[0].stamp < scans[1].stamp < scans[2].stamp
    assert f"lms200: {emulator.port} at 38400 baud: 3 scans" in err
    switch = [(0x20, 0x40), (0x31, None)]  # to 38400 baud, then status at 38400
    assert emulator.commands() == [(0x3B, 180), *switch, (0x20, 0x24), (0x20, 0x25)]


def test_one_json_scan_is_a_scan_file_for_decide(
    emulator: Lms200Emulator, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "lms200", "scan", "--port", emulator.port, "--json")
    assert code == 0, err
    path = tmp_path / "scan.json"
    path.write_text(out)
    assert load_scan_json(path).ranges[180] == float(np.float32(1.25))
    code, out, err = run(capsys, "decide", "--scan", str(path), "--json")
    assert code == 0, err
    assert "turn_rate_radps" in json.loads(out)


def test_scan_human_output(emulator: Lms200Emulator, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "lms200", "scan", "--port", emulator.port, "--baud", "500000")
    assert code == 0
    (line,) = out.splitlines()
    assert line.startswith("scan 1: stamp ")
    assert "361 beams -90.0..+90.0 deg, nearest 1.250 m at +0.0 deg, 10 without return" in line
    assert emulator.baud == 500000


def test_scan_reports_resynchronisation(
    emulator: Lms200Emulator, capsys: pytest.CaptureFixture[str]
) -> None:
    emulator.corrupt_every = 2
    code, _, err = run(capsys, "lms200", "scan", "--port", emulator.port, "--count", "4")
    assert code == 0, err
    bad = int(err.split(" bad CRCs")[0].rsplit(" ", 1)[1])
    assert bad >= 3


def test_no_such_port(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "ttyUSB9"
    code, out, err = run(capsys, "lms200", "scan", "--port", str(missing))
    assert code == 2
    assert out == ""
    assert err == f"navigator: error: {missing}: no such serial port\n"


def test_silent_scanner_exit_2(
    emulator: Lms200Emulator, capsys: pytest.CaptureFixture[str]
) -> None:
    emulator.silent = True
    code, out, err = run(capsys, "lms200", "scan", "--port", emulator.port, "--baud", "9600")
    assert code == 2
    assert out == ""
    assert err == (
        f"navigator: error: {emulator.port}: no answer to 0x3B (set range) within 0.5 s "
        "at 9600 baud nor at 38400, 500000 or 19200 baud\n"
    )


def test_nak_exit_2(emulator: Lms200Emulator, capsys: pytest.CaptureFixture[str]) -> None:
    emulator.nak_next(100)
    code, _, err = run(capsys, "lms200", "scan", "--port", emulator.port)
    assert code == 2
    assert err.startswith(f"navigator: error: {emulator.port}: the scanner NAKed 0x3B (set range)")
    assert len(err.splitlines()) == 1


def test_no_scan_within_timeout_exit_2(
    emulator: Lms200Emulator, capsys: pytest.CaptureFixture[str]
) -> None:
    emulator.rate_hz = 0.5  # one scan now, the next in 2 s
    code, out, err = run(
        capsys, "lms200", "scan", "--port", emulator.port, "--count", "2", "--timeout", "0.3"
    )
    assert code == 2
    assert len(out.splitlines()) == 1
    assert "no scan within 0.3 s at 38400 baud" in err


@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["--count", "0"], "must be >= 1"),
        (["--baud", "115200"], "invalid choice"),
        (["--timeout", "-1"], "must be a number > 0"),
    ],
)
def test_bad_arguments(argv: list[str], problem: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["lms200", "scan", "--port", "/dev/null", *argv])
    assert exit_info.value.code == 2
    assert problem in capsys.readouterr().err


def test_bench_lms200_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bench", "lms200", "--json", "--telegrams", "30", "--passes", "2")
    assert code == 0
    report = json.loads(out)
    assert report["telegrams"] == 30
    assert report["telegrams_per_s"] > 0.0


def test_bench_lms200_text(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bench", "lms200", "--telegrams", "20", "--passes", "1")
    assert code == 0
    assert "telegrams/s" in out
    assert "CRC of one telegram" in out
