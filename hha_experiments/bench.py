"""``hha bench``: how fast the closed loop runs, against the FMU floor and scikit-fuzzy,
and how accurate the fixed-step plant is.

Each measurement returns numbers (``BenchReport``); printing and JSON are separate.
Timings are wall-clock ``time.perf_counter`` over a batch of calls, repeated: the
reported figure is the median over repeats, with min and max as the spread. Items:

1. floor: a trivial pythonfmu FMU with the HHA FMU's 3 inputs and 9 outputs and no work
   per step, stepped through fmpy's ``FMU2Slave`` (setReal of 3, doStep, getReal of 9),
   us per step;
2. the HHA FMU alone under a constant thrust, us per step (default substeps), from a pose
   it holds (``G(q)`` with eq. (20) off, so no stick-slip events: a smooth RK4 step);
3. the same plant stepped in process (``hha_plant.rk4_step``), us per step, and the FMU's
   overhead as a ratio;
4. each controller's ``step`` alone, us;
5. the full loop through the FMU, the paper's 4 s scenario at 1 ms, per controller: us per
   step and real-time factor (simulated time / wall time);
6. the fuzzy scheduler for three joints (the default preset, ``DEFAULT_READING`` /
   ``DEFAULT_SHAPE``, named in the report, and the exact centroid), fed what the loop
   feeds it (tuples of Python floats, a new random point per call) against scikit-fuzzy's
   ControlSystemSimulation of the paper's sets and rules (three scalar evaluations on the
   preset's own sampled universe), us, the ratio, and the largest output
   difference from scikit-fuzzy on the fine universe (``fuzzy_reference.fine_points``,
   60,001 points) over random (e, e') points;
7. accuracy: the paper scenario's closed loop (controller held over each 1 ms) with the
   fixed-step plant against ``hha_plant.reference.reference_step`` (DOP853, rtol 1e-10,
   events located by solve_ivp): largest position difference, per controller;
8. the native FMUs (when a C compiler is found): the native floor (``HHA_native_floor``:
   the same FMI plumbing and 3 in / 9 out, an empty plant) and ``HHA_native`` as in
   items 1 and 2, one ``fmi2DoStep`` of each called straight through ctypes (no fmpy
   wrapper), and the full loops of item 5 through ``HHA_native``; one step of the native
   controller FMU ``HHAController_native`` through fmpy (set q, dq, doStep, get tau), and
   the closed loop of the two native FMUs in an SSP through this project's SSP master
   (the stepping loop, set-up excluded), each loop paired with a batch of the native
   floor;
10. a sweep of the paper scenario (:mod:`hha_experiments.sweep.throughput`) on a
   local 2-worker Dask cluster, through ``HHA_native`` when it was built (else the FMU of
   items 2 and 5): cases per second, the scheduling overhead per case, and the machine's
   1-minute load average beside them;
11. the compiled closed loop (:mod:`hha_experiments.bench_engine`): a whole paper-scenario
   run in one C call, us per step, against item 8's one ``fmi2DoStep``; the sweep of item
   10 on the compiled engine (``sweep.cases_per_s``, item 10's as ``sweep.fmu_cases_per_s``).

Targets (``TARGETS``), each a ratio or a time from this one run: the pythonfmu HHA FMU at
most 2x its floor, ``HHA_native`` at most 1.5x the native floor, one native ``fmi2DoStep``
at most 3 us. The two ratios are measured in pairs (item 9: a batch of the floor, then one
of the FMU, per repeat; the median of the per-repeat ratios), so that a machine whose load
changes between items 1, 2 and 8 does not skew them. Issue #12: each controller's full
loop through the FMU of item 5 at most 6x the floor and at least 20x real time, through
``HHA_native`` at most 35 us per step; the sweep of item 10 at least 10 cases/s. Issue
#20: the closed loop of the two native FMUs at most 3x the native floor (paired). For
every missed target of a loop or of the sweep the report carries a profile of that loop
or of one sweep case (:mod:`hha_experiments.profile`): where the time went.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hha_ctrl.config import CONTROLLER_NAMES
from hha_ctrl.controllers import make_controller
from hha_ctrl.fuzzy import DEFAULT_READING, DEFAULT_SHAPE
from hha_experiments.bench_engine import (
    ENGINE_TARGET_SETTINGS,
    ENGINE_TARGETS,
    EngineBench,
    bench_engine,
    engine_lines,
)
from hha_experiments.cosim import CosimConfig, simulate
from hha_experiments.fmu_session import FmuSession
from hha_experiments.profile import Profile, case_profile, loop_profile
from hha_experiments.sweep.throughput import SweepThroughput, measure_throughput
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, gravity_vector, rk4_step

#: The trivial slave of item 1, a test fixture shipped inside this package.
FLOOR_SLAVE = "floor_slave.py"
#: The HHA FMU's inputs and outputs, which both floors have too.
INPUTS = ["tau1", "tau2", "tau3"]
OUTPUTS = [f"{n}{i}" for n in ("q", "dq", "D") for i in (1, 2, 3)]
#: Speed targets (JSON key, what, limit, "<=" or ">="); each is measured in one run.
#: Issue #11: the FMUs against their floors; issue #12: loops, real time, the sweep.
TARGETS = (
    ("pythonfmu_over_floor", "pythonfmu HHA FMU / pythonfmu floor (3 in, 9 out)", 2.0, "<="),
    ("native_over_floor", "HHA_native / native floor (3 in, 9 out)", 1.5, "<="),
    ("native_dostep_us", "one HHA_native fmi2DoStep, us", 3.0, "<="),
    *(
        target
        for name in CONTROLLER_NAMES
        for target in (
            (f"loop_over_floor.{name}", f"{name} loop via the FMU / floor", 6.0, "<="),
            (f"real_time_factor.{name}", f"{name} loop via the FMU, x real time", 20.0, ">="),
            (f"native_loop_us.{name}", f"{name} loop via HHA_native, us per step", 35.0, "<="),
            (f"closed_loop_over_floor.{name}", f"{name} loop of the two native FMUs (SSP "
             "master) / native floor", 3.0, "<="),
        )
    ),
    ("sweep_cases_per_s", "paper-scenario sweep on 2 workers, cases/s", 10.0, ">="),
    *ENGINE_TARGETS,
)

#: The settings a target's value depends on (beyond repeats and calls per repeat): a
#: per-step loop time counts the loop's set-up over its length, a sweep's rate its cases.
TARGET_SETTINGS: dict[str, tuple[str, ...]] = {
    "loop_over_floor": ("loop_t_end",),
    "real_time_factor": ("loop_t_end",),
    "native_loop_us": ("loop_t_end",),
    "sweep_cases_per_s": ("sweep_cases", "sweep_t_end"),
    **ENGINE_TARGET_SETTINGS,
}
#: What a target the run does not measure as the full run does prints instead of a verdict.
NOT_JUDGED = "quick: not judged"


@dataclass(frozen=True)
class Timing:
    """Median and spread of repeated timings."""

    median: float
    """Median over repeats, us."""
    low: float
    """Fastest repeat, us."""
    high: float
    """Slowest repeat, us."""

    def text(self) -> str:
        return f"{self.median:9.2f}  ({self.low:.2f} .. {self.high:.2f})"


@dataclass(frozen=True)
class BenchSettings:
    """How long each item runs."""

    steps: int = 20000
    """FMU / plant / controller calls per repeat."""
    repeats: int = 5
    """Repeats of each timing."""
    loop_t_end: float = 4.0
    """Simulated time of the full-loop runs, s."""
    fuzzy_evaluations: int = 2000
    """Evaluations per repeat of our fuzzy scheduler (scikit-fuzzy gets a tenth)."""
    fuzzy_points: int = 2000
    """Random (e, e') points (three joints each) of the timings."""
    fuzzy_check_points: int = 100
    """Of those, how many are compared with scikit-fuzzy on the fine universe (about 0.1 s
    per joint each)."""
    accuracy_t_end: float = 4.0
    """Simulated time of the accuracy runs, s."""
    sweep_cases: int = 42
    """Cases of the sweep of item 9 (0: item 9 is not run)."""
    sweep_t_end: float = 4.0
    """Simulated time of each sweep case, s."""
    engine_sweep_cases: int = 1002
    """Cases of item 11's sweep on the compiled engine (0: not run)."""
    profile_t_end: float = 4.0
    """Simulated time of a profiled loop (missed targets; the loops' own length, so that
    setup and steps weigh as in the timing), s."""

    @classmethod
    def quick(cls) -> BenchSettings:
        """Fewer repeats and calls, the same loops: the loop targets keep their meaning
        (a 4 s loop, set-up spread over 4000 steps as in the full run); the sweep's
        target is not judged (3 short cases; :meth:`judges`)."""
        return cls(
            steps=500, repeats=2, fuzzy_evaluations=30, fuzzy_points=100,
            fuzzy_check_points=5, accuracy_t_end=0.2, sweep_cases=3, sweep_t_end=0.2,
            profile_t_end=0.1, engine_sweep_cases=30,
        )  # fmt: skip

    def judges(self, target: str) -> bool:
        """Whether this run measures target ``target`` (a ``TARGETS`` key) as the full run
        does: the settings its value depends on (:data:`TARGET_SETTINGS`; the number of
        repeats and calls only changes the noise) are the full run's."""
        full = BenchSettings()
        names = TARGET_SETTINGS.get(target.split(".")[0], ())
        return all(getattr(self, n) == getattr(full, n) for n in names)


@dataclass(frozen=True)
class NativeBench:
    """Item 8: the native FMUs."""

    fmu: str
    """The native HHA FMU measured (``fmu.select.describe_fmu``)."""
    floor_us_per_step: Timing
    """Native floor (HHA_native_floor) through fmpy: set 3, doStep, get 9, us per step."""
    fmu_us_per_step: Timing
    """HHA_native alone, as item 2, us per step."""
    floor_dostep_us: Timing
    """One fmi2DoStep of the native floor called through ctypes, us."""
    dostep_us: Timing
    """One fmi2DoStep of HHA_native called through ctypes, us."""
    loop_us_per_step: dict[str, Timing]
    """Full loop through HHA_native, us per 1 ms step."""
    real_time_factor: dict[str, float]
    """Simulated time / wall time of those loops."""
    controller_us_per_step: Timing | None = None
    """HHAController_native through fmpy: set q, dq (6), doStep, get tau (3), us per step."""
    closed_loop_us_per_step: dict[str, Timing] = field(default_factory=dict)
    """The two native FMUs (HHAController_native, HHA_native) in the native SSP through
    this project's SSP master, us per 1 ms step (the stepping loop: set-up excluded)."""
    closed_loop_over_floor: dict[str, float] = field(default_factory=dict)
    """Those loops / the native floor (set 3, doStep, get 9), measured in pairs: median of
    per-repeat ratios, 1."""

    def to_json(self) -> dict:
        """The ``native`` block of the JSON (medians, us)."""
        return {
            "fmu": self.fmu,
            "controller_us_per_step": None if self.controller_us_per_step is None
            else self.controller_us_per_step.median,
            "closed_loop_us_per_step": {k: v.median for k, v in
                                        self.closed_loop_us_per_step.items()},
            "closed_loop_over_floor": self.closed_loop_over_floor,
            "floor_us_per_step": self.floor_us_per_step.median,
            "fmu_us_per_step": self.fmu_us_per_step.median,
            "floor_dostep_us": self.floor_dostep_us.median,
            "dostep_us": self.dostep_us.median,
            "loop_us_per_step": {k: v.median for k, v in self.loop_us_per_step.items()},
            "real_time_factor": self.real_time_factor,
            "spread_us": {
                k: asdict(getattr(self, k)) for k in
                ("floor_us_per_step", "fmu_us_per_step", "floor_dostep_us", "dostep_us")
            },
        }  # fmt: skip


@dataclass(frozen=True)
class BenchReport:
    """Everything ``hha bench`` measured, in one run on one machine."""

    machine: dict[str, str]
    """CPU model, cores, Python, numpy, fmpy, pythonfmu versions."""
    settings: BenchSettings
    """The run lengths used."""
    floor_us_per_step: Timing
    """Trivial pythonfmu FMU through fmpy: set, doStep, get, us per step."""
    fmu_us_per_step: Timing
    """HHA FMU alone, constant thrust, us per step."""
    inprocess_us_per_step: Timing
    """The same plant step in process, us per step."""
    controller_us: dict[str, Timing]
    """Each controller's step alone, us."""
    loop_us_per_step: dict[str, Timing]
    """Full loop through the FMU, us per 1 ms step."""
    real_time_factor: dict[str, float]
    """Simulated time / wall time of the full loop (median repeat)."""
    fuzzy_us: Timing
    """Our scheduler, three joints, us per evaluation."""
    skfuzzy_us: Timing
    """scikit-fuzzy, three joints (three scalar computes), us per evaluation."""
    fuzzy_max_abs_diff: float
    """Largest |ours - scikit-fuzzy on the fine universe| over the checked points, m/s^2."""
    max_position_error_m: float
    """Largest position difference from the reference over all controllers, m."""
    position_error_by_controller_m: dict[str, float] = field(default_factory=dict)
    """The same per controller, m."""
    fmu: str = ""
    """The FMU of items 2 and 5 (``fmu.select.describe_fmu``)."""
    fmu_core: str = ""
    """The plant step that FMU runs: ``c`` or ``python`` (its ``plant_core``)."""
    controller_core: str = ""
    """What runs the controllers' nominal model and fuzzy scheduler (``hha_ctrl.native``)."""
    native: NativeBench | None = None
    """Item 8, or None without a C compiler."""
    paired_ratios: dict[str, float] = field(default_factory=dict)
    """Item 9: FMU / its floor, median of per-repeat ratios (``TARGETS`` keys), 1."""
    sweep: SweepThroughput | None = None
    """Item 10, or None when it was not run."""
    sweep_fmu: str = ""
    """The FMU of item 10 (``fmu.select.describe_fmu``)."""
    profiles: tuple[Profile, ...] = ()
    """Where the time went, for each missed target of a loop or of the sweep."""
    engine: EngineBench | None = None
    """Item 11 (:mod:`hha_experiments.bench_engine`), or None when it was not run."""

    def target_values(self) -> dict[str, float]:
        """The measured value of every target of ``TARGETS`` that was measured."""
        floor = self.floor_us_per_step.median
        values: dict[str, float] = dict(self.paired_ratios)
        for name, t in self.loop_us_per_step.items():
            values[f"loop_over_floor.{name}"] = t.median / floor
            values[f"real_time_factor.{name}"] = self.real_time_factor[name]
        if self.native is not None:
            n = self.native
            values["native_dostep_us"] = n.dostep_us.median
            for name, t in n.loop_us_per_step.items():
                values[f"native_loop_us.{name}"] = t.median
            for name, ratio in n.closed_loop_over_floor.items():
                values[f"closed_loop_over_floor.{name}"] = ratio
        if self.sweep is not None:
            values["sweep_cases_per_s"] = self.sweep.cases_per_s
        if self.engine is not None:
            values.update(self.engine.targets)
        return values

    def targets(self) -> dict[str, dict[str, float | bool | str]]:
        """Each target of ``TARGETS``: its value, limit, sense and whether it is met (only
        those that were measured)."""
        values = self.target_values()
        return {
            key: {"what": what, "value": values[key], "limit": limit, "sense": sense,
                  "met": values[key] <= limit if sense == "<=" else values[key] >= limit,
                  "judged": self.settings.judges(key)}
            for key, what, limit, sense in TARGETS if key in values
        }  # fmt: skip

    @property
    def fmu_overhead_ratio(self) -> float:
        """HHA FMU step / in-process plant step."""
        return self.fmu_us_per_step.median / self.inprocess_us_per_step.median

    def _sweep_json(self) -> dict | None:
        block = None if self.sweep is None else {**self.sweep.to_json(), "fmu": self.sweep_fmu}
        return block if self.engine is None else self.engine.sweep_json(block)

    def to_json(self) -> dict:
        """A JSON-ready dict with the documented keys (timings as their medians, us)."""

        def med(x: Timing | dict) -> float | dict:
            return {k: v.median for k, v in x.items()} if isinstance(x, dict) else x.median

        return {
            "machine": self.machine,
            "settings": asdict(self.settings),
            "floor_us_per_step": med(self.floor_us_per_step),
            "fmu_us_per_step": med(self.fmu_us_per_step),
            "inprocess_us_per_step": med(self.inprocess_us_per_step),
            "fmu_overhead_ratio": self.fmu_overhead_ratio,
            "controller_us": med(self.controller_us),
            "loop_us_per_step": med(self.loop_us_per_step),
            "real_time_factor": self.real_time_factor,
            "fuzzy_us": med(self.fuzzy_us),
            "skfuzzy_us": med(self.skfuzzy_us),
            "fuzzy_speed_ratio": self.skfuzzy_us.median / self.fuzzy_us.median,
            "fuzzy_max_abs_diff": self.fuzzy_max_abs_diff,
            "max_position_error_m": self.max_position_error_m,
            "position_error_by_controller_m": self.position_error_by_controller_m,
            "fmu": self.fmu,
            "fmu_core": self.fmu_core,
            "controller_core": self.controller_core,
            "native": None if self.native is None else self.native.to_json(),
            "targets": self.targets(),
            "sweep": self._sweep_json(),
            "engine": None if self.engine is None else self.engine.to_json(),
            "profiles": [
                {"what": p.what, "total_s": p.total_s, "parts_s": dict(p.parts)}
                for p in self.profiles
            ],
            "spread_us": {
                "floor_us_per_step": asdict(self.floor_us_per_step),
                "fmu_us_per_step": asdict(self.fmu_us_per_step),
                "inprocess_us_per_step": asdict(self.inprocess_us_per_step),
                "controller_us": {k: asdict(v) for k, v in self.controller_us.items()},
                "loop_us_per_step": {k: asdict(v) for k, v in self.loop_us_per_step.items()},
                "fuzzy_us": asdict(self.fuzzy_us),
                "skfuzzy_us": asdict(self.skfuzzy_us),
            },
        }


def _timing(samples_us: list[float]) -> Timing:
    return Timing(statistics.median(samples_us), min(samples_us), max(samples_us))


def _repeat(fn: Callable[[], float], repeats: int) -> Timing:
    """``fn`` runs one batch and returns its us per call."""
    return _timing([fn() for _ in range(repeats)])


def machine_info() -> dict[str, str]:
    """What the figures were measured on."""
    import fmpy
    import pythonfmu

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "fmpy": fmpy.__version__,
        "pythonfmu": pythonfmu.__version__,
    }


