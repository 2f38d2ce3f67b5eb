"""FMU steps timed through fmpy or straight through ctypes (items 1, 2, 8 and 9): set the
inputs, doStep, get the outputs, on fresh sessions holding the paper's q(0)."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.timing import Timing, repeat
from hha_experiments.fmu_session import FmuSession
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, gravity_vector

#: The HHA FMU's inputs and outputs, which both floors have too.
INPUTS = ["tau1", "tau2", "tau3"]
OUTPUTS = [f"{n}{i}" for n in ("q", "dq", "D") for i in (1, 2, 3)]


def bench_session(fmu_path: Path, start: dict[str, float] | None = None) -> FmuSession:
    """An initialized session of ``fmu_path`` with the ``start`` values, logging off (the
    benchmark times the FMU, not the logger)."""
    session = FmuSession(fmu_path, instance_name="bench", logging_on=False)
    try:
        session.initialize(0.0, start or {})
    except BaseException:
        session.close()
        raise
    return session


def fmu_steps(slave: FmuSession, u_names: list[str], u: list[float], y_names: list[str],
               n: int, h: float) -> float:  # fmt: skip
    s = slave.slave
    vr_u = [slave.vr[k] for k in u_names]
    vr_y = [slave.vr[k] for k in y_names]
    t0 = time.perf_counter()
    for k in range(n):
        s.setReal(vr_u, u)
        s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        s.getReal(vr_y)
    return (time.perf_counter() - t0) / n * 1e6


def bench_floor(cfg: BenchSettings, path: Path) -> Timing:
    """Item 1: the pythonfmu floor FMU at ``path``, set 3 inputs, doStep, get 9 outputs."""
    with bench_session(path) as slave:
        return repeat(
            lambda: fmu_steps(slave, INPUTS, [0.0, 0.0, 0.0], OUTPUTS, cfg.steps, 1e-3),
            cfg.repeats,
        )


def holding_thrust() -> tuple[list[float], ArmParams]:
    p = ArmParams(disturbance_gain=0.0)
    return list(gravity_vector(PAPER_INITIAL_POSITION, p)), p


#: The held pose is an unstable equilibrium (the forearm points up): round-off grows about
#: e^(6 t), so each timed batch of the HHA FMU starts a fresh instance and lasts <= 2 s.
MAX_HOLD_STEPS = 2000


def bench_hha_fmu(path: Path, cfg: BenchSettings) -> Timing:
    """Item 2: the HHA FMU at ``path`` at its default substeps, holding the paper's q(0)."""
    tau, _ = holding_thrust()
    steps = min(cfg.steps, MAX_HOLD_STEPS)

    def batch() -> float:
        with bench_session(path, {"disturbance_gain": 0.0}) as slave:
            return fmu_steps(slave, INPUTS, tau, OUTPUTS, steps, 1e-3)

    return repeat(batch, cfg.repeats)


def bench_dostep(path: Path, cfg: BenchSettings) -> Timing:
    """One ``fmi2DoStep`` of the FMU at ``path`` called straight through ctypes on the
    instance fmpy made (no fmpy wrapper around it), holding the paper's q(0), us."""
    import ctypes

    tau, _ = holding_thrust()
    steps = min(cfg.steps, MAX_HOLD_STEPS)

    def batch() -> float:
        with bench_session(path, {"disturbance_gain": 0.0}) as slave:
            slave.slave.setReal([slave.vr[k] for k in INPUTS], tau)
            do_step = slave.slave.dll.fmi2DoStep
            do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            do_step.restype = ctypes.c_int
            component = slave.slave.component
            t0 = time.perf_counter()
            for k in range(steps):
                do_step(component, k * 1e-3, 1e-3, 1)
            return (time.perf_counter() - t0) / steps * 1e6

    return repeat(batch, cfg.repeats)


def plant_core(path: Path) -> str:
    """``plant_core`` of a fresh instance of the FMU at ``path`` (``c`` or ``python``)."""
    with bench_session(path) as slave:
        return slave.slave.getString([slave.vr["plant_core"]])[0].decode()


def bench_paired_ratio(floor: Path, fmu: Path, cfg: BenchSettings) -> float:
    """Item 9: per repeat, a batch of ``floor`` then one of ``fmu`` (fresh instances, set
    3, doStep, get 9, holding the paper's q(0)); the median of fmu / floor."""
    tau, _ = holding_thrust()
    steps = min(cfg.steps, MAX_HOLD_STEPS)

    def batch(path: Path) -> float:
        with bench_session(path) as probe:
            start = {"disturbance_gain": 0.0} if "disturbance_gain" in probe.vr else None
        with bench_session(path, start) as slave:
            return fmu_steps(slave, INPUTS, tau, OUTPUTS, steps, 1e-3)

    ratios = []
    for _ in range(cfg.repeats):
        base = batch(floor)
        ratios.append(batch(fmu) / base)
    return statistics.median(ratios)
