"""The nominal model a controller believes: ``tau = M0(q) a + C0(q, q') q' + G0(q)``.

The controllers of :mod:`hha_ctrl.controllers` compute a commanded acceleration ``a``
(m/s^2) and turn it into thrust (N) through a nominal model. Two models:

* :class:`hha_plant.ArmParams`: the HHA arm's Lagrange model (``hha_plant.inverse_dynamics``
  without the eq. (20) disturbance), defined only inside the slip-tube strokes;
* :class:`MassDamperLoad`: three decoupled joints ``tau_i = m_i a_i + c_i q_i' + f_i``
  (mass kg, damping N s/m, constant load N), defined for every q. This is the model of
  a user's own simple plant, e.g. the demo plant FMU of ``fmu/demo_plant_slave.py``.

:func:`nominal_inverse_dynamics` gives the thrust function of either (the arm's through
the compiled core when ``HHA_CTRL_CORE`` allows it, :mod:`hha_ctrl.native`;
:func:`nominal_core` also says which runs), and :func:`measurement_problem` says why a
measured q is outside the model's domain (or None). Pure Python, no numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from hha_ctrl.native import requested_core
from hha_plant import ArmParams, Vector3, check_in_stroke
from hha_plant.compiled import fastest_inverse_dynamics_of
from hha_plant.validators import ParameterError, vector3

InverseDynamics = Callable[[Vector3, Vector3, Vector3], Vector3]


@dataclass(frozen=True)
class MassDamperLoad:
    """Three decoupled joints ``m_i q_i'' + c_i q_i' + f_i = tau_i``."""

    mass: Vector3 = (1.0, 1.0, 1.0)
    """m_i, kg (> 0)."""
    damping: Vector3 = (0.0, 0.0, 0.0)
    """c_i, N s/m (>= 0)."""
    load: Vector3 = (0.0, 0.0, 0.0)
    """f_i, constant load force opposing the thrust, N (finite, any sign)."""

    def __post_init__(self) -> None:
        vector3("MassDamperLoad", "mass", self.mass, positive=True, unit="kg")
        vector3("MassDamperLoad", "damping", self.damping, unit="N s/m")
        if any(v < 0 for v in self.damping):
            raise ParameterError(
                "damping", f"MassDamperLoad.damping must be >= 0 N s/m, got {self.damping!r}"
            )
        vector3("MassDamperLoad", "load", self.load, unit="N")

    def inverse_dynamics(self, q: Vector3, dq: Vector3, a: Vector3) -> Vector3:
        """Thrust tau_i = m_i a_i + c_i dq_i + f_i, N (q: m, unused; dq: m/s; a: m/s^2)."""
        m, c, f = self.mass, self.damping, self.load
        return (
            m[0] * a[0] + c[0] * dq[0] + f[0],
            m[1] * a[1] + c[1] * dq[1] + f[1],
            m[2] * a[2] + c[2] * dq[2] + f[2],
        )


NominalModel = ArmParams | MassDamperLoad


def nominal_inverse_dynamics(model: NominalModel) -> InverseDynamics:
    """``(q m, dq m/s, a m/s^2) -> tau N`` of ``model`` (raises ValueError for an unknown type).

    For the arm it is ``hha_plant.inverse_dynamics_of(model)``: ``inverse_dynamics`` with
    the model's coefficients and strokes looked up once, not at every controller step.
    """
    return nominal_core(model)[0]


def nominal_core(model: NominalModel) -> tuple[InverseDynamics, str]:
    """:func:`nominal_inverse_dynamics` and which implementation runs it: ``"c"`` (the
    arm's ``hha_plant.compiled.fastest_inverse_dynamics_of`` with the core that
    ``HHA_CTRL_CORE`` asks for) or ``"python"`` (the mass-damper model is always Python)."""
    if isinstance(model, MassDamperLoad):
        return model.inverse_dynamics, "python"
    if isinstance(model, ArmParams):
        return fastest_inverse_dynamics_of(model, requested_core())
    raise ValueError(f"unknown nominal model {model!r}; expected ArmParams or MassDamperLoad")


def measurement_problem(model: NominalModel, q: Vector3) -> str | None:
    """Why the model cannot be evaluated at the measured ``q`` (m), or None.

    The arm model needs every slip tube inside its stroke; the mass-damper model takes
    any finite q.
    """
    if isinstance(model, ArmParams):
        try:
            check_in_stroke(q, model)
        except ValueError as exc:
            return f"nominal arm model: {exc}"
    return None