def _session(fmu_path: Path, start: dict[str, float] | None = None) -> FmuSession:
    """An initialized session of ``fmu_path`` with the ``start`` values, logging off (the
    benchmark times the FMU, not the logger)."""
    session = FmuSession(fmu_path, instance_name="bench", logging_on=False)
    try:
        session.initialize(0.0, start or {})
    except BaseException:
        session.close()
        raise
    return session


def build_floor_fmu(dest_dir: Path) -> Path:
    """Build the trivial pythonfmu FMU of item 1 (``fixtures/floor_slave.py``, found
    through the package with importlib.resources) into ``dest_dir``."""
    from importlib.resources import as_file, files

    from pythonfmu.builder import FmuBuilder

    source = files("hha_experiments.fixtures") / FLOOR_SLAVE
    with as_file(source) as script:
        return Path(FmuBuilder.build_FMU(script, dest=dest_dir))


def _fmu_steps(slave: FmuSession, u_names: list[str], u: list[float], y_names: list[str],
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
    with _session(path) as slave:
        return _repeat(
            lambda: _fmu_steps(slave, INPUTS, [0.0, 0.0, 0.0], OUTPUTS, cfg.steps, 1e-3),
            cfg.repeats,
        )


def _holding_thrust() -> tuple[list[float], ArmParams]:
    p = ArmParams(disturbance_gain=0.0)
    return list(gravity_vector(PAPER_INITIAL_POSITION, p)), p


#: The held pose is an unstable equilibrium (the forearm points up): round-off grows about
#: e^(6 t), so each timed batch of the HHA FMU starts a fresh instance and lasts <= 2 s.
MAX_HOLD_STEPS = 2000


def bench_hha_fmu(path: Path, cfg: BenchSettings) -> Timing:
    """Item 2: the HHA FMU at ``path`` at its default substeps, holding the paper's q(0)."""
    tau, _ = _holding_thrust()
    steps = min(cfg.steps, MAX_HOLD_STEPS)

    def batch() -> float:
        with _session(path, {"disturbance_gain": 0.0}) as slave:
            return _fmu_steps(slave, INPUTS, tau, OUTPUTS, steps, 1e-3)

    return _repeat(batch, cfg.repeats)


def bench_dostep(path: Path, cfg: BenchSettings) -> Timing:
    """One ``fmi2DoStep`` of the FMU at ``path`` called straight through ctypes on the
    instance fmpy made (no fmpy wrapper around it), holding the paper's q(0), us."""
    import ctypes

    tau, _ = _holding_thrust()
    steps = min(cfg.steps, MAX_HOLD_STEPS)

    def batch() -> float:
        with _session(path, {"disturbance_gain": 0.0}) as slave:
            slave.slave.setReal([slave.vr[k] for k in INPUTS], tau)
            do_step = slave.slave.dll.fmi2DoStep
            do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            do_step.restype = ctypes.c_int
            component = slave.slave.component
            t0 = time.perf_counter()
            for k in range(steps):
                do_step(component, k * 1e-3, 1e-3, 1)
            return (time.perf_counter() - t0) / steps * 1e6

    return _repeat(batch, cfg.repeats)


def plant_core(path: Path) -> str:
    """``plant_core`` of a fresh instance of the FMU at ``path`` (``c`` or ``python``)."""
    with _session(path) as slave:
        return slave.slave.getString([slave.vr["plant_core"]])[0].decode()


def bench_paired_ratio(floor: Path, fmu: Path, cfg: BenchSettings) -> float:
    """Item 9: per repeat, a batch of ``floor`` then one of ``fmu`` (fresh instances, set
    3, doStep, get 9, holding the paper's q(0)); the median of fmu / floor."""
    tau, _ = _holding_thrust()
    steps = min(cfg.steps, MAX_HOLD_STEPS)

    def batch(path: Path) -> float:
        with _session(path) as probe:
            start = {"disturbance_gain": 0.0} if "disturbance_gain" in probe.vr else None
        with _session(path, start) as slave:
            return _fmu_steps(slave, INPUTS, tau, OUTPUTS, steps, 1e-3)

    ratios = []
    for _ in range(cfg.repeats):
        base = batch(floor)
        ratios.append(batch(fmu) / base)
    return statistics.median(ratios)


def bench_native(cfg: BenchSettings, work: Path, say: Callable[[str], None]) -> NativeBench | None:
    """Item 8, or None (reported) when no C compiler is found."""
    from fmu.compiler import CompilerNotFoundError
    from fmu.native import build_native_fmu
    from fmu.select import describe_fmu

    try:
        floor = build_native_fmu(work / "HHA_native_floor.fmu", floor=True)
        native = build_native_fmu(work / "HHA_native.fmu")
    except CompilerNotFoundError as exc:
        say(f"8/9 native FMUs skipped: {exc}")
        return None
    say("8/9 native FMUs: floor, HHA_native, one doStep, full loops")
    loop, rtf = bench_loop(native, cfg)
    say("item 8: the native controller FMU, the closed loop of the two native FMUs (paired)")
    controller, ssp = _native_loop_fmus(work, native)
    closed, ratios = bench_closed_loop(floor, ssp, cfg)
    return NativeBench(
        fmu=describe_fmu(native, with_path=False), floor_us_per_step=bench_hha_fmu(floor, cfg),
        fmu_us_per_step=bench_hha_fmu(native, cfg), floor_dostep_us=bench_dostep(floor, cfg),
        dostep_us=bench_dostep(native, cfg), loop_us_per_step=loop, real_time_factor=rtf,
        controller_us_per_step=bench_controller_fmu(controller, cfg),
        closed_loop_us_per_step=closed, closed_loop_over_floor=ratios,
    )  # fmt: skip


def _native_loop_fmus(work: Path, plant: Path) -> tuple[Path, Path]:
    """HHAController_native and the SSP of it with the native plant ``plant``, built here."""
    from fmu.native_twins import CONTROLLER, build_twin_fmu
    from fmu.ssp import build_ssp

    controller = build_twin_fmu(CONTROLLER, work / "HHAController_native.fmu")
    return controller, build_ssp(work / "native_loop.ssp", "hha", fmus=(controller, plant))


def bench_controller_fmu(path: Path, cfg: BenchSettings) -> Timing:
    """One step of the controller FMU at ``path`` through fmpy: set q, dq, doStep, get
    tau, at the paper's q(0) at rest (FSMC-ESO, its start values), us per step."""
    q_dq = [*PAPER_INITIAL_POSITION, 0.0, 0.0, 0.0]
    names = [f"{p}{j}" for p in ("q", "dq") for j in (1, 2, 3)]

    def batch() -> float:
        with _session(path) as slave:
            return _fmu_steps(slave, names, q_dq, ["tau1", "tau2", "tau3"], cfg.steps, 1e-3)

    return _repeat(batch, cfg.repeats)


def bench_closed_loop(floor: Path, ssp: Path, cfg: BenchSettings
                      ) -> tuple[dict[str, Timing], dict[str, float]]:  # fmt: skip
    """Per controller and repeat: a batch of the native floor (set 3, doStep, get 9), then
    the paper scenario to ``loop_t_end`` on the two native FMUs of ``ssp`` through the SSP
    master, timed from its first step to its last (instantiation and initialization
    excluded), us per step; and the median of the per-repeat ratios loop / floor."""
    from hha_experiments.ssp_master import SspRun, run_ssp

    steps = min(cfg.steps, MAX_HOLD_STEPS)
    timings, ratios = {}, {}
    for name in CONTROLLER_NAMES:
        loop_us, pair = [], []
        for _ in range(cfg.repeats):
            with _session(floor) as slave:
                base = _fmu_steps(slave, INPUTS, [0.0, 0.0, 0.0], OUTPUTS, steps, 1e-3)
            marks: list[float] = []
            mark = marks.append
            result = run_ssp(ssp, SspRun(controller=name, t_end=cfg.loop_t_end),
                             hook=lambda n, t, mark=mark: mark(time.perf_counter()))  # fmt: skip
            if not result.completed:
                raise RuntimeError(f"benchmark run of {name} did not complete: {result.message}")
            loop_us.append((marks[-1] - marks[0]) / (len(marks) - 1) * 1e6)
            pair.append(loop_us[-1] / base)
        timings[name], ratios[name] = _timing(loop_us), statistics.median(pair)
    return timings, ratios


def bench_inprocess(cfg: BenchSettings) -> Timing:
    """Item 3: ``rk4_step`` on the same case."""
    tau, p = _holding_thrust()
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)

    def batch() -> float:
        t0 = time.perf_counter()
        for k in range(cfg.steps):
            rk4_step(k * 1e-3, q, dq, tau, 1e-3, p)
        return (time.perf_counter() - t0) / cfg.steps * 1e6

    return _repeat(batch, cfg.repeats)


