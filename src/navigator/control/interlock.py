"""The link-loss interlock of the motor controller (``shared/specs/motor-link.md``), pure.

The spec: "when the heartbeat has not changed for longer than the watchdog period (default
250 ms), the controller commands both wheels to zero at its deceleration limit, sets status
bit 1, and ignores speed commands until it sees mode 0 and then mode 1 again with a live
heartbeat." This class is that rule as a state machine, with no clock and no I/O of its own:
the caller reports every write of the holding registers (:meth:`LinkInterlock.observe`,
stamped when it arrived) and asks for the state once per control period
(:meth:`LinkInterlock.update`). Stamps are seconds on one monotonic clock.

Liveness is judged on the *heartbeat register changing*, not on writes arriving: a client
that keeps writing the same heartbeat (a hung loop resending its last frame) is a dead link.
The heartbeat is *live* at time t when it last changed at s with ``t - s <= watchdog``, and
*stale* when ``t - s > watchdog`` ("longer than" the watchdog period: strict).

States (:class:`InterlockState`)::

    LATCHED ---mode == 0, live---> STOP_SEEN ---mode == 1, live---> RUNNING
       ^                               |                             |  ^
       +----------- stale -------------+          mode != 1, live    v  | mode == 1, live
       +------------------- stale (a trip) ------------------- STOPPED -+
       +------------------- stale (a trip) ------------------- RUNNING

- ``RUNNING``: mode is 1 and the heartbeat live; the wheels follow the speed commands.
- ``STOPPED``: armed, but the mode is not 1 (0 = stop; any other value is treated as stop
  too, though only 0 counts as the re-arm's "mode 0"): motors held at zero.
- ``LATCHED``: tripped. Speed commands are ignored; the controller waits for mode 0 with a
  live heartbeat. ``STOP_SEEN``: tripped, mode 0 seen; waiting for mode 1 with a live
  heartbeat. Status bit 1 ("watchdog tripped") is set in both.

A trip is the step from ``STOPPED`` or ``RUNNING`` to ``LATCHED`` on a stale heartbeat; it
increments :attr:`LinkInterlock.trips`. Losing the link in ``STOP_SEEN`` goes back to
``LATCHED`` (the mode 0 seen no longer counts: the re-arm must come from one live link) but
is not a second trip: the controller was already holding the wheels.

Start-up: the controller starts ``LATCHED`` with no trip counted. Nothing has ever been
heard from a navigation computer, so it is held exactly as after a trip, and the first run
takes the same mode 0 then mode 1 with a live heartbeat. (The mode register starts at 0, so
a client whose first write changes the heartbeat without touching the mode has already
shown "mode 0".)

Modes are judged as register *levels* at every observed write and every update, and each
write is evaluated on its own: a client that writes mode 0 and then mode 1 within one
control period is still seen to pass through mode 0. Before a write is applied, the
watchdog is evaluated at the write's stamp against the heartbeat as it was, so a heartbeat
that resumes after a silence longer than the watchdog always counts as a trip, whatever
the timing of the control periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum


class InterlockState(IntEnum):
    """Where the interlock is (module docstring); the values are diagnostic register 110's."""

    LATCHED = 0
    STOP_SEEN = 1
    STOPPED = 2
    RUNNING = 3


_TRIPPED_STATES = (InterlockState.LATCHED, InterlockState.STOP_SEEN)
_RUN_MODE = 1
_STOP_MODE = 0


@dataclass(frozen=True, slots=True)
class InterlockStatus:
    """The interlock after an update.

    ``heartbeat_stamp`` is when the heartbeat last changed (-inf: never); ``trip_stamp``
    when the last trip happened (None: no trip yet), i.e. the stamp of the update or write
    at which the heartbeat was found stale, and ``trip_heartbeat_stamp`` when the heartbeat
    had last changed before that trip (so ``trip_stamp - trip_heartbeat_stamp`` exceeds the
    watchdog by at most the time between two evaluations).
    """

    state: InterlockState
    trips: int
    heartbeat_stamp: float
    trip_stamp: float | None
    trip_heartbeat_stamp: float | None

    @property
    def running(self) -> bool:
        """Whether the wheels follow the speed commands (status bit 0)."""
        return self.state is InterlockState.RUNNING

    @property
    def tripped(self) -> bool:
        """Whether the interlock is tripped and not re-armed yet (status bit 1)."""
        return self.state in _TRIPPED_STATES


