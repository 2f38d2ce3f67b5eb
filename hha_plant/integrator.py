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

from hha_plant.dynamics import Vector3, _accel
from hha_plant.params import ArmParams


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
    for joint, (lo, hi) in enumerate(p.stroke_ranges):
        if not (lo <= q[joint] <= hi):
            raise StrokeRangeError(
                f"q{joint + 1} = {q[joint]:.6f} m left the stroke range [{lo}, {hi}] m of "
                f"slip tube S{joint + 1} at t = {t:.6f} s"
            )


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

    q: m; dq: m/s. Raises ``ValueError`` for a non-positive or non-finite ``h``, a
    ``substeps`` < 1, or non-finite thrust; ``StrokeRangeError`` if a tube leaves its
    stroke and ``PlantDivergenceError`` on NaN/inf, both naming the time.
    """
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"step size h must be a finite number > 0 s, got {h!r}")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    t1, t2, t3 = (float(x) for x in tau)
    if not (math.isfinite(t1) and math.isfinite(t2) and math.isfinite(t3)):
        raise ValueError(f"thrust tau must be finite, got {tuple(tau)} at t = {t:.6f} s")
    q1, q2, q3 = (float(x) for x in q)
    v1, v2, v3 = (float(x) for x in dq)
    dt = h / substeps
    half = 0.5 * dt
    sixth = dt / 6.0
    for k in range(substeps):
        try:
            a1, a2, a3 = _accel(q1, q2, q3, v1, v2, v3, t1, t2, t3, p)
            b1, b2, b3 = _accel(
                q1 + half * v1, q2 + half * v2, q3 + half * v3,
                v1 + half * a1, v2 + half * a2, v3 + half * a3, t1, t2, t3, p,
            )  # fmt: skip
            w1, w2, w3 = v1 + half * a1, v2 + half * a2, v3 + half * a3
            c1, c2, c3 = _accel(
                q1 + half * w1, q2 + half * w2, q3 + half * w3,
                v1 + half * b1, v2 + half * b2, v3 + half * b3, t1, t2, t3, p,
            )  # fmt: skip
            x1, x2, x3 = v1 + half * b1, v2 + half * b2, v3 + half * b3
            y1, y2, y3 = v1 + dt * c1, v2 + dt * c2, v3 + dt * c3
            d1, d2, d3 = _accel(q1 + dt * x1, q2 + dt * x2, q3 + dt * x3, y1, y2, y3, t1, t2, t3, p)
        except (ValueError, ZeroDivisionError) as exc:  # acos/sqrt domain: not assembled
            raise StrokeRangeError(
                f"the linkage cannot be assembled during the step at t = "
                f"{t + k * dt:.6f} s (q = {(q1, q2, q3)}): {exc}"
            ) from exc
        q1 += sixth * (v1 + 2 * w1 + 2 * x1 + y1)
        q2 += sixth * (v2 + 2 * w2 + 2 * x2 + y2)
        q3 += sixth * (v3 + 2 * w3 + 2 * x3 + y3)
        v1 += sixth * (a1 + 2 * b1 + 2 * c1 + d1)
        v2 += sixth * (a2 + 2 * b2 + 2 * c2 + d2)
        v3 += sixth * (a3 + 2 * b3 + 2 * c3 + d3)
        _check_state(t + (k + 1) * dt, (q1, q2, q3), (v1, v2, v3), p)
    return StepResult(q=(q1, q2, q3), dq=(v1, v2, v3))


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
