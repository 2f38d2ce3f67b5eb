"""The controller slave (``fmu/controller_slave.py``) driven in process: its outputs against
the in-process controller for each kind and parameter, the parameter refusals with their
words, several samples in one step, the held thrust, refused inputs and steps, and the
state round trip with the observer. No FMU is packaged, so these tests run on the mutated
sources."""

from __future__ import annotations

import math
from typing import Any

import pytest
from inprocess_slave import initialized

from fmu.controller_slave import (
    DISCRETIZATIONS,
    FUZZY_READINGS,
    FUZZY_SHAPES,
    KINDS,
    NOMINAL_MODELS,
    VARIABLES,
    HHAController,
    InputTrajectory,
    build_controller,
    parameter_problem,
    samples_in_step,
)
from hha_ctrl.config import ControllerConfig, FixedGain, default_config
from hha_ctrl.controllers import SlidingModeController, make_controller
from hha_ctrl.eso import EsoConfig
from hha_ctrl.fuzzy import FuzzySchedulerConfig
from hha_ctrl.nominal import MassDamperLoad
from hha_plant import PAPER_INITIAL_POSITION, ArmParams

VR = {v.name: vr for vr, v in enumerate(VARIABLES)}
H = 1e-3
OUTPUTS = [f"{p}{j}" for p in ("tau", "S", "z3", "lambda", "e", "qref") for j in (1, 2, 3)]
DEFAULTS = {v.name: v.start for v in VARIABLES if v.kind == "fixed"}


