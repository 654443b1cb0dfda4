from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.control.interlock import InterlockState, LinkInterlock

LATCHED = InterlockState.LATCHED
STOP_SEEN = InterlockState.STOP_SEEN
STOPPED = InterlockState.STOPPED
RUNNING = InterlockState.RUNNING


def running_at(stamp: float = 0.0, watchdog: float = 0.25) -> LinkInterlock:
    """An interlock armed at start-up and running, heartbeat 2 last changed at ``stamp``."""
    interlock = LinkInterlock(watchdog)
    interlock.observe(stamp, heartbeat=1, mode=0)
    interlock.observe(stamp, heartbeat=2, mode=1)
    assert interlock.state is RUNNING
    return interlock


def test_starts_latched_without_counting_a_trip() -> None:
    interlock = LinkInterlock()
    status = interlock.update(5.0)
    assert status.state is LATCHED
    assert status.tripped
    assert not status.running
    assert status.trips == 0
    assert status.trip_stamp is None
    assert status.heartbeat_stamp == -math.inf


def test_start_up_arming_takes_mode_zero_then_one_with_a_live_heartbeat() -> None:
    interlock = LinkInterlock()
    # mode 1 with no heartbeat change yet: nothing is alive, so nothing happens
    assert interlock.observe(0.0, heartbeat=0, mode=1).state is LATCHED
    # the first heartbeat change, mode 1: not the re-arm's mode 0
    assert interlock.observe(0.01, heartbeat=1, mode=1).state is LATCHED
    assert interlock.observe(0.02, heartbeat=2, mode=0).state is STOP_SEEN
    assert interlock.update(0.03).state is STOP_SEEN
    status = interlock.observe(0.04, heartbeat=3, mode=1)
    assert status.state is RUNNING
    assert status.running
    assert not status.tripped
    assert status.trips == 0


def test_initial_mode_register_zero_counts_as_the_first_mode_zero() -> None:
    interlock = LinkInterlock(heartbeat=7, mode=0)
    # a heartbeat write that leaves the mode at its initial 0
    assert interlock.observe(1.0, heartbeat=8, mode=0).state is STOP_SEEN
    assert interlock.observe(1.02, heartbeat=9, mode=1).state is RUNNING


def test_trips_only_when_the_age_exceeds_the_watchdog() -> None:
    interlock = running_at(1.0)
    # 1.25 - 1.0 is exactly 0.25: not longer than the watchdog
    assert interlock.update(1.25).state is RUNNING
    status = interlock.update(1.2500001)
    assert status.state is LATCHED
    assert status.trips == 1
    assert status.trip_stamp == 1.2500001
    assert status.trip_heartbeat_stamp == 1.0
    # staying silent is the same trip, not more
    assert interlock.update(9.0).trips == 1


def test_an_unchanged_heartbeat_is_a_dead_link_however_often_written() -> None:
    interlock = running_at(0.0)
    assert interlock.observe(0.1, heartbeat=2, mode=1).state is RUNNING
    assert interlock.observe(0.2, heartbeat=2, mode=1).state is RUNNING
    # 0.3 s after the last *change*, though the last write was 0.1 s ago
    status = interlock.observe(0.3, heartbeat=2, mode=1)
    assert status.state is LATCHED
    assert status.trips == 1


def test_re_arm_needs_mode_zero_then_mode_one_with_a_live_heartbeat() -> None:
    interlock = running_at(0.0)
    assert interlock.update(0.3).trips == 1
    # the heartbeat resumes with mode still 1: speed commands stay ignored
    assert interlock.observe(1.0, heartbeat=3, mode=1).state is LATCHED
    assert interlock.observe(1.02, heartbeat=4, mode=1).state is LATCHED
    assert interlock.update(1.03).state is LATCHED
    assert interlock.observe(1.04, heartbeat=5, mode=0).state is STOP_SEEN
    assert interlock.update(1.05).tripped  # bit 1 stays set until the run
    status = interlock.observe(1.06, heartbeat=6, mode=1)
    assert status.state is RUNNING
    assert not status.tripped
    assert status.trips == 1


def test_mode_zero_and_one_within_one_period_still_re_arm() -> None:
    interlock = running_at(0.0)
    interlock.update(0.3)
    interlock.observe(1.000, heartbeat=3, mode=0)
    interlock.observe(1.001, heartbeat=4, mode=1)  # no update in between
    assert interlock.update(1.01).state is RUNNING


def test_mode_one_needs_a_live_heartbeat_after_mode_zero() -> None:
    interlock = running_at(0.0)
    interlock.update(0.3)
    assert interlock.observe(1.0, heartbeat=3, mode=0).state is STOP_SEEN
    # the link dies again before mode 1: the mode 0 no longer counts, and it is no new trip
    status = interlock.update(1.3)
    assert status.state is LATCHED
    assert status.trips == 1
    # mode 1 written by a live client (without the heartbeat written first, from here)
    assert interlock.observe(2.0, heartbeat=4, mode=1).state is LATCHED
    assert interlock.observe(2.01, heartbeat=5, mode=0).state is STOP_SEEN
    assert interlock.observe(2.02, heartbeat=6, mode=1).state is RUNNING


