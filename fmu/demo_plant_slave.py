"""A second plant to show reuse of the controller FMU: three decoupled mass-damper joints.

This file is the pythonfmu script of ``MassDamper3.fmu``. Per joint i::

    m_i q_i'' + c_i q_i' + f_i = tau_i

with mass m_i (kg), viscous damping c_i (N s/m) and a constant load f_i (N, e.g. a
weight the joint holds up), driven by the thrust tau_i (N) held over each
communication step. The interface mirrors the HHA plant FMU (inputs ``tau1..3``,
outputs ``q1..3``, ``dq1..3`` and the load ``D1..3``), so the SSP wiring of the HHA
loop carries over unchanged.

Each step ``[t, t + h]`` is the exact solution for constant tau (no integration
error): with u = tau - f and a = c / m,
``dq(t + h) = u / c + (dq - u / c) e^(-a h)`` and
``q(t + h) = q + (u / c) h + (dq - u / c) (1 - e^(-a h)) / a``, or for c = 0
``dq + u h / m`` and ``q + dq h + u h^2 / (2 m)``. Standard library only.
"""

from __future__ import annotations

import math

from fmu.table_slave import TableSlave, Variable

#: Default joint parameters: mass kg, damping N s/m, load N.
DEFAULT_MASS = (2.0, 1.5, 1.0)
DEFAULT_DAMPING = (8.0, 6.0, 4.0)
DEFAULT_LOAD = (20.0, 15.0, 10.0)
#: Default initial positions, m (the HHA paper's q(0), so the built-in trajectory fits).
DEFAULT_Q0 = (0.22, 0.17, 0.10)
_J = (1, 2, 3)


def _table() -> tuple[Variable, ...]:
    v: list[Variable] = [
        Variable(f"tau{j}", "input", "Real", "N",
                 f"Thrust on joint {j}, N (held constant over a communication step)", start=0.0)
        for j in _J
    ]  # fmt: skip
    v += [
        Variable(f"q{j}", "output", "Real", "m", f"Position of joint {j}, m",
                 initial_dependencies=(f"q{j}_0",))
        for j in _J
    ]  # fmt: skip
    v += [
        Variable(f"dq{j}", "output", "Real", "m/s", f"Velocity of joint {j}, m/s",
                 initial_dependencies=(f"dq{j}_0",))
        for j in _J
    ]  # fmt: skip
    v += [
        Variable(f"D{j}", "output", "Real", "N", f"Load force on joint {j}, N (the term the "
                 f"equation m q'' + c q' + D = tau subtracts from tau{j})",
                 initial_dependencies=(f"load{j}",))
        for j in _J
    ]  # fmt: skip
    for name, unit, text, starts, low in (
        ("q", "m", "Initial position of joint {j}, m", DEFAULT_Q0, None),
        ("dq", "m/s", "Initial velocity of joint {j}, m/s", (0.0,) * 3, None),
    ):
        v += [Variable(f"{name}{j}_0", "fixed", "Real", unit, text.format(j=j), start=s, min=low)
              for j, s in zip(_J, starts, strict=True)]  # fmt: skip
    for name, unit, text, starts, low in (
        ("mass", "kg", "Mass of joint {j}, kg (> 0)", DEFAULT_MASS, None),
        ("damping", "N.s/m", "Viscous damping of joint {j}, N.s/m (>= 0)", DEFAULT_DAMPING, 0.0),
        ("load", "N", "Constant load on joint {j}, N", DEFAULT_LOAD, None),
    ):
        v += [Variable(f"{name}{j}", "fixed", "Real", unit, text.format(j=j), start=s, min=low)
              for j, s in zip(_J, starts, strict=True)]  # fmt: skip
    return tuple(v)


#: Every FMI variable, in value-reference order (valueReference = position, from 0).
VARIABLES: tuple[Variable, ...] = _table()
_STATE = tuple(f"{p}{j}" for p in ("q", "dq") for j in _J)


def joint_step(
    q: float, dq: float, u: float, mass: float, damping: float, h: float
) -> tuple[float, float]:
    """Exact (q m, dq m/s) after h s of ``m q'' + c q' = u`` from (q, dq); u N held."""
    if damping == 0.0:
        return q + dq * h + 0.5 * u * h * h / mass, dq + u * h / mass
    a = damping / mass
    v_end = u / damping
    decay = -math.expm1(-a * h)  # 1 - e^(-a h), accurate for small a h
    return q + v_end * h + (dq - v_end) * decay / a, v_end + (dq - v_end) * (1.0 - decay)


class MassDamper3(TableSlave):
    """FMI 2.0 co-simulation slave: three decoupled mass-damper joints with constant loads."""

    VARIABLES = VARIABLES
    STATE_FORMAT = "hha-mass-damper3-state/1"

    description = (
        "Three decoupled mass-damper joints m q'' + c q' + f = tau with a constant load f "
        "(demo plant for the HHA controller FMU); exact solution over each step with the "
        "thrust held"
    )

    def _show_initial_state(self) -> None:
        """Before the first step the outputs show the initial state and the load."""
        self.write(_STATE, self.values(tuple(f"{n}_0" for n in _STATE)))
        self.write(("D1", "D2", "D3"), self.values(("load1", "load2", "load3")))

    def _initialize(self) -> str | None:
        for var in VARIABLES:
            if var.kind != "fixed":
                continue
            x = self.value(var.name)
            if (
                not math.isfinite(x)
                or (var.name.startswith("mass") and x <= 0)
                or (var.min is not None and x < var.min)
            ):
                bound = " > 0" if var.name.startswith("mass") else (
                    " >= 0" if var.min is not None else "")  # fmt: skip
                return f"{var.name} = {x!r} {var.unit} is not allowed: it must be a finite " \
                       f"number{bound}"  # fmt: skip
        return None

    def _compute(self, t: float, h: float) -> str | None:
        tau = self.values(("tau1", "tau2", "tau3"))
        for j, x in zip(_J, tau, strict=True):
            if not math.isfinite(x):
                return f"tau{j} = {x!r} N is not a finite number"
        new: list[float] = [0.0] * 6
        for i, j in enumerate(_J):
            q, dq = self.value(f"q{j}"), self.value(f"dq{j}")
            u = tau[i] - self.value(f"load{j}")
            new[i], new[3 + i] = joint_step(q, dq, u, self.value(f"mass{j}"),
                                            self.value(f"damping{j}"), h)  # fmt: skip
        if not all(math.isfinite(x) for x in new):
            return f"the state is not finite after the step: {new}"
        self.write(_STATE, new)
        return None
