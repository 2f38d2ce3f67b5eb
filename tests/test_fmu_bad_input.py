"""Bad input to the HHA FMU: a discarded step or a logged error, never a crash.

pythonfmu 0.7 can return only fmi2OK, fmi2Discard (do_step returning False) or
fmi2Fatal (an exception, which also destroys the instance), so the FMU reports bad
input from fmi2DoStep as fmi2Discard with fmi2LastSuccessfulTime at the step's start,
and everything else as an error-status log message (see fmu/README.md).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hha_plant import ArmParams, rk4_step

H = 1e-3
DISCARD = 2
ERROR = 3
OUTPUTS = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3")
BALANCE = (-16.77996056545929, -6.198428812460561, 12.572848615680616)  # ~G + D at q(0), N


def balanced_run(instance, n_steps: int, t0_step: int = 0) -> list[list[float]]:
    """Step n_steps under the balancing thrust from t = t0_step H; the output rows."""
    rows = []
    for n in range(t0_step, t0_step + n_steps):
        instance.set(tau1=BALANCE[0], tau2=BALANCE[1], tau3=BALANCE[2])
        assert instance.step(n * H, H) == 0, instance.log
        rows.append(instance.get(*OUTPUTS))
    return rows


def ten_steps_and_a_reference(hha_instance) -> tuple[object, list[list[float]]]:
    """An instance 10 balanced steps in, and the output rows of 20 such steps of a fresh
    reference instance (what the first must go on to give once its bad input is gone)."""
    instance = hha_instance()
    instance.initialize()
    balanced_run(instance, 10)
    reference = hha_instance("reference")
    reference.initialize()
    return instance, balanced_run(reference, 20)


def last_message(instance) -> str:
    assert instance.log, "no FMI log message"
    return instance.log[-1][1]


def assert_discarded_unchanged(instance, t: float, h: float, before: list[float]) -> str:
    """doStep(t, h) is discarded, the outputs stay as ``before``; returns the log message."""
    assert instance.step(t, h) == DISCARD
    assert instance.slave.getRealStatus(2) == t  # fmi2LastSuccessfulTime
    np.testing.assert_array_equal(instance.get(*OUTPUTS), before)  # NaN == NaN here
    status, message = instance.log[-1]
    assert status == DISCARD and "state unchanged" in message
    return message


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("joint", [1, 2, 3])
def test_non_finite_thrust_is_discarded_and_named(hha_instance, joint: int, bad: float) -> None:
    instance, expected = ten_steps_and_a_reference(hha_instance)

    before = instance.get(*OUTPUTS)
    instance.set(**{f"tau{joint}": bad})
    message = assert_discarded_unchanged(instance, 10 * H, H, before)
    assert f"tau{joint} = {bad!r} N is not a finite number" in message
    assert balanced_run(instance, 10, t0_step=10) == expected[10:]  # recovers, as if never hit


@pytest.mark.parametrize("h", [0.0, -H, math.nan, math.inf])
def test_bad_communication_step_is_discarded(hha_instance, h: float) -> None:
    instance = hha_instance()
    instance.initialize()
    balanced_run(instance, 5)
    before = instance.get(*OUTPUTS)
    instance.set(tau1=BALANCE[0], tau2=BALANCE[1], tau3=BALANCE[2])
    message = assert_discarded_unchanged(instance, 5 * H, h, before)
    assert f"communicationStepSize = {h!r} s must be a finite number > 0" in message


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf])
def test_non_finite_communication_point_is_discarded(hha_instance, t: float) -> None:
    """A NaN or infinite currentCommunicationPoint would become the FMU's time."""
    instance = hha_instance()
    instance.initialize()
    balanced_run(instance, 5)
    before = instance.get(*OUTPUTS)
    assert instance.step(t, H) == DISCARD
    np.testing.assert_array_equal(instance.get(*OUTPUTS), before)
    status, message = instance.log[-1]
    assert status == DISCARD and "state unchanged" in message
    assert f"currentCommunicationPoint = {t!r} s must be a finite number" in message
    assert instance.step(5 * H, H) == 0  # a plain discard: the next good step runs


