"""The co-simulation master (``hha_experiments.cosim``) on the native plant FMU (C: the same
FMU under every mutant of the master): the scenario's checks and their messages, a short
run bit for bit against the plain fmpy loop, the driven life cycle (until, stop, reset,
set_plant, set_controller, a caller's session), divergence and refused steps as data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_cosim_hotpath import assert_bit_identical, plain_loop

from hha_ctrl.controllers import make_controller
from hha_ctrl.trajectory import CallableTrajectory
from hha_experiments.cosim import (
    CosimConfig,
    CosimResult,
    CoSimulation,
    PlantSettings,
    run_cosimulation,
    simulate,
)
from hha_experiments.fmu_session import INSTANTIATED, FmuSession, LogRecord
from hha_experiments.results import COLUMNS, read_csv
from hha_plant import ArmParams
from hha_plant.validators import ParameterError


@pytest.mark.parametrize("name", ["smc", "fsmc-eso"])
def test_a_short_run_is_the_plain_loop_bit_for_bit(
    native_fmu_path: Path, name: str, tmp_path: Path
) -> None:
    result = simulate(name, native_fmu_path, CosimConfig(t_end=0.2))
    assert result.completed and result.message == "completed" and result.controller == name
    assert len(result.data) == 201 and result.data["time"][-1] == 0.2
    assert_bit_identical(result.data, plain_loop(native_fmu_path, tmp_path, name, 0.2))


def test_start_values_and_plant_settings_reach_the_fmu(native_fmu_path: Path) -> None:
    plant = PlantSettings(payload_mass=0.4, mass_scale=1.2, disturbance_gain=0.0, substeps=3)
    assert plant.reals() == {"payload_mass": 0.4, "mass_scale": 1.2, "disturbance_gain": 0.0}
    assert PlantSettings(mass_scale=2).reals() == {"mass_scale": 2.0}
    cfg = CosimConfig(t_end=1.01, t_start=1.0, initial_position=(0.2, 0.18, 0.11),
                      initial_velocity=(0.01, -0.02, 0.0), plant=plant)  # fmt: skip
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        session = sim._fmu.session
        assert session.get_real(["q1", "q2", "q3", "dq1", "dq2", "dq3"]) == [
            0.2, 0.18, 0.11, 0.01, -0.02, 0.0]  # fmt: skip
        assert session.get_real(["payload_mass", "mass_scale", "disturbance_gain"]) == [
            0.4, 1.2, 0.0]  # fmt: skip
        assert session.slave.getInteger([session.vr["substeps"]]) == [3]
        assert sim.time == 1.0 and sim.last_row is None and sim.plant == plant
        r = sim.run()
    assert r.completed and r.data["time"][0] == 1.0 and r.data["time"][-1] == 1.01
    assert np.array_equal(r.data["D1"], np.zeros(11))  # disturbance gain 0
    assert r.config is cfg


@pytest.mark.parametrize(
    ("kwargs", "field", "message"),
    [({"t_end": 1.0, "t_start": 1.0}, "t_end", r"^CosimConfig\.t_end must be > t_start = 1\.0 s, "
      r"got 1\.0$"),
     ({"t_end": math.nan}, "t_end", r"must be > t_start = 0\.0 s, got nan$"),
     ({"t_end": "4"}, "t_end", r"got '4'$"),
     ({"t_end": 0.0105}, "t_end", r"^CosimConfig: t_end - t_start = 0\.0105 s must be a "
      r"positive multiple of step = 0\.001 s$"),
     ({"t_end": 0.0004}, "t_end", "positive multiple"),
     ({"initial_position": (0.2, 0.1)}, "initial_position",
      r"^CosimConfig\.initial_position must be 3 finite numbers, got \(0\.2, 0\.1\)$"),
     ({"initial_velocity": (0.0, math.inf, 0.0)}, "initial_velocity",
      r"^CosimConfig\.initial_velocity must be 3 finite numbers, got \(0\.0, inf, 0\.0\)$"),
     ({"step": 0.0}, "step", r"CosimConfig\.step"),
     ({"t_start": math.nan}, "t_start", r"CosimConfig\.t_start")],
)  # fmt: skip
def test_a_bad_scenario_is_refused_by_field(kwargs: dict, field: str, message: str) -> None:
    with pytest.raises(ParameterError, match=message) as err:
        CosimConfig(**kwargs)
    assert err.value.field == field


def test_the_number_of_steps_allows_rounding_and_none_for_an_endless_run() -> None:
    assert CosimConfig(t_end=0.3, step=0.1).n_steps == 3  # 0.3 / 0.1 = 2.9999999999999996
    assert CosimConfig(t_end=0.001, step=0.001).n_steps == 1
    assert CosimConfig(t_end=1000.0 + 1e-7, step=0.5, t_start=0.0).n_steps == 2000
    assert CosimConfig(t_end=math.inf).n_steps is None
    assert CosimConfig(t_end=3, step=1, t_start=1).n_steps == 2
    with pytest.raises(ParameterError):
        CosimConfig(t_end=1.0 + 1e-8, step=0.5)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"payload_mass": -0.1}, "payload_mass"), ({"mass_scale": 0.0}, "mass_scale"),
     ({"disturbance_gain": -1e-9}, "disturbance_gain"), ({"substeps": 0}, "substeps"),
     ({"substeps": 1.5}, "substeps")],
)  # fmt: skip
def test_bad_plant_settings_are_refused_by_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=f"PlantSettings.{field}") as err:
        PlantSettings(**kwargs)
    assert err.value.field == field
    PlantSettings(payload_mass=0.0, disturbance_gain=0.0, substeps=1)  # the edges


def test_a_file_that_is_not_the_plant_fmu_is_refused(
    native_fmu_path: Path, native_controller_fmu_path: Path
) -> None:
    missing = native_fmu_path.parent / "missing.fmu"
    with pytest.raises(ParameterError, match=f"^no FMU file at {missing}$") as err:
        CoSimulation(missing, make_controller("smc"))
    assert err.value.field == "fmu_path"
    not_the_plant = r"is not the HHA FMU: no variable\(s\) \['D1', 'q1_0', 'dq1_0'\]$"
    with pytest.raises(ParameterError, match=not_the_plant), CoSimulation(
        native_controller_fmu_path, make_controller("smc")
    ):
        pass
    with FmuSession(native_controller_fmu_path) as session:
        with pytest.raises(ParameterError, match=r"no variable\(s\) \['D1', 'q1_0', 'dq1_0'\]"):
            CoSimulation(native_fmu_path, make_controller("smc"), session=session)
        assert session.usable  # the caller's session is not closed


def test_a_controller_of_another_step_is_refused(native_fmu_path: Path) -> None:
    for step in (5e-4, 1e-3 * (1 + 2e-12)):
        with pytest.raises(ParameterError, match=r"^controller step .* s differs from the "
                           r"communication step 0\.001 s; build the controller with "
                           r"step=0\.001$") as err:  # fmt: skip
            CoSimulation(native_fmu_path, make_controller("smc", step=step))
        assert err.value.field == "controller"
    CoSimulation(native_fmu_path, make_controller("smc", step=1e-3 * (1 + 5e-13)))  # in 1e-12


def test_driving_until_stop_and_the_rows_so_far(native_fmu_path: Path, tmp_path: Path) -> None:
    seen: list[tuple[int, float]] = []
    cfg = CosimConfig(t_end=0.02)
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg,
                      observer=lambda n, t: seen.append((n, t))) as sim:  # fmt: skip
        assert sim.result().message == "running" and len(sim.result().data) == 0
        r = sim.run(until=0.0111)
        assert sim.n == 11 and len(r.data) == 11 and not sim.finished and not sim.completed
        assert sim.last_row["time"] == 0.01 and sim.time == 0.011
        assert seen == [(n, n * 1e-3) for n in range(11)]
        sim.stop("stopped by hand")
        assert not sim.step() and sim.finished and sim.message == "stopped by hand"
        r = sim.result()
    assert r.message == "stopped by hand" and not r.completed and len(r.data) == 11
    csv = r.to_csv(tmp_path / "run.csv")
    assert np.array_equal(read_csv(csv)["q2"], r.data["q2"])
    assert r.column("q").shape == (11, 3) and np.array_equal(r.column("dq")[:, 2], r.data["dq3"])
    assert not sim.step()  # closed
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        assert len(sim.run().data) == 21 and sim.completed and not sim.step()
        assert sim.run().message == "completed"


def test_reset_and_a_new_controller_start_from_the_measured_state(native_fmu_path: Path) -> None:
    cfg = CosimConfig(t_end=0.03)
    full = run_cosimulation(native_fmu_path, make_controller("smc-eso"), cfg)
    changed = PlantSettings(disturbance_gain=0.0, payload_mass=0.2)
    with CoSimulation(native_fmu_path, make_controller("smc-eso"), cfg) as sim:
        sim.run(until=0.004)
        sim.set_plant(changed)
        assert sim.plant == changed
        sim.set_plant(PlantSettings(mass_scale=1.1))
        assert sim.plant == PlantSettings(payload_mass=0.2, mass_scale=1.1, disturbance_gain=0.0)
        with pytest.raises(ParameterError, match=r"^substeps is fixed after initialization; "
                           r"reset$"):  # fmt: skip
            sim.set_plant(PlantSettings(substeps=2))
        sim.set_plant(PlantSettings(substeps=None))
        sim.run(until=0.01)
        sim.reset()
        assert sim.n == 0 and len(sim.data) == 0 and sim.message == ""
        r = sim.run()
    expected = run_cosimulation(native_fmu_path, make_controller("smc-eso"),
                                CosimConfig(t_end=0.03, plant=sim.plant))  # fmt: skip
    assert r.data.tobytes() == expected.data.tobytes()
    assert r.data.tobytes() != full.data.tobytes()
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.005)
        swapped = make_controller("smc-eso")
        sim.set_controller(swapped)
        q = [float(sim._fmu.out[i]) for i in range(6)]  # what the swap read
        r = sim.run()
    assert r.controller == "smc-eso" and sim.controller is swapped
    fresh = make_controller("smc-eso")
    fresh.reset(tuple(q[:3]), tuple(q[3:]))
    assert r.data["tau1"][5] == fresh.step(0.005, tuple(q[:3]), tuple(q[3:])).thrust[0]
    with pytest.raises(ParameterError, match="differs from the communication step"):
        sim.set_controller(make_controller("smc", step=2e-3))


def test_a_state_outside_the_stroke_ends_the_run_as_data(native_fmu_path: Path) -> None:
    """The FMU refuses a step that would leave the stroke; a state that starts outside
    it is the master's own check."""
    traj = CallableTrajectory(position=lambda t: (0.22 + 0.5 * t, 0.17, 0.10),
                              velocity=lambda t: (0.5, 0.0, 0.0),
                              acceleration=lambda t: (0.0, 0.0, 0.0))  # fmt: skip
    r = run_cosimulation(native_fmu_path, make_controller("smc", trajectory=traj),
                         CosimConfig(t_end=1.0))  # fmt: skip
    assert not r.completed and r.message.startswith("diverged: the FMU refused the step at "
                                                    "t = 0.190000 s (")  # fmt: skip
    assert len(r.data) == 191
    lo, hi = ArmParams().stroke_ranges[1]
    cfg = CosimConfig(t_end=0.01, initial_position=(0.22, 0.4, 0.1))
    r = run_cosimulation(native_fmu_path, make_controller("smc"), cfg)
    assert r.message == (f"diverged: q2 = 0.400000 m left the stroke range [{lo}, {hi}] m "
                         "of slip tube S2 at t = 0.000000 s")  # fmt: skip
    assert len(r.data) == 0 and not r.completed


