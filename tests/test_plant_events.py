"""Stick-slip events located on the RK4 step's continuous extension (hha_plant/integrator.py:
``dense_component``, ``dense_slope``, ``step_to_reversal``), against known results."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

import hha_plant as hp
from hha_plant import integrator as integ
from hha_plant.dynamics import accel_stuck, sign

P = hp.ArmParams()
COEFFS = st.floats(-50.0, 50.0, allow_nan=False)


def _quadrature_stages(
    v_coeffs: tuple[float, float, float, float], span: float
) -> tuple[integ.RK4Stages, tuple[float, ...]]:
    """RK4's stages for q' = v(t), v' = a(t) with v(t) = c0 + c1 t + c2 t^2 + c3 t^3 given
    as a function of time (pure quadrature: the stages are v and a at 0, span/2, span/2
    and span), the same on all three tubes, and x = (0, 0, 0, c0, c0, c0)."""
    c0, c1, c2, c3 = v_coeffs

    def v(t: float) -> float:
        return c0 + t * (c1 + t * (c2 + t * c3))

    def a(t: float) -> float:
        return c1 + t * (2 * c2 + t * 3 * c3)

    mid = 0.5 * span
    triple = lambda f, t: (f(t), f(t), f(t))  # noqa: E731
    stages = integ.RK4Stages(
        triple(v, 0.0), triple(v, mid), triple(v, mid), triple(v, span),
        triple(a, 0.0), triple(a, mid), triple(a, mid), triple(a, span),
    )  # fmt: skip
    return stages, (0.0, 0.0, 0.0, c0, c0, c0)


@settings(max_examples=200, deadline=None)
@given(c=st.tuples(COEFFS, COEFFS, COEFFS, COEFFS), span=st.floats(1e-4, 0.1),
       u=st.floats(0.0, 1.0))  # fmt: skip
def test_the_extension_is_exact_for_cubic_velocities(c: tuple, span: float, u: float) -> None:
    """The classical RK4 extension integrates a function of degree 2 exactly (its weights
    integrate 1, s and s^2 over [0, u]): a cubic v(t) (a quadratic acceleration) and its
    slope a(t) are reproduced to rounding at every t = u span, and so is q(t) where v is
    quadratic (the position stages are v at the stage times)."""
    c0, c1, c2, c3 = c
    stages, x = _quadrature_stages(c, span)
    flat_stages, _ = _quadrature_stages((c0, c1, c2, 0.0), span)
    t = u * span
    v_exact = c0 + t * (c1 + t * (c2 + t * c3))
    a_exact = c1 + t * (2 * c2 + t * 3 * c3)
    q_exact = t * (c0 + t * (c1 / 2 + t * c2 / 3))
    scale = abs(c0) + abs(c1) * span + abs(c2) * span**2 + abs(c3) * span**3 + 1e-300
    a_scale = abs(c1) + abs(c2) * span + abs(c3) * span**2 + 1e-300
    for j in range(3):
        assert abs(integ.dense_component(x, span, stages, t, 3 + j) - v_exact) <= 1e-13 * scale
        assert abs(integ.dense_slope(span, stages, t, j) - a_exact) <= 1e-12 * a_scale
        q = integ.dense_component(x, span, flat_stages, t, j)
        assert abs(q - q_exact) <= 1e-13 * scale * span


@settings(max_examples=100, deadline=None)
@given(c=st.tuples(COEFFS, COEFFS, COEFFS, COEFFS), span=st.floats(1e-4, 0.1),
       u=st.floats(0.05, 0.95))  # fmt: skip
def test_the_slope_is_the_extensions_derivative(c: tuple, span: float, u: float) -> None:
    """dense_slope is d/dt of the velocity on the extension (central difference, any
    stages, a cubic one included)."""
    stages, x = _quadrature_stages(c, span)
    t, dt = u * span, 1e-4 * span
    numeric = (
        integ.dense_component(x, span, stages, t + dt, 3)
        - integ.dense_component(x, span, stages, t - dt, 3)
    ) / (2 * dt)
    slope = integ.dense_slope(span, stages, t, 0)
    scale = abs(c[1]) + abs(c[2]) * span + abs(c[3]) * span**2
    rounding = 1e-15 * (abs(c[0]) + scale * span) / dt  # the difference's cancellation
    assert math.isclose(numeric, slope, rel_tol=1e-6, abs_tol=1e-6 * scale + rounding)


def _moving_state() -> tuple[tuple, tuple, tuple]:
    x = (0.25, 0.15, 0.09, 0.02, -0.01, 0.015)
    return x, (30.0, -20.0, 10.0), (sign(x[3]), sign(x[4]), sign(x[5]))


def test_the_extension_starts_at_the_state_and_ends_at_the_rk4_step() -> None:
    """At t = 0 the extension is x itself; at t = span it is the RK4 step's end to a few
    ulps (its weights are the step's 1/6, 1/3, 1/3, 1/6 there)."""
    x, tau, signs = _moving_state()
    span = 1e-3
    end, stages = integ.rk4_with_stages(x, span, tau, P, signs)
    for i in range(6):
        assert integ.dense_component(x, span, stages, 0.0, i) == x[i]
        assert math.isclose(integ.dense_component(x, span, stages, span, i), end[i],
                            rel_tol=4e-16, abs_tol=1e-18)  # fmt: skip
    assert end == integ.rk4_frozen(x, span, tau, P, signs)


def _released_tube_case() -> tuple:
    """tests/test_plant_integrator.py's tube 2 released forwards that reverses in the
    same 10 ms substep (it slides 7 nm): its reversal is ill-conditioned (the tube's
    acceleration at it is about 1e-2 m/s^2)."""
    x = (0.2, 0.2, 0.09, -0.3, 0.0, 0.0)
    tau = (-21.2, -10.36, 4.57)
    p = P.replace(disturbance_gain=0.1)
    signs, stuck = integ.resolve_rest(x, tau, p, (-1.0, 0.0, 0.0), integ.NOT_STUCK, [1, 2])
    return x, tau, p, signs, stuck


def test_the_newton_step_takes_the_reversal_to_the_rk4_solutions_own() -> None:
    """The reversal located on the extension is 2.4 us off the root of the RK4 solution's
    own velocity (found to 1e-12 of the step by the Illinois search on RK4 steps, as the
    integrator did before); one Newton step brings it within 1/1000 of that, and the
    state it gives is the RK4 state at the root to 1e-6 of the tube's excursion."""
    x, tau, p, signs, stuck = _released_tube_case()
    span, j = 0.01, 1
    end, stages = integ.rk4_with_stages(x, span, tau, p, signs, stuck)
    a0 = accel_stuck(*x, *tau, p, *signs, stuck)[j]

    def on_extension(t: float) -> float:
        return integ.dense_component(x, span, stages, t, 3 + j) / t

    def on_rk4(t: float) -> float:
        return integ.rk4_frozen(x, t, tau, p, signs, stuck)[3 + j] / t

    guess = integ.event_time(a0, end[3 + j] / span, span, on_extension)
    root = integ.event_time(a0, end[3 + j] / span, span, on_rk4)
    assert 1e-6 < abs(guess - root) < 1e-5, (guess, root)
    t, y = integ.step_to_reversal(x, stages, span, tau, p, signs, stuck, j, guess)
    assert abs(t - root) < 1e-3 * abs(guess - root), (t, root)
    at_root = integ.rk4_frozen(x, root, tau, p, signs, stuck)
    assert abs(y[3 + j]) < 1e-3 * abs(at_root[3 + j] - integ.rk4_frozen(
        x, guess, tau, p, signs, stuck)[3 + j]) + 1e-15  # fmt: skip
    moved = abs(at_root[j] - x[j])
    assert 1e-9 < moved < 1e-7
    assert abs(y[j] - at_root[j]) < 1e-6 * moved
    # The carry over the 2.4 us correction, against the RK4 step to the corrected time:
    # positions to rounding (a first-order carry of q is 1.3e-13 m off), velocities to
    # 1e-10 m/s (the state at the located time is 1.1e-7 m/s off).
    direct = integ.rk4_frozen(x, t, tau, p, signs, stuck)
    assert max(abs(y[i] - direct[i]) for i in range(3)) < 1e-14, (y, direct)
    assert max(abs(y[i] - direct[i]) for i in range(3, 6)) < 1e-10, (y, direct)


def test_without_a_usable_newton_step_the_rk4_state_is_kept() -> None:
    """A zero slope, or a step that would leave (0, span], keeps the located time and the
    RK4 state there, unchanged (no division by zero, nothing clamped)."""
    x, tau, signs = _moving_state()
    span, t = 1e-3, 4e-4
    y_at_t = integ.rk4_frozen(x, t, tau, P, signs)
    zero = (0.0, 0.0, 0.0)
    flat = integ.RK4Stages(zero, zero, zero, zero, zero, zero, zero, zero)
    assert integ.step_to_reversal(x, flat, span, tau, P, signs, integ.NOT_STUCK, 0, t) == (
        t, y_at_t)  # fmt: skip
    tiny = (1e-30, 1e-30, 1e-30)
    slow = integ.RK4Stages(zero, zero, zero, zero, tiny, tiny, tiny, tiny)
    assert integ.step_to_reversal(x, slow, span, tau, P, signs, integ.NOT_STUCK, 0, t) == (
        t, y_at_t)  # fmt: skip
