"""The HHA plant as an FMI 2.0 co-simulation slave: its model over ``hha_plant``.

This file is the pythonfmu script of the FMU (``resources/hha_slave_<digest>.py`` inside
``HHA.fmu``). The FMI plumbing (values by value reference, the checks of every get, set
and step, the life cycle, the FMU state) is the slave base ``fmu/table_slave.py``; the
model math lives in ``hha_plant``. This module gives the variable table, the initial
state, the parameter checks and the step (the compiled C core through ctypes, writing the
values in place, or ``hha_plant.rk4_step``). At run time it imports nothing but the
Python standard library and what the FMU carries: ``pythonfmu``, ``fmu.table_slave`` and
``hha_plant`` (numpy-free), under the FMU's own names (``fmu.build.private_names``).

FMI status with pythonfmu 0.7: a Python exception escaping a callback becomes
``fmi2Fatal`` *and* frees the Python object behind the instance, after which the host
can crash, so no callback lets an exception escape. ``do_step`` returning ``False``
becomes ``fmi2Discard``; that is how every bad input is reported, with a log message
naming the variable and its value. See ``fmu/README.md``.
"""

from __future__ import annotations

import ctypes
import math
import os
from collections.abc import MutableSequence
from typing import Any

from pythonfmu.enums import Fmi2Status

from fmu.table_slave import FMI_ATTRIBUTES, TableSlave, Value, Variable
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, disturbance, native_core, rk4_step
from hha_plant.validators import ParameterError, outside_stroke
from hha_vocabulary import FMU_CORE_VARIABLE, PLANT_TUNABLES, core_choice

__all__ = ["FMI_ATTRIBUTES", "HHA", "VARIABLES"]

#: Environment variable that picks the plant core at fmi2Instantiate: ``python`` forces
#: the pure-Python ``rk4_step``; anything else (or unset) uses the compiled step if the
#: FMU carries one for this platform and it loads.
CORE_ENVIRONMENT_VARIABLE = FMU_CORE_VARIABLE

#: FMU state format written by ``fmi2GetFMUstate`` (``fmu.table_slave``'s layout: every
#: variable value, mode, time, step count, pending error); bumped on incompatible change.
STATE_FORMAT = "hha-fmu-state/2"

#: Default internal RK4 substeps per communication step (see fmu/README.md for the
#: measured error at 1 ms).
DEFAULT_SUBSTEPS = 1
#: The most RK4 substeps per communication step: more would make one fmi2DoStep run for
#: minutes (2**31 - 1 substeps: an hour), with no way for the master to stop it.
MAX_SUBSTEPS = 1000

_DEFAULT_PARAMS = ArmParams()  # frozen, so sharing it between instances is safe


def _real(name: str, kind: str, unit: str, description: str, **more: Any) -> Variable:
    return Variable(name, kind, "Real", unit, description, **more)


def _stroke(joint: int) -> tuple[float, float]:
    return _DEFAULT_PARAMS.stroke_ranges[joint]


def _variables() -> tuple[Variable, ...]:
    return (*_joint_variables(), *_plant_variables())


