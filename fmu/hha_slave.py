"""The HHA plant as an FMI 2.0 co-simulation slave: FMI plumbing over ``hha_plant``.

This file is the pythonfmu script of the FMU (``resources/hha_slave.py`` inside
``HHA.fmu``). The model math lives in ``hha_plant``; this module only maps FMI
variables onto it, keeps the slave's state and turns bad input into FMI status and
log messages. At run time it imports nothing but the Python standard library,
``pythonfmu`` (bundled in the FMU by pythonfmu) and ``hha_plant`` (bundled by
``fmu.build``; numpy-free).

FMI status with pythonfmu 0.7: a Python exception escaping a callback becomes
``fmi2Fatal`` *and* frees the Python object behind the instance, after which the host
can crash. So no callback here lets an exception escape. ``do_step`` returning
``False`` becomes ``fmi2Discard`` (with ``fmi2LastSuccessfulTime`` = the step's start
time); that is how every bad input is reported, with an ``fmi2Error``-status log
message naming the variable and its value. See ``fmu/README.md``.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pythonfmu import DefaultExperiment, Fmi2Slave, Integer, Real, String
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

from hha_plant import PAPER_INITIAL_POSITION, ArmParams, disturbance, rk4_step
from hha_plant.validators import ParameterError, outside_stroke

try:
    from hha_plant import native_core
except ImportError:  # another FMU's copy of hha_plant, without it, was imported first
    native_core = None  # type: ignore[assignment]

#: Environment variable that picks the plant core at fmi2Instantiate: ``python`` forces
#: the pure-Python ``rk4_step``; anything else (or unset) uses the compiled step if the
#: FMU carries one for this platform and it loads.
CORE_ENVIRONMENT_VARIABLE = "HHA_FMU_CORE"

#: FMU state format written by ``_get_fmu_state``; bumped on incompatible change.
STATE_FORMAT = "hha-fmu-state/1"

#: Default internal RK4 substeps per communication step (see fmu/README.md for the
#: measured error at 1 ms).
DEFAULT_SUBSTEPS = 1

_DEFAULT_PARAMS = ArmParams()  # frozen, so sharing it between instances is safe


@dataclass(frozen=True)
class FmuVariable:
    """One FMI scalar variable of the HHA FMU (its name is public interface)."""

    name: str
    """FMI variable name."""
    kind: str
    """``input``, ``output``, ``fixed`` (fixed parameter), ``tunable`` (tunable parameter)
    or ``calculated`` (read-only String, a calculatedParameter)."""
    unit: str | None
    """FMI unit name (defined in ``UnitDefinitions``); None for Integer and String
    variables."""
    description: str
    """Description written to the modelDescription, including the unit."""
    start: float | int | None = None
    """Start value (inputs and parameters), in ``unit``; None for outputs."""
    min: float | int | None = None
    """Lowest allowed value, in ``unit``; None = unbounded."""
    max: float | None = None
    """Highest allowed value, in ``unit``; None = unbounded."""
    initial_dependencies: tuple[str, ...] = ()
    """Outputs only: the parameters their initial value is computed from."""

    @property
    def is_integer(self) -> bool:
        """True for the one Integer variable (``substeps``)."""
        return self.unit is None and self.kind != "calculated"

    @property
    def type_name(self) -> str:
        """FMI type element: ``Real``, ``Integer`` or ``String``."""
        if self.kind == "calculated":
            return "String"
        return "Integer" if self.is_integer else "Real"


def _stroke(joint: int) -> tuple[float, float]:
    return _DEFAULT_PARAMS.stroke_ranges[joint]


def _variables() -> tuple[FmuVariable, ...]:
    return (*_joint_variables(), *_plant_variables())


def _joint_variables() -> list[FmuVariable]:
    """Inputs, outputs and initial state, three of each (one per joint)."""
    out: list[FmuVariable] = []
    for j in (1, 2, 3):
        out.append(FmuVariable(
            f"tau{j}", "input", "N",
            f"Thrust of linear motor M{j} on slip tube S{j}, N (held constant over a "
            "communication step)", start=0.0,
        ))  # fmt: skip
    for j in (1, 2, 3):
        lo, hi = _stroke(j - 1)
        out.append(FmuVariable(
            f"q{j}", "output", "m",
            f"Position of slip tube S{j} (generalized coordinate q{j}), m", min=lo, max=hi,
            initial_dependencies=(f"q{j}_0",),
        ))  # fmt: skip
    for j in (1, 2, 3):
        out.append(FmuVariable(
            f"dq{j}", "output", "m/s", f"Velocity of slip tube S{j}, dq{j}/dt, m/s",
            initial_dependencies=(f"dq{j}_0",),
        ))  # fmt: skip
    for j in (1, 2, 3):
        out.append(FmuVariable(
            f"D{j}", "output", "N",
            f"Lumped uncertainty/disturbance force F + tau_d of eq. (20) on joint {j}, N: "
            f"the term the plant's equation M q'' + C q' + G + D = tau subtracts from "
            f"tau{j}, evaluated at the reported state (q, dq) and scaled by "
            "disturbance_gain",
            initial_dependencies=(f"q{j}_0", f"dq{j}_0", "disturbance_gain"),
        ))  # fmt: skip
    for j, q0 in zip((1, 2, 3), PAPER_INITIAL_POSITION, strict=True):
        lo, hi = _stroke(j - 1)
        out.append(FmuVariable(
            f"q{j}_0", "fixed", "m",
            f"Initial position of slip tube S{j}, m (paper: {q0} m)", start=q0, min=lo, max=hi,
        ))  # fmt: skip
    for j in (1, 2, 3):
        out.append(FmuVariable(
            f"dq{j}_0", "fixed", "m/s", f"Initial velocity of slip tube S{j}, m/s (paper: 0)",
            start=0.0,
        ))  # fmt: skip
    return out


def _plant_variables() -> list[FmuVariable]:
    """The plant's tunable parameters and the fixed substeps."""
    out: list[FmuVariable] = []
    out.append(FmuVariable(
        "payload_mass", "tunable", "kg",
        "Extra payload at the hand point I, kg (0 = the paper's arm); changes act from the "
        "next step",
        start=_DEFAULT_PARAMS.payload_mass, min=0.0,
    ))  # fmt: skip
    out.append(FmuVariable(
        "mass_scale", "tunable", "1",
        "Scale on every structural mass and inertia (not the payload), 1; must be > 0 "
        "(1 = nominal); changes act from the next step",
        start=_DEFAULT_PARAMS.mass_scale,
    ))  # fmt: skip
    out.append(FmuVariable(
        "disturbance_gain", "tunable", "1",
        "Gain on the eq. (20) disturbance force, 1 (1 = paper, 0 = off); changes act from "
        "the next step",
        start=_DEFAULT_PARAMS.disturbance_gain, min=0.0,
    ))  # fmt: skip
    out.append(FmuVariable(
        "substeps", "fixed", None,
        "Number of classical RK4 steps per communication step, 1 (integer >= 1)",
        start=DEFAULT_SUBSTEPS, min=1,
    ))  # fmt: skip
    out.append(FmuVariable(
        "plant_core", "calculated", None,
        "Which implementation of the plant step runs: 'c' (the compiled step generated "
        "from the same derivation as hha_plant) or 'python' (hha_plant.rk4_step); read-only",
    ))  # fmt: skip
    return out


