"""One pythonfmu co-simulation slave base driven by a variable table (FMI plumbing only).

The plant FMU (``fmu/hha_slave.py``), the controller FMU (``fmu/controller_slave.py``)
and the demo plant FMU (``fmu/demo_plant_slave.py``) subclass :class:`TableSlave`: their
``VARIABLES`` table gives every variable's name, FMI type, kind (causality and
variability, :data:`FMI_ATTRIBUTES`), unit, start value and bounds, and drives both the
registration with pythonfmu (value reference = position in the table) and the completed
modelDescription.xml (``fmu/model_description.py``). The base owns the values (one
container indexed by value reference; :meth:`TableSlave._storage` lets a slave put them
where its model computes, e.g. a ctypes array a C step writes in place), the life-cycle
mode, the checks of every get and set, ``fmi2DoStep``'s checks and the FMU state. A
subclass only says what a step computes (``_compute``), which inputs it refuses
(``_check_inputs``), how parameters are checked (``_initialize``), what its outputs
show before the first step (``_show_initial_state``) and what extra state it keeps.

The rules (``fmu/README.md``): no exception escapes a callback (pythonfmu 0.7 turns one
into ``fmi2Fatal`` and frees the instance); a bad input or parameter makes
``fmi2DoStep`` return ``fmi2Discard`` with a log message naming the variable and its
value, state unchanged; a parameter error found at ``fmi2ExitInitializationMode`` is
logged there and every step is discarded until ``fmi2Reset``; setting an output, a
calculated parameter, a fixed parameter after initialization or an unknown value
reference logs an error and is ignored. The FMU state (get/set and serialize) is every
variable value plus the subclass's extra state, as JSON with floats written by ``repr``
(bit-exact round trip).

At run time this module needs only the standard library and pythonfmu.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, MutableSequence, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from pythonfmu import Boolean, DefaultExperiment, Fmi2Slave, Integer, Real, String
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

Value = float | int | bool | str

_PY_TYPE: dict[str, type] = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
_PYTHONFMU_TYPE = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_DEFAULT: dict[str, Value] = {"Real": math.nan, "Integer": 0, "Boolean": False, "String": ""}

#: FMI attributes (causality, variability, initial) of each variable kind: the one table
#: the pythonfmu registration and the native FMU's modelDescription use. ``calculated``
#: is a read-only calculatedParameter (its value comes from ``_calculated``).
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
    """``input``, ``output``, ``fixed`` (fixed parameter), ``tunable`` (tunable
    parameter) or ``calculated`` (read-only calculatedParameter); see FMI_ATTRIBUTES."""
    type_name: str
    """FMI type: ``Real``, ``Integer``, ``Boolean`` or ``String``."""
    unit: str | None
    """FMI unit name (Real only; defined in ``UnitDefinitions``); None for others."""
    description: str
    """Description written to the modelDescription, including the unit."""
    start: Value | None = None
    """Start value (inputs and parameters), in ``unit``; None for outputs (0 before the
    first step) and calculated parameters."""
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
    """Raise ValueError for duplicate names, unknown kinds/types, a unit on a non-Real
    or a calculated parameter that is not a String."""
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate variable names in {names}")
    for v in variables:
        if v.kind not in FMI_ATTRIBUTES or v.type_name not in _PY_TYPE:
            raise ValueError(f"{v.name}: unknown kind {v.kind!r} or type {v.type_name!r}")
        if (v.unit is not None) != (v.type_name == "Real"):
            raise ValueError(f"{v.name}: Real variables need a unit, others must have none")
        if (v.kind == "calculated") != (v.type_name == "String"):
            raise ValueError(f"{v.name}: calculated parameters are the String variables")


def _article(type_name: str) -> str:
    return "an" if type_name == "Integer" else "a"


class TableSlave(Fmi2Slave):
    """FMI 2.0 co-simulation slave over ``VARIABLES``; subclasses implement the hooks."""

    VARIABLES: ClassVar[tuple[Variable, ...]] = ()
    """The variable table, in value-reference order."""
    STATE_FORMAT: ClassVar[str] = "table-slave/1"
    """Tag of the serialized FMU state; bumped on incompatible change."""
    author: ClassVar[str] = "hha-cosim developers"
    """modelDescription.xml's author (every FMU of this project)."""
    license: ClassVar[str] = "MIT"
    """modelDescription.xml's license."""
    default_experiment: ClassVar[DefaultExperiment] = DefaultExperiment(
        start_time=0.0, stop_time=4.0, step_size=0.001
    )
    """The paper's scenario, 4 s at 1 ms (``hha_vocabulary.PAPER_T_END``, ``PAPER_STEP``;
    typed here: the demo plant's FMU carries this module but not that package)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_table(cls.VARIABLES)
        table = cls.VARIABLES
        cls._INDEX = {v.name: vr for vr, v in enumerate(table)}
        cls._TYPED = {t: frozenset(vr for vr, v in enumerate(table)
                                   if v.type_name == t and v.kind != "calculated")
                      for t in _PY_TYPE}  # fmt: skip
        cls._HOT_INPUTS = frozenset(vr for vr, v in enumerate(table) if v.kind == "input")

    def __init__(self, **kwargs: Any) -> None:
        self._held: list[tuple[str, Fmi2Status, str | None]] | None = []
        super().__init__(**kwargs)
        table = type(self).VARIABLES
        self._index = type(self)._INDEX
        self._mode = INSTANTIATED
        self._time = 0.0
        self._steps = 0
        self._init_error: str | None = None
        self._values: MutableSequence[Value] = self._storage([_initial_value(v) for v in table])
        self._show_initial_state()
        for vr, var in enumerate(table):
            causality, variability, initial = var.registration()
            setter = None if var.kind == "calculated" else self._setter(vr)
            self.register_variable(_PYTHONFMU_TYPE[var.type_name](
                var.name, causality=causality, variability=variability, initial=initial,
                description=var.description, getter=self._getter(vr), setter=setter,
            ))  # fmt: skip

    # ------------------------------------------------------------- hooks for subclasses

    def _storage(self, values: list[Value]) -> MutableSequence[Value]:
        """The container of the variable values, indexed by value reference, made from
        their start ``values`` (called once, in ``__init__``). Default: the list itself.
        A slave may return e.g. a ctypes array of doubles its compiled step reads and
        writes in place (Integer and Boolean values are then stored as doubles and read
        back through int/bool)."""
        return values

    def _show_initial_state(self) -> None:
        """Write what the outputs show before the first step (after instantiation, a
        parameter set before stepping, entering and leaving initialization)."""

    def _parameter_changed(self, var: Variable) -> None:
        """Called after the parameter ``var`` was set (in any mode that allows it)."""

    def _initialize(self) -> str | None:
        """Check the parameters and prepare the model; return an error message or None."""
        return None

    def _check_inputs(self, t: float, h: float) -> str | None:
        """Why the step from ``t`` by ``h`` (s) cannot be taken with the current inputs
        and parameters, or None; checked before the time check's warning."""
        return None

    def _compute(self, t: float, h: float) -> str | None:
        """Advance from ``t`` by ``h`` (s), writing outputs; return why not, or None.
        On a returned problem the state must be unchanged."""
        raise NotImplementedError

    def _calculated(self, var: Variable) -> Value:
        """The value of the calculated parameter ``var``."""
        raise NotImplementedError

    def _extra_state(self) -> dict[str, Any]:
        """JSON-compatible state beyond the variable values."""
        return {}

    def _restore_extra(self, extra: dict[str, Any]) -> str | None:
        """Restore ``_extra_state`` output after the values; return a problem or None."""
        return None

    # ------------------------------------------------------------------------ logging

    def log(
        self,
        msg: str,
        status: Fmi2Status = Fmi2Status.ok,
        category: str | None = None,
        debug: bool | None = None,
    ) -> None:
        """Queue ``msg`` for the FMI logger; pythonfmu passes the queue on after each FMI
        call. Messages logged while the object is made (``fmi2Instantiate``,
        ``fmi2Reset``) are held until the next FMI call: pythonfmu 0.7 frees its logger
        before the slave, so a message still queued when the host frees the instance is
        sent through freed memory and crashes the host (``fmu/README.md``). The host
        sees the same messages as without the hold, at the same call."""
        if self._held is not None:
            self._held.append((msg, status, category))
        else:
            super().log(msg, status, category)

    def _release(self) -> None:
        """Queue the messages held since ``__init__`` (at the first FMI call after it)."""
        held, self._held = self._held, None
        for msg, status, category in held or ():
            super().log(msg, status, category)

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

    def _read(self, vr: int) -> Value:
        var = type(self).VARIABLES[vr]
        if var.kind == "calculated":
            return self._calculated(var)
        value = self._values[vr]
        return value if var.type_name == "Real" else _PY_TYPE[var.type_name](value)

    def _getter(self, vr: int) -> Callable[[], Value]:
        return lambda: self._read(vr)

    def _setter(self, vr: int) -> Callable[[Value], None]:
        return lambda value: self._set_value(vr, value, "set")

    def _error(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        """Queue ``message`` for the FMI logger (pythonfmu passes it on after the call)."""
        self.log(message, status)

    def _set_value(self, vr: int, value: Value, function: str) -> None:
        """Store one value if the FMI state machine allows it; log an error otherwise."""
        var = type(self).VARIABLES[vr]
        if var.kind == "output":
            self._error(f"{function}: {var.name} is an output and cannot be set; ignored")
            return
        if var.kind == "calculated":
            self._error(f"{function}: {var.name} is a calculated parameter and cannot be set; "
                        "ignored")  # fmt: skip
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
        if var.kind != "input":
            self._parameter_changed(var)
            if self._mode != STEPPING:
                self._show_initial_state()

    def _not_typed(self, function: str, vr: int, type_name: str) -> None:
        self._error(f"{function}: valueReference {vr!r} is not {_article(type_name)} "
                    f"{type_name} variable")  # fmt: skip

    def _get(self, vrs: list[int], type_name: str) -> list[Value]:
        if self._held is not None:
            self._release()
        typed, values, out = type(self)._TYPED[type_name], self._values, []
        cast = None if type_name == "Real" else _PY_TYPE[type_name]
        for vr in vrs:
            if vr in typed:
                out.append(values[vr] if cast is None else cast(values[vr]))
            elif type_name == "String" and self._is_calculated(vr):
                out.append(self._read(vr))
            else:
                self._not_typed(f"fmi2Get{type_name}", vr, type_name)
                out.append(_DEFAULT[type_name])
        return out

    def _is_calculated(self, vr: int) -> bool:
        table = type(self).VARIABLES
        return isinstance(vr, int) and 0 <= vr < len(table) and table[vr].kind == "calculated"

    def _set(self, vrs: list[int], values: list[Value], type_name: str) -> None:
        if self._held is not None:
            self._release()
        typed, hot = type(self)._TYPED[type_name], type(self)._HOT_INPUTS
        stepping = self._mode == STEPPING
        for vr, value in zip(vrs, values, strict=False):
            if vr in typed:
                if stepping and vr in hot:
                    self._values[vr] = value  # hot path: inputs, checked in do_step
                else:
                    self._set_value(vr, value, f"fmi2Set{type_name}")
            elif type_name == "String" and self._is_calculated(vr):
                self._set_value(vr, value, f"fmi2Set{type_name}")
            else:
                self._not_typed(f"fmi2Set{type_name}", vr, type_name)

    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal; an unknown reference logs an error and yields NaN."""
        return self._get(vrs, "Real")  # type: ignore[return-value]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal; a bad reference or a forbidden set logs an error and is ignored."""
        self._set(vrs, values, "Real")  # type: ignore[arg-type]

    def get_integer(self, vrs: list[int]) -> list[int]:
        """fmi2GetInteger; an unknown reference logs an error and yields 0."""
        return self._get(vrs, "Integer")  # type: ignore[return-value]

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """fmi2SetInteger."""
        self._set(vrs, values, "Integer")  # type: ignore[arg-type]

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """fmi2GetBoolean; an unknown reference logs an error and yields false."""
        return self._get(vrs, "Boolean")  # type: ignore[return-value]

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """fmi2SetBoolean."""
        self._set(vrs, [bool(v) for v in values], "Boolean")

    def get_string(self, vrs: list[int]) -> list[str]:
        """fmi2GetString; an unknown reference logs an error and yields ""."""
        return self._get(vrs, "String")  # type: ignore[return-value]

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """fmi2SetString; calculated parameters are read-only."""
        self._set(vrs, values, "String")  # type: ignore[arg-type]

    # ------------------------------------------------------------------ FMI life cycle

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """fmi2SetupExperiment: remember the start time, s."""
        self._release()
        self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        """fmi2EnterInitializationMode."""
        self._release()
        self._mode = INITIALIZATION
        self._show_initial_state()

    def exit_initialization_mode(self) -> None:
        """fmi2ExitInitializationMode: check the parameters; a failure is logged and makes
        every fmi2DoStep return fmi2Discard until fmi2Reset (pythonfmu cannot return
        fmi2Error here without destroying the instance)."""
        self._release()
        try:
            self._init_error = self._initialize()
            if self._init_error is None:
                self._show_initial_state()
        except Exception as exc:  # nothing may escape into pythonfmu
            self._init_error = f"unexpected {type(exc).__name__}: {exc}"
        if self._init_error is not None:
            self._error(f"fmi2ExitInitializationMode: {self._init_error}")
        self._mode = STEPPING

    def terminate(self) -> None:
        """fmi2Terminate."""
        self._release()
        self._mode = TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep; a problem is logged and returns False (fmi2Discard), state unchanged."""
        if self._held is not None:
            self._release()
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
        if not math.isfinite(t):
            return f"currentCommunicationPoint = {t!r} s must be a finite number"
        problem = self._check_inputs(t, h)
        if problem is not None:
            return problem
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
        self._release()
        return {
            "format": type(self).STATE_FORMAT,
            "mode": self._mode,
            "time": self._time,
            "steps": self._steps,
            "values": self._value_list(),
            "init_error": self._init_error,
            "extra": self._extra_state(),
        }

    def _value_list(self) -> list[Value | None]:
        """Every variable value in value-reference order (None for calculated ones)."""
        table = type(self).VARIABLES
        return [None if v.kind == "calculated" else self._read(vr) for vr, v in enumerate(table)]

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """fmi2SetFMUstate: restore a state of this FMU (any instance); a malformed state
        is logged and leaves the instance unchanged."""
        self._release()
        problem = self._state_problem(state)
        if problem is not None:
            self._error(f"fmi2SetFMUstate: {problem}; state unchanged")
            return
        saved = self._get_fmu_state()
        self._restore(state)
        try:
            problem = self._restore_extra(state["extra"])
        except Exception as exc:  # nothing may escape into pythonfmu
            problem = f"unexpected {type(exc).__name__}: {exc}"
        if problem is not None:
            self._restore(saved)
            self._restore_extra(saved["extra"])
            self._error(f"fmi2SetFMUstate: {problem}; state unchanged")

    def _restore(self, state: dict[str, Any]) -> None:
        """The mode, time, step count, values and pending error of ``state``; the values
        in place (a compiled step may point into the storage)."""
        self._mode, self._time, self._steps = state["mode"], float(state["time"]), state["steps"]
        values = state["values"]  # one per variable: _state_problem or _get_fmu_state made it
        for vr, var in enumerate(type(self).VARIABLES):
            if var.kind != "calculated":
                self._values[vr] = _PY_TYPE[var.type_name](values[vr])
        self._init_error = state["init_error"]

    def _state_problem(self, state: object) -> str | None:
        if not isinstance(state, dict):
            return f"expected a state from fmi2GetFMUstate, got {type(state).__name__}"
        if state.get("format") != type(self).STATE_FORMAT:
            return state.get("problem") or f"unknown state format {state.get('format')!r}"
        table = type(self).VARIABLES
        try:
            ok = (
                state["mode"] in _MODES
                and isinstance(state["steps"], int)
                and isinstance(state["time"], int | float)
                and all(_storable(v, x) for v, x in zip(table, state["values"], strict=True))
                and (state["init_error"] is None or isinstance(state["init_error"], str))
                and isinstance(state["extra"], dict)
            )
        except (KeyError, TypeError, ValueError):  # ValueError: not one value per variable
            ok = False
        return None if ok else "the state is incomplete or has wrong types"

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        """fmi2SerializeFMUstate: JSON, floats by repr (bit-exact; NaN/inf as extensions)."""
        return json.dumps(state, separators=(",", ":")).encode()  # UTF-8

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        """fmi2DeSerializeFMUstate; undecodable bytes give a state fmi2SetFMUstate rejects."""
        try:
            state = json.loads(data.decode())  # UTF-8
        except (UnicodeDecodeError, ValueError) as exc:
            return {"problem": f"cannot decode the serialized state: {exc}"}
        return state if isinstance(state, dict) else {}  # no format: refused as unknown


def _storable(var: Variable, x: object) -> bool:
    """Whether ``x`` can be a state's value of ``var`` (None for a calculated one)."""
    return x is None if var.kind == "calculated" else isinstance(x, int | float)


def _initial_value(var: Variable) -> Value:
    cast = _PY_TYPE[var.type_name]
    if var.kind == "calculated":
        return 0.0  # a placeholder: the value comes from TableSlave._calculated
    return cast(var.start) if var.start is not None else cast(0)
