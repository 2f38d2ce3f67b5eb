"""A reference integrator for the plant: scipy's DOP853 between located stick-slip events.

``reference_step`` advances the same hybrid model as :func:`hha_plant.rk4_step` (thrust
held over the step, eq. (20)'s Coulomb term as stick-slip friction), but integrates each
smooth piece with ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) and finds the
reversals and breakaways with solve_ivp's own event location. The mode rules at an event
(who sticks, who moves off) are the plant's own (``resolve_rest``, ``after_event``);
everything else is independent of the fixed-step integrator, so the two can be compared.
Needs scipy; not part of the FMU.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from hha_plant.dynamics import Vector3, accel_stuck, sign
from hha_plant.integrator import (
    NOT_STUCK,
    Flags3,
    StepResult,
    after_event,
    resolve_rest,
    stick_ratio,
)
from hha_plant.params import ArmParams

#: Events handled in one step before giving up (a tube chattering between stick and slip).
MAX_EVENTS_PER_STEP = 64


def reference_step(
    q: Sequence[float],
    dq: Sequence[float],
    tau: Sequence[float],
    h: float,
    p: ArmParams,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> StepResult:
    """Advance by ``h`` (s) under constant thrust ``tau`` (N) from q (m), dq (m/s)."""
    thrust: Vector3 = (float(tau[0]), float(tau[1]), float(tau[2]))
    x = np.array([*q, *dq], dtype=float)
    signs: Vector3 = (sign(x[3]), sign(x[4]), sign(x[5]))
    stuck: Flags3 = NOT_STUCK
    at_rest = [j for j in range(3) if signs[j] == 0.0] if p.disturbance_gain else []
    if at_rest:
        signs, stuck = resolve_rest(tuple(x), thrust, p, signs, stuck, at_rest)  # type: ignore[arg-type]
    t = 0.0
    for _ in range(MAX_EVENTS_PER_STEP):
        modes = (signs, stuck)

        def rhs(_t: float, y: np.ndarray, modes: tuple = modes) -> np.ndarray:
            s, k = modes
            a = accel_stuck(*y, *thrust, p, *s, k)[:3]
            return np.array([y[3], y[4], y[5], *a])

        events, kinds = _events(thrust, p, signs, stuck)
        sol = solve_ivp(
            rhs, (t, h), x, method="DOP853", rtol=rtol, atol=atol, events=events or None
        )
        if sol.status != 1:  # reached h
            x = sol.y[:, -1]
            break
        hit = min(
            (float(sol.t_events[i][0]), i) for i in range(len(events)) if len(sol.t_events[i])
        )
        t = hit[0]
        x = np.array(sol.y_events[hit[1]][0], dtype=float)
        kind, joint = kinds[hit[1]]
        after, signs, stuck = after_event(tuple(x), thrust, p, signs, stuck, joint, kind)  # type: ignore[arg-type]
        x = np.array(after, dtype=float)
        if h - t <= 1e-12 * h:
            break
    else:
        raise RuntimeError(f"more than {MAX_EVENTS_PER_STEP} stick-slip events in one step")
    return StepResult(q=(x[0], x[1], x[2]), dq=(x[3], x[4], x[5]))


def _events(
    thrust: Vector3, p: ArmParams, signs: Vector3, stuck: Flags3
) -> tuple[list[Callable[[float, np.ndarray], float]], list[tuple[str, int]]]:
    """The terminal solve_ivp events of the current modes: a stuck tube breaking away, a
    sliding one reversing; with their (kind, joint)."""
    events: list[Callable[[float, np.ndarray], float]] = []
    kinds: list[tuple[str, int]] = []
    if not p.disturbance_gain:
        return events, kinds
    modes = (signs, stuck)
    for j in range(3):
        if stuck[j]:

            def slip(_t: float, y: np.ndarray, j: int = j, modes: tuple = modes) -> float:
                return abs(stick_ratio(tuple(y), thrust, p, *modes, j)) - 1.0

            slip.terminal, slip.direction = True, 1.0  # type: ignore[attr-defined]
            events.append(slip)
            kinds.append(("breakaway", j))
        elif signs[j] != 0.0:

            def reverse(_t: float, y: np.ndarray, j: int = j) -> float:
                return float(y[3 + j])

            reverse.terminal, reverse.direction = True, -signs[j]  # type: ignore[attr-defined]
            events.append(reverse)
            kinds.append(("reversal", j))
    return events, kinds