def test_step_leaving_the_stroke_is_discarded_and_names_the_joint(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize(q1_0=0.314)
    before = instance.get(*OUTPUTS)
    instance.set(tau1=30000.0)
    message = assert_discarded_unchanged(instance, 0.0, H, before)
    assert re.search(r"q1 = 0\.3203\d\d m left the stroke range \[0\.185, 0\.315\] m", message)
    instance.set(tau1=0.0)
    assert instance.step(0.0, H) == 0  # the instance is still usable


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("payload_mass", -1.0, "payload_mass = -1.0 is not allowed"),
        ("mass_scale", 0.0, "mass_scale = 0.0 is not allowed"),
        ("mass_scale", math.nan, "mass_scale = nan is not allowed"),
        ("disturbance_gain", -0.5, "disturbance_gain = -0.5 is not allowed"),
        ("q1_0", 0.5, "q1_0 = 0.5 m is outside the stroke range [0.185, 0.315] m"),
        ("q3_0", math.nan, "q3_0 = nan m is outside the stroke range"),
        ("dq2_0", math.inf, "dq2_0 = inf m/s is not a finite number"),
        ("substeps", 0, "substeps = 0 is not allowed"),
        ("substeps", 1001, "substeps = 1001 is not allowed: it must be an integer from 1 to 1000"),
        ("substeps", 2**31 - 1, "substeps = 2147483647 is not allowed"),
    ],
)
def test_non_physical_parameter_at_initialization(hha_instance, name, value, expected) -> None:
    instance = hha_instance()
    instance.initialize(**{name: value})
    status, message = instance.log[-1]
    assert status == ERROR and message.startswith("fmi2ExitInitializationMode: ")
    assert expected in message
    before = instance.get(*OUTPUTS)
    message = assert_discarded_unchanged(instance, 0.0, H, before)
    assert "initialization failed" in message and expected in message
    instance.slave.reset()  # fmi2Reset gives a working instance again
    instance.initialize()
    assert instance.step(0.0, H) == 0


def test_bad_tunable_parameter_discards_until_fixed(hha_instance) -> None:
    instance, expected = ten_steps_and_a_reference(hha_instance)
    instance.set(mass_scale=-2.0)
    before = instance.get(*OUTPUTS)
    message = assert_discarded_unchanged(instance, 10 * H, H, before)
    assert "mass_scale = -2.0 is not allowed: ArmParams.mass_scale must be" in message
    instance.set(mass_scale=1.0)
    assert balanced_run(instance, 10, t0_step=10) == expected[10:]


