"""A hostile FMI 2.0 master: Hypothesis's rule-based state machine over the Co-Simulation
API of one native FMU, through ctypes (the function prototypes fmpy's ``FMU2Slave`` sets
on the loaded library), with two instances interleaved.

Every rule makes one FMI call in whatever state the instance is in, with arguments from
the classes a careless or hostile importer passes: every value reference (valid, of
another type, one past the table, ``2**32 - 1``), NaN, +-inf, +-1e308, subnormals, zero
and negative step sizes, huge and non-multiple steps, state bytes truncated, extended,
flipped or random, calls on a NULL instance. The expectation of each call comes from
:data:`ALLOWED` (the FMI 2.0 Co-Simulation state table, section 4.2.4, with the deviations
listed in fmu/README.md, each named in :data:`DEVIATIONS`): its status, the mode
afterwards, and the values the getters return. After every rule both instances are read
back (every Real, Integer and Boolean, the last successful time, fmi2Terminated) and
compared with the model; a refused call must leave the serialized state bytes identical.

Run as a script (the test runs it in a subprocess, so that a crash or a hang is a test
failure and the sanitized build can be loaded with LD_PRELOAD)::

    python tests/fmi_state_machine.py FMU_DIR [FMU_DIR ...] --sequences N [--steps K]

prints ``SUMMARY {json}`` (sequences run, calls made per function) and exits 0, or prints
Hypothesis's shrunk failing sequence and exits 1.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import struct
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CoSimulation,
    fmi2LastSuccessfulTime,
    fmi2ModelExchange,
    fmi2Terminated,
)
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
    run_state_machine_as_test,
)

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
INST, INIT, STEP, TERM = "instantiated", "initialization", "stepping", "terminated"
ANY = frozenset({INST, INIT, STEP, TERM})
TYPES = ("Boolean", "Integer", "Real", "String")
KINDS = ("input", "output", "fixed", "tunable", "calculated")

#: FMI 2.0 section 4.2.4 (Co-Simulation): the modes each call is allowed in, among the four
#: modes the native FMUs have (they have no stepFailed, stepCanceled, error or fatal
#: mode: a refused call leaves the mode as it was, see DEVIATIONS).
FMI2_TABLE: dict[str, frozenset[str]] = {
    "fmi2SetDebugLogging": ANY,
    "fmi2SetupExperiment": frozenset({INST}),
    "fmi2EnterInitializationMode": frozenset({INST}),
    "fmi2ExitInitializationMode": frozenset({INIT}),
    "fmi2Terminate": frozenset({STEP}),
    "fmi2Reset": ANY,
    "fmi2DoStep": frozenset({STEP}),
    "fmi2Get": frozenset({INIT, STEP, TERM}),
    "fmi2Set": frozenset({INST, INIT, STEP}),
    "fmi2GetStatus": frozenset({STEP}),
    "fmi2FMUstate": ANY,
}

#: The deviations of fmu/README.md ("Deviations from FMI 2.0") that widen a row above.
DEVIATIONS: dict[str, frozenset[str]] = {
    "fmi2Get": frozenset({INST}),  # start values readable before initialization
    "fmi2GetStatus": frozenset({INST, INIT, TERM}),  # fmi2LastSuccessfulTime, fmi2Terminated
}

#: The modes each call is allowed in by this test's expectation.
ALLOWED = {name: modes | DEVIATIONS.get(name, frozenset()) for name, modes in FMI2_TABLE.items()}

SPECIAL_REALS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324,
                 1.1125369292536007e-308, 0.0, -0.0, 1.0, -1.0)  # fmt: skip
SPECIAL_INTEGERS = (2**31 - 1, -(2**31), 0, 1, 2, 3, 4, -1, 7, 1000, 1001)
STEP_SIZES = (1e-3, 1e-3, 2e-3, 0.0, -0.0, -1e-3, 1.5e-3, 1e-9, 5e-324, 0.25, 1e308,
              math.inf, -math.inf, math.nan)  # fmt: skip


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


@dataclass(frozen=True)
class Variable:
    """One model variable as the modelDescription declares it."""

    vr: int  # value reference
    name: str  # variable name
    type: str  # Real, Integer, Boolean or String
    kind: str  # input, output, fixed, tunable or calculated
    start: float | None  # start value (None: calculated)

    def __post_init__(self) -> None:
        if self.type not in TYPES or self.kind not in KINDS:
            raise ValueError(f"{self.name}: unknown type {self.type!r} or kind {self.kind!r}")


@dataclass(frozen=True)
class FmuSpec:
    """What the test reads from an extracted native FMU."""

    directory: Path  # the extracted FMU
    identifier: str  # its model identifier
    guid: str  # its GUID
    variables: tuple[Variable, ...]  # every variable, by value reference

    def __post_init__(self) -> None:
        if any(v.vr != position for position, v in enumerate(self.variables)):
            raise ValueError(f"{self.identifier}: value references are not the positions")

    def of_type(self, type_: str) -> list[int]:
        return [v.vr for v in self.variables if v.type == type_]

    def probes(self) -> list[int]:
        """The value references a getter or setter is tried with beside those of its type:
        every one of the table, one past it, and the largest."""
        return [v.vr for v in self.variables] + [len(self.variables), 2**32 - 1]


def _kind(var: Any) -> str:
    if var.causality in ("input", "output"):
        return str(var.causality)
    if var.causality == "calculatedParameter":
        return "calculated"
    return "tunable" if var.variability == "tunable" else "fixed"


def read_spec(directory: Path) -> FmuSpec:
    md = read_model_description(str(directory))
    variables = []
    for var in md.modelVariables:
        start = None if var.start is None or var.type == "String" else float(
            {"true": 1, "false": 0}.get(str(var.start), var.start))  # fmt: skip
        variables.append(Variable(var.valueReference, var.name, var.type, _kind(var), start))
    return FmuSpec(directory, md.coSimulation.modelIdentifier, md.guid, tuple(variables))


@dataclass
class Expected:
    """The model of one instance: what its next reads must give."""

    mode: str = INST
    values: dict[int, float | None] = field(default_factory=dict)
    """Expected value by value reference (Boolean as 0/1); None: not known (an output
    after a call that may recompute it), learned at the next read."""
    last_successful: float = 0.0
    terminated: bool = False
    time: float = 0.0

    def copy(self) -> Expected:
        return Expected(self.mode, dict(self.values), self.last_successful, self.terminated,
                        self.time)  # fmt: skip


#: Byte offsets in a native FMU state (fmu/c/fmi2_slave.h, fmi2s_header).
MODE_AT, TERMINATED_AT, CHECKSUM_AT, TIME_AT, LAST_AT, ERROR_AT = 36, 40, 44, 48, 56, 72
MODES = {1: INST, 2: INIT, 4: STEP, 8: TERM}


def masked(blob: bytes, *offsets: tuple[int, int]) -> bytes:
    """``blob`` with the byte ranges ``(start, length)`` zeroed (the checksum always)."""
    out = bytearray(blob)
    for start, length in ((CHECKSUM_AT, 4), *offsets):
        out[start:start + length] = bytes(length)
    return bytes(out)


class Fmi:
    """The FMU's library, loaded once by fmpy, the messages every instance logged and the
    count of every call made."""

    def __init__(self, spec: FmuSpec) -> None:
        from fmpy.fmi2 import defaultCallbacks

        self.spec = spec
        self.slave = FMU2Slave(guid=spec.guid, unzipDirectory=str(spec.directory),
                               modelIdentifier=spec.identifier, instanceName="hostile")  # fmt: skip
        self.dll = self.slave.dll
        self.log: list[tuple[str, int, str]] = []
        self.calls: Counter[str] = Counter()

        def logger(env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
            self.log.append(((name or b"").decode(), status, (message or b"").decode("utf-8",
                                                                                  "replace")))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory

    def __call__(self, name: str, *args: Any) -> Any:
        self.calls[name] += 1
        return getattr(self.dll, name)(*args)

    def instantiate(self, name: str, guid: str | None, kind: int = fmi2CoSimulation,
                    callbacks: bool = True, logging: bool = False) -> int | None:  # fmt: skip
        uri = self.spec.directory.joinpath("resources").as_uri().encode()
        return self("fmi2Instantiate", name.encode(), kind,
                    None if guid is None else guid.encode(), uri,
                    ctypes.byref(self.callbacks) if callbacks else None, 0, int(logging))

    def state_bytes(self, c: int) -> bytes:
        """The instance's whole state, serialized (fmi2GetFMUstate, fmi2SerializeFMUstate)."""
        state, size = ctypes.c_void_p(), ctypes.c_size_t()
        assert self("fmi2GetFMUstate", c, ctypes.byref(state)) == OK
        assert self("fmi2SerializedFMUstateSize", c, state, ctypes.byref(size)) == OK
        buffer = ctypes.create_string_buffer(size.value)
        assert self("fmi2SerializeFMUstate", c, state, buffer, size) == OK
        assert self("fmi2FreeFMUstate", c, ctypes.byref(state)) == OK
        return buffer.raw


CTYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int,
          "String": ctypes.c_char_p}  # fmt: skip


def fmi_values(type_: str, values: Sequence[float]) -> Any:
    """A C array of ``values`` for fmi2Set<type_>."""
    array = CTYPES[type_] * max(len(values), 1)
    if type_ == "String":
        return array(*[b"x" for _ in values])
    return array(*[float(x) if type_ == "Real" else int(x) for x in values])


def as_stored(type_: str, x: float) -> float:
    """The value a getter gives back for ``x`` set as ``type_``."""
    return float(x) if type_ != "Boolean" else (1.0 if x else 0.0)


def same(a: float | None, b: float | None) -> bool:
    return a is not None and b is not None and bits(a) == bits(b)


@dataclass
class SavedState:
    """An FMU state from fmi2GetFMUstate or fmi2DeSerializeFMUstate and what the instance
    was when it was taken."""

    handle: ctypes.c_void_p
    owner: int
    snapshot: Expected


#: The message every refused deserialization logs.
DECODE_MESSAGE = "cannot decode the serialized state"


def corrupt(blob: bytes, kind: str, where: float, byte: int) -> bytes:
    """A malformed variant of a serialized state: ``kind`` truncate, extend, flip (one
    byte xor ``byte``), random (as many random bytes), version (the tag's version digit),
    empty."""
    import random

    at = min(int(where * len(blob)), len(blob) - 1)
    if kind == "truncate":
        return blob[:at]
    if kind == "extend":
        return blob + bytes([byte]) * (1 + at % 16)
    if kind == "flip":
        return blob[:at] + bytes([blob[at] ^ byte]) + blob[at + 1:]
    if kind == "random":
        return random.Random(at * 256 + byte).randbytes(len(blob))
    if kind == "version":
        slash = blob.index(b"/")
        return blob[:slash + 1] + bytes([blob[slash + 1] ^ byte]) + blob[slash + 2:]
    return b""


