"""The co-simulation master: a controller against the HHA FMU through fmpy (FMI 2.0 CS).

:class:`CoSimulation` is an object that callers drive::

    with CoSimulation(fmu_path, controller, CosimConfig()) as sim:
        while sim.step():           # or sim.run(), sim.run(until=1.0)
            ...                     # sim.time, sim.last_row, sim.set_plant(...), ...
    result = sim.result()

Entering opens an :class:`~hha_experiments.fmu_session.FmuSession` (extract, instantiate;
or uses the ``session`` a caller passes, FMPy style), sets the start values and
initializes; leaving terminates, frees the instance and removes the extracted files, in
``finally`` (a session the caller passed in is terminated and reset, not freed, and
kept). Per communication step n, at ``t = t0 + n h`` (never accumulated),
:meth:`CoSimulation.step`:

1. reads ``q1..q3`` (m), ``dq1..dq3`` (m/s), ``D1..D3`` (N) from the FMU;
2. stops with a message if the state is not finite or a slip tube left its stroke;
3. computes the controller's :class:`hha_ctrl.controllers.ControlSignals` and records
   one row (:mod:`hha_experiments.results`);
4. at ``n = n_steps`` stops as completed; else sets ``tau1..tau3`` and does
   ``doStep(t, h)`` (a refused step stops the run with the FMU's log message);
5. calls the optional ``observer(n, t)`` (progress bars).

Divergence and refused steps are data: ``step()`` returns False, ``completed`` is False
and ``message`` says why; nothing raises for plant trouble. Between steps a caller may
:meth:`~CoSimulation.reset` (initial state, rows cleared, ``fmi2Reset``, the plant as last
set), :meth:`~CoSimulation.set_plant` (tunable parameters from the next step on) and
:meth:`~CoSimulation.set_controller` (same step; starts from the measured state).

Hot path: the value-reference and value arrays are ctypes arrays allocated once, and
fmpy's low-level ``fmi2GetReal`` / ``fmi2SetReal`` / ``fmi2DoStep`` are called with them
(not the convenience methods, which allocate per call); each row's 28 doubles are
packed (``struct.pack_into``) straight into a preallocated structured array (``time``
first); the stroke bounds, ``t0`` and ``h`` are read once, not per step. The controller
receives q and q' as tuples of Python floats read from the ctypes output array.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hha_ctrl.controllers import SlidingModeController, make_controller
from hha_experiments.fmu_session import WARNING, FmuCallError, FmuSession
from hha_experiments.results import RESULT_DTYPE, column, pack_row, write_csv
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, Vector3
from hha_plant.validators import ParameterError, finite_number, integer, outside_stroke, vector3
from hha_vocabulary import PAPER_STEP, PAPER_T_END, PLANT_TUNABLES

#: ``observer(n, t)``: called after step n (at time t, s) has been done.
StepObserver = Callable[[int, float], None]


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
        owner = "PlantSettings"
        if self.payload_mass is not None:
            finite_number(owner, "payload_mass", self.payload_mass, at_least=0.0)
        if self.mass_scale is not None:
            finite_number(owner, "mass_scale", self.mass_scale, above=0.0)
        if self.disturbance_gain is not None:
            finite_number(owner, "disturbance_gain", self.disturbance_gain, at_least=0.0)
        if self.substeps is not None:
            integer(owner, "substeps", self.substeps, at_least=1)

    def reals(self) -> dict[str, float]:
        """The Real parameters that are set (name -> value)."""
        return {n: float(getattr(self, n)) for n in PLANT_TUNABLES if getattr(self, n) is not None}


@dataclass(frozen=True)
class CosimConfig:
    """Scenario and step of one co-simulation; defaults: the paper's Section 4."""

    t_end: float = PAPER_T_END
    """End time, s (a multiple of ``step`` after ``t_start``; inf = until the caller stops)."""
    step: float = PAPER_STEP
    """Communication step = controller step h, s."""
    t_start: float = 0.0
    """Start time, s."""
    initial_position: Vector3 = PAPER_INITIAL_POSITION
    """q(t_start), m (paper: 0.22, 0.17, 0.10)."""
    initial_velocity: Vector3 = (0.0, 0.0, 0.0)
    """q'(t_start), m/s (paper: at rest)."""
    plant: PlantSettings = field(default_factory=PlantSettings)
    """The plant's uncertainty settings (payload, mass scale, disturbance gain)."""
    record: bool = True
    """Keep every step's row (False: only the latest, for endless driven runs)."""

    def __post_init__(self) -> None:
        h = finite_number("CosimConfig", "step", self.step, above=0.0, unit="s")
        t0 = finite_number("CosimConfig", "t_start", self.t_start, unit="(s)")
        t1 = self.t_end
        if not (isinstance(t1, int | float) and t1 > t0) or math.isnan(t1):
            raise ParameterError(
                "t_end", f"CosimConfig.t_end must be > t_start = {t0} s, got {t1!r}"
            )
        if math.isfinite(t1):
            n = round((t1 - t0) / h)
            if n < 1 or abs(t0 + n * h - t1) > 1e-9 * max(1.0, abs(t1)):
                raise ParameterError(
                    "t_end",
                    f"CosimConfig: t_end - t_start = {t1 - t0:g} s must be a positive multiple "
                    f"of step = {h:g} s",
                )
        for name in ("initial_position", "initial_velocity"):
            value = getattr(self, name)
            try:
                vector3("CosimConfig", name, value)
            except ParameterError as exc:  # one line for the vector, not its entry
                raise ParameterError(
                    name, f"CosimConfig.{name} must be 3 finite numbers, got {value!r}"
                ) from exc

    @property
    def n_steps(self) -> int | None:
        """Number of communication steps, or None for an endless run."""
        if not math.isfinite(self.t_end):
            return None
        return round((self.t_end - self.t_start) / self.step)