def _measured(n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    q = tuple(q0 + 0.002 * math.sin(0.3 * n + j) for j, q0 in enumerate(PAPER_INITIAL_POSITION))
    dq = tuple(0.01 * math.cos(0.2 * n + j) for j in range(3))
    return q, dq


def _set(slave: HHAController, values: dict[str, Any]) -> None:
    for name, value in values.items():
        var = VARIABLES[VR[name]]
        setter = {"Real": slave.set_real, "Integer": slave.set_integer,
                  "Boolean": slave.set_boolean}[var.type_name]  # fmt: skip
        setter([VR[name]], [value])


def _controller(**params: Any) -> HHAController:
    slave = HHAController(instance_name="ctrl", resources=None)
    _set(slave, params)
    return initialized(slave)


def _messages(slave: HHAController) -> list[tuple[str, str]]:
    out = [(m.status.name, m.msg) for m in slave.log_queue]
    slave.log_queue.clear()
    return out


def _feed(slave: HHAController, start: int, stop: int, h: float = H) -> list[list[float]]:
    out = []
    for n in range(start, stop):
        q, dq = _measured(n)
        slave.set_real([VR[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)], [*q, *dq])
        assert slave.do_step(n * h, h) is True, _messages(slave)
        out.append(slave.get_real([VR[o] for o in OUTPUTS]))
    return out


def _law_outputs(law: SlidingModeController, start: int, stop: int, kind: str) -> list[list]:
    out = []
    for n in range(start, stop):
        q, dq = _measured(n)
        s = law.step(n * H, q, dq)
        z3 = s.disturbance_estimate if kind != "smc" else (0.0, 0.0, 0.0)
        out.append([*s.thrust, *s.surface, *z3, *s.switching_gain, *s.error, *s.desired])
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_outputs_equal_the_in_process_controller(kind: str) -> None:
    slave = _controller(kind=KINDS.index(kind) + 1)
    assert _feed(slave, 0, 30) == _law_outputs(make_controller(kind), 0, 30, kind)
    assert slave.get_integer([VR["held_steps"]]) == [0] and _messages(slave) == []


def test_the_defaults_are_the_papers_controllers() -> None:
    for kind in KINDS:
        controller, nominal = build_controller({**DEFAULTS, "kind": KINDS.index(kind) + 1})
        assert controller.config == default_config(kind) and nominal == ArmParams()
        assert controller.step_size == 1e-3
    assert DEFAULTS["kind"] == 3 and DEFAULTS["eso_discretization"] == 1
    assert FUZZY_READINGS[DEFAULTS["fuzzy_reading"] - 1] == "split-m2"
    assert FUZZY_SHAPES[DEFAULTS["fuzzy_shape"] - 1] == "equal"
    assert DISCRETIZATIONS == ("euler", "zoh")
    assert NOMINAL_MODELS == ("hha-arm", "mass-damper-load")


def test_every_parameter_reaches_the_controller() -> None:
    values = {**DEFAULTS, "kind": 2, "surface_gain1": 11.0, "surface_gain2": 12.0,
              "surface_gain3": 13.0, "reaching_gain1": 4.0, "reaching_gain2": 5.0,
              "reaching_gain3": 6.0, "switching_gain_smc_eso1": 7.0,
              "switching_gain_smc_eso2": 8.0, "switching_gain_smc_eso3": 9.0,
              "eso_bandwidth1": 50.0, "eso_bandwidth2": 60.0, "eso_bandwidth3": 70.0,
              "eso_discretization": 2, "boundary_layer": 0.01, "sample_period": 2e-3,
              "nominal_payload_mass": 0.3, "nominal_mass_scale": 1.2}  # fmt: skip
    controller, nominal = build_controller(values)
    expected = ControllerConfig(surface_gain=(11.0, 12.0, 13.0), reaching_gain=(4.0, 5.0, 6.0),
                                switching=FixedGain((7.0, 8.0, 9.0)),
                                observer=EsoConfig.from_eso_bandwidth((50.0, 60.0, 70.0), "zoh"),
                                boundary_layer=0.01)  # fmt: skip
    assert controller.config == expected and controller.step_size == 2e-3
    assert nominal == ArmParams(payload_mass=0.3, mass_scale=1.2)
    smc, _ = build_controller({**values, "kind": 1, "switching_gain_smc1": 3.0,
                               "switching_gain_smc2": 2.0, "switching_gain_smc3": 1.0})  # fmt: skip
    assert smc.config == ControllerConfig(surface_gain=(11.0, 12.0, 13.0),
                                          reaching_gain=(4.0, 5.0, 6.0),
                                          switching=FixedGain((3.0, 2.0, 1.0)),
                                          boundary_layer=0.01)  # fmt: skip
    fuzzy, _ = build_controller({**values, "kind": 3, "fuzzy_reading": 2, "fuzzy_shape": 1,
                                 "fuzzy_defuzzification": 2})  # fmt: skip
    assert fuzzy.config.switching == FuzzySchedulerConfig.from_reading(
        FUZZY_READINGS[1], FUZZY_SHAPES[0], "discretized")
    damper, model = build_controller({**values, "nominal_model": 2, "nominal_mass1": 2.0,
                                      "nominal_mass2": 3.0, "nominal_mass3": 4.0,
                                      "nominal_damping1": 0.5, "nominal_damping2": 0.0,
                                      "nominal_damping3": 1.5, "nominal_load1": -1.0,
                                      "nominal_load2": 0.0, "nominal_load3": 2.0})  # fmt: skip
    assert model == MassDamperLoad((2.0, 3.0, 4.0), (0.5, 0.0, 1.5), (-1.0, 0.0, 2.0))
    assert damper.nominal == model
    inputs, _ = build_controller({**values, "use_trajectory_inputs": True})
    assert isinstance(inputs.trajectory, InputTrajectory)
    assert not isinstance(controller.trajectory, InputTrajectory)


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [("kind", 4, "kind = 4 is not allowed: it must be an integer in 1..3 (Controller (1 = smc, "
      "2 = smc-eso, 3 = fsmc-eso))"),
     ("kind", 0, "kind = 0 is not allowed: it must be an integer in 1..3 (Controller (1 = smc, "
      "2 = smc-eso, 3 = fsmc-eso))"),
     ("fuzzy_reading", 5, "fuzzy_reading = 5 is not allowed: it must be an integer in 1..4 "
      "(Reading of the fuzzy output sets of Fig. 5(c) (kind 3) (1 = tens, 2 = literal, "
      "3 = split-m2, 4 = split-m50))"),
     ("nominal_model", 3, "nominal_model = 3 is not allowed: it must be an integer in 1..2 "
      "(Nominal model M0, C0, G0 the controller believes (1 = hha-arm, 2 = mass-damper-load))"),
     ("sample_period", 0.0, "sample_period = 0.0 s is not allowed: it must be a finite number > 0"),
     ("surface_gain2", -1.0, "surface_gain2 = -1.0 1/s is not allowed: it must be a finite "
      "number > 0"),
     ("reaching_gain3", math.inf, "reaching_gain3 = inf 1/s is not allowed: it must be a "
      "finite number > 0"),
     ("switching_gain_smc1", 0.0, "switching_gain_smc1 = 0.0 m/s2 is not allowed: it must be "
      "a finite number > 0"),
     ("eso_bandwidth1", -5.0, "eso_bandwidth1 = -5.0 rad/s is not allowed: it must be a finite "
      "number > 0"),
     ("nominal_mass_scale", 0.0, "nominal_mass_scale = 0.0 1 is not allowed: it must be a "
      "finite number > 0"),
     ("nominal_mass2", -1.0, "nominal_mass2 = -1.0 kg is not allowed: it must be a finite "
      "number > 0"),
     ("boundary_layer", -0.1, "boundary_layer = -0.1 m/s is not allowed: it must be a finite "
      "number >= 0"),
     ("nominal_damping1", -0.1, "nominal_damping1 = -0.1 N.s/m is not allowed: it must be a "
      "finite number >= 0"),
     ("nominal_payload_mass", -0.1, "nominal_payload_mass = -0.1 kg is not allowed: it must "
      "be a finite number >= 0"),
     ("nominal_load1", math.nan, "nominal_load1 = nan N is not allowed: it must be a finite "
      "number")],
)  # fmt: skip
def test_a_bad_parameter_is_refused_by_name(name: str, value: Any, message: str) -> None:
    assert parameter_problem({**DEFAULTS, name: value}) == message  # the whole message
    slave = _controller(**{name: value})
    assert _messages(slave)[-1] == ("error", f"fmi2ExitInitializationMode: {message}")
    assert slave.do_step(0.0, H) is False
    assert f"initialization failed: {message}" in _messages(slave)[0][1]


