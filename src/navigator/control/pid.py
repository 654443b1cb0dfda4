"""Discrete PID for one wheel-speed loop, in velocity (incremental) form (paper, section 2).

The paper's motor controller "uses a non-standard form of the discrete PID to avoid some
problems discovered with tuning the algorithm under saturation conditions". The problem is
integrator wind-up, and the form used here is the velocity form with the derivative taken on
the measurement, with the clamped output as its only memory of the past.

Derivation. The textbook positional PID with sample period T, error e_k = r_k - y_k
(setpoint r, measurement y) and derivative on the measurement is::

    u_k = kp e_k + ki T sum_{j<=k} e_j - (kd / T) (y_k - y_{k-1})

Subtracting the same expression at k-1 removes the sum::

    u_k = u_{k-1} + kp (e_k - e_{k-1}) + ki T e_k - (kd / T) (y_k - 2 y_{k-1} + y_{k-2})

Here u_{k-1} is the output actually applied at the previous step, i.e. after clamping to
[output_min, output_max]. Without saturation the two forms give the same outputs (the first
step starts from u_{-1} = 0, e_{-1} = 0 and y_{-1} = y_{-2} = y_0, a loop at rest, which makes
the first output equal to the positional form's too).

Under saturation. The integral of the positional form is a separate state that keeps growing
while the output is pinned at a limit: after a long saturation it must be unwound by an error
of the opposite sign for as long as it was wound up, and the wheel overshoots for that time.
The velocity form has no such state: its memory is the clamped u_{k-1}, which can never lie
beyond the limit. While saturated, increments that push further into the limit are simply
discarded; as soon as the error changes sign, the increment ``ki T e_k + kp (e_k - e_{k-1})``
is negative (against an upper limit) and the output leaves the limit at that very step. It
is inherently anti-windup, with no extra tuning constant (back-calculation gain) to choose.

The derivative acts on the measurement, not the error, so a step of the setpoint (a new
steering command) causes no derivative kick; the proportional term still answers a setpoint
step at once, by ``kp`` times the step.

Limitations of the form: the integral gain carries the loop's operating point, so with
``ki = 0`` the controller is not a plain P(D) controller but keeps whatever output it
reached (offset that depends on the saturation history); use ``ki > 0`` for a speed loop.
"""

from __future__ import annotations

import math

from navigator.config import ConfigError, PidParams


def check_pid_params(params: PidParams) -> None:
    """Reject a PID parameter set that cannot run.

    Raises:
        ConfigError: a gain is negative or not finite, the output limits are not ordered
            (``output_min < output_max``), or the period is not > 0; the message names the
            field (``pid.<name>``).
    """
    for name in ("kp", "ki", "kd"):
        value = getattr(params, name)
        if not (math.isfinite(value) and value >= 0.0):
            msg = f"pid.{name} must be a finite number >= 0, got {value}"
            raise ConfigError(msg)
    if not (math.isfinite(params.output_min) and math.isfinite(params.output_max)):
        msg = (
            f"pid.output_min and pid.output_max must be finite, got "
            f"{params.output_min}, {params.output_max}"
        )
        raise ConfigError(msg)
    if not params.output_min < params.output_max:
        msg = (
            f"pid.output_min must be < pid.output_max, got {params.output_min} >= "
            f"{params.output_max}"
        )
        raise ConfigError(msg)
    if not (math.isfinite(params.period) and params.period > 0.0):
        msg = f"pid.period must be a finite number > 0, got {params.period}"
        raise ConfigError(msg)


class WheelPid:
    """Velocity-form PID with derivative on measurement and a clamped output (module docstring).

    One instance runs one wheel's speed loop and must be called once per ``params.period``.
    State (the previous output, error and two measurements) lives here because the loop
    needs it; everything else is fixed at construction.
    """

    __slots__ = (
        "_d_gain",
        "_e_prev",
        "_i_gain",
        "_kp",
        "_max",
        "_min",
        "_started",
        "_u_prev",
        "_y_prev",
        "_y_prev2",
    )

    def __init__(self, params: PidParams) -> None:
        """Set up the loop at rest (output 0).

        Raises:
            ConfigError: the parameters cannot run (see :func:`check_pid_params`).
        """
        check_pid_params(params)
        self._kp = params.kp
        self._i_gain = params.ki * params.period
        self._d_gain = params.kd / params.period
        self._min = params.output_min
        self._max = params.output_max
        self._u_prev = 0.0
        self._e_prev = 0.0
        self._y_prev = 0.0
        self._y_prev2 = 0.0
        self._started = False

    @property
    def output(self) -> float:
        """The output of the last :meth:`update` (after clamping); 0 after a reset."""
        return self._u_prev

    def reset(self) -> None:
        """Forget the past: the next :meth:`update` starts a loop at rest (output 0)."""
        self._u_prev = 0.0
        self._e_prev = 0.0
        self._started = False

    def update(self, setpoint: float, measurement: float) -> float:
        """One control step: the new output (e.g. motor voltage), within the limits.

        Args:
            setpoint: Wanted wheel speed [rad/s].
            measurement: Measured wheel speed [rad/s].

        Raises:
            ValueError: the setpoint or the measurement is not finite (a NaN would poison
                the state for good).
        """
        if not (math.isfinite(setpoint) and math.isfinite(measurement)):
            msg = f"PID inputs must be finite, got setpoint {setpoint}, measurement {measurement}"
            raise ValueError(msg)
        if not self._started:
            # A loop at rest: no derivative from an unknown past measurement.
            self._y_prev = measurement
            self._y_prev2 = measurement
            self._started = True
        error = setpoint - measurement
        output = (
            self._u_prev
            + self._kp * (error - self._e_prev)
            + self._i_gain * error
            - self._d_gain * (measurement - 2.0 * self._y_prev + self._y_prev2)
        )
        # Storing the clamped value is what makes the form anti-windup (module docstring).
        output = min(self._max, max(self._min, output))
        self._u_prev = output
        self._e_prev = error
        self._y_prev2 = self._y_prev
        self._y_prev = measurement
        return output
