"""A pythonfmu co-simulation slave driven by one variable table (FMI plumbing only).

The controller FMU (``fmu/controller_slave.py``) and the demo plant FMU
(``fmu/demo_plant_slave.py``) subclass :class:`TableSlave`: their ``VARIABLES`` table
gives every variable's name, FMI type, causality, unit, start value and bounds, and
drives both the registration with pythonfmu (value reference = position in the table)
and the completed modelDescription.xml (``fmu/model_description.py``). The subclass
only says what a step computes (``_compute``), how parameters are checked
(``_initialize``) and what extra state it keeps.

The rules are those of the plant FMU (``fmu/README.md``): no exception escapes a
callback (pythonfmu 0.7 turns one into ``fmi2Fatal`` and frees the instance); a bad
input or parameter makes ``fmi2DoStep`` return ``fmi2Discard`` with a log message
naming the variable and its value, state unchanged; a parameter error found at
``fmi2ExitInitializationMode`` is logged there and every step is discarded until
``fmi2Reset``; setting an output, a fixed parameter after initialization or an
unknown value reference logs an error and is ignored. The FMU state (get/set and
serialize) is every variable value plus the subclass's extra state, as JSON with floats
written by ``repr`` (bit-exact round trip).

At run time this module needs only the standard library and pythonfmu.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from pythonfmu import Boolean, Fmi2Slave, Integer, Real
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

Value = float | int | bool

_PY_TYPE: dict[str, type] = {"Real": float, "Integer": int, "Boolean": bool}
_PYTHONFMU_TYPE = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {
    "input": (Fmi2Causality.input, Fmi2Variability.continuous, None),
    "output": (Fmi2Causality.output, Fmi2Variability.continuous, Fmi2Initial.calculated),
    "fixed": (Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Initial.exact),
    "tunable": (Fmi2Causality.parameter, Fmi2Variability.tunable, Fmi2Initial.exact),
}
_DISCRETE = {"input": Fmi2Variability.discrete, "output": Fmi2Variability.discrete}

INSTANTIATED = "instantiated"
INITIALIZATION = "initialization"
STEPPING = "stepping"
TERMINATED = "terminated"
_MODES = (INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED)


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable (its name is public interface)."""

    name: str
    """FMI variable name."""
    kind: str
    """``input``, ``output``, ``fixed`` (fixed parameter) or ``tunable`` (tunable parameter)."""
    type_name: str
    """FMI type: ``Real``, ``Integer`` or ``Boolean``."""
    unit: str | None
    """FMI unit name (Real only; defined in ``UnitDefinitions``); None for others."""
    description: str
    """Description written to the modelDescription, including the unit."""
    start: Value | None = None
    """Start value (inputs and parameters), in ``unit``; None for outputs (0 before the
    first step)."""
    min: float | int | None = None
    """Lowest allowed value, in ``unit``; None = unbounded."""
    max: float | int | None = None
    """Highest allowed value, in ``unit``; None = unbounded."""
    initial_dependencies: tuple[str, ...] = ()
    """Outputs only: the parameters their initial value is computed from."""
    discrete: bool = False
    """Inputs/outputs only: ``variability="discrete"`` (changes only at communication
    points, e.g. a sampled controller's output)."""

    @property
    def is_integer(self) -> bool:
        """True for Integer variables (``fmu.model_description`` reads it)."""
        return self.type_name == "Integer"

    def registration(self) -> tuple[Fmi2Causality, Fmi2Variability, Fmi2Initial | None]:
        """pythonfmu causality, variability, initial of this variable."""
        causality, variability, initial = _CAUSALITY[self.kind]
        if self.discrete and self.kind in _DISCRETE:
            variability = _DISCRETE[self.kind]
        return causality, variability, initial


def check_table(variables: Sequence[Variable]) -> None:
    """Raise ValueError for duplicate names, unknown kinds/types or a unit on a non-Real."""
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate variable names in {names}")
    for v in variables:
        if v.kind not in _CAUSALITY or v.type_name not in _PY_TYPE:
            raise ValueError(f"{v.name}: unknown kind {v.kind!r} or type {v.type_name!r}")
        if (v.unit is not None) != (v.type_name == "Real"):
            raise ValueError(f"{v.name}: Real variables need a unit, others must have none")