def test_a_thrust_that_is_not_finite_ends_the_run(native_fmu_path: Path) -> None:
    controller = make_controller("smc")
    original = controller.step
    controller.step = lambda t, q, dq: (  # type: ignore[method-assign]
        original(t, q, dq) if t < 0.0025 else _with_thrust(original(t, q, dq)))
    r = run_cosimulation(native_fmu_path, controller, CosimConfig(t_end=0.01))
    assert r.message == ("diverged: the smc controller's thrust is (1.0, nan, 2.0) N at "
                         "t = 0.003000 s")  # fmt: skip
    assert len(r.data) == 3 and not r.completed


def _with_thrust(signals):
    return signals._replace(thrust=(1.0, math.nan, 2.0))


def test_a_refused_step_ends_the_run_with_the_fmus_message(native_fmu_path: Path) -> None:
    cfg = CosimConfig(t_end=0.01, plant=PlantSettings(mass_scale=1.0))
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.002)
        sim._fmu.session.slave.setReal([sim._fmu.session.vr["mass_scale"]], [-1.0])
        assert not sim.step()
        message = sim.message
        assert sim._fmu.log and all(isinstance(m, str) for m in sim._fmu.log)
    assert message.startswith("diverged: the FMU refused the step at t = 0.002000 s (")
    assert "mass_scale" in message and "; last state q = (0.22" in message
    assert ") m, dq = (" in message and ") m/s, thrust (" in message and message.endswith(") N")
    assert len(sim.data) == 3


