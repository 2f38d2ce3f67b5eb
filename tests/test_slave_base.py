"""The slave base (``fmu/table_slave.py``) driven in process on a small model made here:
registration, every getter and setter with good and bad references, the set rules of the
FMI state machine, ``fmi2DoStep``'s checks and messages, the held messages, and the FMU
state with its refusals. No FMU is packaged (pythonfmu's ``Fmi2Slave`` is made directly),
so these tests run on the mutated sources."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

from fmu.table_slave import FMI_ATTRIBUTES, TableSlave, Variable

#: The model: y += k * u * h per step, z = -y; every kind and type of variable once.
TOY = (
    Variable("u", "input", "Real", "m", "input u", start=1.5),
    Variable("y", "output", "Real", "m", "output y", discrete=True),
    Variable("z", "output", "Real", "m", "output z"),
    Variable("k", "fixed", "Real", "1", "gain k", start=2.0),
    Variable("n", "tunable", "Integer", None, "count n", start=3),
    Variable("flag", "tunable", "Boolean", None, "flag"),
    Variable("label", "calculated", "String", None, "label"),
    Variable("w", "input", "Real", "m", "input w", discrete=True),
)
U, Y, Z, K, N, FLAG, LABEL, W = range(len(TOY))


class Toy(TableSlave):
    """A small model over the base: the hooks record that they ran."""

    VARIABLES = TOY
    STATE_FORMAT = "toy/1"

    def __init__(self, **kwargs: Any) -> None:
        self.changed: list[str] = []
        self.calls = 0
        self.shown = 0
        self.checked: list[tuple[float, float]] = []
        super().__init__(**kwargs)

    def _show_initial_state(self) -> None:
        self.shown += 1
        self.write(("y", "z"), (10.0 * self.value("k"), -10.0 * self.value("k")))

    def _parameter_changed(self, var: Variable) -> None:
        self.changed.append(var.name)

    def _initialize(self) -> str | None:
        k = self.value("k")
        if k == 0.0:
            raise ZeroDivisionError("k is zero")
        return None if k > 0 else f"k = {k!r} must be > 0"

    def _check_inputs(self, t: float, h: float) -> str | None:
        self.checked.append((t, h))
        u = self.value("u")
        return None if math.isfinite(u) else f"u = {u!r} m is not finite"

    def _compute(self, t: float, h: float) -> str | None:
        if self.value("u") < 0:
            return "u is negative"
        y = self.value("y") + self.value("k") * self.value("u") * h
        self.write(("y", "z"), (y, -y))
        self.calls += 1
        return None

    def _calculated(self, var: Variable) -> str:
        return f"{var.description[:3]} {self.value('n')}"

    def _extra_state(self) -> dict[str, Any]:
        return {"calls": self.calls}

    def _restore_extra(self, extra: dict[str, Any]) -> str | None:
        if extra.get("calls") == "boom":
            raise KeyError("boom")
        if not isinstance(extra.get("calls"), int):
            return "calls must be an integer"
        self.calls = extra["calls"]
        return None


def _toy(initialized: bool = False) -> Toy:
    """A new instance of a class made now (the base's class set-up runs in the test)."""
    slave = type("Toy", (Toy,), {})(instance_name="toy", resources=None)
    if initialized:
        slave.setup_experiment(0.0)
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
    slave.log_queue.clear()
    return slave


def _messages(slave: Toy) -> list[tuple[Fmi2Status, str]]:
    out = [(m.status, m.msg) for m in slave.log_queue]
    slave.log_queue.clear()
    return out


def _error(text: str) -> list[tuple[Fmi2Status, str]]:
    return [(Fmi2Status.error, text)]


def test_each_variable_is_registered_with_its_kinds_attributes_at_its_position() -> None:
    slave = _toy()
    assert [v.name for v in slave.vars.values()] == [v.name for v in TOY]
    for vr, (registered, var) in enumerate(zip(slave.vars.values(), TOY, strict=True)):
        causality, variability, initial = FMI_ATTRIBUTES[var.kind]
        if var.discrete:
            variability = "discrete"
        assert registered.value_reference == vr
        assert registered.causality == Fmi2Causality[causality]
        assert registered.variability == Fmi2Variability[variability]
        assert registered.initial == (None if initial is None else Fmi2Initial[initial])
        assert registered.description == var.description
        assert registered.getter() == slave._read(vr)
        assert (registered.setter is None) == (var.kind == "calculated")
    slave.vars[N].setter(7)  # the registered setter is the checked set
    assert slave.get_integer([N]) == [7] and slave.get_string([LABEL]) == ["lab 7"]
    assert slave.vars[LABEL].getter() == "lab 7"
    # a discrete flag on a parameter changes nothing
    fixed = Variable("p", "fixed", "Real", "1", "p", discrete=True)
    assert fixed.registration() == Variable("p", "fixed", "Real", "1", "p").registration()
    assert Variable("i", "tunable", "Integer", None, "i").is_integer
    assert not Variable("r", "tunable", "Real", "1", "r").is_integer


def test_start_values_and_what_the_outputs_show_before_the_first_step() -> None:
    slave = _toy()
    assert slave.get_real([U, Y, Z, K, W]) == [1.5, 20.0, -20.0, 2.0, 0.0]
    assert slave.get_integer([N]) == [3] and slave.get_boolean([FLAG]) == [False]
    assert slave.values(("k", "n")) == (2.0, 3) and slave.value("flag") is False
    assert type(slave.get_integer([N])[0]) is int and type(slave.get_boolean([FLAG])[0]) is bool
    # a parameter set before stepping shows at once, and the hook hears of it
    slave.set_real([K], [3.0])
    assert slave.get_real([Y, Z]) == [30.0, -30.0] and slave.changed == ["k"]
    slave.set_real([U], [0.5])  # an input is no parameter
    assert slave.changed == ["k"] and _messages(slave) == []
    slave.enter_initialization_mode()
    slave.set_real([K], [4.0])
    assert slave.get_real([Y]) == [40.0]
    slave.exit_initialization_mode()
    assert slave.get_real([Y]) == [40.0] and _messages(slave) == []


def test_a_getter_of_the_wrong_type_or_an_unknown_reference_logs_and_yields_the_default(
) -> None:
    slave = _toy()
    assert math.isnan(slave.get_real([N])[0])
    assert _messages(slave) == _error("fmi2GetReal: valueReference 4 is not a Real variable")
    assert slave.get_integer([U, 99]) == [0, 0]
    assert _messages(slave) == [
        *_error("fmi2GetInteger: valueReference 0 is not an Integer variable"),
        *_error("fmi2GetInteger: valueReference 99 is not an Integer variable"),
    ]
    assert slave.get_boolean([-1]) == [False]
    assert _messages(slave) == _error("fmi2GetBoolean: valueReference -1 is not a Boolean variable")
    assert slave.get_string([U, LABEL, len(TOY)]) == ["", "lab 3", ""]
    assert [m for _, m in _messages(slave)] == [
        "fmi2GetString: valueReference 0 is not a String variable",
        f"fmi2GetString: valueReference {len(TOY)} is not a String variable"]  # fmt: skip
    assert math.isnan(slave.get_real([LABEL])[0])  # no Real there
    assert _messages(slave)[0][1] == "fmi2GetReal: valueReference 6 is not a Real variable"


def test_sets_that_the_state_machine_forbids_are_logged_and_ignored() -> None:
    slave = _toy()
    slave.set_real([Y, 99], [5.0, 6.0])
    slave.set_integer([U], [1])
    slave.set_string([LABEL], ["x"])
    slave.set_boolean([N], [True])
    assert _messages(slave) == [
        *_error("fmi2SetReal: y is an output and cannot be set; ignored"),
        *_error("fmi2SetReal: valueReference 99 is not a Real variable"),
        *_error("fmi2SetInteger: valueReference 0 is not an Integer variable"),
        *_error("fmi2SetString: label is a calculated parameter and cannot be set; ignored"),
        *_error("fmi2SetBoolean: valueReference 4 is not a Boolean variable"),
    ]
    slave.set_string([U], ["x"])
    assert _messages(slave) == _error("fmi2SetString: valueReference 0 is not a String variable")
    assert slave.get_real([Y, U]) == [20.0, 1.5] and slave.get_integer([N]) == [3]
    slave.set_boolean([FLAG], [1])
    assert slave.get_boolean([FLAG]) == [True] and type(slave.value("flag")) is bool
    slave.set_integer([N], [2.0])  # stored as the variable's type
    assert type(slave.value("n")) is int
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.set_real([K], [9.0])
    assert _messages(slave) == _error(
        "fmi2SetReal: k is a fixed parameter and cannot be changed after initialization "
        "(requested 9.0); ignored, call fmi2Reset first")  # fmt: skip
    slave.set_integer([N], [5])  # a tunable one may change; the outputs keep the step's
    assert slave.get_integer([N]) == [5] and slave.changed == ["flag", "n", "n"]
    assert slave.get_real([Y]) == [20.0] and _messages(slave) == []
    slave.terminate()
    slave.set_real([U], [1.0])
    slave.set_integer([N], [6])
    assert _messages(slave) == [
        *_error("fmi2SetReal: u cannot be set after fmi2Terminate; ignored"),
        *_error("fmi2SetInteger: n cannot be set after fmi2Terminate; ignored"),
    ]
    assert slave.get_real([U]) == [1.5] and slave.get_integer([N]) == [5]


def test_inputs_set_while_stepping_are_checked_by_the_step() -> None:
    slave = _toy(initialized=True)
    slave.set_real([U, W], [math.inf, 2.0])
    assert _messages(slave) == [] and slave.get_real([U, W]) == [math.inf, 2.0]
    assert slave.do_step(0.0, 0.1) is False
    assert _messages(slave) == [(Fmi2Status.discard,
        "fmi2DoStep(currentCommunicationPoint = 0.0 s, communicationStepSize = 0.1 s): "
        "u = inf m is not finite; step discarded, state unchanged")]  # fmt: skip
    slave.set_real([U], [1.0])
    assert slave.do_step(0.0, 0.5) is True and slave.get_real([Y, Z]) == [21.0, -21.0]
    assert _messages(slave) == []


@pytest.mark.parametrize(
    ("h", "why"),
    [(0.0, "communicationStepSize = 0.0 s must be a finite number > 0"),
     (-1e-3, "communicationStepSize = -0.001 s must be a finite number > 0"),
     (math.inf, "communicationStepSize = inf s must be a finite number > 0"),
     (math.nan, "communicationStepSize = nan s must be a finite number > 0")],
)  # fmt: skip
def test_a_bad_step_size_is_discarded_with_its_value(h: float, why: str) -> None:
    slave = _toy(initialized=True)
    assert slave.do_step(0.0, h) is False
    assert _messages(slave) == [(Fmi2Status.discard,
        f"fmi2DoStep(currentCommunicationPoint = 0.0 s, communicationStepSize = {h!r} s): "
        f"{why}; step discarded, state unchanged")]  # fmt: skip
    assert slave.get_real([Y]) == [20.0] and slave.calls == 0


def test_steps_outside_the_stepping_mode_or_after_a_failed_initialization_are_discarded(
) -> None:
    slave = _toy()
    assert slave.do_step(0.0, 0.1) is False
    assert "): not allowed in mode 'instantiated'; step discarded" in _messages(slave)[0][1]
    slave.enter_initialization_mode()
    assert slave.do_step(0.0, 0.1) is False
    assert "): not allowed in mode 'initialization'; step" in _messages(slave)[0][1]
    slave.set_real([K], [-1.0])
    slave.exit_initialization_mode()
    assert _messages(slave) == _error("fmi2ExitInitializationMode: k = -1.0 must be > 0")
    assert slave.get_real([Y]) == [-10.0]  # shown when the parameter was set
    assert slave.do_step(0.0, 0.1) is False
    assert _messages(slave)[0][1].endswith(
        "): initialization failed: k = -1.0 must be > 0; step discarded, state unchanged")
    slave.terminate()
    assert slave.do_step(0.0, 0.1) is False
    assert "): not allowed in mode 'terminated'; step" in _messages(slave)[0][1]


def test_an_exception_of_the_model_is_logged_not_raised() -> None:
    slave = _toy()
    slave.set_real([K], [0.0])
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    assert _messages(slave) == _error(
        "fmi2ExitInitializationMode: unexpected ZeroDivisionError: k is zero")
    assert slave.get_real([Y]) == [0.0]
    slave = _toy(initialized=True)
    slave.write(("u",), ("text",))  # the model's comparison raises TypeError
    assert slave.do_step(0.0, 0.1) is False
    assert "): unexpected TypeError: " in _messages(slave)[0][1]


def test_a_step_from_another_time_warns_and_a_refused_step_keeps_the_time() -> None:
    slave = _toy(initialized=True)
    assert slave.do_step(0.0, 0.25) and slave.do_step(0.25 + 1e-10, 0.25)
    assert _messages(slave) == []  # within 1e-9 of the last step's end
    slave.set_real([U], [-1.0])
    assert slave.do_step(0.5, 0.25) is False
    assert _messages(slave)[0][1].endswith("u is negative; step discarded, state unchanged")
    slave.set_real([U], [1.0])
    assert slave.do_step(0.75, 0.25) is True  # the refused step did not advance the time
    assert _messages(slave) == [(Fmi2Status.warning,
        "fmi2DoStep: currentCommunicationPoint = 0.75 s differs from the end of the last "
        "step, 0.5000000001 s; stepping from the given time")]  # fmt: skip
    assert slave.do_step(1.0 + 5e-10, 0.25) is True and _messages(slave) == []
    big = 2000.0  # the tolerance grows with the time: 1e-9 * |t|
    slave.setup_experiment(big)
    assert slave.do_step(big + 1e-6, 0.25) is True and _messages(slave) == []
    assert slave.do_step(big + 0.25 + 5e-6, 0.25) is True
    assert _messages(slave)[0][0] == Fmi2Status.warning
    assert slave.calls == 6


def test_messages_of_construction_are_held_until_the_next_call() -> None:
    class Talking(Toy):
        def _show_initial_state(self) -> None:
            super()._show_initial_state()
            self.log("showing", Fmi2Status.warning, "cat")

    for call in ("get_real", "set_real", "do_step", "setup_experiment",
                 "enter_initialization_mode", "exit_initialization_mode", "terminate",
                 "_get_fmu_state"):  # fmt: skip
        slave = Talking(instance_name="t", resources=None)
        assert slave.log_queue == []
        args = {"get_real": ([U],), "set_real": ([U], [1.0]), "do_step": (0.0, 0.1),
                "setup_experiment": (0.0,)}.get(call, ())  # fmt: skip
        getattr(slave, call)(*args)
        held = slave.log_queue[0]
        assert (held.msg, held.status, held.category) == ("showing", Fmi2Status.warning, "cat")
        slave.log_queue.clear()
        slave.log("later")
        assert [m.msg for m in slave.log_queue] == ["later"]
    slave = Talking(instance_name="t", resources=None)
    slave._set_fmu_state(slave._get_fmu_state())
    assert slave.log_queue[0].msg == "showing"


def _stepped() -> Toy:
    slave = _toy(initialized=True)
    slave.do_step(0.0, 0.5)
    return slave


def test_the_fmu_state_round_trips_through_bytes_into_another_instance() -> None:
    a = _stepped()
    a.set_boolean([FLAG], [True])
    state = a._get_fmu_state()
    assert state == {"format": "toy/1", "mode": "stepping", "time": 0.5, "steps": 1,
                     "values": [1.5, 21.5, -21.5, 2.0, 3, True, None, 0.0],
                     "init_error": None, "extra": {"calls": 1}}  # fmt: skip
    data = Toy._fmu_state_to_bytes(state)
    assert b" " not in data and json.loads(data) == state
    b = _toy()
    b._set_fmu_state(Toy._fmu_state_from_bytes(data))
    assert _messages(b) == [] and b._get_fmu_state() == state
    assert type(b.value("n")) is int and type(b.value("flag")) is bool
    a.do_step(0.5, 0.5)
    b.do_step(0.5, 0.5)
    assert a._get_fmu_state() == b._get_fmu_state() and b._steps == 2
    failed = _toy()
    failed.set_real([K], [-2.0])
    failed.enter_initialization_mode()
    failed.exit_initialization_mode()
    b._set_fmu_state(failed._get_fmu_state())
    assert b._init_error == "k = -2.0 must be > 0" and b._mode == "stepping"


def _corrupt(**change: Any) -> dict[str, Any]:
    state = _stepped()._get_fmu_state()
    state.update(change)
    return state


@pytest.mark.parametrize(
    ("state", "problem"),
    [([1, 2], "expected a state from fmi2GetFMUstate, got list"),
     ({"format": "other/1"}, "unknown state format 'other/1'"),
     ({}, "unknown state format None"),
     (_corrupt(mode="running"), "the state is incomplete or has wrong types"),
     (_corrupt(steps=1.0), "the state is incomplete or has wrong types"),
     (_corrupt(time="0.5"), "the state is incomplete or has wrong types"),
     (_corrupt(values=[1.0] * 7), "the state is incomplete or has wrong types"),
     (_corrupt(values=[1.0] * 9), "the state is incomplete or has wrong types"),
     (_corrupt(values=[1.5, 21.5, -21.5, 2.0, 3, True, None]),  # each storable, one short
      "the state is incomplete or has wrong types"),
     (_corrupt(values=[1.5, 21.5, -21.5, 2.0, 3, True, None, 0.0, 1.0]),  # one too many
      "the state is incomplete or has wrong types"),
     (_corrupt(values=[1.0, "y", 1.0, 2.0, 3, True, None, 0.0]),
      "the state is incomplete or has wrong types"),
     (_corrupt(values=[1.0, 1.0, 1.0, 2.0, 3, True, "label", 0.0]),
      "the state is incomplete or has wrong types"),
     (_corrupt(init_error=3), "the state is incomplete or has wrong types"),
     (_corrupt(extra=[]), "the state is incomplete or has wrong types"),
     (_corrupt(values=None), "the state is incomplete or has wrong types"),
     ({k: v for k, v in _corrupt().items() if k != "time"},
      "the state is incomplete or has wrong types"),
     (_corrupt(extra={"calls": "many"}), "calls must be an integer"),
     (_corrupt(extra={"calls": "boom"}), "unexpected KeyError: 'boom'"),
     (b"\xff",
      "cannot decode the serialized state: 'utf-8' codec can't decode byte 0xff in "
      "position 0: invalid start byte"),
     (b"{", "cannot decode the serialized state: Expecting "
      "property name enclosed in double quotes: line 1 column 2 (char 1)"),
     (b"[1]", "unknown state format None")],
)  # fmt: skip
def test_a_malformed_state_is_refused_by_name_and_changes_nothing(
    state: object, problem: str
) -> None:
    slave = _toy(initialized=True)
    slave.set_real([U], [0.25])
    before = slave._get_fmu_state()
    if isinstance(state, bytes):  # serialized: decoded here, under the test
        state = Toy._fmu_state_from_bytes(state)
    slave._set_fmu_state(state)  # type: ignore[arg-type]
    assert _messages(slave) == _error(f"fmi2SetFMUstate: {problem}; state unchanged")
    assert slave._get_fmu_state() == before and slave.calls == 0
    assert slave.do_step(0.0, 0.5) and slave.get_real([Y]) == [20.25]


def test_the_hooks_run_when_the_base_says() -> None:
    slave = _toy()
    assert slave.shown == 1  # after instantiation
    slave.set_real([K], [3.0])
    slave.set_real([U], [2.0])  # an input: no
    assert slave.shown == 2
    slave.enter_initialization_mode()
    assert slave.shown == 3
    slave.exit_initialization_mode()
    assert slave.shown == 4  # after a successful _initialize
    slave.set_integer([N], [4])  # stepping: the outputs are the model's now
    assert slave.shown == 4
    assert slave.do_step(0.0, 0.25) and slave.checked == [(0.0, 0.25)]
    failed = _toy()
    failed.set_real([K], [-1.0])
    failed.enter_initialization_mode()
    shown = failed.shown
    failed.exit_initialization_mode()
    assert failed.shown == shown  # not after a failed one


def test_a_fresh_instance_starts_at_time_zero_with_no_error() -> None:
    slave = _toy()
    state = slave._get_fmu_state()
    assert state["time"] == 0.0 and state["init_error"] is None and state["steps"] == 0
    slave.enter_initialization_mode()  # no fmi2SetupExperiment
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, 0.1) is True and _messages(slave) == []