INSTANCE = st.integers(0, 1)


class HostileMaster(RuleBasedStateMachine):
    """Two instances of one native FMU, driven by random FMI calls; a subclass per FMU
    (:func:`machine_class`) sets ``fmi`` and ``counts``."""

    fmi: Fmi
    counts: Counter[str]

    @property
    def spec(self) -> FmuSpec:
        return self.fmi.spec

    def __init__(self) -> None:
        super().__init__()
        self.c: list[int | None] = [None, None]
        self.model = [Expected(), Expected()]
        self.states: list[SavedState] = []
        self.blobs: list[tuple[bytes, Expected]] = []
        self.fresh: dict[int, float] | None = None

    # ------------------------------------------------------------ calls and expectations

    def name(self, i: int) -> str:
        return "ab"[i]

    def expect(self, i: int, function: str, status: int, expected: int | set[int],
               logged: bool = True) -> None:  # fmt: skip
        """The status is the expected one; a refusal was logged by the instance."""
        allowed = {expected} if isinstance(expected, int) else expected
        assert status in allowed, f"{function}: status {status}, expected {allowed}"
        if logged and status in (WARNING, DISCARD, ERROR):
            mine = [s for n, s, _ in self.fmi.log if n == self.name(i)]
            assert any(s >= WARNING for s in mine), f"{function}: status {status}, no message"
        assert all(s != FATAL for _, s, _ in self.fmi.log), self.fmi.log

    def call(self, i: int, function: str, *args: Any) -> int:
        self.fmi.log.clear()
        return self.fmi(function, self.c[i], *args)

    def refused(self, i: int, function: str, *args: Any) -> None:
        """The call must be refused (fmi2Error, logged) and change nothing."""
        before = self.fmi.state_bytes(self.c[i])
        self.expect(i, function, self.call(i, function, *args), ERROR)
        after = self.fmi.state_bytes(self.c[i])
        assert after == before, f"{function} refused but changed the state"

    def allowed(self, i: int, row: str) -> bool:
        return self.model[i].mode in ALLOWED[row]

    def new_instance(self, i: int) -> None:
        self.c[i] = self.fmi.instantiate(self.name(i), self.spec.guid, logging=bool(i))
        assert self.c[i], "fmi2Instantiate failed"
        self.model[i] = Expected(values=dict(self.fresh) if self.fresh else
                                 {v.vr: v.start for v in self.spec.variables if v.type != "String"})

    def unknown_outputs(self, i: int) -> None:
        for vr in (v.vr for v in self.spec.variables if v.kind == "output"):
            self.model[i].values[vr] = None

    # ------------------------------------------------------------ the checks

    def read(self, i: int, type_: str, vrs: Sequence[int]) -> tuple[int, list[Any]]:
        out = (CTYPES[type_] * max(len(vrs), 1))()
        array = (ctypes.c_uint * max(len(vrs), 1))(*vrs)
        status = self.call(i, f"fmi2Get{type_}", array, len(vrs), out)
        return status, list(out)[:len(vrs)]

    def check(self, i: int) -> None:
        """Every value, the status queries and the mode are what the model says."""
        m = self.model[i]
        for type_ in ("Real", "Integer", "Boolean"):
            vrs = self.spec.of_type(type_)
            status, got = self.read(i, type_, vrs)
            assert status == OK, (type_, status)
            for vr, x in zip(vrs, got, strict=True):
                if m.values[vr] is None:
                    m.values[vr] = float(x)
                assert same(m.values[vr], float(x)), (self.spec.variables[vr].name, m.values[vr], x)
        if self.fresh is None:
            self.fresh = dict(m.values)
        real, flag = ctypes.c_double(), ctypes.c_int()
        assert self.call(i, "fmi2GetRealStatus", fmi2LastSuccessfulTime,
                         ctypes.byref(real)) == OK  # fmt: skip
        assert same(real.value, m.last_successful), (real.value, m.last_successful)
        assert self.call(i, "fmi2GetBooleanStatus", fmi2Terminated, ctypes.byref(flag)) == OK
        assert bool(flag.value) == m.terminated
        blob = self.fmi.state_bytes(self.c[i])
        assert MODES[struct.unpack_from("<i", blob, MODE_AT)[0]] == m.mode
        assert same(struct.unpack_from("<d", blob, TIME_AT)[0], m.time)

    @initialize()
    def instantiate_both(self) -> None:
        for i in (0, 1):
            self.new_instance(i)
            self.check(i)

    def teardown(self) -> None:
        for s in self.states:
            self.fmi("fmi2FreeFMUstate", self.c[s.owner], ctypes.byref(s.handle))
        for c in self.c:
            if c:
                self.fmi("fmi2FreeInstance", c)
        self.counts["sequences"] += 1

    @invariant()
    def both_instances_are_as_modelled(self) -> None:
        for i in (0, 1):
            if self.c[i]:
                self.check(i)

    # ------------------------------------------------------------ life cycle

    @rule(i=INSTANCE, variant=st.sampled_from(["good", "guid", "null guid", "model exchange",
                                               "no callbacks", "no callbacks, bad guid"]))
    def free_and_instantiate(self, i: int, variant: str) -> None:
        for s in [s for s in self.states if s.owner == i]:
            assert self.fmi("fmi2FreeFMUstate", self.c[i], ctypes.byref(s.handle)) == OK
            self.states.remove(s)
        self.fmi("fmi2FreeInstance", self.c[i])
        self.c[i] = None
        if variant != "good":
            self.fmi.log.clear()
            guid = None if variant == "null guid" else (
                self.spec.guid if variant == "model exchange" else "{not-this-fmu}")  # fmt: skip
            kind = fmi2ModelExchange if variant == "model exchange" else fmi2CoSimulation
            c = self.fmi.instantiate(self.name(i), guid, kind, "no callbacks" not in variant)
            assert not c, f"fmi2Instantiate ({variant}) gave an instance"
            if "no callbacks" not in variant:
                assert any(s == ERROR for _, s, _ in self.fmi.log), "no message"
        self.new_instance(i)

    @rule(i=INSTANCE, start=st.sampled_from([0.0, 0.5, -1.0, 1e308]))
    def setup_experiment(self, i: int, start: float) -> None:
        args = (0, ctypes.c_double(0.0), ctypes.c_double(start), 1, ctypes.c_double(1e3))
        if not self.allowed(i, "fmi2SetupExperiment"):
            return self.refused(i, "fmi2SetupExperiment", *args)
        self.expect(i, "fmi2SetupExperiment", self.call(i, "fmi2SetupExperiment", *args), OK)
        self.model[i].time = self.model[i].last_successful = start

    @rule(i=INSTANCE, function=st.sampled_from(["fmi2EnterInitializationMode",
                                                "fmi2ExitInitializationMode",
                                                "fmi2Terminate", "fmi2Reset"]))
    def life_cycle(self, i: int, function: str) -> None:
        if not self.allowed(i, function):
            return self.refused(i, function)
        self.expect(i, function, self.call(i, function), OK)
        m = self.model[i]
        if function == "fmi2Reset":
            self.model[i] = Expected(values=dict(self.fresh or {}))
            return
        m.mode = {"fmi2EnterInitializationMode": INIT, "fmi2ExitInitializationMode": STEP,
                  "fmi2Terminate": TERM}[function]  # fmt: skip
        if function != "fmi2Terminate":
            self.unknown_outputs(i)

    @rule(i=INSTANCE, steps=st.integers(1, 4))
    def run_a_little(self, i: int, steps: int) -> None:
        """A master's usual start (when the instance is instantiated), then a few
        steps of the default size: most sequences reach the stepping mode."""
        if self.model[i].mode == INST:
            self.life_cycle(i, "fmi2EnterInitializationMode")
            self.life_cycle(i, "fmi2ExitInitializationMode")
        for _ in range(steps):
            self.do_step(i, 1e-3, "end")

    @rule(i=INSTANCE, data=st.data())
    def start_with_a_special_parameter(self, i: int, data: st.DataObject) -> None:
        """fmi2Reset, one parameter set to a special value, a few steps: what a master
        does with a user's bad parameter file."""
        self.life_cycle(i, "fmi2Reset")
        kinds = {(v.type, v.kind) for v in self.spec.variables if v.kind in ("fixed", "tunable")}
        type_, kind = data.draw(st.sampled_from(sorted(kinds)))
        parameter = data.draw(st.sampled_from([v for v in self.spec.variables
                                               if (v.type, v.kind) == (type_, kind)]))
        self.set_values(i, parameter.type, data, [parameter.vr])
        self.run_a_little(i, 2)

    @rule()
    def types_platform_and_version(self) -> None:
        for function, expected in (("fmi2GetTypesPlatform", b"default"),
                                   ("fmi2GetVersion", b"2.0")):  # fmt: skip
            getattr(self.fmi.dll, function).restype = ctypes.c_char_p
            assert self.fmi(function) == expected, function

    @rule(i=INSTANCE, on=st.booleans())
    def set_debug_logging(self, i: int, on: bool) -> None:
        categories = (ctypes.c_char_p * 2)(b"logAll", b"no such category")
        status = self.call(i, "fmi2SetDebugLogging", int(on), 2, categories)
        self.expect(i, "fmi2SetDebugLogging", status, OK)

    @rule(i=INSTANCE, function=st.sampled_from(["fmi2CancelStep", "fmi2SetRealInputDerivatives",
                                                "fmi2GetRealOutputDerivatives",
                                                "fmi2GetDirectionalDerivative"]))
    def unsupported(self, i: int, function: str) -> None:
        vr, order, value = (ctypes.c_uint * 1)(0), (ctypes.c_int * 1)(1), (ctypes.c_double * 1)()
        args = {"fmi2CancelStep": (),
                "fmi2SetRealInputDerivatives": (vr, 1, order, value),
                "fmi2GetRealOutputDerivatives": (vr, 1, order, value),
                "fmi2GetDirectionalDerivative": (vr, 1, vr, 1, value, value)}[function]
        self.refused(i, function, *args)

    @rule(function=st.sampled_from(["fmi2DoStep", "fmi2Reset", "fmi2Terminate",
                                    "fmi2EnterInitializationMode", "fmi2SetReal",
                                    "fmi2GetReal", "fmi2GetFMUstate", "fmi2SetFMUstate"]))
    def null_instance(self, function: str) -> None:
        vr, value, state = (ctypes.c_uint * 1)(0), (ctypes.c_double * 1)(), ctypes.c_void_p()
        args = {"fmi2DoStep": (ctypes.c_double(0.0), ctypes.c_double(1e-3), 1),
                "fmi2SetReal": (vr, 1, value), "fmi2GetReal": (vr, 1, value),
                "fmi2GetFMUstate": (ctypes.byref(state),), "fmi2SetFMUstate": (None,)}
        assert self.fmi(function, None, *args.get(function, ())) == ERROR, function

    # ------------------------------------------------------------ values

    def value_references(self, type_: str, data: st.DataObject, most: int) -> list[int]:
        """Up to ``most`` value references, half of them of ``type_``, the others any
        of :meth:`FmuSpec.probes`."""
        mine = st.sampled_from(self.spec.of_type(type_) or [len(self.spec.variables)])
        any_ = st.sampled_from(self.spec.probes())
        return data.draw(st.lists(st.one_of(mine, any_), max_size=most))

    @rule(i=INSTANCE, type_=st.sampled_from(TYPES), data=st.data())
    def set_values(self, i: int, type_: str, data: st.DataObject,
                   vrs: list[int] | None = None) -> None:  # fmt: skip
        vrs = self.value_references(type_, data, 3) if vrs is None else vrs
        starts = sorted({v.start for v in self.spec.variables
                         if v.type == "Real" and v.start is not None})  # fmt: skip
        pool = {"Real": st.sampled_from(SPECIAL_REALS + tuple(starts)),
                "Integer": st.sampled_from(SPECIAL_INTEGERS),
                "Boolean": st.sampled_from([0, 1, 2, -1]), "String": st.just(0)}[type_]
        values = [data.draw(pool) for _ in vrs]
        function = f"fmi2Set{type_}"
        args = ((ctypes.c_uint * max(len(vrs), 1))(*vrs), len(vrs), fmi_values(type_, values))
        if not self.allowed(i, "fmi2Set"):
            return self.refused(i, function, *args)
        m, expected = self.model[i], OK
        status = self.call(i, function, *args)
        for vr, x in zip(vrs, values, strict=True):
            var = self.spec.variables[vr] if vr < len(self.spec.variables) else None
            if (var is None or var.type != type_ or type_ == "String"
                    or var.kind in ("output", "calculated")
                    or (var.kind == "fixed" and m.mode == STEP)):  # fmt: skip
                expected = WARNING
                continue
            m.values[vr] = as_stored(type_, x)
            if var.kind != "input" and m.mode != STEP:
                self.unknown_outputs(i)
        self.expect(i, function, status, expected)

    @rule(i=INSTANCE, type_=st.sampled_from(TYPES), data=st.data())
    def get_values(self, i: int, type_: str, data: st.DataObject) -> None:
        vrs = self.value_references(type_, data, 4)
        if not self.allowed(i, "fmi2Get"):
            out = (CTYPES[type_] * max(len(vrs), 1))()
            return self.refused(i, f"fmi2Get{type_}", (ctypes.c_uint * max(len(vrs), 1))(*vrs),
                                len(vrs), out)  # fmt: skip
        before = self.fmi.state_bytes(self.c[i])
        status, got = self.read(i, type_, vrs)
        expected = OK
        for vr, x in zip(vrs, got, strict=True):
            var = self.spec.variables[vr] if vr < len(self.spec.variables) else None
            if var is None or var.type != type_:
                expected = WARNING
                want: Any = {"Real": math.nan, "Integer": 0, "Boolean": 0, "String": b""}[type_]
                assert (math.isnan(x) if type_ == "Real" else x == want), (vr, x)
            elif type_ == "String":
                assert x == b"c", x  # plant_core: the only String variable
            else:
                assert same(float(x), self.model[i].values[vr]), (var.name, x)
        self.expect(i, f"fmi2Get{type_}", status, expected)
        assert self.fmi.state_bytes(self.c[i]) == before

    @rule(i=INSTANCE, function=st.sampled_from(["fmi2GetStatus", "fmi2GetRealStatus",
                                                "fmi2GetIntegerStatus",
                                                "fmi2GetBooleanStatus",
                                                "fmi2GetStringStatus"]),
          kind=st.integers(-1, 4))
    def status_query(self, i: int, function: str, kind: int) -> None:
        ctype = {"fmi2GetStatus": ctypes.c_int, "fmi2GetRealStatus": ctypes.c_double,
                 "fmi2GetIntegerStatus": ctypes.c_int, "fmi2GetBooleanStatus": ctypes.c_int,
                 "fmi2GetStringStatus": ctypes.c_char_p}[function]  # fmt: skip
        value = ctype()
        before = self.fmi.state_bytes(self.c[i])
        status = self.call(i, function, kind, ctypes.byref(value))
        answered = {"fmi2GetRealStatus": fmi2LastSuccessfulTime,
                    "fmi2GetBooleanStatus": fmi2Terminated}.get(function)  # fmt: skip
        if not self.allowed(i, "fmi2GetStatus"):
            self.expect(i, function, status, ERROR)
        else:
            self.expect(i, function, status, OK if kind == answered else DISCARD, logged=False)
        assert self.fmi.state_bytes(self.c[i]) == before

    # ------------------------------------------------------------ steps

    @rule(i=INSTANCE, h=st.sampled_from(STEP_SIZES),
          at=st.sampled_from(["end", "end", "later", "earlier", "nan", "inf", "1e308"]))
    def do_step(self, i: int, h: float, at: str) -> None:
        m = self.model[i]
        t = {"end": m.time, "later": m.time + 0.5, "earlier": m.time - 1e-3, "nan": math.nan,
             "inf": math.inf, "1e308": 1e308}[at]  # fmt: skip
        args = (ctypes.c_double(t), ctypes.c_double(h), 1)
        if not self.allowed(i, "fmi2DoStep"):
            return self.refused(i, "fmi2DoStep", *args)
        before = self.fmi.state_bytes(self.c[i])
        init_failed = before[ERROR_AT] != 0
        plain = not (math.isfinite(h) and h > 0.0) or not math.isfinite(t)
        status = self.call(i, "fmi2DoStep", *args)
        self.expect(i, "fmi2DoStep", status, DISCARD if init_failed or plain else {OK, DISCARD})
        if status == OK:
            m.time = m.last_successful = t + h
            self.unknown_outputs(i)
            return
        m.last_successful = t
        flag = ctypes.c_int()
        self.call(i, "fmi2GetBooleanStatus", fmi2Terminated, ctypes.byref(flag))
        if init_failed:
            assert flag.value, "a step after a failed initialization is a final discard"
        elif plain:
            assert bool(flag.value) == m.terminated, "a plain discard changed fmi2Terminated"
        assert flag.value or not m.terminated, "fmi2Terminated was cleared by a discard"
        m.terminated = bool(flag.value)
        after = self.fmi.state_bytes(self.c[i])
        keep = ((TERMINATED_AT, 4), (LAST_AT, 8))
        assert masked(after, *keep) == masked(before, *keep), "a discarded step changed the state"

    # ------------------------------------------------------------ FMU state

    @rule(i=INSTANCE, reuse=st.booleans())
    def get_state(self, i: int, reuse: bool) -> None:
        mine = [s for s in self.states if s.owner == i]
        saved = mine[0] if reuse and mine else SavedState(ctypes.c_void_p(), i, Expected())
        before = self.fmi.state_bytes(self.c[i])
        status = self.call(i, "fmi2GetFMUstate", ctypes.byref(saved.handle))
        self.expect(i, "fmi2GetFMUstate", status, OK)
        assert saved.handle.value and self.fmi.state_bytes(self.c[i]) == before
        saved.snapshot = self.model[i].copy()
        if saved not in self.states:
            self.states.append(saved)

    @rule(i=INSTANCE, k=st.integers(0, 7))
    def set_state(self, i: int, k: int) -> None:
        if not self.states:
            return self.refused(i, "fmi2SetFMUstate", None)
        saved = self.states[k % len(self.states)]
        self.expect(i, "fmi2SetFMUstate", self.call(i, "fmi2SetFMUstate", saved.handle), OK)
        self.model[i] = saved.snapshot.copy()

    @rule(k=st.integers(0, 7))
    def free_state(self, k: int) -> None:
        if not self.states:
            return
        saved = self.states.pop(k % len(self.states))
        assert self.fmi("fmi2FreeFMUstate", self.c[saved.owner], ctypes.byref(saved.handle)) == OK
        assert not saved.handle.value

    @rule(k=st.integers(0, 7), short=st.sampled_from([0, 0, 1, 8]))
    def serialize(self, k: int, short: int) -> None:
        if not self.states:
            return
        saved = self.states[k % len(self.states)]
        i, size = saved.owner, ctypes.c_size_t()
        assert self.call(i, "fmi2SerializedFMUstateSize", saved.handle, ctypes.byref(size)) == OK
        buffer = ctypes.create_string_buffer(size.value)
        status = self.call(i, "fmi2SerializeFMUstate", saved.handle, buffer, size.value - short)
        self.expect(i, "fmi2SerializeFMUstate", status, ERROR if short else OK)
        if not short:
            self.blobs.append((buffer.raw, saved.snapshot.copy()))

    @rule(i=INSTANCE, k=st.integers(0, 7), where=st.floats(0.0, 1.0), byte=st.integers(1, 255),
          kind=st.sampled_from(["intact", "intact", "truncate", "extend", "flip", "flip",
                                "random", "version", "empty"]))
    def deserialize(self, i: int, k: int, kind: str, where: float, byte: int) -> None:
        if not self.blobs:
            self.blobs.append((self.fmi.state_bytes(self.c[i]), self.model[i].copy()))
        blob, snapshot = self.blobs[k % len(self.blobs)]
        data = blob if kind == "intact" else corrupt(blob, kind, where, byte)
        handle, before = ctypes.c_void_p(), self.fmi.state_bytes(self.c[i])
        buffer = ctypes.create_string_buffer(data, len(data)) if data else None
        status = self.call(i, "fmi2DeSerializeFMUstate", buffer, len(data), ctypes.byref(handle))
        assert self.fmi.state_bytes(self.c[i]) == before, "deserializing changed the instance"
        if kind == "intact":
            self.expect(i, "fmi2DeSerializeFMUstate", status, OK)
            self.states.append(SavedState(handle, i, snapshot.copy()))
            return
        self.expect(i, "fmi2DeSerializeFMUstate", status, ERROR)
        assert not handle.value, "a refused deserialization gave a state"
        assert any(DECODE_MESSAGE in text for _, _, text in self.fmi.log), self.fmi.log