def test_the_edges_of_the_parameters_are_allowed() -> None:
    edges = {"boundary_layer": 0.0, "nominal_payload_mass": 0.0, "nominal_damping2": 0.0,
             "nominal_load3": -5.0, "kind": 1, "fuzzy_reading": 4, "nominal_model": 2}  # fmt: skip
    assert parameter_problem({**DEFAULTS, **edges}) is None
    assert parameter_problem(DEFAULTS) is None


def test_a_controller_that_cannot_run_is_refused_and_warnings_are_logged(monkeypatch) -> None:
    slave = _controller(kind=2, eso_bandwidth1=2500.0)
    assert "ESO joint 1: bandwidth w0 = 2500" in _messages(slave)[-1][1]
    import warnings

    import fmu.controller_slave as module

    original = module.build_controller

    def warning_build(values):  # (bandwidths give Hurwitz gains: no warning reaches here)
        warnings.warn("an unstable continuous observer", UserWarning, stacklevel=1)
        return original(values)

    monkeypatch.setattr(module, "build_controller", warning_build)
    slave = _controller(kind=2)
    assert _messages(slave) == [("warning",
                                 "controller parameters: an unstable continuous observer")]
    assert slave.do_step(0.0, H) is True


@pytest.mark.parametrize(
    ("h", "period", "n"),
    [(1e-3, 1e-3, 1), (3e-3, 1e-3, 3), (0.3, 0.1, 3), (1e-3 * (1 + 5e-10), 1e-3, 1),
     (1e-3 * (1 + 2e-9), 1e-3, None), (1.5e-3, 1e-3, None), (0.4e-3, 1e-3, None),
     (math.inf, 1e-3, None), (1.0, 1e-12, None), (2.0**31 * 1e-3, 1e-3, None),
     ((2.0**31 - 1) * 1e-3, 1e-3, 2**31 - 1), (math.nan, 1e-3, None),
     # the tolerance grows with the samples: 5e-10 of 3 samples is in, 2e-9 is not
     (3e-3 * (1 + 5e-10), 1e-3, 3), (3e-3 * (1 + 2e-9), 1e-3, None)],
)  # fmt: skip
def test_samples_in_a_step(h: float, period: float, n: int | None) -> None:
    assert samples_in_step(h, period) == n


