"""The demo plant slave (``fmu/demo_plant_slave.py``) driven in process: its table, the
exact step against the matrix exponential, the outputs before the first step and every
refused parameter and input with its message. No FMU is packaged, so these tests run on
the mutated sources."""

from __future__ import annotations

import math

import numpy as np
import pytest
from inprocess_slave import drained, initialized
from scipy.linalg import expm

from fmu.demo_plant_slave import (
    DEFAULT_DAMPING,
    DEFAULT_LOAD,
    DEFAULT_MASS,
    DEFAULT_Q0,
    VARIABLES,
    MassDamper3,
    joint_step,
)

VR = {v.name: vr for vr, v in enumerate(VARIABLES)}


def _plant(**params: float) -> MassDamper3:
    plant = MassDamper3(instance_name="demo", resources=None)
    plant.set_real([VR[n] for n in params], list(params.values()))
    return initialized(plant)


_messages = drained


def _get(plant: MassDamper3, *names: str) -> list[float]:
    return plant.get_real([VR[n] for n in names])


def test_the_table_holds_the_interface_and_the_defaults() -> None:
    names = [v.name for v in VARIABLES]
    assert names[:12] == ["tau1", "tau2", "tau3", "q1", "q2", "q3", "dq1", "dq2", "dq3",
                          "D1", "D2", "D3"]  # fmt: skip
    assert names[12:] == [
        *(f"{p}{j}_0" for p in ("q", "dq") for j in (1, 2, 3)),
        *(f"{p}{j}" for p in ("mass", "damping", "load") for j in (1, 2, 3)),
    ]
    by_name = {v.name: v for v in VARIABLES}
    assert [by_name[f"q{j}_0"].start for j in (1, 2, 3)] == list(DEFAULT_Q0)
    assert [by_name[f"dq{j}_0"].start for j in (1, 2, 3)] == [0.0] * 3
    for name, values, unit, low in (("mass", DEFAULT_MASS, "kg", None),
                                    ("damping", DEFAULT_DAMPING, "N.s/m", 0.0),
                                    ("load", DEFAULT_LOAD, "N", None)):  # fmt: skip
        for j, value in zip((1, 2, 3), values, strict=True):
            var = by_name[f"{name}{j}"]
            assert (var.kind, var.unit, var.start, var.min) == ("fixed", unit, value, low)
    assert by_name["mass2"].description == "Mass of joint 2, kg (> 0)"
    assert by_name["damping3"].description == "Viscous damping of joint 3, N.s/m (>= 0)"
    assert by_name["load1"].description == "Constant load on joint 1, N"
    assert by_name["q3_0"].description == "Initial position of joint 3, m"
    assert by_name["dq2_0"].description == "Initial velocity of joint 2, m/s"
    assert by_name["q1_0"].min is None and by_name["dq1_0"].min is None
    assert by_name["tau2"].description.startswith("Thrust on joint 2, N")
    assert by_name["q2"].initial_dependencies == ("q2_0",)
    assert by_name["dq3"].initial_dependencies == ("dq3_0",)
    assert by_name["D1"].initial_dependencies == ("load1",)
    assert by_name["D2"].description.startswith("Load force on joint 2, N (the term")
    assert (by_name["q1"].unit, by_name["dq1"].unit, by_name["D1"].unit) == ("m", "m/s", "N")
    assert by_name["dq1"].description == "Velocity of joint 1, m/s"
    assert by_name["q2"].description == "Position of joint 2, m"
    assert MassDamper3.default_experiment.stop_time == 4.0
    assert MassDamper3.default_experiment.step_size == 0.001


def test_the_outputs_show_the_initial_state_and_the_load_before_the_first_step() -> None:
    plant = MassDamper3(instance_name="demo", resources=None)
    assert _get(plant, "q1", "q2", "q3", "dq1", "dq2", "dq3") == [*DEFAULT_Q0, 0.0, 0.0, 0.0]
    assert _get(plant, "D1", "D2", "D3") == list(DEFAULT_LOAD)
    plant.set_real([VR["dq2_0"], VR["load3"]], [0.5, -1.0])
    assert _get(plant, "dq2", "D3") == [0.5, -1.0]