def machine_class(fmi: Fmi, counts: Counter[str]) -> type[HostileMaster]:
    """The state machine over ``fmi``'s FMU; ``counts['sequences']`` counts the runs."""
    return type(f"HostileMaster_{fmi.spec.identifier}", (HostileMaster,),
                {"fmi": fmi, "counts": counts})  # fmt: skip


def run(directory: Path, sequences: int, steps: int) -> dict[str, Any]:
    """Run ``sequences`` random call sequences of up to ``steps`` rules on the FMU
    extracted at ``directory``; raises on the first failure (after shrinking it)."""
    fmi = Fmi(read_spec(directory))
    counts: Counter[str] = Counter()
    machine = machine_class(fmi, counts)
    profile = settings(max_examples=sequences, stateful_step_count=steps, deadline=None,
                       database=None, suppress_health_check=list(HealthCheck),
                       phases=[Phase.generate, Phase.shrink])  # fmt: skip
    started = time.monotonic()
    run_state_machine_as_test(machine, settings=profile)
    return {"fmu": fmi.spec.identifier, "sequences": counts["sequences"],
            "seconds": round(time.monotonic() - started, 1), "calls": dict(fmi.calls)}


def main(argv: list[str] | None = None) -> int:
    import faulthandler

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("fmu_dirs", nargs="+", type=Path, help="extracted native FMUs")
    parser.add_argument("--sequences", type=int, required=True, help="sequences per FMU")
    parser.add_argument("--steps", type=int, default=25, help="rules per sequence (max)")
    parser.add_argument("--hang-after", type=float, default=600.0,
                        help="dump the stack and exit 3 when a run takes longer (s)")
    args = parser.parse_args(argv)
    faulthandler.dump_traceback_later(args.hang_after, exit=True)
    for directory in args.fmu_dirs:
        print("SUMMARY " + json.dumps(run(directory, args.sequences, args.steps)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
