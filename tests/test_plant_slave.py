"""The plant slave (``fmu/hha_slave.py``) driven in process, on both cores: the Python
core step by step against ``hha_plant.rk4_step``, the compiled core (the project's built
step library placed where an FMU carries it) bit for bit against the Python core, the
choice of core and its messages, the parameter and input refusals, tunable parameters from
the next step, and the state round trip. No FMU is packaged, so these tests run on the
mutated sources."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import pytest
from inprocess_slave import drained, initialized

from fmu.hha_slave import HHA, VARIABLES
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, disturbance, native_core, rk4_step

VR = {v.name: vr for vr, v in enumerate(VARIABLES)}
LIBRARY = Path(__file__).resolve().parents[1] / "hha_plant" / "_build" / native_core.library_name()
OUT = [f"{p}{j}" for p in ("q", "dq", "D") for j in (1, 2, 3)]


@pytest.fixture
def resources(tmp_path: Path) -> Path:
    """An FMU's resources folder holding the compiled plant step for this platform."""
    if not LIBRARY.is_file():
        pytest.fail(f"no compiled plant step at {LIBRARY}: run `hha build-core`")
    target = tmp_path / "binaries" / native_core.platform_tag()
    target.mkdir(parents=True)
    shutil.copy(LIBRARY, target / native_core.library_name())
    return tmp_path


def _plant(monkeypatch, core: str, resources: Path | None = None, **params: float) -> HHA:
    monkeypatch.setenv("HHA_FMU_CORE", core)
    plant = HHA(instance_name="plant", resources=None if resources is None else str(resources))
    for name, value in params.items():
        if name == "substeps":
            plant.set_integer([VR[name]], [int(value)])
        else:
            plant.set_real([VR[name]], [value])
    return initialized(plant)


_messages = drained


def _get(plant: HHA, names: list[str]) -> list[float]:
    return plant.get_real([VR[n] for n in names])


def _tau(plant: HHA, tau: tuple[float, float, float]) -> None:
    plant.set_real([VR["tau1"], VR["tau2"], VR["tau3"]], list(tau))


def test_the_python_core_steps_as_rk4_step(monkeypatch) -> None:
    plant = _plant(monkeypatch, "python", substeps=2, payload_mass=0.2, disturbance_gain=0.5)
    assert _messages(plant) == ["plant core: python (HHA_FMU_CORE=python)"]
    assert plant.get_string([VR["plant_core"]]) == ["python"]
    p = ArmParams(payload_mass=0.2, disturbance_gain=0.5)
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    assert _get(plant, OUT) == [*q, *dq, *disturbance(q, dq, 0.5)]
    t, h = 0.0, 1e-3
    for tau in ((30.0, 40.0, 20.0), (-5.0, 60.0, 25.0), (0.0, 0.0, 0.0)):
        _tau(plant, tau)
        assert plant.do_step(t, h) is True
        result = rk4_step(t, q, dq, tau, h, p, 2)
        q, dq = result.q, result.dq
        assert _get(plant, OUT) == [*q, *dq, *disturbance(q, dq, 0.5)]
        t += h
    assert _messages(plant) == []


def test_the_compiled_core_gives_the_python_cores_doubles(monkeypatch, resources: Path) -> None:
    c = _plant(monkeypatch, "auto", resources, substeps=3, mass_scale=1.1)
    assert _messages(c) == [f"plant core: c ({resources / 'binaries' / native_core.platform_tag() / native_core.library_name()})"]  # noqa: E501
    assert c.get_string([VR["plant_core"]]) == ["c"]
    py = _plant(monkeypatch, "python", resources, substeps=3, mass_scale=1.1)
    assert _get(c, OUT) == _get(py, OUT)
    t, h = 0.0, 1e-3
    for k in range(5):
        tau = (30.0 + k, 40.0 - 2 * k, 20.0)
        for plant in (c, py):
            _tau(plant, tau)
            assert plant.do_step(t, h) is True
        assert _get(c, OUT) == _get(py, OUT)
        t += h
    for plant in (c, py):  # a tunable parameter from the next step on, on both cores
        plant.set_real([VR["payload_mass"]], [0.5])
        assert plant.do_step(t, h) is True
    assert _get(c, OUT) == _get(py, OUT) and _get(c, ["payload_mass"]) == [0.5]
    state = c._get_fmu_state()
    for plant in (c, py):
        plant.do_step(t + h, h)
    after = _get(c, OUT)
    c._set_fmu_state(state)
    assert c.do_step(t + h, h) is True and _get(c, OUT) == after == _get(py, OUT)