def _joint_variables() -> list[Variable]:
    """Inputs, outputs and initial state, three of each (one per joint)."""
    out: list[Variable] = []
    for j in (1, 2, 3):
        out.append(_real(
            f"tau{j}", "input", "N",
            f"Thrust of linear motor M{j} on slip tube S{j}, N (held constant over a "
            "communication step)", start=0.0,
        ))  # fmt: skip
    for j in (1, 2, 3):
        lo, hi = _stroke(j - 1)
        out.append(_real(
            f"q{j}", "output", "m",
            f"Position of slip tube S{j} (generalized coordinate q{j}), m", min=lo, max=hi,
            initial_dependencies=(f"q{j}_0",),
        ))  # fmt: skip
    for j in (1, 2, 3):
        out.append(_real(
            f"dq{j}", "output", "m/s", f"Velocity of slip tube S{j}, dq{j}/dt, m/s",
            initial_dependencies=(f"dq{j}_0",),
        ))  # fmt: skip
    for j in (1, 2, 3):
        out.append(_real(
            f"D{j}", "output", "N",
            f"Lumped uncertainty/disturbance force F + tau_d of eq. (20) on joint {j}, N: "
            f"the term the plant's equation M q'' + C q' + G + D = tau subtracts from "
            f"tau{j}, evaluated at the reported state (q, dq) and scaled by "
            "disturbance_gain",
            initial_dependencies=(f"q{j}_0", f"dq{j}_0", "disturbance_gain"),
        ))  # fmt: skip
    for j, q0 in enumerate(PAPER_INITIAL_POSITION, start=1):
        lo, hi = _stroke(j - 1)
        out.append(_real(
            f"q{j}_0", "fixed", "m",
            f"Initial position of slip tube S{j}, m (paper: {q0} m)", start=q0, min=lo, max=hi,
        ))  # fmt: skip
    for j in (1, 2, 3):
        out.append(_real(
            f"dq{j}_0", "fixed", "m/s", f"Initial velocity of slip tube S{j}, m/s (paper: 0)",
            start=0.0,
        ))  # fmt: skip
    return out


def _plant_variables() -> list[Variable]:
    """The plant's tunable parameters and the fixed substeps."""
    out: list[Variable] = []
    out.append(_real(
        "payload_mass", "tunable", "kg",
        "Extra payload at the hand point I, kg (0 = the paper's arm); changes act from the "
        "next step",
        start=_DEFAULT_PARAMS.payload_mass, min=0.0,
    ))  # fmt: skip
    out.append(_real(
        "mass_scale", "tunable", "1",
        "Scale on every structural mass and inertia (not the payload), 1; must be > 0 "
        "(1 = nominal); changes act from the next step",
        start=_DEFAULT_PARAMS.mass_scale,
    ))  # fmt: skip
    out.append(_real(
        "disturbance_gain", "tunable", "1",
        "Gain on the eq. (20) disturbance force, 1 (1 = paper, 0 = off); changes act from "
        "the next step",
        start=_DEFAULT_PARAMS.disturbance_gain, min=0.0,
    ))  # fmt: skip
    out.append(Variable(
        "substeps", "fixed", "Integer", None,
        f"Number of classical RK4 steps per communication step, 1 (integer from 1 to "
        f"{MAX_SUBSTEPS})",
        start=DEFAULT_SUBSTEPS, min=1, max=MAX_SUBSTEPS,
    ))  # fmt: skip
    out.append(Variable(
        "plant_core", "calculated", "String", None,
        "Which implementation of the plant step runs: 'c' (the compiled step generated "
        "from the same derivation as hha_plant) or 'python' (hha_plant.rk4_step); read-only",
    ))  # fmt: skip
    return out


#: Every FMI variable, in value-reference order (valueReference = position, from 0).
VARIABLES: tuple[Variable, ...] = _variables()
_VR = {v.name: vr for vr, v in enumerate(VARIABLES)}
_TAU = (_VR["tau1"], _VR["tau2"], _VR["tau3"])
_Q = (_VR["q1"], _VR["q2"], _VR["q3"])
_DQ = (_VR["dq1"], _VR["dq2"], _VR["dq3"])
_D = (_VR["D1"], _VR["D2"], _VR["D3"])
_Q0 = (_VR["q1_0"], _VR["q2_0"], _VR["q3_0"])
_DQ0 = (_VR["dq1_0"], _VR["dq2_0"], _VR["dq3_0"])
_PLANT_FIELDS = PLANT_TUNABLES
_SUBSTEPS = _VR["substeps"]
_N_STORED = _VR["plant_core"]  # the values the compiled step's array holds (all but plant_core)