@dataclass(frozen=True)
class CosimResult:
    """Outcome of a co-simulation."""

    data: np.ndarray
    """Structured array, dtype ``RESULT_DTYPE``, one row per step, ``time`` first."""
    completed: bool
    """True if the run reached t_end."""
    message: str
    """Why the run ended (or "completed")."""
    controller: str
    """Name of the (last) controller."""
    config: CosimConfig
    """The scenario that was run."""

    def to_csv(self, path: Path | str) -> Path:
        """Write ``data`` with :func:`hha_experiments.results.write_csv`."""
        return write_csv(self.data, path)

    def column(self, prefix: str) -> np.ndarray:
        """The three joint columns ``prefix1..3`` as an (n, 3) float array."""
        return column(self.data, prefix)


def stroke_model(controller: SlidingModeController) -> ArmParams:
    """Whose strokes bound the HHA FMU's state: the controller's arm model, or the
    default arm's when the controller believes another model (e.g. a mass-damper)."""
    nominal = controller.nominal
    return nominal if isinstance(nominal, ArmParams) else ArmParams()


def stroke_bounds(p: ArmParams) -> tuple[float, float, float, float, float, float]:
    """(lo1, hi1, lo2, hi2, lo3, hi3) of ``p``'s strokes, m: read once per controller,
    not per step."""
    (lo1, hi1), (lo2, hi2), (lo3, hi3) = p.stroke_ranges
    return (lo1, hi1, lo2, hi2, lo3, hi3)


def state_ok(q: Vector3, dq: Vector3, b: tuple[float, ...]) -> bool:
    """True if q is inside the strokes ``b`` (:func:`stroke_bounds`) and dq is finite:
    the usual case in six comparisons (a nan q fails its own)."""
    isfinite = math.isfinite
    return (b[0] <= q[0] <= b[1] and b[2] <= q[1] <= b[3] and b[4] <= q[2] <= b[5]
            and isfinite(dq[0]) and isfinite(dq[1]) and isfinite(dq[2]))  # fmt: skip


def check_state(t: float, q: Vector3, dq: Vector3, p: ArmParams) -> str | None:
    """Why the state cannot go on (not finite, out of a stroke), or None: the words for a
    state that :func:`state_ok`, the per-step test, refused."""
    if not all(math.isfinite(x) for x in (*q, *dq)):
        return f"plant state is not finite at t = {t:.6f} s: q = {q} m, dq = {dq} m/s"
    joint = outside_stroke(q, p.stroke_ranges)
    if joint is not None:
        lo, hi = p.stroke_ranges[joint]
        return (
            f"q{joint + 1} = {q[joint]:.6f} m left the stroke range [{lo}, {hi}] m of slip "
            f"tube S{joint + 1} at t = {t:.6f} s"
        )
    return None