def bench_controllers(cfg: BenchSettings) -> dict[str, Timing]:
    """Item 4: ``step`` along a fixed state (the ESO's state evolves)."""
    out = {}
    for name in CONTROLLER_NAMES:
        ctrl = make_controller(name)
        ctrl.reset(PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0))

        def batch(ctrl=ctrl) -> float:
            t0 = time.perf_counter()
            for k in range(cfg.steps):
                ctrl.step(k * 1e-3, PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0))  # signals unused
            return (time.perf_counter() - t0) / cfg.steps * 1e6

        out[name] = _repeat(batch, cfg.repeats)
    return out


def bench_loop(path: Path, cfg: BenchSettings) -> tuple[dict[str, Timing], dict[str, float]]:
    """Item 5: ``simulate`` through the FMU at ``path`` (lifecycle included)."""
    steps = round(cfg.loop_t_end / 1e-3)
    timings, rtf = {}, {}
    for name in CONTROLLER_NAMES:

        def batch(name: str = name) -> float:
            t0 = time.perf_counter()
            result = simulate(name, path, CosimConfig(t_end=cfg.loop_t_end))
            if not result.completed:
                raise RuntimeError(f"benchmark run of {name} did not complete: {result.message}")
            return (time.perf_counter() - t0) / steps * 1e6

        timings[name] = _repeat(batch, cfg.repeats)
        rtf[name] = 1e3 / timings[name].median
    return timings, rtf