def test_forbidden_sets_are_logged_and_ignored(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize()
    instance.set(q1=0.3)
    assert instance.log[-1] == (ERROR, "fmi2SetReal: q1 is an output and cannot be set; ignored")
    assert instance.get("q1") == [0.22]
    instance.set(q2_0=0.2)
    assert instance.log[-1][0] == ERROR
    assert (
        "q2_0 is a fixed parameter and cannot be changed after initialization"
        in (instance.log[-1][1])
    )
    assert instance.get("q2_0") == [0.17]
    instance.set(substeps=3)
    assert "substeps is a fixed parameter" in instance.log[-1][1]
    assert instance.slave.getInteger([instance.vr["substeps"]]) == [1]


def test_unknown_value_references_do_not_crash(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize()
    values = instance.slave.getReal([instance.vr["q1"], 999])
    assert values[0] == 0.22 and math.isnan(values[1])
    assert instance.log[-1] == (ERROR, "fmi2GetReal: valueReference 999 is not a Real variable")
    instance.slave.setReal([999], [1.0])
    assert "valueReference 999" in instance.log[-1][1]
    assert instance.slave.getInteger([instance.vr["q1"]]) == [0]
    assert "is not an Integer variable" in instance.log[-1][1]
    assert instance.step(0.0, H) == 0


def test_corrupt_serialized_state_is_rejected_and_logged(hha_instance) -> None:
    """The native FMU refuses the bytes at fmi2DeSerializeFMUstate (fmi2Error); pythonfmu
    can only refuse the state they give at fmi2SetFMUstate. Either way: logged, unchanged."""
    from fmpy.fmi1 import FMICallException

    instance = hha_instance()
    instance.initialize()
    balanced_run(instance, 3)
    before = instance.get(*OUTPUTS)
    try:
        state = instance.slave.deSerializeFMUstate(b"not a state")
    except FMICallException as exc:
        assert instance.kind == "native" and exc.status == ERROR
    else:
        instance.slave.setFMUstate(state)
    assert instance.log[-1][0] == ERROR
    assert "cannot decode the serialized state" in instance.log[-1][1]
    assert instance.get(*OUTPUTS) == before
    balanced_run(instance, 3, t0_step=3)


def test_step_before_initialization_is_refused(hha_instance) -> None:
    """pythonfmu can only discard the call; the native FMU checks the life cycle on entry
    and refuses it with fmi2Error (as FMI 2.0 has it for a call in a wrong state)."""
    instance = hha_instance()
    instance.slave.setupExperiment(startTime=0.0)
    assert instance.step(0.0, H) == (ERROR if instance.kind == "native" else DISCARD)
    assert "not allowed in mode 'instantiated'" in last_message(instance)


finite_thrust = st.floats(min_value=-200.0, max_value=200.0, allow_nan=False)
any_float = st.floats(allow_nan=True, allow_infinity=True)


@pytest.fixture(scope="module")
def stepped(any_module_instance):
    """An instance stepped to t = 0.05 s, its saved FMU state, q (m) and dq (m/s) there."""
    instance = any_module_instance("property")
    instance.initialize()
    balanced_run(instance, 50)
    state = instance.slave.getFMUstate()
    q = tuple(instance.get("q1", "q2", "q3"))
    dq = tuple(instance.get("dq1", "dq2", "dq3"))
    return instance, state, q, dq


@settings(max_examples=40, deadline=None)
@given(tau=st.tuples(finite_thrust, finite_thrust, finite_thrust),
       h=st.sampled_from([1e-4, 5e-4, 1e-3, 2e-3]))  # fmt: skip
def test_any_finite_step_matches_the_in_process_integrator(stepped, tau, h) -> None:
    """From a saved state, one FMU step equals one ``rk4_step`` bit for bit, or both
    refuse it (the thrust drives a tube out of its stroke)."""
    instance, state, q, dq = stepped
    instance.slave.setFMUstate(state)
    instance.set(tau1=tau[0], tau2=tau[1], tau3=tau[2])
    try:
        expected = rk4_step(0.05, q, dq, tau, h, ArmParams())
    except ValueError:
        assert instance.step(0.05, h) == DISCARD
        assert instance.get("q1", "q2", "q3") == list(q)
        return
    assert instance.step(0.05, h) == 0
    assert instance.get("q1", "q2", "q3", "dq1", "dq2", "dq3") == [*expected.q, *expected.dq]


def _with_a_non_finite_entry(values: tuple, joint: int, bad: float) -> tuple:
    return tuple(bad if j == joint else v for j, v in enumerate(values))


#: Three thrusts of which at least one is NaN or infinite (built, not filtered).
non_finite_thrust = st.builds(
    _with_a_non_finite_entry, st.tuples(any_float, any_float, any_float),
    st.integers(0, 2), st.sampled_from([math.nan, math.inf, -math.inf]),
)  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(tau=non_finite_thrust)
def test_any_non_finite_thrust_leaves_the_state_unchanged(stepped, tau) -> None:
    instance, state, _, _ = stepped
    instance.slave.setFMUstate(state)
    before = instance.get(*OUTPUTS)
    instance.set(tau1=tau[0], tau2=tau[1], tau3=tau[2])
    assert instance.step(0.05, H) == DISCARD
    assert np.array_equal(instance.get(*OUTPUTS), before)
    bad = next(j for j, x in enumerate(tau, start=1) if not math.isfinite(x))
    assert f"tau{bad} = {tau[bad - 1]!r} N" in last_message(instance)
