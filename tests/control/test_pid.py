from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigator.config import ConfigError, PidParams
from navigator.control.pid import WheelPid

# Simple numbers for hand computation: ki T = 1, kd / T = 5.
HAND = PidParams(kp=2.0, ki=10.0, kd=0.5, output_min=-100.0, output_max=100.0, period=0.1)

# A first-order DC motor seen from the wheel: tau dw/dt = -w + K u, discretised exactly at
# the controller period (zero-order hold). 24 V drives it to 9.6 rad/s, above the default
# vehicle's 7.85 rad/s wheel limit, as a geared motor with headroom would.
MOTOR_GAIN = 0.4  # [rad/s per V]
MOTOR_TAU = 0.2  # [s]

Controller = Callable[[float, float], float]


def run_motor(
    controller: Controller, setpoints: Sequence[float], period: float
) -> list[tuple[float, float, float]]:
    """Drive the motor model from rest; (setpoint, measured speed, output) at every step."""
    decay = math.exp(-period / MOTOR_TAU)
    speed = 0.0
    trace = []
    for setpoint in setpoints:
        output = controller(setpoint, speed)
        trace.append((setpoint, speed, output))
        speed = decay * speed + (1.0 - decay) * MOTOR_GAIN * output
    return trace


class NaivePositionalPid:
    """The textbook positional PI(D) with the output clamped but the integral left free."""

    def __init__(self, params: PidParams) -> None:
        self.params = params
        self.integral = 0.0
        self.previous_measurement: float | None = None

    def __call__(self, setpoint: float, measurement: float) -> float:
        p = self.params
        error = setpoint - measurement
        self.integral += error * p.period
        previous = measurement if self.previous_measurement is None else self.previous_measurement
        self.previous_measurement = measurement
        raw = p.kp * error + p.ki * self.integral - p.kd * (measurement - previous) / p.period
        return min(p.output_max, max(p.output_min, raw))


def steps_to_leave_upper_limit(trace: list[tuple[float, float, float]], params: PidParams) -> int:
    """Updates, after the error first turns negative, during which the output stays at max."""
    first = next(k for k, (r, y, _u) in enumerate(trace) if r - y < 0.0)
    return next(k for k in range(first, len(trace)) if trace[k][2] < params.output_max) - first


# --- hand-computed ----------------------------------------------------------------------------


def test_first_steps_hand_computed() -> None:
    pid = WheelPid(HAND)
    # k=0: e=1, loop at rest: u = 2*1 + 1*1 = 3.
    assert pid.update(1.0, 0.0) == pytest.approx(3.0, rel=1e-12)
    # k=1: e=0.8: u = 3 + 2*(0.8 - 1) + 0.8 - 5*(0.2 - 0 + 0) = 2.4.
    assert pid.update(1.0, 0.2) == pytest.approx(2.4, rel=1e-12)
    # k=2: e=0.5: u = 2.4 + 2*(0.5 - 0.8) + 0.5 - 5*(0.5 - 0.4 + 0) = 1.8.
    assert pid.update(1.0, 0.5) == pytest.approx(1.8, rel=1e-12)
    # k=3: e=0.1: u = 1.8 + 2*(0.1 - 0.5) + 0.1 - 5*(0.9 - 1.0 + 0.2) = 0.6; the positional
    # form gives the same: 2*0.1 + 1*(1 + 0.8 + 0.5 + 0.1) - 5*(0.9 - 0.5) = 0.6.
    assert pid.update(1.0, 0.9) == pytest.approx(0.6, rel=1e-12)
    assert pid.output == pytest.approx(0.6, rel=1e-12)


def test_clamped_output_is_what_the_next_step_builds_on() -> None:
    params = PidParams(kp=2.0, ki=10.0, kd=0.5, output_min=-2.5, output_max=2.5, period=0.1)
    pid = WheelPid(params)
    assert pid.update(1.0, 0.0) == 2.5  # 3 clamped
    # From the clamped 2.5, not the unclamped 3: 2.5 - 0.4 + 0.8 - 1.0 = 1.9.
    assert pid.update(1.0, 0.2) == pytest.approx(1.9, rel=1e-12)


def test_setpoint_step_gives_no_derivative_kick() -> None:
    pid = WheelPid(HAND)
    for _ in range(5):
        assert pid.update(1.0, 1.0) == 0.0  # at rest on the setpoint
    # Setpoint 1 -> 3 with the wheel still at 1: only P and I answer, 2*2 + 1*2 = 6. A
    # derivative on the error would add kd/T * 2 = 10 more.
    assert pid.update(3.0, 1.0) == pytest.approx(6.0, rel=1e-12)
    # The measurement moving does drive the derivative: y 1 -> 1.5 gives -5*0.5 from it.
    # u = 6 + 2*(1.5 - 2) + 1.5 - 5*(1.5 - 2 + 1) = 6 - 1 + 1.5 - 2.5 = 4.
    assert pid.update(3.0, 1.5) == pytest.approx(4.0, rel=1e-12)


