"""Co-simulation of a controller with the HHA FMU through fmpy (FMI 2.0 co-simulation).

One function owns the FMU lifecycle: :func:`run_cosimulation` extracts the FMU,
instantiates an ``fmpy.fmi2.FMU2Slave``, sets the start values, initializes, runs the
loop and in a ``finally`` terminates (when initialized), frees the instance and removes
the extracted files. Per communication step n, at ``t = t0 + n h`` (never accumulated):

1. read ``q1..q3`` (m), ``dq1..dq3`` (m/s), ``D1..D3`` (N) from the FMU;
2. stop with a message if the state is not finite or a slip tube left its stroke;
3. ``tau = controller.step(t, q, dq)`` (N) and record one row;
4. set ``tau1..tau3``, ``doStep(t, h)`` (a refused step stops the run with the FMU's
   log message);
5. call ``hook(record)`` if given; its :class:`StepCommand` may stop, reset, swap the
   controller or change the plant's tunable parameters from the next step on.

The result is a :class:`CosimResult` whose ``data`` is a structured numpy array with
``time`` first and the columns of :data:`COLUMNS` (usable by ``fmpy.util.plot_result``
and written by :meth:`CosimResult.to_csv`). A run that stops early (divergence,
refused step, hook STOP) returns the rows up to that point, ``completed=False`` and the
reason in ``message``; it never raises for plant trouble.

API for a step-wise driver (e.g. a dashboard running this in a background thread): pass
``hook``. It is called in the simulation thread after every step with a
:class:`StepRecord`; it may block (pause), return ``None`` (continue: one more step,
which is single-stepping when the caller blocks again in the next call), or a
:class:`StepCommand` with ``action`` ``STOP`` / ``RESET`` (back to the initial state,
recorded rows cleared, FMU reset through ``fmi2Reset``, the plant settings kept as the
hook last set them), a new ``controller`` (same step; it continues from the measured
state: :meth:`SlidingModeController.reset`) and/or
new ``plant`` settings. With ``t_end = inf`` the run lasts until the hook says STOP; set
``CosimConfig.record = False`` then, so rows are not kept.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hha_ctrl.controllers import ControlSignals, SlidingModeController, make_controller
from hha_ctrl.trajectory import Vector3
from hha_plant import PAPER_INITIAL_POSITION, ArmParams

#: Result columns, in order (``time`` first); the CSV header uses these names.
COLUMNS: tuple[str, ...] = (
    "time",
    *(f"q{i}" for i in (1, 2, 3)),
    *(f"dq{i}" for i in (1, 2, 3)),
    *(f"qd{i}" for i in (1, 2, 3)),
    *(f"e{i}" for i in (1, 2, 3)),
    *(f"tau{i}" for i in (1, 2, 3)),
    *(f"S{i}" for i in (1, 2, 3)),
    *(f"z3{i}" for i in (1, 2, 3)),
    *(f"D{i}" for i in (1, 2, 3)),
    *(f"lambda{i}" for i in (1, 2, 3)),
)
#: Units of :data:`COLUMNS` (z3 is the ESO's D estimate of eq. 11, an acceleration).
UNITS: dict[str, str] = {
    "time": "s", "q": "m", "dq": "m/s", "qd": "m", "e": "m", "tau": "N", "S": "m/s",
    "z3": "m/s^2", "D": "N", "lambda": "m/s^2",
}  # fmt: skip
RESULT_DTYPE = np.dtype([(name, np.float64) for name in COLUMNS])


@dataclass(frozen=True)
class PlantSettings:
    """The FMU's plant parameters; None leaves the FMU's own start value."""

    payload_mass: float | None = None
    """Payload at the hand, kg (>= 0); None = the FMU's default."""
    mass_scale: float | None = None
    """Scale on structural masses, 1 (> 0); None = the FMU's default (1 = nominal)."""
    disturbance_gain: float | None = None
    """Gain on the eq. (20) disturbance, 1 (>= 0); None = the FMU's default (1 = paper)."""
    substeps: int | None = None
    """RK4 steps per communication step (integer >= 1); None = the FMU's default."""

    def __post_init__(self) -> None:
        for name, low, strict in (
            ("payload_mass", 0.0, False),
            ("mass_scale", 0.0, True),
            ("disturbance_gain", 0.0, False),
        ):
            v = getattr(self, name)
            if v is None:
                continue
            finite = isinstance(v, int | float) and math.isfinite(v)
            if not (finite and (v > low if strict else v >= low)):
                raise ValueError(
                    f"PlantSettings.{name} must be a finite number {'>' if strict else '>='} "
                    f"{low:g}, got {v!r}"
                )
        if self.substeps is not None and not (
            isinstance(self.substeps, int) and self.substeps >= 1
        ):
            raise ValueError(
                f"PlantSettings.substeps must be an integer >= 1, got {self.substeps!r}"
            )

    def reals(self) -> dict[str, float]:
        """The Real parameters that are set (name -> value)."""
        return {
            name: float(getattr(self, name))
            for name in ("payload_mass", "mass_scale", "disturbance_gain")
            if getattr(self, name) is not None
        }