#: A sample period, s, whose tolerance for 5 samples, 1e-9 * 5 * EXACT_PERIOD, rounds to
#: 2**-20 exactly (checked by the test), so that a step can be off by exactly the tolerance.
EXACT_PERIOD = 190.73486328125


def test_a_step_off_by_exactly_the_tolerance_is_whole() -> None:
    h = 5 * EXACT_PERIOD + 2.0**-20
    assert abs(h - 5 * EXACT_PERIOD) == 1e-9 * 5 * EXACT_PERIOD == 2.0**-20
    assert samples_in_step(h, EXACT_PERIOD) == 5
    assert samples_in_step(h + 2.0**-20, EXACT_PERIOD) is None


def test_a_step_of_several_samples_runs_the_law_at_each() -> None:
    slave = _controller(kind=2)
    law = make_controller("smc-eso")
    q, dq = _measured(0)
    slave.set_real([VR[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)], [*q, *dq])
    assert slave.do_step(0.0, 3 * H) is True
    for k in range(3):
        s = law.step(k * H, q, dq)
    assert slave.get_real([VR[o] for o in ("tau1", "tau2", "tau3")]) == list(s.thrust)
    assert slave.get_real([VR["qref1"]]) == [s.desired[0]]


def test_refused_inputs_and_steps_leave_the_state(monkeypatch) -> None:
    slave, reference = _controller(kind=2), _controller(kind=2)
    _feed(slave, 0, 5), _feed(reference, 0, 5)
    before = slave.get_real([VR[o] for o in OUTPUTS])
    slave.set_real([VR["dq2"]], [math.nan])
    assert slave.do_step(5 * H, H) is False
    assert "): input dq2 = nan is not a finite number; step" in _messages(slave)[0][1]
    assert slave.do_step(5 * H, 1.5 * H) is False
    assert _messages(slave)[0][1].endswith(
        "): communicationStepSize = 0.0015 s is not a whole multiple of sample_period = "
        "0.001 s; step discarded, state unchanged")  # fmt: skip
    assert slave.get_real([VR[o] for o in OUTPUTS]) == before
    assert _feed(slave, 5, 15) == _feed(reference, 5, 15)
    inputs = _controller(kind=2, use_trajectory_inputs=True)
    inputs.set_real([VR["ddqd3"]], [math.inf])
    assert inputs.do_step(0.0, H) is False
    assert "input ddqd3 = inf is not a finite number" in _messages(inputs)[0][1]
    plain = _controller(kind=2)
    plain.set_real([VR["ddqd3"]], [math.inf])  # not read without use_trajectory_inputs
    assert plain.do_step(0.0, H) is True


def test_a_thrust_that_is_not_finite_is_refused_with_the_observer_kept() -> None:
    slave = _controller(kind=2)
    _feed(slave, 0, 3)
    state = slave._controller.observer.state
    before = slave.get_real([VR[o] for o in OUTPUTS])
    q, dq = _measured(3)
    slave.set_real([VR[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)], [*q, dq[0], 1e308,
                                                                              dq[2]])  # fmt: skip
    saved = slave._get_fmu_state()
    assert slave.do_step(3 * H, 2 * H) is False
    assert "the thrust is not finite: tau = (" in _messages(slave)[0][1]
    assert slave._controller.observer.state == state
    assert slave.get_real([VR[o] for o in OUTPUTS]) == before
    assert slave._get_fmu_state() == saved  # the observer state it would save too