@pytest.mark.parametrize("damping", [8.0, 0.0, 0.5])
def test_a_step_is_the_exact_solution(damping: float) -> None:
    """Against the matrix exponential of the augmented linear system (scipy)."""
    params = {"mass2": 1.5, "damping2": damping, "load2": -3.0, "q2_0": 0.1, "dq2_0": -0.2}
    plant = _plant(**params)
    tau = (35.0, 4.0, -2.0)
    plant.set_real([VR["tau1"], VR["tau2"], VR["tau3"]], list(tau))
    h = 0.05
    assert plant.do_step(0.0, h) is True and _messages(plant) == []
    masses = (DEFAULT_MASS[0], 1.5, DEFAULT_MASS[2])
    dampings = (DEFAULT_DAMPING[0], damping, DEFAULT_DAMPING[2])
    loads = (DEFAULT_LOAD[0], -3.0, DEFAULT_LOAD[2])
    starts = ((DEFAULT_Q0[0], 0.0), (0.1, -0.2), (DEFAULT_Q0[2], 0.0))
    for j in (1, 2, 3):
        m, c, u = masses[j - 1], dampings[j - 1], tau[j - 1] - loads[j - 1]
        a = np.array([[0.0, 1.0, 0.0], [0.0, -c / m, u / m], [0.0, 0.0, 0.0]])
        x = expm(a * h) @ np.array([*starts[j - 1], 1.0])
        assert _get(plant, f"q{j}", f"dq{j}") == pytest.approx(x[:2], rel=1e-12, abs=1e-15)
        assert _get(plant, f"D{j}") == [loads[j - 1]]


def test_the_joint_step_by_hand() -> None:
    # c = 0: q + dq h + u h^2 / (2 m), dq + u h / m
    assert joint_step(1.0, 2.0, 4.0, 2.0, 0.0, 0.5) == (1.0 + 1.0 + 0.25, 2.0 + 1.0)
    # u = c dq: the velocity is at its end value and stays there
    q, dq = joint_step(0.0, 2.0, 6.0, 1.0, 3.0, 0.25)
    assert (q, dq) == (pytest.approx(0.5, rel=1e-15), pytest.approx(2.0, rel=1e-15))


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [("mass1", 0.0, "mass1 = 0.0 kg is not allowed: it must be a finite number > 0"),
     ("mass3", -1.0, "mass3 = -1.0 kg is not allowed: it must be a finite number > 0"),
     ("damping2", -0.5,
      "damping2 = -0.5 N.s/m is not allowed: it must be a finite number >= 0"),
     ("load1", math.inf, "load1 = inf N is not allowed: it must be a finite number"),
     ("q2_0", math.nan, "q2_0 = nan m is not allowed: it must be a finite number"),
     ("damping1", math.inf,
      "damping1 = inf N.s/m is not allowed: it must be a finite number >= 0")],
)  # fmt: skip
def test_a_bad_parameter_is_named_with_its_bound(name: str, value: float, message: str) -> None:
    plant = _plant(**{name: value})
    assert _messages(plant) == [f"fmi2ExitInitializationMode: {message}"]
    assert plant.do_step(0.0, 1e-3) is False
    assert _messages(plant)[0].endswith(f"initialization failed: {message}; step discarded, "
                                        "state unchanged")  # fmt: skip


def test_the_edges_of_the_allowed_parameters_are_allowed() -> None:
    plant = _plant(damping1=0.0, load2=-1e6, mass3=1e-12, q1_0=-5.0, dq1_0=-1.0)
    assert _messages(plant) == []
    assert plant.do_step(0.0, 1e-3) is True


@pytest.mark.parametrize("j", [1, 2, 3])
def test_a_thrust_that_is_not_finite_is_discarded_and_the_state_kept(j: int) -> None:
    plant = _plant()
    before = _get(plant, "q1", "q2", "q3", "dq1", "dq2", "dq3")
    plant.set_real([VR[f"tau{j}"]], [-math.inf])
    assert plant.do_step(0.0, 1e-3) is False
    assert _messages(plant)[0].endswith(f"): tau{j} = -inf N is not a finite number; step "
                                        "discarded, state unchanged")  # fmt: skip
    assert _get(plant, "q1", "q2", "q3", "dq1", "dq2", "dq3") == before


def test_a_step_that_overflows_is_discarded_and_the_state_kept() -> None:
    plant = _plant(mass2=1e-300, damping2=0.0)
    plant.set_real([VR["tau2"]], [1e300])
    before = _get(plant, "q1", "q2", "q3", "dq1", "dq2", "dq3")
    assert plant.do_step(0.0, 1.0) is False
    assert "): the state is not finite after the step: [" in _messages(plant)[0]
    assert _get(plant, "q1", "q2", "q3", "dq1", "dq2", "dq3") == before