@dataclass(frozen=True)
class CosimConfig:
    """Scenario and step of one co-simulation; defaults: the paper's Section 4."""

    t_end: float = 4.0
    """End time, s (a multiple of ``step`` after ``t_start``; inf = until the hook stops)."""
    step: float = 1e-3
    """Communication step = controller step h, s."""
    t_start: float = 0.0
    """Start time, s."""
    initial_position: Vector3 = PAPER_INITIAL_POSITION
    """q(t_start), m (paper: 0.22, 0.17, 0.10)."""
    initial_velocity: Vector3 = (0.0, 0.0, 0.0)
    """q'(t_start), m/s (paper: at rest)."""
    plant: PlantSettings = field(default_factory=PlantSettings)
    """The plant's uncertainty settings (payload, mass scale, disturbance gain)."""
    fmu_path: Path | None = None
    """The FMU; None = ``fmu.build.ensure_fmu()`` (builds build/HHA.fmu if needed)."""
    record: bool = True
    """Keep every step's row in the result (False for endless hook-driven runs)."""

    def __post_init__(self) -> None:
        h, t0, t1 = self.step, self.t_start, self.t_end
        if not (isinstance(h, int | float) and math.isfinite(h) and h > 0):
            raise ValueError(f"CosimConfig.step must be a finite number > 0 s, got {h!r}")
        if not (isinstance(t0, int | float) and math.isfinite(t0)):
            raise ValueError(f"CosimConfig.t_start must be a finite number (s), got {t0!r}")
        if not (isinstance(t1, int | float) and t1 > t0) or math.isnan(t1):
            raise ValueError(f"CosimConfig.t_end must be > t_start = {t0} s, got {t1!r}")
        if math.isfinite(t1):
            n = round((t1 - t0) / h)
            if n < 1 or abs(t0 + n * h - t1) > 1e-9 * max(1.0, abs(t1)):
                raise ValueError(
                    f"CosimConfig: t_end - t_start = {t1 - t0:g} s must be a positive multiple "
                    f"of step = {h:g} s"
                )
        for name in ("initial_position", "initial_velocity"):
            v = getattr(self, name)
            if len(v) != 3 or not all(isinstance(x, int | float) and math.isfinite(x) for x in v):
                raise ValueError(f"CosimConfig.{name} must be 3 finite numbers, got {v!r}")

    @property
    def n_steps(self) -> int | None:
        """Number of communication steps, or None for an endless run."""
        if not math.isfinite(self.t_end):
            return None
        return round((self.t_end - self.t_start) / self.step)


class StepRecord(NamedTuple):
    """One communication step, as seen by the hook."""

    n: int
    """Step index since the start (or the last reset)."""
    time: float
    """t = t_start + n h, s."""
    q: Vector3
    """Measured positions, m."""
    dq: Vector3
    """Measured velocities, m/s."""
    disturbance: Vector3
    """The plant's true eq. (20) disturbance D at (q, dq), N."""
    signals: ControlSignals
    """The controller's signals of this step (tau, S, z3, lambda, ...)."""
    controller: str
    """Name of the controller that computed tau."""


class Action(Enum):
    """What the hook asks the loop to do next."""

    CONTINUE = "continue"
    RESET = "reset"
    STOP = "stop"


@dataclass(frozen=True)
class StepCommand:
    """A hook's answer; fields left None change nothing."""

    action: Action = Action.CONTINUE
    """CONTINUE, RESET (initial state, rows cleared) or STOP."""
    controller: SlidingModeController | None = None
    """Use this controller from the next step on (must have the run's step)."""
    plant: PlantSettings | None = None
    """New tunable plant parameters from the next step on (substeps is fixed: ignored)."""