def test_mode_zero_counts_only_with_a_live_heartbeat() -> None:
    interlock = running_at(0.0)
    interlock.update(0.3)
    interlock.observe(1.0, heartbeat=3, mode=0)
    assert interlock.update(1.5).state is LATCHED  # died again
    interlock.observe(2.0, heartbeat=3, mode=0)  # mode 0 written, heartbeat unchanged: stale
    assert interlock.state is LATCHED
    interlock.observe(2.01, heartbeat=4, mode=0)
    assert interlock.state is STOP_SEEN


def test_stop_mode_holds_and_run_resumes_without_a_trip() -> None:
    interlock = running_at(0.0)
    assert interlock.observe(0.1, heartbeat=3, mode=0).state is STOPPED
    status = interlock.update(0.2)
    assert not status.running
    assert not status.tripped
    assert interlock.observe(0.3, heartbeat=4, mode=1).state is RUNNING
    assert interlock.trips == 0


def test_losing_the_link_while_stopped_is_a_trip() -> None:
    interlock = running_at(0.0)
    interlock.observe(0.1, heartbeat=3, mode=0)
    status = interlock.update(0.4)
    assert status.state is LATCHED
    assert status.trips == 1
    assert status.trip_heartbeat_stamp == 0.1


def test_other_mode_values_stop_but_are_not_the_re_arm_mode_zero() -> None:
    interlock = running_at(0.0)
    assert interlock.observe(0.1, heartbeat=3, mode=7).state is STOPPED
    interlock.update(0.5)
    assert interlock.observe(1.0, heartbeat=4, mode=7).state is LATCHED
    assert interlock.observe(1.01, heartbeat=5, mode=2).state is LATCHED


def test_a_write_after_a_long_silence_trips_before_it_is_applied() -> None:
    interlock = running_at(0.0)
    # no control period ran during the silence; the write itself finds the heartbeat stale
    status = interlock.observe(0.5, heartbeat=3, mode=1)
    assert status.trips == 1
    assert status.trip_stamp == 0.5
    assert status.trip_heartbeat_stamp == 0.0
    assert status.state is LATCHED  # and its mode 1 does not re-arm


def test_heartbeat_wraps_like_any_change() -> None:
    interlock = LinkInterlock(heartbeat=65535)
    interlock.observe(0.0, heartbeat=0, mode=0)
    assert interlock.state is STOP_SEEN
    assert interlock.heartbeat_stamp == 0.0


def test_rejects_a_clock_going_backwards_and_bad_watchdogs() -> None:
    interlock = running_at(1.0)
    with pytest.raises(ValueError, match="must not decrease"):
        interlock.update(0.5)
    with pytest.raises(ValueError, match="finite"):
        interlock.observe(math.nan, heartbeat=3, mode=1)
    for watchdog in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="watchdog"):
            LinkInterlock(watchdog)


# A random history: (time step, kind, heartbeat change?, mode).
events = st.lists(
    st.tuples(
        st.floats(0.0, 0.4),
        st.sampled_from(["write", "update"]),
        st.booleans(),
        st.sampled_from([0, 1, 1, 2]),
    ),
    max_size=60,
)


@settings(max_examples=300)
@given(events)
def test_invariants_over_random_histories(history: list[tuple[float, str, bool, int]]) -> None:
    watchdog = 0.25
    interlock = LinkInterlock(watchdog)
    now, heartbeat, mode = 0.0, 0, 0
    trips = 0
    zero_written_since_trip = False
    for step, kind, change, new_mode in history:
        now += step
        if kind == "write":
            heartbeat = (heartbeat + 1) % 65536 if change else heartbeat
            mode = new_mode
            status = interlock.observe(now, heartbeat, mode)
        else:
            status = interlock.update(now)
        assert status.trips in (trips, trips + 1)  # at most one trip per call
        if status.trips > trips:
            zero_written_since_trip = False
            # tripped; a write that found the link dead may already be the re-arm's mode 0
            rearm_step = kind == "write" and change and mode == 0
            assert status.state is (STOP_SEEN if rearm_step else LATCHED)
            assert status.trip_heartbeat_stamp is not None
            assert status.trip_stamp is not None
            assert status.trip_stamp - status.trip_heartbeat_stamp > watchdog
        trips = status.trips
        if kind == "write" and mode == 0:
            zero_written_since_trip = True
        if status.running:
            assert now - status.heartbeat_stamp <= watchdog
            assert mode == 1
            assert trips == 0 or zero_written_since_trip
        assert status.tripped == (status.state in (LATCHED, STOP_SEEN))