def test_an_endless_run_needs_until_and_keeps_only_the_latest_row(native_fmu_path: Path) -> None:
    cfg = CosimConfig(t_end=math.inf, record=False)
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        with pytest.raises(ParameterError, match=r"^an endless run \(t_end = inf\) needs "
                           r"run\(until=\.\.\.\)$"):  # fmt: skip
            sim.run()
        for _ in range(7):
            assert sim.step()
        assert sim.last_row["time"] == 0.006 and len(sim.data) == 1
        assert sim.data[0]["time"] == 0.006
        r = sim.run(until=0.01)
    assert len(r.data) == 1 and r.data["time"][0] == 9 * 1e-3 and sim.n == 10
    recorded = CosimConfig(t_end=math.inf, record=True)
    with CoSimulation(native_fmu_path, make_controller("smc"), recorded) as sim:
        assert len(sim._rows) == 1024
        sim.run(until=1.1)
        assert len(sim.data) == 1100 and len(sim._rows) == 2048
        assert np.array_equal(sim.data["time"], np.arange(1100) * 1e-3)


def test_a_callers_session_is_reset_for_its_next_run_and_counts_runs(
    native_fmu_path: Path,
) -> None:
    cfg = CosimConfig(t_end=0.02)
    full = run_cosimulation(native_fmu_path, make_controller("smc"), cfg)
    with FmuSession(native_fmu_path, instance_name="mine") as session:
        for run in (1, 2):
            session.records.append(LogRecord(3, "an older run's message"))
            with CoSimulation(native_fmu_path, make_controller("smc"), cfg,
                              session=session) as sim:  # fmt: skip
                assert not any("older" in m for _, m in session.records)
                r = sim.run()
            assert r.data.tobytes() == full.data.tobytes()
            assert session.state == INSTANTIATED and session.runs == run
        sim.close()  # closing again does not touch the caller's session
        assert session.state == INSTANTIATED