class _Fmu:
    """The fmpy side of a run: a :class:`~hha_experiments.fmu_session.FmuSession` (its own
    or a caller's), the value references and ctypes arrays of the hot path."""

    def __init__(self, fmu_path: Path, session: FmuSession | None) -> None:
        if session is None and not fmu_path.is_file():
            raise ParameterError("fmu_path", f"no FMU file at {fmu_path}")
        self.path, self.given, self.session = fmu_path, session, session
        if session is not None:
            self._check(session)

    def _check(self, session: FmuSession) -> None:
        missing = session.missing(("tau1", "q1", "dq1", "D1", "q1_0", "dq1_0"))
        if missing:
            raise ParameterError(
                "fmu_path", f"{self.path} is not the HHA FMU: no variable(s) {missing}"
            )

    def _arrays(self) -> None:
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        vr = self.session.vr
        out = [vr[f"{p}{i}"] for p in ("q", "dq", "D") for i in (1, 2, 3)]
        tau = [vr[f"tau{i}"] for i in (1, 2, 3)]
        self.vr_out = (fmi2ValueReference * len(out))(*out)
        self.out = (fmi2Real * len(out))()
        self.vr_tau = (fmi2ValueReference * len(tau))(*tau)
        self.tau = (fmi2Real * len(tau))()

    def open(self) -> None:
        """Open a session of our own (unless one was given); the hot path's handles."""
        from fmpy.fmi1 import FMICallException

        if self.session is None:
            self.session = FmuSession(self.path)
            try:
                self._check(self.session)
            except BaseException:
                self.session.close()
                raise
        else:
            self.session.records.clear()  # this run's messages only
            self.session.runs += 1
        self._arrays()
        self.call_error = FMICallException
        s = self.session.slave
        self.component = s.component
        self.get_real, self.set_real, self.do_step = s.fmi2GetReal, s.fmi2SetReal, s.fmi2DoStep

    @property
    def log(self) -> list[str]:
        """The FMU's warning-or-worse messages of this run."""
        return [r.message for r in self.session.records if r.status >= WARNING]

    def initialize(self, config: CosimConfig, plant: PlantSettings) -> None:
        """Start values, initialization mode and out of it (ValueError if refused)."""
        values: dict[str, float | int] = {
            **{f"q{i}_0": float(config.initial_position[i - 1]) for i in (1, 2, 3)},
            **{f"dq{i}_0": float(config.initial_velocity[i - 1]) for i in (1, 2, 3)},
            **plant.reals(),
        }
        if plant.substeps is not None:
            values["substeps"] = plant.substeps
        try:
            self.session.initialize(config.t_start, values)
        except FmuCallError as exc:
            raise ParameterError(
                "plant", f"the FMU refused the start values: {exc}; {' '.join(self.log)}"
            ) from exc

    def set_plant(self, plant: PlantSettings) -> None:
        """The tunable plant parameters that are set, from the next step on."""
        self.session.set(plant.reals())

    def read(self) -> None:
        """Outputs q, dq, D into ``self.out`` (one low-level call, no allocation)."""
        self.get_real(self.component, self.vr_out, len(self.vr_out), self.out)

    def reset(self) -> None:
        self.session.reset()

    def close(self) -> None:
        """Our own session: terminate, free, remove its files; a given one: terminate and
        reset it (back to instantiated for the caller's next run)."""
        session = self.session
        if session is None:
            return
        if session is not self.given:
            self.session = None
            session.close()
            return
        with contextlib.suppress(Exception):  # already failing: reset anyway
            session.terminate()
        session.reset()


