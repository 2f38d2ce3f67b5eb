"""Fixed-step integration of the full plant (classical 4th-order Runge-Kutta).

The thrust is held constant over a step (zero-order hold, as a co-simulation
master applies it). A step of length ``h`` is split into ``substeps`` RK4 steps.
Plain Python floats only, so the FMU can run it without numpy. Time is always
``t0 + n * h``; it is never accumulated.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from hha_plant.dynamics import Vector3, accel_signed, accel_stuck, sign
from hha_plant.params import ArmParams
from hha_plant.validators import outside_stroke


class PlantDivergenceError(ArithmeticError):
    """The plant state became NaN or infinite; the message gives the time, s."""


class StrokeRangeError(ValueError):
    """A slip tube left its stroke range (or the linkage could not be assembled)."""


@dataclass(frozen=True)
class StepResult:
    """State after one communication step."""

    q: Vector3
    """Slip-tube positions (q1, q2, q3), m."""
    dq: Vector3
    """Slip-tube velocities, m/s."""


def _check_state(t: float, q: Vector3, dq: Vector3, p: ArmParams) -> None:
    for joint in range(3):
        if not (math.isfinite(q[joint]) and math.isfinite(dq[joint])):
            raise PlantDivergenceError(
                f"plant state is not finite at t = {t:.6f} s: q = {q}, dq = {dq}"
            )
    joint = outside_stroke(q, p.stroke_ranges)
    if joint is not None:
        lo, hi = p.stroke_ranges[joint]
        raise StrokeRangeError(
            f"q{joint + 1} = {q[joint]:.6f} m left the stroke range [{lo}, {hi}] m of "
            f"slip tube S{joint + 1} at t = {t:.6f} s"
        )


#: Stick-slip events (a tube reversing, or a stuck tube breaking away) located per substep;
#: past this many in one substep the rest of it is a plain step with the modes it has.
MAX_EVENTS_PER_SUBSTEP = 8
#: Time tolerance of an event located on the step's continuous extension, relative to the
#: substep length (``event_time``; a reversal then takes one Newton step on the RK4
#: solution, ``step_to_reversal``).
EVENT_TIME_TOLERANCE = 1e-12

State6 = tuple[float, float, float, float, float, float]
Flags3 = tuple[bool, bool, bool]
NOT_STUCK: Flags3 = (False, False, False)


@dataclass(frozen=True)
class RK4Stages:
    """The four evaluations of one RK4 step, per joint (``hha_step.c``'s rk4_stages)."""

    v: Vector3
    """Velocity at the first stage (the step's start), m/s."""
    w: Vector3
    """Velocity at the second stage, m/s."""
    x: Vector3
    """Velocity at the third stage, m/s."""
    y: Vector3
    """Velocity at the fourth stage, m/s."""
    a: Vector3
    """Acceleration at the first stage, m/s^2."""
    b: Vector3
    """Acceleration at the second stage, m/s^2."""
    c: Vector3
    """Acceleration at the third stage, m/s^2."""
    d: Vector3
    """Acceleration at the fourth stage, m/s^2."""


def _rk4(
    x: State6, dt: float, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3
) -> tuple[State6, tuple[Vector3, ...]]:
    """One classical RK4 step of length dt (s) with the Coulomb signs of eq. (20) held and
    the ``stuck`` tubes held at rest: the state at its end, and its stages as plain tuples
    in ``RK4Stages``' order (a step whose stages are not wanted does not pay for the
    dataclass: ``rk4_frozen`` is the plant's every step)."""
    q1, q2, q3, v1, v2, v3 = x
    t1, t2, t3 = tau
    s1, s2, s3 = signs
    if stuck == NOT_STUCK:
        acc = accel_signed

        def accel(*state: float) -> Vector3:
            return acc(*state, t1, t2, t3, p, s1, s2, s3)
    else:

        def accel(*state: float) -> Vector3:
            return accel_stuck(*state, t1, t2, t3, p, s1, s2, s3, stuck)[:3]

    half = 0.5 * dt
    a1, a2, a3 = accel(q1, q2, q3, v1, v2, v3)
    w1, w2, w3 = v1 + half * a1, v2 + half * a2, v3 + half * a3
    b1, b2, b3 = accel(q1 + half * v1, q2 + half * v2, q3 + half * v3, w1, w2, w3)
    x1, x2, x3 = v1 + half * b1, v2 + half * b2, v3 + half * b3
    c1, c2, c3 = accel(q1 + half * w1, q2 + half * w2, q3 + half * w3, x1, x2, x3)
    y1, y2, y3 = v1 + dt * c1, v2 + dt * c2, v3 + dt * c3
    d1, d2, d3 = accel(q1 + dt * x1, q2 + dt * x2, q3 + dt * x3, y1, y2, y3)
    sixth = dt / 6.0
    end = (
        q1 + sixth * (v1 + 2 * w1 + 2 * x1 + y1),
        q2 + sixth * (v2 + 2 * w2 + 2 * x2 + y2),
        q3 + sixth * (v3 + 2 * w3 + 2 * x3 + y3),
        v1 + sixth * (a1 + 2 * b1 + 2 * c1 + d1),
        v2 + sixth * (a2 + 2 * b2 + 2 * c2 + d2),
        v3 + sixth * (a3 + 2 * b3 + 2 * c3 + d3),
    )
    stages = (
        (v1, v2, v3), (w1, w2, w3), (x1, x2, x3), (y1, y2, y3), (a1, a2, a3), (b1, b2, b3),
        (c1, c2, c3), (d1, d2, d3),
    )  # fmt: skip
    return end, stages


def rk4_frozen(
    x: State6, dt: float, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3 = NOT_STUCK
) -> State6:
    """One classical RK4 step of length dt (s) with the Coulomb signs of eq. (20) held and
    the ``stuck`` tubes held at rest: the state at its end."""
    return _rk4(x, dt, tau, p, signs, stuck)[0]


def rk4_with_stages(
    x: State6, dt: float, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3 = NOT_STUCK
) -> tuple[State6, RK4Stages]:
    """``rk4_frozen``'s step: the state at its end, and its stages."""
    end, stages = _rk4(x, dt, tau, p, signs, stuck)
    return end, RK4Stages(*stages)


def dense_component(x: State6, span: float, st: RK4Stages, t: float, i: int) -> float:
    """Component i (q1, q2, q3, v1, v2, v3; m or m/s) at t (s) in [0, span] of the
    continuous extension of the RK4 step of length span from x with stages st.

    It is classical RK4's own extension (third order, the weights b_i(u) of u = t / span
    below, which are the step's 1/6, 1/3, 1/3, 1/6 at u = 1), so it costs no evaluation
    of the dynamics: an event is located on it, and the step to the event is then made."""
    u = t / span
    b1 = u * (1.0 + u * (-1.5 + u * (2.0 / 3.0)))
    b2 = u * u * (1.0 - u * (2.0 / 3.0))
    b4 = u * u * (-0.5 + u * (2.0 / 3.0))
    if i < 3:
        return x[i] + span * (b1 * st.v[i] + b2 * (st.w[i] + st.x[i]) + b4 * st.y[i])
    j = i - 3
    return x[i] + span * (b1 * st.a[j] + b2 * (st.b[j] + st.c[j]) + b4 * st.d[j])


def stick_ratio(x: State6, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3, j: int):
    """s* of stuck tube j at state x (friction needed over Coulomb force; |s*| > 1: it slips)."""
    return accel_stuck(*x, *tau, p, *signs, stuck)[3 + j]


#: Modes a tube at rest can take, in the order ``resolve_rest`` tries them: held by
#: friction (0), or sliding off forwards (+1) or backwards (-1).
REST_MODES = (0.0, 1.0, -1.0)


def _modes_consistent(
    x: State6, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3, check: list[int]
) -> bool:
    """Whether the tubes in ``check`` (all at rest) are in a Filippov-consistent mode: a
    held tube needs at most the Coulomb force (|s*| <= 1), a sliding one accelerates the
    way its Coulomb sign says it moves (a_j s_j > 0)."""
    acc = accel_stuck(*x, *tau, p, *signs, stuck)
    for j in check:
        if stuck[j]:
            if abs(acc[3 + j]) > 1.0:
                return False
        elif acc[j] * signs[j] <= 0.0:
            return False
    return True


def resolve_rest(
    x: State6, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3, at_rest: list[int]
) -> tuple[Vector3, Flags3]:
    """Modes of the tubes at rest (v = 0), all decided together.

    eq. (20)'s sgn(0) is, in Filippov's sense, any value in [-1, 1]. The tubes at rest
    then solve a small complementarity problem: each either sticks (acceleration 0, the
    friction it needs within the Coulomb force) or slides with the full Coulomb force
    against the direction it accelerates. It is the optimality condition of a strictly
    convex problem (min 1/2 a'Ma - f'a + sum_j c_j |a_j|), so exactly one combination of
    modes is consistent. With three tubes at most there are 3^3 combinations: they are
    tried in a fixed order (``REST_MODES`` per tube, the first tube slowest), so sticking,
    the common case, costs one evaluation. Deciding tube by tube instead can release a
    tube in a direction that the next release reverses, and friction then pushes it along
    its motion for the whole step (first-order error). If rounding leaves no combination
    consistent (a tube exactly at its breakaway limit), every tube at rest is held."""
    n = len(at_rest)
    for code in range(3**n):
        s, k = list(signs), list(stuck)
        for position, j in enumerate(at_rest):
            mode = REST_MODES[(code // 3 ** (n - 1 - position)) % 3]
            s[j], k[j] = mode, mode == 0.0
        modes = ((s[0], s[1], s[2]), (k[0], k[1], k[2]))
        if _modes_consistent(x, tau, p, *modes, at_rest):
            return modes
    s, k = list(signs), list(stuck)
    for j in at_rest:
        s[j], k[j] = 0.0, True
    return (s[0], s[1], s[2]), (k[0], k[1], k[2])


def event_time(f0: float, f1: float, span: float, f: Callable[[float], float]) -> float:
    """Root in (0, span] s of f, which has f(0) = f0 and f(span) = f1 of opposite signs
    (Illinois regula falsi); returns a time at or just past the root."""
    lo, hi, f_lo, f_hi = 0.0, span, f0, f1
    side = 0
    for _ in range(60):
        if hi - lo <= EVENT_TIME_TOLERANCE * span:
            break
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not (lo < mid < hi):
            mid = 0.5 * (lo + hi)
        f_mid = f(mid)
        if f_mid == 0.0:
            return mid
        if (f_mid > 0) == (f_lo > 0):
            lo, f_lo = mid, f_mid
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = mid, f_mid
            if side == 1:
                f_lo *= 0.5
            side = 1
    return hi


def _first_event(
    x: State6, end: State6, st: RK4Stages, span: float, tau: Vector3, p: ArmParams,
    signs: Vector3, stuck: Flags3,
) -> tuple[float, int, str] | None:  # fmt: skip
    """Earliest (time s, joint, "reversal" | "breakaway") in (0, span] of the step from x
    that ends at ``end`` (stages ``st``) with these modes, or None.

    Each event is a root on the step's continuous extension (``dense_component``): a
    reversal costs no evaluation of the dynamics, a breakaway one per iteration (the
    friction needed at the extension's state). A tube that starts the interval at rest
    (just released) has v_j(0) = 0, which is no bracket; its reversal is searched as a
    root of v_j(t) / t, which starts at a_j(0) (of the tube's sign, see ``resolve_rest``)
    and has the same roots for t > 0."""

    def velocity(t: float, j: int) -> float:
        return dense_component(x, span, st, t, 3 + j)

    def state(t: float) -> State6:
        return tuple(dense_component(x, span, st, t, i) for i in range(6))  # type: ignore[return-value]

    def slip_margin(xt: State6, j: int) -> float:
        return abs(stick_ratio(xt, tau, p, signs, stuck, j)) - 1.0

    events: list[tuple[float, int, str]] = []
    for j in range(3):
        if not stuck[j] and end[3 + j] * signs[j] < 0.0:
            if x[3 + j] == 0.0:
                a0 = accel_stuck(*x, *tau, p, *signs, stuck)[j]
                t_j = event_time(a0, end[3 + j] / span, span, lambda t, j=j: velocity(t, j) / t)
            else:
                t_j = event_time(x[3 + j], end[3 + j], span, lambda t, j=j: velocity(t, j))
            events.append((t_j, j, "reversal"))
        elif stuck[j]:
            margin_end = slip_margin(end, j)
            if margin_end > 0.0:
                t_j = event_time(
                    slip_margin(x, j), margin_end, span, lambda t, j=j: slip_margin(state(t), j)
                )
                events.append((t_j, j, "breakaway"))
    return min(events) if events else None


def dense_slope(span: float, st: RK4Stages, t: float, j: int) -> float:
    """d/dt of ``dense_component(x, span, st, t, 3 + j)``: tube j's acceleration on the
    extension at t (s), m/s^2."""
    u = t / span
    b1 = 1.0 + u * (-3.0 + u * 2.0)
    b2 = u * (2.0 - u * 2.0)
    b4 = u * (-1.0 + u * 2.0)
    return b1 * st.a[j] + b2 * (st.b[j] + st.c[j]) + b4 * st.d[j]


def step_to_reversal(
    x: State6, st: RK4Stages, span: float, tau: Vector3, p: ArmParams, signs: Vector3,
    stuck: Flags3, j: int, t: float,
) -> tuple[float, State6]:  # fmt: skip
    """(time s, state) of tube j's reversal, located at t on the extension of the step of
    length span from x (stages st).

    The RK4 step to t is made. Its velocity of tube j there is the extension's error; one
    Newton step on it (with the extension's slope) gives the correction dt to the time,
    and every tube is carried over dt to second order (q += dt (v + dt a / 2), v += dt a,
    a the extension's slope). A tube that barely moves (slope near zero at its
    reversal) is where this matters: its reversal time is ill-conditioned on the
    extension. Without a usable step (zero slope, or outside (0, span]) the state at t is
    kept."""
    y = rk4_frozen(x, t, tau, p, signs, stuck)
    slope = dense_slope(span, st, t, j)
    if slope == 0.0:
        return t, y
    dt = -y[3 + j] / slope
    after = t + dt
    if not (0.0 < after <= span):
        return t, y
    q, v = list(y[:3]), list(y[3:])
    for i in range(3):
        a = dense_slope(span, st, t, i)
        q[i] += dt * (v[i] + 0.5 * dt * a)
        v[i] += dt * a
    return after, (q[0], q[1], q[2], v[0], v[1], v[2])


def after_event(
    x: State6, tau: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3, joint: int,
    kind: str,
) -> tuple[State6, Vector3, Flags3]:  # fmt: skip
    """State and modes just after an event of ``joint`` at state x. A reversing tube is
    brought to rest; then every tube at rest (it, and the stuck ones, whose holding force
    the new mode changes) is decided again by ``resolve_rest``. A breaking-away tube
    slides off the way the friction it needed points, and the stuck ones are decided
    again with it sliding."""
    s, k = list(signs), list(stuck)
    if kind == "reversal":
        x = (*x[: 3 + joint], 0.0, *x[4 + joint :])  # type: ignore[assignment]
        s[joint], k[joint] = 0.0, True
    else:
        ratio = stick_ratio(x, tau, p, signs, stuck, joint)
        s[joint], k[joint] = (1.0 if ratio > 0 else -1.0), False
    at_rest = [j for j in range(3) if k[j]]
    signs, stuck = (s[0], s[1], s[2]), (k[0], k[1], k[2])
    return (x, *resolve_rest(x, tau, p, signs, stuck, at_rest))


def _substep(x: State6, dt: float, tau: Vector3, p: ArmParams) -> State6:
    """Advance by dt (s), treating eq. (20)'s Coulomb term sgn(q') as stick-slip friction.

    sgn(q') is discontinuous where a tube reverses, and a plain RK4 step across that is
    only first-order accurate. So each reversal is located (on the step's continuous
    extension to ``EVENT_TIME_TOLERANCE``, then one Newton step on the RK4 solution:
    ``step_to_reversal``), the tube is brought to rest there and then sticks or moves off
    (``resolve_rest``); a stuck tube is held at rest until the friction it needs exceeds
    the Coulomb force, and that breakaway is located too (on the extension). Between
    events the motion is smooth and RK4 keeps its fourth order."""
    signs = (sign(x[3]), sign(x[4]), sign(x[5]))
    if not p.disturbance_gain:
        return rk4_frozen(x, dt, tau, p, signs)
    at_rest = [j for j in range(3) if signs[j] == 0.0]
    signs, stuck = resolve_rest(x, tau, p, signs, NOT_STUCK, at_rest)
    remaining = dt
    for _ in range(MAX_EVENTS_PER_SUBSTEP):
        end, stages = rk4_with_stages(x, remaining, tau, p, signs, stuck)
        event = _first_event(x, end, stages, remaining, tau, p, signs, stuck)
        if event is None:
            return end
        t_event, joint, kind = event
        if kind == "reversal":
            t_event, x = step_to_reversal(
                x, stages, remaining, tau, p, signs, stuck, joint, t_event
            )
        else:
            x = rk4_frozen(x, t_event, tau, p, signs, stuck)
        x, signs, stuck = after_event(x, tau, p, signs, stuck, joint, kind)
        remaining -= t_event
        if remaining <= EVENT_TIME_TOLERANCE * dt:
            return x
    return rk4_frozen(x, remaining, tau, p, signs, stuck)


def rk4_step(
    t: float,
    q: Sequence[float],
    dq: Sequence[float],
    tau: Sequence[float],
    h: float,
    p: ArmParams,
    substeps: int = 1,
) -> StepResult:
    """Advance the plant from time ``t`` (s) by ``h`` (s) under constant thrust ``tau`` (N).

    q: m; dq: m/s. ``substeps`` RK4 steps per ``h``; velocity reversals inside a substep
    are located and stepped across (see ``_substep``). Raises ``ValueError`` for a
    non-positive or non-finite ``h``, a ``substeps`` < 1, or non-finite thrust;
    ``StrokeRangeError`` if a tube leaves its stroke and ``PlantDivergenceError`` on
    NaN/inf, both naming the time.
    """
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"step size h must be a finite number > 0 s, got {h!r}")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    thrust = (float(tau[0]), float(tau[1]), float(tau[2]))
    if not all(math.isfinite(x) for x in thrust):
        raise ValueError(f"thrust tau must be finite, got {tuple(tau)} at t = {t:.6f} s")
    x: State6 = (float(q[0]), float(q[1]), float(q[2]), float(dq[0]), float(dq[1]), float(dq[2]))
    dt = h / substeps
    for k in range(substeps):
        try:
            x = _substep(x, dt, thrust, p)
        except (ValueError, ZeroDivisionError) as exc:  # acos/sqrt domain: not assembled
            raise StrokeRangeError(
                f"the linkage cannot be assembled during the step at t = "
                f"{t + k * dt:.6f} s (q = {x[:3]}): {exc}"
            ) from exc
        _check_state(t + (k + 1) * dt, x[:3], x[3:], p)
    return StepResult(q=x[:3], dq=x[3:])


def simulate_open_loop(
    q0: Sequence[float],
    dq0: Sequence[float],
    thrust: Callable[[float], Sequence[float]],
    t_end: float,
    h: float,
    p: ArmParams,
    substeps: int = 1,
    t0: float = 0.0,
) -> list[tuple[float, Vector3, Vector3]]:
    """Integrate from ``t0`` to ``t_end`` (s) with thrust ``thrust(t)`` (N) held per step.

    Returns ``[(t, q, dq), ...]`` at ``t = t0 + n h`` including the initial state.
    """
    n_steps = round((t_end - t0) / h)
    if n_steps < 1 or abs(t0 + n_steps * h - t_end) > 1e-9 * max(1.0, abs(t_end)):
        raise ValueError(f"(t_end - t0) = {t_end - t0} s must be a positive multiple of h = {h} s")
    q = tuple(float(x) for x in q0)
    dq = tuple(float(x) for x in dq0)
    _check_state(t0, q, dq, p)  # type: ignore[arg-type]
    out = [(t0, q, dq)]
    for n in range(n_steps):
        t = t0 + n * h
        res = rk4_step(t, q, dq, thrust(t), h, p, substeps)
        q, dq = res.q, res.dq
        out.append((t0 + (n + 1) * h, q, dq))
    return out  # type: ignore[return-value]