def fuzzy_inputs(points: np.ndarray) -> list[tuple[tuple[float, float, float], ...]]:
    """Rows ``(e1, e2, e3, e1', e2', e3')`` of ``points`` as the ``(e, e')`` pairs of
    Python floats that the controller hands the scheduler in the loop.

    The co-simulation master reads q, q' from a ctypes ``fmi2Real`` array (indexing it
    gives Python floats) and the controller's errors are differences of Python floats,
    so ``FuzzyScheduler.evaluate`` sees tuples of ``float``. Rows of a numpy array would
    give ``numpy.float64`` scalars instead, whose arithmetic costs about twice as much
    and would time something the loop never runs.
    """
    return [((r[0], r[1], r[2]), (r[3], r[4], r[5])) for r in points.tolist()]


def bench_fuzzy(cfg: BenchSettings) -> tuple[Timing, Timing, float]:
    """Item 6: our scheduler on tuples of Python floats (:func:`fuzzy_inputs`, what the
    loop feeds it), each call on another random point (no two calls of a batch share
    an input: nothing can be memoized), against scikit-fuzzy."""
    import warnings

    from hha_ctrl.fuzzy import FuzzyScheduler
    from hha_ctrl.fuzzy_reference import fine_points, skfuzzy_evaluate, skfuzzy_simulation

    ours = FuzzyScheduler()
    ref = skfuzzy_simulation(ours.config, cache=False)
    fine = skfuzzy_simulation(ours.config, fine_points(ours.config), cache=False)
    rng = np.random.default_rng(0)
    e_lo, e_hi = ours.config.error.universe
    r_lo, r_hi = ours.config.rate.universe
    points = np.column_stack([rng.uniform(e_lo, e_hi, (cfg.fuzzy_points, 3)),
                              rng.uniform(r_lo, r_hi, (cfg.fuzzy_points, 3))])  # fmt: skip
    inputs = fuzzy_inputs(points)
    n_ours = min(cfg.fuzzy_evaluations, len(inputs))  # distinct inputs within a batch
    start = [0]

    def ours_batch() -> float:
        batch = [inputs[(start[0] + k) % len(inputs)] for k in range(n_ours)]
        start[0] += n_ours
        evaluate = ours.evaluate
        t0 = time.perf_counter()
        for e, de in batch:
            evaluate(e, de)
        return (time.perf_counter() - t0) / n_ours * 1e6

    n_ref = max(3, cfg.fuzzy_evaluations // 10)
    offset = [0]

    def ref_batch() -> float:
        t0 = time.perf_counter()
        for k in range(n_ref):
            e, de = inputs[(offset[0] + k) % len(inputs)]
            for j in range(3):
                skfuzzy_evaluate(ref, e[j], de[j])
        offset[0] += n_ref
        return (time.perf_counter() - t0) / n_ref * 1e6

    diff = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # scikit-fuzzy's own numpy use
        skf = _repeat(ref_batch, cfg.repeats)
        for e, de in inputs[: cfg.fuzzy_check_points]:
            mine = ours.evaluate(e, de)
            for j in range(3):
                diff = max(diff, abs(mine[j] - skfuzzy_evaluate(fine, e[j], de[j])))
    return _repeat(ours_batch, cfg.repeats), skf, diff


def bench_accuracy(cfg: BenchSettings) -> dict[str, float]:
    """Item 7: fixed-step plant vs the DOP853 reference, same closed loop, per controller."""
    from hha_plant.reference import reference_step

    p = ArmParams()
    h = 1e-3
    n_steps = round(cfg.accuracy_t_end / h)
    out = {}
    for name in CONTROLLER_NAMES:
        ours, ref = make_controller(name), make_controller(name)
        q_a = q_b = PAPER_INITIAL_POSITION
        v_a = v_b = (0.0, 0.0, 0.0)
        ours.reset(q_a, v_a)
        ref.reset(q_b, v_b)
        worst = 0.0
        for n in range(n_steps):
            t = n * h
            step_a = rk4_step(t, q_a, v_a, ours.step(t, q_a, v_a).thrust, h, p)
            step_b = reference_step(q_b, v_b, ref.step(t, q_b, v_b).thrust, h, p)
            q_a, v_a, q_b, v_b = step_a.q, step_a.dq, step_b.q, step_b.dq
            worst = max(worst, *(abs(a - b) for a, b in zip(q_a, q_b, strict=True)))
        out[name] = worst
    return out


def run_benchmark(
    fmu_path: Path,
    cfg: BenchSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> BenchReport:
    """Run items 1-10 with the HHA FMU at ``fmu_path`` (items 2, 5, 9) and the native FMUs
    built here (items 8, 9, 10), then profile what missed its target; ``progress(label)``
    before each."""
    cfg = cfg or BenchSettings()
    say = _InOrder(progress or (lambda _label: None), 11 if cfg.sweep_cases > 0 else 10)
    from fmu.select import describe_fmu

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        say("1/10 trivial FMU floor (pythonfmu, 3 in, 9 out)")
        floor_fmu = build_floor_fmu(work)
        floor = bench_floor(cfg, floor_fmu)
        native = bench_native(cfg, work, say)
        native_path = work / "HHA_native.fmu" if native is not None else None
        say("9/10 the targets' ratios, floor and FMU in pairs")
        paired = {"pythonfmu_over_floor": bench_paired_ratio(floor_fmu, fmu_path, cfg)}
        if native is not None:
            paired["native_over_floor"] = bench_paired_ratio(
                work / "HHA_native_floor.fmu", work / "HHA_native.fmu", cfg)
        say("2/10 HHA FMU alone")
        fmu_t = bench_hha_fmu(fmu_path, cfg)
        say("3/10 plant in process")
        inproc = bench_inprocess(cfg)
        say("4/10 controller steps")
        ctrl = bench_controllers(cfg)
        say("5/10 full loops through the FMU")
        loop, rtf = bench_loop(fmu_path, cfg)
        say("6/10 fuzzy scheduler vs scikit-fuzzy")
        fz, skf, fz_diff = bench_fuzzy(cfg)
        say("7/10 accuracy vs DOP853 reference")
        acc = bench_accuracy(cfg)
        sweep_path = native_path or Path(fmu_path)
        sweep_fmu = describe_fmu(sweep_path, with_path=False)
        sweep = None
        if cfg.sweep_cases > 0:
            say(f"10/10 sweep of the paper scenario on 2 workers ({sweep_fmu})")
            sweep = measure_throughput(sweep_path, cfg.sweep_cases, 2, cfg.sweep_t_end)
        say("11/11 the compiled closed loop, and its sweep on 2 workers")
        dostep = native.dostep_us.median if native is not None else float("nan")
        engine = bench_engine(cfg.repeats, dostep, cfg.engine_sweep_cases, cfg.sweep_t_end,
                              sweep)  # fmt: skip
        report = BenchReport(
            machine=machine_info(), settings=cfg, floor_us_per_step=floor,
            fmu_us_per_step=fmu_t, inprocess_us_per_step=inproc, controller_us=ctrl,
            loop_us_per_step=loop, real_time_factor=rtf, fuzzy_us=fz, skfuzzy_us=skf,
            fuzzy_max_abs_diff=fz_diff, max_position_error_m=max(acc.values()),
            position_error_by_controller_m=acc, fmu=describe_fmu(fmu_path, with_path=False),
            fmu_core=plant_core(fmu_path), native=native, paired_ratios=paired, sweep=sweep,
            sweep_fmu=sweep_fmu, controller_core=_controller_core(), engine=engine,
        )  # fmt: skip
        profiles = missed_target_profiles(report, Path(fmu_path), native_path, sweep_path, say)
    return dataclasses.replace(report, profiles=profiles)


class _InOrder:
    """Progress labels counted in the order the parts run: a label ``"N/M what"`` (N the
    item's number in the report) becomes ``"k/total item N: what"``; others pass as
    they are."""

    def __init__(self, say: Callable[[str], None], total: int) -> None:
        self.say, self.total, self.done = say, total, 0

    def __call__(self, label: str) -> None:
        number, sep, what = label.partition(" ")
        item = number.split("/")[0]
        if not (sep and "/" in number and item.isdigit()):
            self.say(label)
            return
        self.done += 1
        self.say(f"{self.done}/{self.total} item {item}: {what}")


def _controller_core() -> str:
    from hha_ctrl.native import describe_cores

    return describe_cores(make_controller("fsmc-eso").cores)


def missed_target_profiles(
    report: BenchReport,
    fmu_path: Path,
    native_path: Path | None,
    sweep_path: Path,
    say: Callable[[str], None],
) -> tuple[Profile, ...]:
    """A profile of every loop (per FMU and controller) and of one sweep case whose target
    ``report`` misses: where the time went."""
    missed = {k for k, t in report.targets().items() if t["judged"] and not t["met"]}
    t_end = min(report.settings.profile_t_end, report.settings.loop_t_end)
    out = []
    for name in CONTROLLER_NAMES:
        if {f"loop_over_floor.{name}", f"real_time_factor.{name}"} & missed:
            say(f"profile: {name} loop via the FMU (missed target)")
            out.append(loop_profile(fmu_path, name, t_end))
        if f"native_loop_us.{name}" in missed and native_path is not None:
            say(f"profile: {name} loop via HHA_native (missed target)")
            p = loop_profile(native_path, name, t_end)
            out.append(dataclasses.replace(p, what=p.what + " via HHA_native"))
    if "sweep_cases_per_s" in missed:
        say("profile: one sweep case (missed target)")
        out.append(case_profile(sweep_path, "fsmc-eso", report.settings.sweep_t_end))
    return tuple(out)


def format_report(r: BenchReport) -> str:
    """The table ``hha bench`` prints (median, then min .. max over repeats)."""
    m = r.machine
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, "
        f"fmpy {m['fmpy']}, pythonfmu {m['pythonfmu']}",
        f"repeats: {r.settings.repeats}; timings in us: median (min .. max)",
        f"items 2, 5: {r.fmu}",
        f"controller core (items 4-8): {r.controller_core}",
        "",
        f"{'item':<48} {'median (min .. max)':>30}",
        f"{'1 trivial FMU floor (3 in, 9 out), per step':<48} {r.floor_us_per_step.text():>30}",
        f"{'2 HHA FMU alone, per step':<48} {r.fmu_us_per_step.text():>30}",
        f"{'3 plant in process, per step':<48} {r.inprocess_us_per_step.text():>30}",
        f"{'  FMU overhead ratio (2 / 3)':<48} {r.fmu_overhead_ratio:>30.2f}",
    ]
    for name, t in r.controller_us.items():
        lines.append(f"{'4 controller step, ' + name:<48} {t.text():>30}")
    for name, t in r.loop_us_per_step.items():
        label = f"5 full loop via FMU, {name}, per step"
        lines.append(f"{label:<48} {t.text():>30}")
        ratio = t.median / r.floor_us_per_step.median
        lines.append(
            f"{'    real-time factor / x floor':<48} "
            f"{f'{r.real_time_factor[name]:.1f}x RT, {ratio:.1f}x floor':>30}"
        )
    lines += [
        f"{f'6 fuzzy, ours ({DEFAULT_READING}/{DEFAULT_SHAPE}), 3 joints':<48} "
        f"{r.fuzzy_us.text():>30}",
        f"{'    inputs: Python floats, as the loop feeds it':<48}",
        f"{'6 fuzzy, scikit-fuzzy, 3 joints':<48} {r.skfuzzy_us.text():>30}",
        f"{'    speed ratio':<48} {r.skfuzzy_us.median / r.fuzzy_us.median:>29.0f}x",
        f"{'    largest output difference (m/s^2)':<48} {r.fuzzy_max_abs_diff:>30.2e}",
    ]
    for name, err in r.position_error_by_controller_m.items():
        lines.append(f"{'7 position error vs DOP853 (m), ' + name:<48} {err:>30.2e}")
    lines += _native_lines(r.native)
    lines += _sweep_lines(r)
    lines += engine_lines(r.engine)
    lines += ["", "targets (this run; the ratios from item 9: floor and FMU in pairs):"]
    for t in r.targets().values():
        verdict = NOT_JUDGED if not t["judged"] else "met" if t["met"] else "NOT met"
        lines.append(
            f"  {t['what']:<52} {t['value']:8.2f} {t['sense']} {t['limit']:<4} {verdict}"
        )
    for p in r.profiles:
        lines += ["", p.text()]
    return "\n".join(lines)


def _sweep_lines(r: BenchReport) -> list[str]:
    w = r.sweep
    if w is None:
        return ["10 sweep: not run"]
    return [
        f"10 sweep: {w.cases} cases of the paper scenario ({w.completed} completed) on "
        f"{w.workers} workers, {r.sweep_fmu}",
        f"{'10 sweep, cases per second':<48} {w.cases_per_s:>30.2f}",
        f"{'    mean case where it ran (s)':<48} {w.mean_case_s:>30.3f}",
        f"{'    scheduling overhead per case (s)':<48} {w.overhead_per_case_s:>30.3f}",
        f"{'    cluster start (s, not in the rate)':<48} {w.startup_s:>30.1f}",
        f"{'    1-minute load average after it':<48} {w.load_avg:>30.2f}",
    ]


def _native_lines(n: NativeBench | None) -> list[str]:
    if n is None:
        return ["8 native FMUs: not measured (no C compiler)"]
    lines = [
        f"8 native: {n.fmu}",
        f"{'8 native floor (3 in, 9 out), per step':<48} {n.floor_us_per_step.text():>30}",
        f"{'8 HHA_native alone, per step':<48} {n.fmu_us_per_step.text():>30}",
        f"{'8 native floor, one fmi2DoStep (ctypes)':<48} {n.floor_dostep_us.text():>30}",
        f"{'8 HHA_native, one fmi2DoStep (ctypes)':<48} {n.dostep_us.text():>30}",
    ]
    for name, t in n.loop_us_per_step.items():
        lines.append(f"{'8 full loop via HHA_native, ' + name + ', per step':<48} {t.text():>30}")
        lines.append(f"{'    real-time factor':<48} {f'{n.real_time_factor[name]:.1f}x RT':>30}")
    if n.controller_us_per_step is not None:
        lines.append(f"{'8 HHAController_native, one step (fmpy)':<48} "
                     f"{n.controller_us_per_step.text():>30}")  # fmt: skip
    for name, t in n.closed_loop_us_per_step.items():
        lines.append(f"{'8 native SSP loop, ' + name + ', per step':<48} {t.text():>30}")
        lines.append(f"{'    x native floor (paired)':<48} "
                     f"{n.closed_loop_over_floor[name]:>29.2f}x")  # fmt: skip
    return lines


def write_json(r: BenchReport, path: Path) -> Path:
    """Write ``r.to_json()`` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(r.to_json(), indent=2, allow_nan=True) + "\n")
    return path
