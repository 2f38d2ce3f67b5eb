"""The co-simulation master's hot path gives what the plain loop gives, bit for bit.

The reference here is the obvious master written with fmpy's convenience methods
(``getReal`` / ``setReal`` / ``doStep`` on lists) and one dict per row by column name:
no preallocated arrays, no flat views, no shortcuts. :class:`CoSimulation` must give the
same array to the last bit, for every controller, through the native FMU over the paper's
4 s and through the pythonfmu FMU over a shorter run, and must hand the controller what
that loop hands it: Python floats.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hha_ctrl.controllers import make_controller
from hha_experiments.cosim import CosimConfig, CoSimulation
from hha_experiments.fmu_session import FmuSession
from hha_experiments.results import COLUMNS
from hha_plant import PAPER_INITIAL_POSITION

CONTROLLERS = ("smc", "smc-eso", "fsmc-eso")


def plain_loop(
    fmu_path: Path, unzip: Path, name: str, t_end: float, h: float = 1e-3
) -> dict[str, list]:
    """The paper scenario with fmpy's convenience calls (the FMU extracted into
    ``unzip``); column name -> values."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid, unzipDirectory=extract(str(fmu_path), str(unzip)),
        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plain",
    )  # fmt: skip
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.setReal([vr[f"q{i}_0"] for i in (1, 2, 3)], list(PAPER_INITIAL_POSITION))
    slave.setReal([vr[f"dq{i}_0"] for i in (1, 2, 3)], [0.0, 0.0, 0.0])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    controller = make_controller(name, step=h)
    controller.reset(PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0))
    out = [vr[f"{p}{i}"] for p in ("q", "dq", "D") for i in (1, 2, 3)]
    cols: dict[str, list] = {c: [] for c in COLUMNS}
    n_steps = round(t_end / h)
    try:
        for n in range(n_steps + 1):
            t = n * h
            y = slave.getReal(out)
            q, dq, d = tuple(y[0:3]), tuple(y[3:6]), tuple(y[6:9])
            s = controller.step(t, q, dq)
            cols["time"].append(t)
            groups = (("q", q), ("dq", dq), ("qd", s.desired), ("e", s.error),
                      ("tau", s.thrust), ("S", s.surface), ("z3", s.disturbance_estimate),
                      ("D", d), ("lambda", s.switching_gain))  # fmt: skip
            for prefix, values in groups:
                for i in (1, 2, 3):
                    cols[f"{prefix}{i}"].append(values[i - 1])
            if n < n_steps:
                slave.setReal([vr[f"tau{i}"] for i in (1, 2, 3)], list(s.thrust))
                slave.doStep(t, h)
        slave.terminate()
    finally:
        slave.freeInstance()
    return cols


def assert_bit_identical(data: np.ndarray, cols: dict[str, list]) -> None:
    assert data.dtype.names == COLUMNS
    for name in COLUMNS:
        expected = np.asarray(cols[name], dtype=np.float64)
        # bit for bit (nan where the controller has no observer, in both)
        assert np.array_equal(data[name], expected, equal_nan=True), name
        assert np.array_equal(np.signbit(data[name]), np.signbit(expected)), name


@pytest.mark.parametrize("name", CONTROLLERS)
def test_native_paper_run_is_the_plain_loop_bit_for_bit(
    native_fmu_path: Path, name: str, tmp_path: Path
) -> None:
    with CoSimulation(native_fmu_path, make_controller(name), CosimConfig()) as sim:
        result = sim.run()
    assert result.completed and len(result.data) == 4001
    assert_bit_identical(result.data, plain_loop(native_fmu_path, tmp_path, name, 4.0))


@pytest.mark.parametrize("name", CONTROLLERS)
def test_pythonfmu_run_on_a_reused_instance_is_the_plain_loop(
    hha_fmu_path: Path, name: str, tmp_path: Path
) -> None:
    reference = plain_loop(hha_fmu_path, tmp_path, name, 0.3)
    instance = FmuSession(hha_fmu_path)
    try:
        for _ in range(2):  # the second run on the reset instance too
            cfg = CosimConfig(t_end=0.3)
            with CoSimulation(hha_fmu_path, make_controller(name), cfg, session=instance) as sim:
                result = sim.run()
            assert_bit_identical(result.data, reference)
    finally:
        instance.close()


def test_the_controller_gets_python_floats(native_fmu_path: Path) -> None:
    """What ``controller.step`` receives from the master: t a float, q and q' tuples of
    three Python floats (read from the ctypes value array), not numpy scalars."""
    controller = make_controller("fsmc-eso")
    seen: list[tuple] = []
    original = controller.step

    def spy(t, q, dq):
        seen.append((t, q, dq))
        return original(t, q, dq)

    controller.step = spy  # type: ignore[method-assign]
    with CoSimulation(native_fmu_path, controller, CosimConfig(t_end=0.05)) as sim:
        assert sim.run().completed
    assert len(seen) == 51
    for t, q, dq in seen:
        assert type(t) is float
        assert type(q) is tuple and type(dq) is tuple and len(q) == len(dq) == 3
        assert all(type(x) is float for x in (*q, *dq))


def test_an_endless_recorded_run_grows_without_losing_a_row(native_fmu_path: Path) -> None:
    """Past its first 1024 rows an endless recorded run moves to a larger array; the
    rows are packed into the new one, the same bits as a run of known length."""
    finite = CoSimulation(native_fmu_path, make_controller("smc-eso"), CosimConfig(t_end=2.5))
    with finite as sim:
        expected = sim.run().data
    endless = CosimConfig(t_end=float("inf"), record=True)
    with CoSimulation(native_fmu_path, make_controller("smc-eso"), endless) as sim:
        sim.run(until=2.5)
        assert sim.step()  # the row at 2.5 s
        data = sim.data
    assert len(data) == len(expected) == 2501
    assert data.tobytes() == expected.tobytes()


def test_profile_counts_the_fmu_calls_of_the_steps_only(native_fmu_path: Path) -> None:
    """The start values of every run go through fmi2SetReal too; the profile's FMU
    value exchange is what the steps called (so the parts add up to the run)."""
    from hha_experiments.profile import cumulative_time, loop_parts, profiled

    def many_starts() -> None:
        with CoSimulation(native_fmu_path, make_controller("smc"), CosimConfig()) as sim:
            for _ in range(200):  # 200 initializations, one step each
                sim.step()
                sim.reset()

    stats, total = profiled(many_starts)
    assert cumulative_time(stats, "get_set") <= cumulative_time(stats, "master")
    assert cumulative_time(stats, "do_step") <= cumulative_time(stats, "master")
    parts = dict(loop_parts(stats, total))
    assert sum(parts.values()) <= total * 1.001