def test_reset_starts_a_fresh_loop() -> None:
    pid = WheelPid(HAND)
    for measurement in (0.0, 0.3, 0.7):
        pid.update(2.0, measurement)
    pid.reset()
    assert pid.output == 0.0
    fresh = WheelPid(HAND)
    for measurement in (0.5, 0.1, -0.2):
        assert pid.update(1.0, measurement) == fresh.update(1.0, measurement)


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"kp": -1.0}, "pid.kp"),
        ({"ki": math.nan}, "pid.ki"),
        ({"kd": math.inf}, "pid.kd"),
        ({"output_min": 5.0, "output_max": 5.0}, "pid.output_min"),
        ({"period": 0.0}, "pid.period"),
    ],
)
def test_unusable_parameters_name_the_field(changes: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        WheelPid(PidParams(**changes))


def test_non_finite_input_is_rejected() -> None:
    pid = WheelPid(PidParams())
    with pytest.raises(ValueError, match="measurement nan"):
        pid.update(1.0, math.nan)


# --- saturation -------------------------------------------------------------------------------


def test_leaves_saturation_at_once_when_the_error_changes_sign() -> None:
    params = PidParams()  # kp 8, ki 40, +-24 V, 100 Hz
    # 20 rad/s cannot be reached (the motor tops out at 9.6 rad/s at 24 V): 5 s pinned at
    # +24 V, then the setpoint is reversed to -5 rad/s.
    setpoints = [20.0] * 500 + [-5.0] * 1000
    ours = run_motor(WheelPid(params).update, setpoints, params.period)
    naive = run_motor(NaivePositionalPid(params), setpoints, params.period)
    assert ours[499][2] == params.output_max  # really saturated before the reversal
    assert naive[499][2] == params.output_max
    ours_steps = steps_to_leave_upper_limit(ours, params)
    naive_steps = steps_to_leave_upper_limit(naive, params)
    assert ours_steps <= 3
    # The free integral holds ~52 rad * 40 = 2080 V and unwinds by 40 * 0.01 * 14.6 V per
    # step: some 345 steps (3.5 s) of full forward voltage against a reverse command.
    assert naive_steps > 100
    # And ours then reaches the new setpoint.
    assert ours[-1][1] == pytest.approx(-5.0, abs=1e-3)


def test_no_windup_overshoot_on_a_step_into_saturation() -> None:
    params = PidParams()
    # 9 rad/s needs 22.5 V at steady state; on the way up the output is pinned at 24 V.
    setpoints = [9.0] * 500
    ours = run_motor(WheelPid(params).update, setpoints, params.period)
    naive = run_motor(NaivePositionalPid(params), setpoints, params.period)
    ours_overshoot = max(y for _r, y, _u in ours) - 9.0
    naive_overshoot = max(y for _r, y, _u in naive) - 9.0
    assert ours_overshoot < 0.01
    assert naive_overshoot > 0.3  # the wound-up integral carries the wheel past 9 rad/s


def test_closed_loop_step_response_settles_on_the_setpoint() -> None:
    params = PidParams()
    trace = run_motor(WheelPid(params).update, [5.0] * 300, params.period)
    speeds = [y for _r, y, _u in trace]
    assert max(speeds) < 5.0 * 1.01  # under 1 % overshoot
    assert all(abs(y - 5.0) < 0.05 for y in speeds[100:])  # within 1 % after 1 s
    assert speeds[-1] == pytest.approx(5.0, abs=1e-4)
    # At steady state the integral alone holds the 12.5 V the motor needs for 5 rad/s.
    assert trace[-1][2] == pytest.approx(5.0 / MOTOR_GAIN, abs=1e-3)


# --- properties -------------------------------------------------------------------------------

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
gains = st.floats(min_value=0.0, max_value=100.0)


@settings(max_examples=60)
@given(
    kp=gains,
    ki=gains,
    kd=gains,
    limit=st.floats(min_value=0.1, max_value=50.0),
    inputs=st.lists(st.tuples(finite, finite), min_size=1, max_size=40),
)
def test_output_always_within_limits(
    kp: float, ki: float, kd: float, limit: float, inputs: list[tuple[float, float]]
) -> None:
    params = PidParams(kp=kp, ki=ki, kd=kd, output_min=-limit, output_max=0.5 * limit)
    pid = WheelPid(params)
    for setpoint, measurement in inputs:
        output = pid.update(setpoint, measurement)
        assert params.output_min <= output <= params.output_max


@settings(max_examples=60)
@given(
    kp=gains,
    ki=gains,
    kd=st.floats(min_value=0.0, max_value=1.0),
    inputs=st.lists(
        st.tuples(
            st.floats(min_value=-10.0, max_value=10.0), st.floats(min_value=-10.0, max_value=10.0)
        ),
        min_size=1,
        max_size=30,
    ),
)
def test_equals_the_positional_form_while_unsaturated(
    kp: float, ki: float, kd: float, inputs: list[tuple[float, float]]
) -> None:
    # Limits far beyond anything these inputs can drive: neither form ever clamps.
    params = PidParams(kp=kp, ki=ki, kd=kd, output_min=-1e9, output_max=1e9)
    pid = WheelPid(params)
    reference = NaivePositionalPid(params)
    for setpoint, measurement in inputs:
        assert pid.update(setpoint, measurement) == pytest.approx(
            reference(setpoint, measurement), rel=1e-9, abs=1e-9
        )
