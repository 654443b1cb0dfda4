from __future__ import annotations

from navigator.bench.interlock import format_report, run_interlock_bench


def test_one_kill_is_measured_and_reported() -> None:
    # Three real processes (controller, client, this one); no timing targets asserted here:
    # the bench prints its numbers, tests/link/test_modbus.py checks the trip itself.
    report = run_interlock_bench(runs=1, speed=0.6)
    (run,) = report["runs"]
    assert run["trips"] == 1
    assert run["matched_last_write"]  # the client printed the heartbeat the controller saw
    assert run["heartbeat_age_at_trip_s"] > report["watchdog_s"]
    assert run["last_write_to_trip_s"] > report["watchdog_s"]
    assert 0.5 < run["speed_at_trip_mps"] < 0.7
    assert run["trip_to_setpoints_zero_s"] <= run["trip_to_standstill_s"]
    assert run["deceleration_mps2"] > 0.0
    assert report["limit_s"] == report["watchdog_s"] + report["period_s"]
    text = format_report(report)
    assert "watchdog + one period = 0.250 + 0.010 = 0.260 s" in text
    assert len(text.splitlines()) == 7 + len(report["runs"])  # title, target, table, verdicts