@pytest.mark.parametrize(("substeps", "when"), [(1, "0.001000"), (4, "0.000250")])
def test_a_step_the_compiled_core_refuses_carries_the_python_plants_words(
    monkeypatch, resources: Path, substeps: int, when: str
) -> None:
    """The same words on both cores, with the substep where the tube left its stroke."""
    c = _plant(monkeypatch, "auto", resources, q1_0=0.3149, dq1_0=2.0, substeps=substeps)
    py = _plant(monkeypatch, "python", None, q1_0=0.3149, dq1_0=2.0, substeps=substeps)
    _messages(c), _messages(py)
    before = _get(c, OUT)
    assert c.do_step(0.0, 1e-3) is False and py.do_step(0.0, 1e-3) is False
    words_c, words_py = _messages(c)[0], _messages(py)[0]
    assert words_c == words_py and "stroke" in words_c and f"at t = {when} s" in words_c
    assert _get(c, OUT) == before


def test_a_step_only_the_compiled_core_refuses_names_its_code_joint_and_time(
    monkeypatch, resources: Path
) -> None:
    """A failure of the compiled step that the Python plant does not share (by design
    none: the two compute the same doubles) is still reported, with the C core's record
    of it (here a core whose step fails with code 3 on joint 2 at t = 0.4 ms)."""
    c = _plant(monkeypatch, "auto", resources, substeps=2)
    _messages(c)
    before = _get(c, OUT)

    def failing(plant: object, t: float, h: float, substeps: int, tau: object, x: object,
                d: object, why: Any) -> int:  # fmt: skip
        record = why._obj  # the failure record, filled through its pointer as the C step does
        record.joint, record.t = 1, t + 0.4e-3
        return 3

    monkeypatch.setattr(c._core, "step", failing)
    assert c.do_step(0.0, 1e-3) is False
    (message,) = _messages(c)
    assert message.endswith("the compiled plant step failed (code 3, joint 2, at t = 0.000400 s) "
                            "where the Python plant did not; step discarded, state unchanged")
    assert _get(c, OUT) == before


@pytest.mark.parametrize(
    ("env", "messages", "statuses"),
    [("python", ["plant core: python (HHA_FMU_CORE=python)"], ["ok"]),
     ("fast", ["HHA_FMU_CORE='fast' is not a core; allowed: auto, c, python (or unset); "
               "taking auto",
               "plant core: python (this FMU carries no compiled step for platform linux64)"],
      ["warning", "warning"]),
     ("", ["plant core: python (this FMU carries no compiled step for platform linux64)"],
      ["warning"])],
)  # fmt: skip
def test_the_core_choice_is_logged(monkeypatch, tmp_path: Path, env: str,
                                   messages: list[str], statuses: list[str]) -> None:  # fmt: skip
    monkeypatch.setenv("HHA_FMU_CORE", env)
    plant = HHA(instance_name="p", resources=str(tmp_path))  # no binaries there
    plant.get_real([0])
    assert [m.msg for m in plant.log_queue] == messages
    assert [m.status.name for m in plant.log_queue] == statuses
    assert plant.get_string([VR["plant_core"]]) == ["python"]


def test_a_compiled_step_that_does_not_load_falls_back_to_python(
    monkeypatch, tmp_path: Path
) -> None:
    target = tmp_path / "binaries" / native_core.platform_tag()
    target.mkdir(parents=True)
    (target / native_core.library_name()).write_bytes(b"not a library")
    monkeypatch.setenv("HHA_FMU_CORE", "auto")
    plant = HHA(instance_name="p", resources=str(tmp_path))
    plant.get_real([0])
    (message,) = plant.log_queue
    assert message.msg.startswith("plant core: python (the compiled step did not load: ")
    assert message.status.name == "warning"
    assert plant.get_string([VR["plant_core"]]) == ["python"]
    plant.setup_experiment(0.0)
    plant.enter_initialization_mode()
    plant.exit_initialization_mode()
    assert plant.do_step(0.0, 1e-3) is True


@pytest.mark.parametrize(
    ("params", "message"),
    [({"q1_0": 0.5}, "q1_0 = 0.5 m is outside the stroke range [0.185, 0.315] m"),
     ({"q3_0": math.nan}, "q3_0 = nan m is outside the stroke range"),
     ({"dq2_0": math.inf}, "dq2_0 = inf m/s is not a finite number"),
     ({"substeps": 0}, "substeps = 0 is not allowed: it must be an integer from 1 to 1000"),
     ({"substeps": 1001}, "substeps = 1001 is not allowed: it must be an integer from 1 to 1000"),
     ({"mass_scale": -1.0}, "mass_scale = -1.0 is not allowed: "),
     ({"payload_mass": -0.5}, "payload_mass = -0.5 is not allowed: ")],
)  # fmt: skip
@pytest.mark.parametrize("core", ["python", "auto"])
def test_a_bad_parameter_is_refused_by_name(monkeypatch, resources: Path, core: str,
                                            params: dict, message: str) -> None:  # fmt: skip
    plant = _plant(monkeypatch, core, resources, **params)
    messages = _messages(plant)
    assert messages[-1].startswith(f"fmi2ExitInitializationMode: {message}")
    assert plant.do_step(0.0, 1e-3) is False
    assert f"initialization failed: {message}" in _messages(plant)[0]