def test_a_refused_initialization_names_the_fmus_messages(native_fmu_path: Path) -> None:
    from fmpy.fmi1 import FMICallException

    with FmuSession(native_fmu_path) as session:
        def refuse() -> None:
            session.records.append(LogRecord(3, "no initialization today"))
            raise FMICallException("fmi2EnterInitializationMode", 3)

        session.slave.enterInitializationMode = refuse
        refused = (r"^the FMU refused the start values: HHA_native\.fmu refused to "
                   r"initialize: no initialization today; no initialization today$")
        with pytest.raises(ParameterError, match=refused) as err, CoSimulation(
            native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.01), session=session
        ):
            pass
        assert err.value.field == "plant"
        assert isinstance(err.value.__cause__, ValueError)


def test_the_stroke_model_is_the_default_arms_for_another_nominal_model() -> None:
    from types import SimpleNamespace

    from hha_experiments.cosim import stroke_model

    arm = ArmParams(payload_mass=0.3)
    assert stroke_model(SimpleNamespace(nominal=arm)) is arm  # type: ignore[arg-type]
    other = SimpleNamespace(nominal=object())  # e.g. a mass-damper nominal model
    assert stroke_model(other) == ArmParams()  # type: ignore[arg-type]


def test_the_state_check_words(native_fmu_path: Path) -> None:
    from hha_experiments.cosim import check_state, state_ok, stroke_bounds

    p = ArmParams()
    b = stroke_bounds(p)
    assert b == tuple(x for r in p.stroke_ranges for x in r)
    q = (0.22, 0.17, 0.10)
    assert state_ok(q, (0.0, 0.0, 0.0), b) and check_state(0.5, q, (0.0,) * 3, p) is None
    for j in range(3):
        for edge in (0, 1):
            at = list(q)
            at[j] = b[2 * j + edge]
            assert state_ok(tuple(at), (0.0,) * 3, b)
            at[j] = math.nextafter(at[j], -1.0 if edge == 0 else 1.0)
            assert not state_ok(tuple(at), (0.0,) * 3, b)
        dq = [0.0, 0.0, 0.0]
        dq[j] = math.nan
        assert not state_ok(q, tuple(dq), b)
        assert check_state(0.5, q, tuple(dq), p) == (
            f"plant state is not finite at t = 0.500000 s: q = {q} m, dq = {tuple(dq)} m/s")
    lo, hi = p.stroke_ranges[2]
    assert check_state(1.25, (0.22, 0.17, 1.0), (0.0,) * 3, p) == (
        f"q3 = 1.000000 m left the stroke range [{lo}, {hi}] m of slip tube S3 at "
        "t = 1.250000 s")  # fmt: skip
    assert "not finite" in check_state(0.0, (math.nan, 0.17, 0.1), (0.0,) * 3, p)
    assert isinstance(CosimResult, type) and COLUMNS[0] == "time"