class LinkInterlock:
    """Heartbeat watchdog with the latched trip and its mode 0 -> mode 1 re-arm."""

    def __init__(self, watchdog: float = 0.25, heartbeat: int = 0, mode: int = 0) -> None:
        """Start latched, with the registers' initial values.

        Args:
            watchdog: [s] a heartbeat unchanged for longer than this is a lost link.
            heartbeat: the heartbeat register's value at start.
            mode: the mode register's value at start.

        Raises:
            ValueError: ``watchdog`` is not a finite number > 0.
        """
        if not (math.isfinite(watchdog) and watchdog > 0.0):
            msg = f"interlock watchdog must be a finite number > 0 s, got {watchdog}"
            raise ValueError(msg)
        self.watchdog = watchdog
        self._heartbeat = heartbeat
        self._mode = mode
        self._heartbeat_stamp = -math.inf
        self._state = InterlockState.LATCHED
        self._trips = 0
        self._trip_stamp: float | None = None
        self._trip_heartbeat_stamp: float | None = None
        self._now = -math.inf

    @property
    def state(self) -> InterlockState:
        """The current state."""
        return self._state

    @property
    def trips(self) -> int:
        """Trips since start (a start-up latch is not one)."""
        return self._trips

    @property
    def heartbeat_stamp(self) -> float:
        """When the heartbeat register last changed [s]; -inf if it never has."""
        return self._heartbeat_stamp

    def status(self) -> InterlockStatus:
        """The state now, without advancing time."""
        return InterlockStatus(
            self._state,
            self._trips,
            self._heartbeat_stamp,
            self._trip_stamp,
            self._trip_heartbeat_stamp,
        )

    def live(self, now: float) -> bool:
        """Whether the heartbeat has changed within the watchdog period before ``now``."""
        return now - self._heartbeat_stamp <= self.watchdog

    def observe(self, stamp: float, heartbeat: int, mode: int) -> InterlockStatus:
        """A write of the holding registers arrived at ``stamp``; the values after it.

        Raises:
            ValueError: ``stamp`` is earlier than the last stamp given (the clock must not
                go backwards) or not finite.
        """
        self._advance(stamp)
        self._evaluate(stamp)  # a silence that ended with this write was still a silence
        if heartbeat != self._heartbeat:
            self._heartbeat = heartbeat
            self._heartbeat_stamp = stamp
        self._mode = mode
        self._evaluate(stamp)
        return self.status()

    def update(self, now: float) -> InterlockStatus:
        """One control period at ``now``: the watchdog and re-arm rules applied.

        Raises:
            ValueError: ``now`` is earlier than the last stamp given, or not finite.
        """
        self._advance(now)
        self._evaluate(now)
        return self.status()

    def _advance(self, now: float) -> None:
        if not math.isfinite(now):
            msg = f"interlock stamps must be finite, got {now}"
            raise ValueError(msg)
        if now < self._now:
            msg = f"interlock stamps must not decrease: {now} after {self._now}"
            raise ValueError(msg)
        self._now = now

    def _evaluate(self, now: float) -> None:
        state = self._state
        if not self.live(now):
            if state in (InterlockState.STOPPED, InterlockState.RUNNING):
                self._trips += 1
                self._trip_stamp = now
                self._trip_heartbeat_stamp = self._heartbeat_stamp
            self._state = InterlockState.LATCHED
            return
        mode = self._mode
        if state is InterlockState.LATCHED:
            if mode == _STOP_MODE:
                self._state = InterlockState.STOP_SEEN
        elif state is InterlockState.STOP_SEEN:
            if mode == _RUN_MODE:
                self._state = InterlockState.RUNNING
        else:
            self._state = InterlockState.RUNNING if mode == _RUN_MODE else InterlockState.STOPPED