class CoSimulation:
    """A driven co-simulation of ``controller`` against the HHA FMU (module docstring)."""

    def __init__(
        self,
        fmu_path: Path | str,
        controller: SlidingModeController,
        config: CosimConfig | None = None,
        *,
        session: FmuSession | None = None,
        observer: StepObserver | None = None,
    ) -> None:
        """fmu_path: the HHA FMU file (see :func:`fmu.select.resolve_fmu`); controller:
        built with the config's step; config: scenario (paper's by default); session: an
        open, not yet initialized :class:`~hha_experiments.fmu_session.FmuSession` of that
        FMU to use (terminated and reset, not freed, on close: a sweep worker opens one for
        all its cases); observer: ``observer(n, t)`` after every step."""
        self.config = cfg = config or CosimConfig()
        self._check_step(controller)
        self.controller = controller
        self.observer = observer
        self._fmu = _Fmu(Path(fmu_path), session)
        self._plant = cfg.plant
        self._stroke = stroke_model(controller)
        self._n_steps = cfg.n_steps
        capacity = (self._n_steps + 1) if cfg.record and self._n_steps is not None else 1024
        self._rows = np.zeros(capacity if cfg.record else 1, dtype=RESULT_DTYPE)
        self._memory = memoryview(self._rows).cast("B")  # the rows' bytes, for pack_row
        self._t0, self._h = cfg.t_start, cfg.step
        self._bounds = stroke_bounds(self._stroke)
        self._count = 0
        self._open = False
        self.n = 0
        """Index of the next step (0 at the start and after a reset)."""
        self.completed = False
        """True once the run reached t_end."""
        self.message = ""
        """Why the run stopped ("completed", "diverged: ..."), empty while it can go on."""

    # -- lifecycle ---------------------------------------------------------------------
    def __enter__(self) -> CoSimulation:
        try:
            self._fmu.open()
            self._fmu.initialize(self.config, self._plant)
        except BaseException:
            self._fmu.close()
            raise
        self._open = True
        self._restart()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Terminate and free the FMU (idempotent)."""
        self._open = False
        self._fmu.close()

    def _restart(self) -> None:
        cfg = self.config
        self.controller.reset(tuple(cfg.initial_position), tuple(cfg.initial_velocity))
        self.n, self._count = 0, 0
        self.completed, self.message = False, ""

    def _check_step(self, controller: SlidingModeController) -> None:
        h = self.config.step
        if abs(controller.step_size - h) > 1e-12 * h:
            raise ParameterError(
                "controller",
                f"controller step {controller.step_size:g} s differs from the communication "
                f"step {h:g} s; build the controller with step={h:g}",
            )

    # -- state -------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Time of the next step, t0 + n h, s."""
        return self.config.t_start + self.n * self.config.step

    @property
    def finished(self) -> bool:
        """True once the run completed or stopped (until a reset)."""
        return bool(self.message)

    @property
    def plant(self) -> PlantSettings:
        """The plant settings in force."""
        return self._plant

    @property
    def data(self) -> np.ndarray:
        """The recorded rows (a view; only the latest when ``record`` is False)."""
        if not self.config.record:
            return self._rows[: min(self._count, 1)]
        return self._rows[: self._count]

    @property
    def last_row(self) -> np.void | None:
        """The latest recorded row (a view), or None before the first step."""
        if self._count == 0:
            return None
        return self._rows[(self._count - 1) if self.config.record else 0]

    def result(self) -> CosimResult:
        """The run so far as a :class:`CosimResult` (rows copied)."""
        return CosimResult(
            self.data.copy(), self.completed, self.message or "running", self.controller.name,
            self.config,
        )  # fmt: skip

    # -- driving -----------------------------------------------------------------------
    def step(self) -> bool:
        """Do one communication step; False when the run is over (see ``message``).

        The hot path allocates nothing but the values themselves: the FMU's outputs land
        in the ctypes array ``out`` (fmpy's low-level ``fmi2GetReal``), q and q' go to the
        controller as tuples of Python floats read from it, the row is packed into the
        preallocated array, the thrust goes through the ctypes array ``tau``.
        """
        if self.message or not self._open:
            return False
        n, o = self.n, self._fmu.out
        t = self._t0 + n * self._h
        self._fmu.read()
        q, dq = (o[0], o[1], o[2]), (o[3], o[4], o[5])
        if not state_ok(q, dq, self._bounds):
            problem = check_state(t, q, dq, self._stroke)
            if problem is not None:
                return self._stop(f"diverged: {problem}")
        signals = self.controller.step(t, q, dq)
        tau = signals.thrust
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1]) and math.isfinite(tau[2])):
            return self._stop(
                f"diverged: the {self.controller.name} controller's thrust is {tau} N "
                f"at t = {t:.6f} s"
            )
        self._record(t, q, dq, signals)
        if n == self._n_steps:
            self.completed = True
            return self._stop("completed")
        if not self._advance(t, q, dq, tau):
            return False
        self.n = n + 1
        if self.observer is not None:
            self.observer(n, t)
        return True

    def _record(self, t: float, q: Vector3, dq: Vector3, s: Any) -> None:
        """Row ``t``, q, dq (read from the FMU's ``out`` by :meth:`step`), the signals, D,
        into the next slot (in the order of :data:`~hha_experiments.results.COLUMNS`)."""
        k = self._count if self.config.record else 0
        if k == len(self._rows):
            self._grow()
        pack_row(self._memory, k, t, q, dq, s.desired, s.error, s.thrust, s.surface,
                 s.disturbance_estimate, self._fmu.out[6:], s.switching_gain)  # fmt: skip
        self._count += 1

    def _grow(self) -> None:
        rows = np.zeros(2 * len(self._rows), dtype=RESULT_DTYPE)
        rows[: len(self._rows)] = self._rows
        self._rows, self._memory = rows, memoryview(rows).cast("B")

    def _advance(self, t: float, q: Vector3, dq: Vector3, tau: Vector3) -> bool:
        fmu = self._fmu
        buf = fmu.tau
        buf[0], buf[1], buf[2] = tau
        try:
            fmu.set_real(fmu.component, fmu.vr_tau, len(buf), buf)
            fmu.do_step(fmu.component, t, self._h, 1)
        except fmu.call_error as exc:
            detail = " ".join(m for m in fmu.log[-3:] if m) or str(exc)
            return self._stop(
                f"diverged: the FMU refused the step at t = {t:.6f} s ({detail}); last "
                f"state q = {tuple(round(x, 6) for x in q)} m, dq = "
                f"{tuple(round(x, 6) for x in dq)} m/s, thrust "
                f"{tuple(round(x, 3) for x in tau)} N"
            )
        return True

    def _stop(self, message: str) -> bool:
        self.message = message
        return False

    def run(self, until: float | None = None) -> CosimResult:
        """Step until t_end (or until the next step's time reaches ``until``, s, or the run
        stops); returns :meth:`result`. An endless run needs ``until``."""
        if until is None and self._n_steps is None:
            raise ParameterError("until", "an endless run (t_end = inf) needs run(until=...)")
        step = self.step
        if until is None:
            while step():
                pass
        else:
            last = round((until - self.config.t_start) / self.config.step)
            while self.n < last and step():
                pass
        return self.result()

    def stop(self, message: str) -> None:
        """End the run here with ``message`` (completed stays False)."""
        self.message = message

    def reset(self) -> None:
        """Back to the initial state (fmi2Reset), rows cleared, the plant as last set."""
        self._fmu.reset()
        self._fmu.initialize(self.config, self._plant)
        self._restart()

    def set_plant(self, plant: PlantSettings) -> None:
        """Tunable plant parameters from the next step on (``substeps`` is fixed at start)."""
        if plant.substeps is not None and plant.substeps != self._plant.substeps:
            raise ParameterError("substeps", "substeps is fixed after initialization; reset")
        self._fmu.set_plant(plant)
        changed = {k: v for k, v in dataclasses.asdict(plant).items() if v is not None}
        self._plant = dataclasses.replace(self._plant, **changed)

    def set_controller(self, controller: SlidingModeController) -> None:
        """Use ``controller`` from the next step on, started at the measured state."""
        self._check_step(controller)
        self._fmu.read()
        o = self._fmu.out
        controller.reset((o[0], o[1], o[2]), (o[3], o[4], o[5]))
        self.controller = controller
        self._stroke = stroke_model(controller)
        self._bounds = stroke_bounds(self._stroke)


def run_cosimulation(
    fmu_path: Path | str,
    controller: SlidingModeController,
    config: CosimConfig | None = None,
    observer: StepObserver | None = None,
) -> CosimResult:
    """Run ``controller`` against the FMU at ``fmu_path`` to t_end; SI units."""
    with CoSimulation(fmu_path, controller, config, observer=observer) as sim:
        return sim.run()


def simulate(
    name: str,
    fmu_path: Path | str,
    config: CosimConfig | None = None,
    observer: StepObserver | None = None,
) -> CosimResult:
    """Co-simulate the controller ``name`` with the paper's gains on ``config``'s scenario."""
    cfg = config or CosimConfig()
    return run_cosimulation(fmu_path, make_controller(name, step=cfg.step), cfg, observer)