def test_more_words_of_the_scenarios_checks() -> None:
    with pytest.raises(ParameterError, match=r"^CosimConfig\.t_start must be a finite number "
                       r"\(s\), got nan$"):  # fmt: skip
        CosimConfig(t_start=math.nan)
    with pytest.raises(ParameterError, match=r"^CosimConfig: t_end - t_start = 1\.0105 s must "):
        CosimConfig(t_end=2.0105, t_start=1.0)
    with pytest.raises(ParameterError, match="positive multiple"):
        CosimConfig(t_end=1.0 + 1.5e-9, step=0.5)  # off by more than 1e-9 s at t_end < 1 s


def test_the_callers_words_fields_and_arguments(
    native_fmu_path: Path, native_controller_fmu_path: Path
) -> None:
    controller = make_controller("smc")
    with pytest.raises(ParameterError) as err, CoSimulation(native_controller_fmu_path, controller):
        pass
    assert err.value.field == "fmu_path"
    seen: list[int] = []
    r = simulate("smc", native_fmu_path, CosimConfig(t_end=0.01, step=2e-3),
                 lambda n, t: seen.append(n))  # fmt: skip
    assert r.completed and seen == [0, 1, 2, 3, 4] and len(r.data) == 6
    seen.clear()
    run_cosimulation(native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.003),
                     lambda n, t: seen.append(n))  # fmt: skip
    assert seen == [0, 1, 2]
    cfg = CosimConfig(t_end=math.inf, t_start=1.0)
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        with pytest.raises(ParameterError) as err:
            sim.run()
        assert err.value.field == "until"
        sim.run(until=1.005)
        assert sim.n == 5
        with pytest.raises(ParameterError) as err:
            sim.set_plant(PlantSettings(substeps=2))
        assert err.value.field == "substeps"


def test_a_run_with_substeps_may_change_its_tunables(native_fmu_path: Path) -> None:
    cfg = CosimConfig(t_end=0.01, plant=PlantSettings(substeps=3))
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        sim.set_plant(PlantSettings(mass_scale=1.1))
        sim.set_plant(PlantSettings(substeps=3))  # the same value is no change
        assert sim.plant == PlantSettings(mass_scale=1.1, substeps=3) and sim.run().completed


def test_the_swap_starts_every_joint_from_the_measured_state(native_fmu_path: Path) -> None:
    cfg = CosimConfig(t_end=0.01)
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.005)
        sim.set_controller(make_controller("smc-eso"))
        q = [float(sim._fmu.out[i]) for i in range(6)]
        r = sim.run()
    fresh = make_controller("smc-eso")
    fresh.reset(tuple(q[:3]), tuple(q[3:]))
    assert len(r.data) == 11
    for row in r.data[5:]:  # the observer, started at the measured state, through the rest
        qk = tuple(float(row[f"q{j}"]) for j in (1, 2, 3))
        dqk = tuple(float(row[f"dq{j}"]) for j in (1, 2, 3))
        s = fresh.step(float(row["time"]), qk, dqk)
        assert [row[f"tau{j}"] for j in (1, 2, 3)] == list(s.thrust)
        assert [row[f"z3{j}"] for j in (1, 2, 3)] == list(s.disturbance_estimate)


def test_a_closed_or_unopened_run_does_not_step(native_fmu_path: Path) -> None:
    sim = CoSimulation(native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.01))
    assert sim.step() is False  # not entered
    with sim:
        sim.run(until=0.003)
    assert sim.step() is False and sim.message == ""  # closed, not finished
    sim.close()  # again: nothing to do


def test_a_callers_session_is_reset_even_when_terminate_fails(native_fmu_path: Path) -> None:
    with FmuSession(native_fmu_path) as session:
        with CoSimulation(native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.003),
                          session=session) as sim:  # fmt: skip
            def fail() -> None:
                raise RuntimeError("terminate refused")

            session.slave.terminate = fail
            assert sim.run().completed
        assert session.state == INSTANTIATED