StepHook = Callable[[StepRecord], StepCommand | None]


@dataclass(frozen=True)
class CosimResult:
    """Outcome of :func:`run_cosimulation`."""

    data: np.ndarray
    """Structured array, dtype :data:`RESULT_DTYPE`, one row per step, ``time`` first."""
    completed: bool
    """True if the run reached t_end."""
    message: str
    """Why the run ended (or "completed")."""
    controller: str
    """Name of the (last) controller."""
    config: CosimConfig
    """The scenario that was run."""

    def to_csv(self, path: Path | str) -> Path:
        """Write ``data`` as CSV with a header row of :data:`COLUMNS`; returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        table = np.column_stack([self.data[name] for name in COLUMNS]) if len(self.data) else (
            np.empty((0, len(COLUMNS)))
        )
        np.savetxt(path, table, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.12g")
        return path

    def column(self, prefix: str) -> np.ndarray:
        """The three joint columns ``prefix1..3`` as an (n, 3) float array."""
        return np.column_stack([self.data[f"{prefix}{i}"] for i in (1, 2, 3)])


def read_csv(path: Path | str) -> np.ndarray:
    """Read a CSV written by :meth:`CosimResult.to_csv` back into a structured array."""
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    data = np.zeros(len(table), dtype=RESULT_DTYPE)
    for k, name in enumerate(COLUMNS):
        data[name] = table[:, k]
    return data


def _row(t: float, q: Vector3, dq: Vector3, d: Vector3, s: ControlSignals) -> tuple[float, ...]:
    return (t, *q, *dq, *s.qd, *s.e, *s.tau, *s.s, *s.z3, *d, *s.lam)


def _check_state(t: float, q: Vector3, dq: Vector3, p: ArmParams) -> str | None:
    if not all(math.isfinite(x) for x in (*q, *dq)):
        return f"plant state is not finite at t = {t:.6f} s: q = {q} m, dq = {dq} m/s"
    for joint, (lo, hi) in enumerate(p.stroke_ranges):
        if not (lo <= q[joint] <= hi):
            return (
                f"q{joint + 1} = {q[joint]:.6f} m left the stroke range [{lo}, {hi}] m of slip "
                f"tube S{joint + 1} at t = {t:.6f} s"
            )
    return None


def run_cosimulation(
    controller: SlidingModeController,
    config: CosimConfig | None = None,
    hook: StepHook | None = None,
) -> CosimResult:
    """Run ``controller`` against the HHA FMU (see the module docstring); SI units."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    cfg = config or CosimConfig()
    if abs(controller.step_size - cfg.step) > 1e-12 * cfg.step:
        raise ValueError(
            f"controller step {controller.step_size:g} s differs from the communication step "
            f"{cfg.step:g} s; build the controller with step={cfg.step:g}"
        )
    if cfg.n_steps is None and hook is None:
        raise ValueError("CosimConfig.t_end = inf needs a hook that stops the run")
    if cfg.fmu_path is None:
        from fmu.build import ensure_fmu

        fmu_path = Path(ensure_fmu())
    else:
        fmu_path = Path(cfg.fmu_path)
        if not fmu_path.is_file():
            raise ValueError(f"CosimConfig.fmu_path: no FMU file at {fmu_path}")
    stroke = controller.nominal
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    missing = [n for n in ("tau1", "q1", "dq1", "D1", "q1_0", "dq1_0") if n not in vr]
    if missing:
        raise ValueError(f"{fmu_path} is not the HHA FMU: no variable(s) {missing}")
    vr_out = [vr[f"{p}{i}"] for p in ("q", "dq", "D") for i in (1, 2, 3)]
    vr_tau = [vr[f"tau{i}"] for i in (1, 2, 3)]

    log: list[str] = []

    def _logger(_env, _name, status, _category, message) -> None:
        log.append(message.decode("utf-8", "replace") if message else "")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(_logger)
    from fmpy.fmi2 import defaultCallbacks

    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    try:
        from ctypes import byref

        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(callbacks))
    except Exception:
        pass

    unzipdir = extract(str(fmu_path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="hha",
    )
    rows: list[tuple[float, ...]] = []
    message = "completed"
    completed = False
    instantiated = initialized = False
    h, t0, n_steps = cfg.step, cfg.t_start, cfg.n_steps
    plant_now = cfg.plant  # tunable plant settings in force (the hook may change them)

    def _initialize(plant: PlantSettings) -> None:
        fmu.setupExperiment(startTime=t0)
        fmu.setReal([vr[f"q{i}_0"] for i in (1, 2, 3)], list(cfg.initial_position))
        fmu.setReal([vr[f"dq{i}_0"] for i in (1, 2, 3)], list(cfg.initial_velocity))
        _set_plant(plant, initial=True)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()

    def _set_plant(plant: PlantSettings, initial: bool) -> None:
        reals = plant.reals()
        if reals:
            fmu.setReal([vr[k] for k in reals], list(reals.values()))
        if initial and plant.substeps is not None:
            fmu.setInteger([vr["substeps"]], [plant.substeps])

    try:
        fmu.instantiate(callbacks=callbacks, loggingOn=True)  # else the FMU drops its messages
        instantiated = True
        try:
            _initialize(cfg.plant)
        except FMICallException as exc:
            raise ValueError(f"the FMU refused the start values: {exc}; {' '.join(log)}") from exc
        initialized = True
        controller.reset(tuple(cfg.initial_position), tuple(cfg.initial_velocity))
        n = 0
        while True:
            t = t0 + n * h
            out = fmu.getReal(vr_out)
            q, dq, d = tuple(out[0:3]), tuple(out[3:6]), tuple(out[6:9])
            problem = _check_state(t, q, dq, stroke)  # type: ignore[arg-type]
            if problem is not None:
                message = f"diverged: {problem}"
                break
            tau = controller.step(t, q, dq)  # type: ignore[arg-type]
            signals = controller.signals
            if not all(math.isfinite(x) for x in tau):
                message = (
                    f"diverged: the {controller.name} controller's thrust is {tau} N "
                    f"at t = {t:.6f} s"
                )
                break
            if cfg.record:
                rows.append(_row(t, q, dq, d, signals))  # type: ignore[arg-type]
            if n_steps is not None and n >= n_steps:
                completed = True
                break
            fmu.setReal(vr_tau, list(tau))
            try:
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            except FMICallException as exc:
                detail = " ".join(m for m in log[-3:] if m) or str(exc)
                message = (
                    f"diverged: the FMU refused the step at t = {t:.6f} s ({detail}); last "
                    f"state q = {tuple(round(x, 6) for x in q)} m, dq = "
                    f"{tuple(round(x, 6) for x in dq)} m/s, thrust "
                    f"{tuple(round(x, 3) for x in tau)} N"
                )
                break
            n += 1
            if hook is None:
                continue
            command = hook(StepRecord(n - 1, t, q, dq, d, signals, controller.name))  # type: ignore[arg-type]
            if command is None:
                continue
            if command.controller is not None:
                new = command.controller
                if abs(new.step_size - h) > 1e-12 * h:
                    message = f"stopped: a new controller's step {new.step_size:g} s is not {h:g} s"
                    break
                nxt = fmu.getReal(vr_out)
                new.reset(tuple(nxt[0:3]), tuple(nxt[3:6]))
                controller = new
            if command.plant is not None:
                _set_plant(command.plant, initial=False)
                plant_now = dataclasses.replace(
                    plant_now,
                    **{k: v for k, v in dataclasses.asdict(command.plant).items()
                       if v is not None and k != "substeps"},
                )  # fmt: skip
            if command.action is Action.STOP:
                message = f"stopped by the hook at t = {t0 + n * h:.6f} s"
                break
            if command.action is Action.RESET:
                fmu.reset()
                initialized = False
                _initialize(plant_now)  # the plant as the hook last set it
                initialized = True
                controller.reset(tuple(cfg.initial_position), tuple(cfg.initial_velocity))
                rows.clear()
                n = 0
        if initialized:
            fmu.terminate()
            initialized = False
    finally:
        if initialized:
            with contextlib.suppress(Exception):  # already failing: free the instance anyway
                fmu.terminate()
        if instantiated:
            fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    data = np.array(rows, dtype=RESULT_DTYPE) if rows else np.zeros(0, dtype=RESULT_DTYPE)
    return CosimResult(data, completed, message, controller.name, cfg)


def simulate(
    name: str, config: CosimConfig | None = None, hook: StepHook | None = None
) -> CosimResult:
    """Co-simulate the controller ``name`` with the paper's gains on ``config``'s scenario."""
    cfg = config or CosimConfig()
    return run_cosimulation(make_controller(name, step=cfg.step), cfg, hook)