class HHA(TableSlave):
    """FMI 2.0 co-simulation slave of the 3-DOF hybrid humanoid arm (model identifier HHA).

    State: time (s), completed step count, q (m), dq (m/s); the inputs and parameters
    are part of the FMU state too. RK4 keeps no memory between steps.
    """

    VARIABLES = VARIABLES
    STATE_FORMAT = STATE_FORMAT

    description = (
        "3-DOF serial-parallel hybrid humanoid arm (Wang, Shi, Wang 2014): Lagrange "
        "dynamics M(q) q'' + C(q, q') q' + G(q) + D(q, q') = tau with the eq. (20) "
        "disturbance D, slip-tube positions q (m) driven by motor thrusts tau (N); "
        "fixed-step RK4 with thrust held over each communication step"
    )

    def __init__(self, **kwargs: Any) -> None:
        self._plant: ArmParams | None = _DEFAULT_PARAMS
        self._plant_error: str | None = None
        self._core: Any = None  # a native_core.NativeCore when the C core runs
        self._core_name = "python"
        super().__init__(**kwargs)

    # ------------------------------------------------------------------ storage, core

    def _storage(self, values: list[Value]) -> MutableSequence[Value]:
        """The values in a ctypes array the compiled step (``resources/binaries/
        <platform>/``) reads and writes in place when it loads, else the list (the
        pure-Python plant); log which core runs (a warning when the C core was expected)."""
        library = self._core_library()
        if library is None:
            return values
        try:
            self._core = native_core.load_core(library)
        except OSError as exc:
            self.log(f"plant core: python (the compiled step did not load: {exc})",
                     Fmi2Status.warning)  # fmt: skip
            return values
        store = (ctypes.c_double * _N_STORED)(*values[:_N_STORED])
        size = ctypes.sizeof(ctypes.c_double)  # byte offsets of tau, (q, dq) and D
        self._tau_ptr = ctypes.byref(store, size * _TAU[0])
        self._x_ptr = ctypes.byref(store, size * _Q[0])
        self._d_ptr = ctypes.byref(store, size * _D[0])
        self._why = native_core.FailureStruct()
        self._why_ptr = ctypes.byref(self._why)
        self._core_name = "c"
        self._plant = None  # built with its C twin before the first step
        self.log(f"plant core: c ({library})")
        return store  # type: ignore[return-value]

    def _core_library(self) -> str | None:
        """The compiled step's file if this instance should load it, else None (logged)."""
        tag = native_core.platform_tag()
        try:
            python = core_choice(CORE_ENVIRONMENT_VARIABLE) == "python"
        except ValueError as exc:  # an FMU cannot refuse to instantiate over it: say so
            self.log(f"{exc}; taking auto", Fmi2Status.warning)
            python = False
        if python:
            self.log(f"plant core: python ({CORE_ENVIRONMENT_VARIABLE}=python)")
            return None
        library = None
        if self.resources:
            library = os.path.join(self.resources, "binaries", tag, native_core.library_name())
        if library is None or not os.path.isfile(library):
            self.log(f"plant core: python (this FMU carries no compiled step for platform "
                     f"{tag})", Fmi2Status.warning)  # fmt: skip
            return None
        return library

    def _calculated(self, var: Variable) -> Value:
        return self._core_name  # plant_core, the one calculated parameter

    # ------------------------------------------------------------------------ the model

    def _show_initial_state(self) -> None:
        """Copy the initial-state parameters to the outputs (before the first step)."""
        r = self._values
        for j in range(3):
            r[_Q[j]] = r[_Q0[j]]
            r[_DQ[j]] = r[_DQ0[j]]
        gain = r[_VR["disturbance_gain"]]
        try:
            d = disturbance((r[_Q[0]], r[_Q[1]], r[_Q[2]]), (r[_DQ[0]], r[_DQ[1]], r[_DQ[2]]),
                            gain)  # fmt: skip
        except (TypeError, ValueError, OverflowError):  # non-finite initial values
            d = (math.nan, math.nan, math.nan)
        r[_D[0]], r[_D[1]], r[_D[2]] = d

    def _parameter_changed(self, var: Variable) -> None:
        if var.name in _PLANT_FIELDS:
            self._plant = None  # rebuilt (and validated) before the next step

    def _plant_params(self) -> ArmParams | None:
        """The plant's ``ArmParams`` for the current parameter values, or None (the
        reason in ``_plant_error``)."""
        if self._plant is None:
            changes = {name: self._values[_VR[name]] for name in _PLANT_FIELDS}
            try:
                self._plant = _DEFAULT_PARAMS.replace(**changes)
                self._plant_error = None
                if self._core is not None:
                    self._plant_c = self._core.plant(self._plant)
                    self._plant_ptr = ctypes.byref(self._plant_c)
            except ParameterError as exc:
                name = exc.field if exc.field in _PLANT_FIELDS else "parameters"
                value = self._values[_VR[name]] if name in _VR else changes
                self._plant_error = f"{name} = {value!r} is not allowed: {exc}"
                return None
        return self._plant

    def _q_dq_tau(self) -> tuple[tuple[float, ...], ...]:
        """The state q (m), dq (m/s) and the thrust tau (N) now."""
        r = self._values
        return (r[_Q[0]], r[_Q[1]], r[_Q[2]]), (r[_DQ[0]], r[_DQ[1]], r[_DQ[2]]), (
            r[_TAU[0]], r[_TAU[1]], r[_TAU[2]])  # fmt: skip

    def _substeps(self) -> int:
        return int(self._values[_SUBSTEPS])

    def _initialize(self) -> str | None:
        r = self._values
        ranges = _DEFAULT_PARAMS.stroke_ranges
        joint = outside_stroke([r[vr] for vr in _Q0], ranges)
        if joint is not None:
            lo, hi = ranges[joint]
            value = r[_Q0[joint]]
            return f"q{joint + 1}_0 = {value!r} m is outside the stroke range [{lo}, {hi}] m"
        for j in range(3):
            value = r[_DQ0[j]]
            if not math.isfinite(value):
                return f"dq{j + 1}_0 = {value!r} m/s is not a finite number"
        if not 1 <= self._substeps() <= MAX_SUBSTEPS:
            return (f"substeps = {self._substeps()} is not allowed: it must be an integer from 1 "
                    f"to {MAX_SUBSTEPS}")
        if self._plant_params() is None:
            return self._plant_error
        return None

    def _check_inputs(self, t: float, h: float) -> str | None:
        r = self._values
        for j, vr in enumerate(_TAU, start=1):
            if not math.isfinite(r[vr]):
                return f"tau{j} = {r[vr]!r} N is not a finite number"
        return self._plant_error if self._plant_params() is None else None

    def _compute(self, t: float, h: float) -> str | None:
        """Step the plant state with the core in use; None or the problem."""
        r, p = self._values, self._plant
        if self._core is not None:
            code = self._core.step(self._plant_ptr, t, h, self._substeps(), self._tau_ptr,
                                   self._x_ptr, self._d_ptr, self._why_ptr)  # fmt: skip
            return None if code == 0 else self._core_failure(code, t, h)  # 0: STEP_OK
        try:
            result = rk4_step(t, *self._q_dq_tau(), h, p, self._substeps())
        except (ValueError, ArithmeticError) as exc:  # StrokeRangeError, PlantDivergenceError
            return str(exc)
        r[_Q[0]], r[_Q[1]], r[_Q[2]] = result.q
        r[_DQ[0]], r[_DQ[1]], r[_DQ[2]] = result.dq
        r[_D[0]], r[_D[1]], r[_D[2]] = disturbance(result.q, result.dq, p.disturbance_gain)
        return None

    def _core_failure(self, code: int, t: float, h: float) -> str:
        """The message for a step the compiled core refused: the Python plant's own
        message for the same step (it refuses it too: the two cores compute the same
        doubles), or the core's code if it does not."""
        try:
            rk4_step(t, *self._q_dq_tau(), h, self._plant, self._substeps())
        except (ValueError, ArithmeticError) as exc:
            return str(exc)
        why = self._why
        return (f"the compiled plant step failed (code {code}, joint {why.joint + 1}, at "
                f"t = {why.t:.6f} s) where the Python plant did not")  # fmt: skip

    def _restore_extra(self, extra: dict[str, Any]) -> str | None:
        self._plant = None  # rebuilt from the restored parameters before the next step
        return None