def test_a_refused_step_names_the_last_messages_and_state(native_fmu_path: Path) -> None:
    cfg = CosimConfig(t_end=0.01)
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.002)
        sim._fmu.session.records.append(LogRecord(1, "an earlier warning"))
        sim._fmu.session.slave.setReal([sim._fmu.session.vr["mass_scale"]], [-1.0])
        assert not sim.step()
        log = sim._fmu.log
    q = tuple(round(float(sim.data[f"q{j}"][-1]), 6) for j in (1, 2, 3))
    dq = tuple(round(float(sim.data[f"dq{j}"][-1]), 6) for j in (1, 2, 3))
    tau = tuple(round(float(sim.data[f"tau{j}"][-1]), 3) for j in (1, 2, 3))
    assert len(log) >= 2 and log[0] == "an earlier warning"
    assert sim.message == (f"diverged: the FMU refused the step at t = 0.002000 s "
                           f"({' '.join(m for m in log[-3:] if m)}); last state q = {q} m, "
                           f"dq = {dq} m/s, thrust {tau} N")  # fmt: skip


def test_a_thrust_not_finite_on_the_first_joint_ends_the_run(native_fmu_path: Path) -> None:
    controller = make_controller("smc")
    original = controller.step
    controller.step = lambda t, q, dq: original(t, q, dq)._replace(  # type: ignore[method-assign]
        thrust=(math.inf, 1.0, 2.0))
    r = run_cosimulation(native_fmu_path, controller, CosimConfig(t_end=0.01))
    assert r.message.startswith("diverged: the smc controller's thrust is (inf, 1.0, 2.0) N")


def test_a_refused_initialization_joins_every_message(native_fmu_path: Path) -> None:
    from fmpy.fmi1 import FMICallException

    with FmuSession(native_fmu_path) as session:
        def refuse() -> None:
            session.records.extend([LogRecord(2, "first"), LogRecord(3, "second")])
            raise FMICallException("fmi2EnterInitializationMode", 3)

        session.slave.enterInitializationMode = refuse
        with pytest.raises(ParameterError, match=r"; first second$"), CoSimulation(
            native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.01), session=session
        ):
            pass


def test_a_run_not_yet_entered_is_at_its_start_with_its_rows_allocated_once(
    native_fmu_path: Path,
) -> None:
    """Before entering: step 0 at t_start, no rows, not finished; a recorded run of n steps
    holds its n + 1 rows from the start (no growing on the way), an unrecorded one one."""
    cfg = CosimConfig(t_end=0.51, t_start=0.5)
    sim = CoSimulation(native_fmu_path, make_controller("smc"), cfg)
    assert (sim.n, sim.time, sim.completed, sim.message, sim.finished) == (0, 0.5, False, "",
                                                                           False)  # fmt: skip
    assert sim.last_row is None and len(sim.data) == 0 and len(sim._rows) == 11
    r = sim.result()
    assert (r.message, r.completed, len(r.data)) == ("running", False, 0)
    with sim:
        assert len(sim.run().data) == 11 and len(sim._rows) == 11
    latest = CoSimulation(native_fmu_path, make_controller("smc"),
                          CosimConfig(t_end=0.01, record=False))  # fmt: skip
    assert len(latest._rows) == 1
    with latest:
        assert len(latest.run().data) == 1 and len(latest._rows) == 1


def test_a_refused_step_names_the_last_three_messages_or_the_call(native_fmu_path: Path) -> None:
    from fmpy.fmi1 import FMICallException

    cfg = CosimConfig(t_end=0.01)
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.002)
        sim._fmu.session.records.extend(LogRecord(1, f"warning {i}") for i in range(4))
        sim._fmu.session.slave.setReal([sim._fmu.session.vr["mass_scale"]], [-1.0])
        assert not sim.step()
        log = sim._fmu.log
    assert len(log) == 5 and log[:4] == [f"warning {i}" for i in range(4)]
    assert sim.message.startswith(f"diverged: the FMU refused the step at t = 0.002000 s "
                                  f"(warning 2 warning 3 {log[4]}); last state q = (")  # fmt: skip
    with CoSimulation(native_fmu_path, make_controller("smc"), cfg) as sim:
        def refuse(*_args: object) -> int:  # a refusal the FMU logged nothing about
            raise FMICallException("fmi2DoStep", 3)

        sim._fmu.do_step = refuse
        assert not sim.step()
    assert sim.message.startswith("diverged: the FMU refused the step at t = 0.000000 s "
                                  "(fmi2DoStep failed with status 3 (error).); last state q = (")