class TableSlave(Fmi2Slave):
    """FMI 2.0 co-simulation slave over ``VARIABLES``; subclasses implement the hooks."""

    VARIABLES: ClassVar[tuple[Variable, ...]] = ()
    """The variable table, in value-reference order."""
    STATE_FORMAT: ClassVar[str] = "table-slave/1"
    """Tag of the serialized FMU state; bumped on incompatible change."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        table = type(self).VARIABLES
        self._index = {v.name: vr for vr, v in enumerate(table)}
        self._values: list[Value] = [_initial_value(v) for v in table]
        self._mode = INSTANTIATED
        self._time = 0.0
        self._steps = 0
        self._init_error: str | None = None
        for vr, var in enumerate(table):
            causality, variability, initial = var.registration()
            self.register_variable(_PYTHONFMU_TYPE[var.type_name](
                var.name, causality=causality, variability=variability, initial=initial,
                description=var.description, getter=self._getter(vr), setter=self._setter(vr),
            ))  # fmt: skip

    # ------------------------------------------------------------- hooks for subclasses

    def _initialize(self) -> str | None:
        """Check the parameters and prepare the model; return an error message or None."""
        return None

    def _compute(self, t: float, h: float) -> str | None:
        """Advance from ``t`` by ``h`` (s), writing outputs; return why not, or None.
        On a returned problem the state must be unchanged."""
        raise NotImplementedError

    def _extra_state(self) -> dict[str, Any]:
        """JSON-compatible state beyond the variable values."""
        return {}

    def _restore_extra(self, extra: dict[str, Any]) -> str | None:
        """Restore ``_extra_state`` output after the values; return a problem or None."""
        return None

    def _parameters_changed(self) -> None:
        """Called after a parameter is set outside the stepping mode."""

    # ----------------------------------------------------------------- value plumbing

    def value(self, name: str) -> Value:
        """Current value of the variable ``name``."""
        return self._values[self._index[name]]

    def values(self, names: Sequence[str]) -> tuple[Value, ...]:
        """Current values of several variables."""
        v, i = self._values, self._index
        return tuple(v[i[n]] for n in names)

    def write(self, names: Sequence[str], values: Sequence[Value]) -> None:
        """Store output (or internal) values by name."""
        i = self._index
        for n, x in zip(names, values, strict=True):
            self._values[i[n]] = x

    def _getter(self, vr: int) -> Callable[[], Value]:
        return lambda: self._values[vr]

    def _setter(self, vr: int) -> Callable[[Value], None]:
        return lambda value: self._set_value(vr, value, "set")

    def _error(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        self.log(message, status)

    def _set_value(self, vr: int, value: Value, function: str) -> None:
        var = type(self).VARIABLES[vr]
        if var.kind == "output":
            self._error(f"{function}: {var.name} is an output and cannot be set; ignored")
            return
        if self._mode == TERMINATED:
            self._error(f"{function}: {var.name} cannot be set after fmi2Terminate; ignored")
            return
        if var.kind == "fixed" and self._mode == STEPPING:
            self._error(
                f"{function}: {var.name} is a fixed parameter and cannot be changed after "
                f"initialization (requested {value!r}); ignored, call fmi2Reset first"
            )
            return
        self._values[vr] = _PY_TYPE[var.type_name](value)
        if var.kind != "input" and self._mode != STEPPING:
            self._parameters_changed()

    def _get(self, vrs: list[int], type_name: str, default: Value) -> list[Value]:
        table, out = type(self).VARIABLES, []
        for vr in vrs:
            if 0 <= vr < len(table) and table[vr].type_name == type_name:
                out.append(self._values[vr])
            else:
                self._error(f"fmi2Get{type_name}: valueReference {vr!r} is not a {type_name} "
                            "variable")  # fmt: skip
                out.append(default)
        return out

    def _set(self, vrs: list[int], values: list[Value], type_name: str) -> None:
        table = type(self).VARIABLES
        for vr, value in zip(vrs, values, strict=False):
            if 0 <= vr < len(table) and table[vr].type_name == type_name:
                if table[vr].kind == "input" and self._mode == STEPPING:
                    self._values[vr] = value  # hot path: inputs, checked in do_step
                else:
                    self._set_value(vr, value, f"fmi2Set{type_name}")
            else:
                self._error(f"fmi2Set{type_name}: valueReference {vr!r} is not a {type_name} "
                            "variable; ignored")  # fmt: skip

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal; an unknown reference logs an error and yields NaN."""
        return self._get(vrs, "Real", math.nan)  # type: ignore[return-value]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal; a bad reference or a forbidden set logs an error and is ignored."""
        self._set(vrs, values, "Real")  # type: ignore[arg-type]

    def get_integer(self, vrs: list[int]) -> list[int]:
        """fmi2GetInteger."""
        return self._get(vrs, "Integer", 0)  # type: ignore[return-value]

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """fmi2SetInteger."""
        self._set(vrs, values, "Integer")  # type: ignore[arg-type]

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """fmi2GetBoolean."""
        return self._get(vrs, "Boolean", False)  # type: ignore[return-value]

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """fmi2SetBoolean."""
        self._set(vrs, [bool(v) for v in values], "Boolean")

    def get_string(self, vrs: list[int]) -> list[str]:
        """fmi2GetString: no String variables."""
        for vr in vrs:
            self._error(f"fmi2GetString: valueReference {vr!r} is not a String variable")
        return [""] * len(vrs)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """fmi2SetString: no String variables."""
        for vr in vrs:
            self._error(f"fmi2SetString: valueReference {vr!r} is not a String variable")

    # ------------------------------------------------------------------ FMI life cycle

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """fmi2SetupExperiment: remember the start time, s."""
        self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        """fmi2EnterInitializationMode."""
        self._mode = INITIALIZATION

    def exit_initialization_mode(self) -> None:
        """fmi2ExitInitializationMode: check the parameters (a failure is logged and makes
        every fmi2DoStep return fmi2Discard until fmi2Reset)."""
        try:
            self._init_error = self._initialize()
        except Exception as exc:  # nothing may escape into pythonfmu
            self._init_error = f"unexpected {type(exc).__name__}: {exc}"
        if self._init_error is not None:
            self._error(f"fmi2ExitInitializationMode: {self._init_error}")
        self._mode = STEPPING

    def terminate(self) -> None:
        """fmi2Terminate."""
        self._mode = TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep; a problem is logged and returns False (fmi2Discard), state unchanged."""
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
        if self._mode != STEPPING:
            return f"not allowed in mode {self._mode!r}"
        if self._init_error is not None:
            return f"initialization failed: {self._init_error}"
        if not (math.isfinite(h) and h > 0.0):
            return f"communicationStepSize = {h!r} s must be a finite number > 0"
        if abs(t - self._time) > 1e-9 * max(1.0, abs(t)):
            self.log(
                f"fmi2DoStep: currentCommunicationPoint = {t!r} s differs from the end of "
                f"the last step, {self._time!r} s; stepping from the given time",
                Fmi2Status.warning,
            )
        problem = self._compute(t, h)
        if problem is None:
            self._time = t + h
            self._steps += 1
        return problem

    # ------------------------------------------------------------------------ FMU state

    def _get_fmu_state(self) -> dict[str, Any]:
        """fmi2GetFMUstate: the whole internal state as a JSON-compatible dict."""
        return {
            "format": type(self).STATE_FORMAT,
            "mode": self._mode,
            "time": self._time,
            "steps": self._steps,
            "values": list(self._values),
            "init_error": self._init_error,
            "extra": self._extra_state(),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """fmi2SetFMUstate: restore a state of this FMU (any instance); a malformed state
        is logged and leaves the instance unchanged."""
        problem = self._state_problem(state)
        if problem is not None:
            self._error(f"fmi2SetFMUstate: {problem}; state unchanged")
            return
        saved = self._get_fmu_state()
        self._mode, self._time, self._steps = state["mode"], float(state["time"]), state["steps"]
        table = type(self).VARIABLES
        self._values = [_PY_TYPE[v.type_name](x) for v, x in zip(table, state["values"],
                                                                 strict=True)]  # fmt: skip
        self._init_error = state["init_error"]
        try:
            problem = self._restore_extra(state["extra"])
        except Exception as exc:  # nothing may escape into pythonfmu
            problem = f"unexpected {type(exc).__name__}: {exc}"
        if problem is not None:
            self._set_fmu_state(saved)
            self._error(f"fmi2SetFMUstate: {problem}; state unchanged")

    def _state_problem(self, state: object) -> str | None:
        if not isinstance(state, dict):
            return f"expected a state from fmi2GetFMUstate, got {type(state).__name__}"
        if state.get("format") != type(self).STATE_FORMAT:
            return state.get("problem") or f"unknown state format {state.get('format')!r}"
        try:
            ok = (
                state["mode"] in _MODES
                and isinstance(state["steps"], int)
                and isinstance(state["time"], int | float)
                and len(state["values"]) == len(type(self).VARIABLES)
                and all(isinstance(x, int | float) for x in state["values"])
                and (state["init_error"] is None or isinstance(state["init_error"], str))
                and isinstance(state["extra"], dict)
            )
        except (KeyError, TypeError):
            ok = False
        return None if ok else "the state is incomplete or has wrong types"

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        """fmi2SerializeFMUstate: JSON, floats by repr (bit-exact; NaN/inf as extensions)."""
        return json.dumps(state, separators=(",", ":")).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        """fmi2DeSerializeFMUstate; undecodable bytes give a state fmi2SetFMUstate rejects."""
        try:
            state = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as exc:
            return {"format": None, "problem": f"cannot decode the serialized state: {exc}"}
        return state if isinstance(state, dict) else {"format": None}


def _initial_value(var: Variable) -> Value:
    cast = _PY_TYPE[var.type_name]
    return cast(var.start) if var.start is not None else cast(0)