def test_the_time_tolerance_at_its_edges() -> None:
    slave = _toy(initialized=True)
    assert slave.do_step(1e-9, 0.25) is True  # exactly 1e-9 s off: no warning
    assert _messages(slave) == []
    slave = _toy(initialized=True)
    assert slave.do_step(1.5e-9, 0.25) is True  # 1.5e-9 s off at t < 1 s: a warning
    assert [s for s, _ in _messages(slave)] == [Fmi2Status.warning]


def test_the_registered_setter_names_set_and_log_keeps_the_category() -> None:
    slave = _toy()
    slave.get_real([U])  # the first FMI call ends the hold of construction messages
    slave.vars[Y].setter(5.0)
    assert _messages(slave) == _error("set: y is an output and cannot be set; ignored")
    slave.log("note", Fmi2Status.warning, "myCategory")
    (message,) = slave.log_queue
    assert (message.msg, message.status, message.category) == ("note", Fmi2Status.warning,
                                                               "myCategory")  # fmt: skip


def test_a_calculated_variable_may_come_first() -> None:
    class First(TableSlave):
        VARIABLES = (Variable("label", "calculated", "String", None, "label"),
                     Variable("u", "input", "Real", "m", "u", start=1.0))  # fmt: skip

        def _calculated(self, var: Variable) -> str:
            return "first"

    slave = First(instance_name="first", resources=None)
    assert slave.get_string([0]) == ["first"]
    slave.set_string([0], ["x"])
    assert [m.msg for m in slave.log_queue] == [
        "fmi2SetString: label is a calculated parameter and cannot be set; ignored"]


def test_writing_names_and_values_of_different_lengths_is_refused() -> None:
    """``write`` is for the model's own code: a value without a name (or a name without a
    value) is a bug there and raises (once the pairs before it are written)."""
    slave = _toy(initialized=True)
    before = slave.get_real([Y, Z])
    with pytest.raises(ValueError, match="zip"):
        slave.write(("y",), (1.0, 2.0))
    with pytest.raises(ValueError, match="zip"):
        slave.write(("y", "z"), (1.0,))
    assert slave.get_real([Y, Z]) == [1.0, before[1]]