#: Every FMI variable, in value-reference order (valueReference = position, from 0).
VARIABLES: tuple[FmuVariable, ...] = _variables()
_VR = {v.name: vr for vr, v in enumerate(VARIABLES)}
_TAU = (_VR["tau1"], _VR["tau2"], _VR["tau3"])
_Q = (_VR["q1"], _VR["q2"], _VR["q3"])
_DQ = (_VR["dq1"], _VR["dq2"], _VR["dq3"])
_D = (_VR["D1"], _VR["D2"], _VR["D3"])
_Q0 = (_VR["q1_0"], _VR["q2_0"], _VR["q3_0"])
_DQ0 = (_VR["dq1_0"], _VR["dq2_0"], _VR["dq3_0"])
_PLANT_FIELDS = ("payload_mass", "mass_scale", "disturbance_gain")
_SUBSTEPS = _VR["substeps"]
_N_REAL = _SUBSTEPS  # every variable before substeps is Real
_PLANT_CORE = _VR["plant_core"]

#: FMI attributes (causality, variability, initial) of each variable kind; the one table
#: both the pythonfmu registration and the native FMU's modelDescription use.
FMI_ATTRIBUTES: dict[str, tuple[str, str, str | None]] = {
    "input": ("input", "continuous", None),
    "output": ("output", "continuous", "calculated"),
    "fixed": ("parameter", "fixed", "exact"),
    "tunable": ("parameter", "tunable", "exact"),
    "calculated": ("calculatedParameter", "fixed", "calculated"),
}