def test_trajectory_inputs_replace_the_built_in_trajectory() -> None:
    built_in, external = _controller(), _controller(use_trajectory_inputs=True)
    law = make_controller("fsmc-eso")
    for n in range(5):
        qd, dqd, ddqd = law.trajectory.evaluate(n * H)
        external.set_real([VR[f"{p}{j}"] for p in ("qd", "dqd", "ddqd") for j in (1, 2, 3)],
                          [*qd, *dqd, *ddqd])  # fmt: skip
        for slave in (built_in, external):
            q, dq = _measured(n)
            slave.set_real([VR[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)], [*q, *dq])
            assert slave.do_step(n * H, H) is True
        assert external.get_real([VR[o] for o in OUTPUTS]) == built_in.get_real(
            [VR[o] for o in OUTPUTS])  # fmt: skip
    external.set_real([VR["qd1"]], [0.3])
    external.do_step(5 * H, H)
    assert external.get_real([VR["qref1"]]) == [0.3]
    assert external.get_real([VR["e1"]]) == [0.3 - _measured(4)[0][0]]


def test_a_measurement_outside_the_stroke_holds_the_thrust() -> None:
    slave, fresh = _controller(kind=2), _controller(kind=2)
    _feed(slave, 0, 2)
    held = slave.get_real([VR[o] for o in OUTPUTS])
    slave.set_real([VR["q1"], VR["q2"], VR["q3"]], [0.0, 0.0, 0.0])
    assert slave.do_step(2 * H, 2 * H) is True
    assert slave.get_real([VR[o] for o in OUTPUTS]) == held
    assert slave.get_integer([VR["held_steps"]]) == [2]  # two samples in the step
    status, message = _messages(slave)[0]
    tau = tuple(held[:3])
    assert status == "warning" and message.startswith("fmi2DoStep at t = 0.002 s: ")
    assert message.endswith(f"; thrust held at {tau} N") and "stroke" in message
    first = _controller(kind=2)
    first.set_real([VR["q1"], VR["q2"], VR["q3"]], [0.0, 0.0, 0.0])
    assert first.do_step(0.0, H) is True and first._controller.observer.state is None
    assert _feed(first, 1, 6) == _feed(fresh, 1, 6)  # starts as a fresh controller would


def test_the_state_round_trips_with_the_observer_into_another_instance() -> None:
    slave = _controller(kind=3)
    _feed(slave, 0, 10)
    state = slave._get_fmu_state()
    assert len(state["extra"]["observer"]) == 3
    first = _feed(slave, 10, 20)
    slave._set_fmu_state(state)
    assert _feed(slave, 10, 20) == first
    other = _controller(kind=1)
    other._set_fmu_state(HHAController._fmu_state_from_bytes(
        HHAController._fmu_state_to_bytes(state)))  # fmt: skip
    assert _messages(other) == [] and _feed(other, 10, 20) == first
    fresh = _controller(kind=1)
    assert fresh._get_fmu_state()["extra"] == {"observer": None}
    fresh_state = fresh._get_fmu_state()
    other._set_fmu_state(fresh_state)
    assert _feed(other, 0, 3) == _feed(_controller(kind=1), 0, 3)
    for bad in ([[1.0, 2.0, 3.0]] * 2, [[1.0, 2.0]] * 3):
        broken = dict(state, extra={"observer": bad})
        before = slave._get_fmu_state()
        slave._set_fmu_state(broken)
        assert _messages(slave) == [("error", "fmi2SetFMUstate: the observer state must be 3 "
                                     "joints x (z1, z2, z3); state unchanged")]  # fmt: skip
        assert slave._get_fmu_state() == before


def test_a_new_instance_saves_no_observer_state() -> None:
    """fmi2GetFMUstate is allowed before initialization: no observer has run."""
    slave = HHAController(instance_name="ctrl", resources=None)
    assert slave._get_fmu_state()["extra"] == {"observer": None}


def test_a_parameter_set_between_steps_rebuilds_the_controller() -> None:
    slave = _controller()
    slave.enter_initialization_mode()  # (a host may go back: the base allows it)
    assert slave._controller is not None
    slave.set_real([VR["surface_gain1"]], [20.0])
    assert slave._controller is None
    slave.exit_initialization_mode()
    law = SlidingModeController(
        ControllerConfig(surface_gain=(20.0, 30.0, 30.0),
                         switching=default_config("fsmc-eso").switching,
                         observer=EsoConfig()), H)  # fmt: skip
    assert _feed(slave, 0, 3) == _law_outputs(law, 0, 3, "fsmc-eso")