@pytest.mark.parametrize("core", ["python", "auto"])
def test_inputs_and_tunables_are_checked_at_the_step(monkeypatch, resources: Path,
                                                     core: str) -> None:  # fmt: skip
    plant = _plant(monkeypatch, core, resources)
    _messages(plant)
    before = _get(plant, OUT)
    plant.set_real([VR["tau2"]], [math.nan])
    assert plant.do_step(0.0, 1e-3) is False
    assert "): tau2 = nan N is not a finite number; step discarded" in _messages(plant)[0]
    _tau(plant, (10.0, 10.0, 10.0))
    plant.set_real([VR["mass_scale"]], [0.0])
    assert plant.do_step(0.0, 1e-3) is False
    assert "): mass_scale = 0.0 is not allowed: " in _messages(plant)[0]
    assert _get(plant, OUT) == before
    plant.set_real([VR["mass_scale"]], [1.0])
    assert plant.do_step(0.0, 1e-3) is True
    assert _get(plant, OUT) != before


def test_outputs_before_the_first_step_show_the_initial_state(monkeypatch) -> None:
    monkeypatch.setenv("HHA_FMU_CORE", "python")
    plant = HHA(instance_name="p", resources=None)
    plant.set_real([VR["q2_0"], VR["dq3_0"], VR["disturbance_gain"]], [0.2, 0.1, 2.0])
    q, dq = (PAPER_INITIAL_POSITION[0], 0.2, PAPER_INITIAL_POSITION[2]), (0.0, 0.0, 0.1)
    assert _get(plant, OUT) == [*q, *dq, *disturbance(q, dq, 2.0)]
    plant.set_real([VR["dq1_0"]], [math.inf])
    assert _get(plant, ["D1", "D2", "D3"]) == list(disturbance(q, (math.inf, 0.0, 0.1), 2.0))
    assert _get(plant, ["dq1"]) == [math.inf]
    plant.set_real([VR["q2_0"]], [math.inf])  # sin(inf) is no number: D unknown, nan
    d = _get(plant, ["D1", "D2", "D3"])
    assert _get(plant, ["q2"]) == [math.inf] and all(math.isnan(x) for x in d)


def test_the_most_substeps_are_allowed(monkeypatch) -> None:
    plant = _plant(monkeypatch, "python", substeps=1000)
    assert _messages(plant) == ["plant core: python (HHA_FMU_CORE=python)"]
    _tau(plant, (30.0, 40.0, 20.0))
    assert plant.do_step(0.0, 1e-3) is True
    result = rk4_step(0.0, PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0), (30.0, 40.0, 20.0), 1e-3,
                      ArmParams(), 1000)  # fmt: skip
    assert _get(plant, OUT[:6]) == [*result.q, *result.dq]


def test_the_table_names_units_and_bounds() -> None:
    by_name = {v.name: v for v in VARIABLES}
    lo, hi = ArmParams().stroke_ranges[1]
    assert (by_name["q2"].min, by_name["q2"].max) == (lo, hi)
    assert (by_name["q2_0"].min, by_name["q2_0"].max, by_name["q2_0"].start) == (lo, hi, 0.17)
    assert by_name["substeps"].start == 1 and by_name["substeps"].min == 1
    assert by_name["payload_mass"].min == 0.0 and by_name["disturbance_gain"].min == 0.0
    assert by_name["D2"].initial_dependencies == ("q2_0", "dq2_0", "disturbance_gain")
    assert [v.name for v in VARIABLES][-5:] == [
        "payload_mass", "mass_scale", "disturbance_gain", "substeps", "plant_core"]
    assert HHA.STATE_FORMAT == "hha-fmu-state/2"


def test_values_stored_as_doubles_for_the_compiled_step_read_back_as_their_type(
    monkeypatch, resources: Path
) -> None:
    plant = _plant(monkeypatch, "auto", resources, substeps=2)
    assert plant.get_string([VR["plant_core"]]) == ["c"]
    (n,) = plant.get_integer([VR["substeps"]])
    assert n == 2 and type(n) is int
    getter = plant.vars[VR["substeps"]].getter()
    assert getter == 2 and type(getter) is int
    assert type(plant.vars[VR["q1"]].getter()) is float
    values = plant._get_fmu_state()["values"]
    assert type(values[VR["substeps"]]) is int and type(values[VR["q1"]]) is float


def test_a_restored_state_steps_on_the_python_core(monkeypatch) -> None:
    plant = _plant(monkeypatch, "python", payload_mass=0.3)
    _tau(plant, (30.0, 40.0, 20.0))
    assert plant.do_step(0.0, 1e-3) is True
    state = plant._get_fmu_state()
    assert plant.do_step(1e-3, 1e-3) is True
    after = _get(plant, OUT)
    plant._set_fmu_state(state)
    assert plant.do_step(1e-3, 1e-3) is True and _get(plant, OUT) == after