_CAUSALITY = {
    kind: (
        Fmi2Causality[causality], Fmi2Variability[variability],
        None if initial is None else Fmi2Initial[initial],
    )
    for kind, (causality, variability, initial) in FMI_ATTRIBUTES.items()
}  # fmt: skip

# Life-cycle modes of an instance (FMI 2.0 co-simulation state machine, simplified).
_INSTANTIATED = "instantiated"
_INITIALIZATION = "initialization"
_STEPPING = "stepping"
_TERMINATED = "terminated"


class HHA(Fmi2Slave):
    """FMI 2.0 co-simulation slave of the 3-DOF hybrid humanoid arm (model identifier HHA).

    State: time (s), completed step count, q (m), dq (m/s); the inputs and parameters
    are part of the FMU state too. RK4 keeps no memory between steps.
    """

    author = "hha-cosim developers"
    license = "MIT"
    description = (
        "3-DOF serial-parallel hybrid humanoid arm (Wang, Shi, Wang 2014): Lagrange "
        "dynamics M(q) q'' + C(q, q') q' + G(q) + D(q, q') = tau with the eq. (20) "
        "disturbance D, slip-tube positions q (m) driven by motor thrusts tau (N); "
        "fixed-step RK4 with thrust held over each communication step"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=4.0, step_size=0.001)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._reals: list[float] = [0.0] * _N_REAL
        for vr, var in enumerate(VARIABLES[:_N_REAL]):
            if var.start is not None:
                self._reals[vr] = float(var.start)
        self._substeps: int = DEFAULT_SUBSTEPS
        self._mode = _INSTANTIATED
        self._time = 0.0
        self._steps = 0
        self._plant: ArmParams | None = _DEFAULT_PARAMS
        self._plant_error: str | None = None
        self._init_error: str | None = None
        self._core: Any = None  # a native_core.NativeCore when the C core runs
        self._core_name = "python"
        self._select_core()
        self._apply_initial_state()
        for vr, var in enumerate(VARIABLES):
            causality, variability, initial = _CAUSALITY[var.kind]
            cls = {"Integer": Integer, "Real": Real, "String": String}[var.type_name]
            setter = None if var.kind == "calculated" else self._setter(vr)
            self.register_variable(cls(
                var.name, causality=causality, variability=variability, initial=initial,
                description=var.description, getter=self._getter(vr), setter=setter,
            ))  # fmt: skip

    def _select_core(self) -> None:
        """Use the compiled step from ``resources/binaries/<platform>/`` when it loads
        (values then live in a ctypes array the step reads and writes in place), else the
        pure-Python plant; log which one runs (a warning when the C core was expected)."""
        core = native_core
        if core is None and self.resources:
            core = _load_module(os.path.join(self.resources, "hha_plant", "native_core.py"))
        if core is None:
            self.log("plant core: python (hha_plant.native_core is missing)", Fmi2Status.warning)
            return
        library = None
        if self.resources:
            library = os.path.join(
                self.resources, "binaries", core.platform_tag(), core.library_name()
            )
        choice = os.environ.get(CORE_ENVIRONMENT_VARIABLE, "").strip().lower()
        if choice == "python":
            self.log(f"plant core: python ({CORE_ENVIRONMENT_VARIABLE}=python)")
            return
        if library is None or not os.path.isfile(library):
            self.log(
                "plant core: python (this FMU carries no compiled step for platform "
                f"{core.platform_tag()})", Fmi2Status.warning,
            )  # fmt: skip
            return
        try:
            self._core = core.load_core(library)
        except OSError as exc:
            self.log(f"plant core: python (the compiled step did not load: {exc})",
                     Fmi2Status.warning)  # fmt: skip
            return
        reals = (ctypes.c_double * _N_REAL)(*self._reals)
        self._reals = reals  # type: ignore[assignment]
        self._tau_ptr = ctypes.byref(reals, 8 * _TAU[0])
        self._x_ptr = ctypes.byref(reals, 8 * _Q[0])
        self._d_ptr = ctypes.byref(reals, 8 * _D[0])
        self._why = core.FailureStruct()
        self._why_ptr = ctypes.byref(self._why)
        self._core_name = "c"
        self._plant = None  # built with its C twin before the first step
        self.log(f"plant core: c ({library})")

    # ----------------------------------------------------------------- plumbing helpers

    def _getter(self, vr: int) -> Callable[[], float | int | str]:
        if vr == _PLANT_CORE:
            return lambda: self._core_name
        if vr == _SUBSTEPS:
            return lambda: self._substeps
        return lambda: self._reals[vr]

    def _setter(self, vr: int) -> Callable[[float | int], None]:
        return lambda value: self._set_value(vr, value, "set")

    def _error(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        """Queue ``message`` for the FMI logger (pythonfmu passes it on after the call)."""
        self.log(message, status)

    def _apply_initial_state(self) -> None:
        """Copy the initial-state parameters to the outputs (before the first step)."""
        r = self._reals
        for vr_q, vr_q0, vr_dq, vr_dq0 in zip(_Q, _Q0, _DQ, _DQ0, strict=True):
            r[vr_q] = r[vr_q0]
            r[vr_dq] = r[vr_dq0]
        self._update_disturbance_output()

    def _update_disturbance_output(self) -> None:
        r = self._reals
        gain = r[_VR["disturbance_gain"]]
        q = (r[_Q[0]], r[_Q[1]], r[_Q[2]])
        dq = (r[_DQ[0]], r[_DQ[1]], r[_DQ[2]])
        try:
            d = disturbance(q, dq, gain)
        except (TypeError, ValueError, OverflowError):  # non-finite initial values
            d = (math.nan, math.nan, math.nan)
        r[_D[0]], r[_D[1]], r[_D[2]] = d

    def _set_value(self, vr: int, value: float | int, function: str) -> None:
        """Store one value if the FMI state machine allows it; log an error otherwise."""
        var = VARIABLES[vr]
        if var.kind == "output":
            self._error(f"{function}: {var.name} is an output and cannot be set; ignored")
            return
        if self._mode == _TERMINATED:
            self._error(f"{function}: {var.name} cannot be set after fmi2Terminate; ignored")
            return
        if var.kind == "fixed" and self._mode == _STEPPING:
            self._error(
                f"{function}: {var.name} is a fixed parameter and cannot be changed after "
                f"initialization (requested {value!r}); ignored, call fmi2Reset first"
            )
            return
        if vr == _SUBSTEPS:
            self._substeps = int(value)
        else:
            self._reals[vr] = float(value)
        if var.name in _PLANT_FIELDS:
            self._plant = None  # rebuilt (and validated) before the next step
        if self._mode != _STEPPING and var.kind != "input":
            self._apply_initial_state()

    def _plant_params(self) -> ArmParams | None:
        """The plant's ``ArmParams`` for the current parameter values, or None (logged)."""
        if self._plant is None:
            changes = {name: self._reals[_VR[name]] for name in _PLANT_FIELDS}
            try:
                self._plant = _DEFAULT_PARAMS.replace(**changes)
                self._plant_error = None
                if self._core is not None:
                    self._plant_c = self._core.plant(self._plant)
                    self._plant_ptr = ctypes.byref(self._plant_c)
            except ParameterError as exc:
                name = exc.field if exc.field in _PLANT_FIELDS else "parameters"
                value = self._reals[_VR[name]] if name in _VR else changes
                self._plant_error = f"{name} = {value!r} is not allowed: {exc}"
                return None
        return self._plant

    def _check_initial_state(self) -> str | None:
        r = self._reals
        ranges = _DEFAULT_PARAMS.stroke_ranges
        joint = outside_stroke([r[vr] for vr in _Q0], ranges)
        if joint is not None:
            lo, hi = ranges[joint]
            value = r[_Q0[joint]]
            return f"q{joint + 1}_0 = {value!r} m is outside the stroke range [{lo}, {hi}] m"
        for j in range(3):
            name = f"dq{j + 1}_0"
            value = r[_DQ0[j]]
            if not math.isfinite(value):
                return f"{name} = {value!r} m/s is not a finite number"
        if self._substeps < 1:
            return f"substeps = {self._substeps} is not allowed: it must be an integer >= 1"
        if self._plant_params() is None:
            return self._plant_error
        return None

    # ------------------------------------------------------------------ FMI life cycle

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """fmi2SetupExperiment: remember the start time, s."""
        self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        """fmi2EnterInitializationMode."""
        self._mode = _INITIALIZATION
        self._apply_initial_state()

    def exit_initialization_mode(self) -> None:
        """fmi2ExitInitializationMode: validate the parameters; a failure is logged and
        makes every following fmi2DoStep return fmi2Discard (pythonfmu cannot return
        fmi2Error here without destroying the instance)."""
        try:
            self._init_error = self._check_initial_state()
        except Exception as exc:  # nothing may escape into pythonfmu
            self._init_error = f"unexpected {type(exc).__name__}: {exc}"
        if self._init_error is not None:
            self._error(f"fmi2ExitInitializationMode: {self._init_error}")
        else:
            self._apply_initial_state()
        self._mode = _STEPPING

    def terminate(self) -> None:
        """fmi2Terminate."""
        self._mode = _TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: advance from ``current_time`` by ``step_size`` (s) under the thrust
        inputs; on bad input log an error, keep the state and return False (fmi2Discard)."""
        try:
            problem = self._step(current_time, step_size)
        except Exception as exc:  # nothing may escape into pythonfmu
            problem = f"unexpected {type(exc).__name__}: {exc}"
        if problem is None:
            return True
        self._error(
            f"fmi2DoStep(currentCommunicationPoint = {current_time!r} s, "
            f"communicationStepSize = {step_size!r} s): {problem}; step discarded, state "
            "unchanged",
            Fmi2Status.discard,
        )
        return False

    def _step(self, t: float, h: float) -> str | None:
        if self._mode != _STEPPING:
            return f"not allowed in mode {self._mode!r}"
        if self._init_error is not None:
            return f"initialization failed: {self._init_error}"
        if not (math.isfinite(h) and h > 0.0):
            return f"communicationStepSize = {h!r} s must be a finite number > 0"
        r = self._reals
        tau = (r[_TAU[0]], r[_TAU[1]], r[_TAU[2]])
        for j, value in enumerate(tau, start=1):
            if not math.isfinite(value):
                return f"tau{j} = {value!r} N is not a finite number"
        p = self._plant_params()
        if p is None:
            return self._plant_error
        if abs(t - self._time) > 1e-9 * max(1.0, abs(t)):
            self.log(
                f"fmi2DoStep: currentCommunicationPoint = {t!r} s differs from the end of "
                f"the last step, {self._time!r} s; stepping from the given time",
                Fmi2Status.warning,
            )
        problem = self._advance(t, h, tau, p)
        if problem is None:
            self._time = t + h
            self._steps += 1
        return problem

    def _advance(self, t: float, h: float, tau: tuple, p: ArmParams) -> str | None:
        """Step the plant state in ``_reals`` with the core in use; None or the problem."""
        if self._core is not None:
            code = self._core.step(self._plant_ptr, t, h, self._substeps, self._tau_ptr,
                                   self._x_ptr, self._d_ptr, self._why_ptr)  # fmt: skip
            return None if code == 0 else self._core_failure(code, t, tau, h, p)  # 0: STEP_OK
        r = self._reals
        q = (r[_Q[0]], r[_Q[1]], r[_Q[2]])
        dq = (r[_DQ[0]], r[_DQ[1]], r[_DQ[2]])
        try:
            result = rk4_step(t, q, dq, tau, h, p, self._substeps)
        except (ValueError, ArithmeticError) as exc:  # StrokeRangeError, PlantDivergenceError
            return str(exc)
        r[_Q[0]], r[_Q[1]], r[_Q[2]] = result.q
        r[_DQ[0]], r[_DQ[1]], r[_DQ[2]] = result.dq
        r[_D[0]], r[_D[1]], r[_D[2]] = disturbance(result.q, result.dq, p.disturbance_gain)
        return None

    def _core_failure(self, code: int, t: float, tau: tuple, h: float, p: ArmParams) -> str:
        """The message for a step the compiled core refused: the Python plant's own
        message for the same step (it refuses it too: the two cores compute the same
        doubles), or the core's code if it does not."""
        r = self._reals
        q = (r[_Q[0]], r[_Q[1]], r[_Q[2]])
        dq = (r[_DQ[0]], r[_DQ[1]], r[_DQ[2]])
        try:
            rk4_step(t, q, dq, tau, h, p, self._substeps)
        except (ValueError, ArithmeticError) as exc:
            return str(exc)
        why = self._why
        return (f"the compiled plant step failed (code {code}, joint {why.joint + 1}, at "
                f"t = {why.t:.6f} s) where the Python plant did not")  # fmt: skip

    # ------------------------------------------------------- variable access (no raising)

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal; an unknown or non-Real reference logs an error and yields NaN."""
        reals = self._reals
        out = []
        for vr in vrs:
            if 0 <= vr < _N_REAL:
                out.append(reals[vr])
            else:
                self._error(f"fmi2GetReal: valueReference {vr!r} is not a Real variable")
                out.append(math.nan)
        return out

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal; a bad reference or a forbidden set logs an error and is ignored."""
        for vr, value in zip(vrs, values, strict=False):
            if vr in _TAU and self._mode == _STEPPING:
                self._reals[vr] = value  # hot path: thrust inputs, checked in do_step
            elif 0 <= vr < _N_REAL:
                self._set_value(vr, value, "fmi2SetReal")
            else:
                self._error(f"fmi2SetReal: valueReference {vr!r} is not a Real variable")

    def get_integer(self, vrs: list[int]) -> list[int]:
        """fmi2GetInteger; only ``substeps`` is an Integer."""
        out = []
        for vr in vrs:
            if vr == _SUBSTEPS:
                out.append(self._substeps)
            else:
                self._error(f"fmi2GetInteger: valueReference {vr!r} is not an Integer variable")
                out.append(0)
        return out

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """fmi2SetInteger; only ``substeps`` is an Integer."""
        for vr, value in zip(vrs, values, strict=False):
            if vr == _SUBSTEPS:
                self._set_value(vr, value, "fmi2SetInteger")
            else:
                self._error(f"fmi2SetInteger: valueReference {vr!r} is not an Integer variable")

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """fmi2GetBoolean: the model has no Boolean variables."""
        for vr in vrs:
            self._error(f"fmi2GetBoolean: valueReference {vr!r} is not a Boolean variable")
        return [False] * len(vrs)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """fmi2SetBoolean: the model has no Boolean variables."""
        for vr in vrs:
            self._error(f"fmi2SetBoolean: valueReference {vr!r} is not a Boolean variable")

    def get_string(self, vrs: list[int]) -> list[str]:
        """fmi2GetString; only ``plant_core`` is a String."""
        out = []
        for vr in vrs:
            if vr == _PLANT_CORE:
                out.append(self._core_name)
            else:
                self._error(f"fmi2GetString: valueReference {vr!r} is not a String variable")
                out.append("")
        return out

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """fmi2SetString; ``plant_core`` is read-only, there is nothing to set."""
        for vr in vrs:
            if vr == _PLANT_CORE:
                self._error("fmi2SetString: plant_core is a calculated parameter and cannot "
                            "be set; ignored")  # fmt: skip
            else:
                self._error(f"fmi2SetString: valueReference {vr!r} is not a String variable")

    # ------------------------------------------------------------------------ FMU state

    def _get_fmu_state(self) -> dict[str, Any]:
        """fmi2GetFMUstate: the whole internal state as a JSON-compatible dict."""
        return {
            "format": STATE_FORMAT,
            "mode": self._mode,
            "time": self._time,
            "steps": self._steps,
            "reals": list(self._reals),
            "substeps": self._substeps,
            "init_error": self._init_error,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """fmi2SetFMUstate: restore a state from ``_get_fmu_state`` (any instance of HHA).
        A malformed state is logged as an error and leaves the instance unchanged."""
        problem = _state_problem(state)
        if problem is not None:
            self._error(f"fmi2SetFMUstate: {problem}; state unchanged")
            return
        self._mode = state["mode"]
        self._time = float(state["time"])
        self._steps = int(state["steps"])
        self._reals[:] = [float(x) for x in state["reals"]]  # in place: the C core points here
        self._substeps = int(state["substeps"])
        self._init_error = state["init_error"]
        self._plant = None

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        """fmi2SerializeFMUstate: JSON; floats are written with repr, so they round-trip
        bit-exactly (NaN/inf as the JSON extensions NaN/Infinity)."""
        return json.dumps(state, separators=(",", ":")).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        """fmi2DeSerializeFMUstate; undecodable bytes give a state that fmi2SetFMUstate
        rejects with a logged error (raising here would destroy the instance)."""
        try:
            state = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as exc:
            return {"format": None, "problem": f"cannot decode the serialized state: {exc}"}
        return state if isinstance(state, dict) else {"format": None}


def _load_module(path: str) -> Any:
    """The module in the file ``path`` (imported on its own), or None if it cannot be."""
    import importlib.util

    try:
        spec = importlib.util.spec_from_file_location("hha_fmu_native_core", path)
        module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
        spec.loader.exec_module(module)  # type: ignore[union-attr]
    except (OSError, ImportError, AttributeError):
        return None
    return module


def _state_problem(state: object) -> str | None:
    """Why ``state`` is not a valid HHA FMU state, or None."""
    if not isinstance(state, dict):
        return f"expected a state from fmi2GetFMUstate, got {type(state).__name__}"
    if state.get("format") != STATE_FORMAT:
        return state.get("problem") or f"unknown state format {state.get('format')!r}"
    try:
        ok = (
            state["mode"] in (_INSTANTIATED, _INITIALIZATION, _STEPPING, _TERMINATED)
            and isinstance(state["steps"], int)
            and isinstance(state["substeps"], int)
            and len(state["reals"]) == _N_REAL
            and all(isinstance(x, int | float) for x in state["reals"])
            and isinstance(state["time"], int | float)
            and (state["init_error"] is None or isinstance(state["init_error"], str))
        )
    except (KeyError, TypeError):
        ok = False
    return None if ok else "the state is incomplete or has wrong types"
