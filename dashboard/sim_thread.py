"""The co-simulation in a background thread, paced to (a multiple of) real time.

:class:`SimulationThread` drives an endless :class:`hha_experiments.cosim.CoSimulation`
(``t_end = inf``, ``record = False``) itself, one ``sim.step()`` at a time; after every
communication step it:

1. appends the step's row (``sim.last_row``, columns of
   ``hha_experiments.results.COLUMNS``) to a bounded :class:`History` ring that the
   GUI reads for drawing, plots and CSV export;
2. ends the run on a reset or shutdown request (the ``with`` block closes the FMU);
3. waits while paused (single-step requests let steps through one by one);
4. applies changed settings, at most once per ``apply_interval`` (a controller rebuild
   validates the gains and costs milliseconds; a slider drag must not trigger one per
   step): a new controller through ``sim.set_controller``, plant parameters through
   ``sim.set_plant``. Settings the library refuses (``ValueError``, e.g. an observer
   unstable at the step) are not applied; the run continues with what it had and the
   status says why;
5. sleeps so that simulated time advances at ``speed`` simulated s per wall-clock s
   (:class:`Pacer`).

A run that diverges (``sim.step()`` returns False with the reason in ``sim.message``)
or raises leaves the thread alive: the status becomes STOPPED with the message and the
thread waits for a reset, which starts a fresh run from the initial state with the
settings of that moment (a new FMU instance, so the plant starts with the current
payload and disturbance gain).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dashboard.settings import (
    DashboardSettings,
    RunState,
    SettingsStore,
    build_controller,
    plant_settings,
    run_settings,
)
from hha_ctrl.controllers import SlidingModeController
from hha_experiments.cosim import CoSimulation, PlantSettings
from hha_experiments.results import COLUMNS, RESULT_DTYPE


@dataclass(frozen=True)
class SimulationConfig:
    """Fixed settings of the background simulation (chosen at start)."""

    step: float = 1e-3
    """Communication step = controller step h, s."""
    history: float = 60.0
    """Length of the kept full-rate history (plots, metrics, CSV export), simulated s."""
    apply_interval: float = 0.25
    """Shortest wall-clock time between two applications of changed settings, s."""
    status_interval: float = 0.05
    """Wall-clock time between status updates (time, real-time factor), s."""
    max_lag: float = 0.25
    """Pacing: when the run falls this far behind (wall s), it re-anchors instead of
    racing to catch up."""
    fmu_path: Path | None = None
    """The FMU file (``hha dashboard`` resolves it with ``fmu.select.resolve_fmu``);
    None: runs cannot start (the status says so)."""

    def __post_init__(self) -> None:
        for name in ("step", "history", "apply_interval", "status_interval", "max_lag"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SimulationConfig.{name} must be a finite number > 0, got {v!r}")
        if self.history < 10 * self.step:
            raise ValueError(
                f"SimulationConfig.history must hold at least 10 steps ({10 * self.step:g} s), "
                f"got {self.history!r}"
            )

    @property
    def capacity(self) -> int:
        """Rows kept in the history ring."""
        return round(self.history / self.step)


class Pacer:
    """How long to wait so that simulated time runs at ``speed`` x wall-clock time.

    Anchored at the first call (and again after :meth:`reanchor`, a speed change, or
    falling more than ``max_lag`` wall s behind): a step ending at simulated time
    ``t`` is due at ``wall0 + (t - t0) / speed``.
    """

    def __init__(self, max_lag: float = 0.25) -> None:
        """max_lag: s of wall-clock lag after which the schedule restarts."""
        self.max_lag = max_lag
        self._anchor: tuple[float, float, float] | None = None

    def reanchor(self) -> None:
        """Restart the schedule at the next call (after a pause, a reset, ...)."""
        self._anchor = None

    def delay(self, t_sim: float, speed: float, now: float) -> float:
        """Wall-clock seconds to wait before going on from simulated time ``t_sim`` (s)."""
        if speed == math.inf:
            self._anchor = None
            return 0.0
        if self._anchor is None or self._anchor[2] != speed:
            self._anchor = (t_sim, now, speed)
            return 0.0
        t0, wall0, _ = self._anchor
        wait = wall0 + (t_sim - t0) / speed - now
        if wait < -self.max_lag:
            self._anchor = (t_sim, now, speed)
            return 0.0
        return max(wait, 0.0)


class RateMeter:
    """Simulated s per wall-clock s over the last ``span`` wall s."""

    def __init__(self, span: float = 1.0) -> None:
        """span: averaging window, wall-clock s."""
        self.span = span
        self._samples: collections.deque[tuple[float, float]] = collections.deque()

    def clear(self) -> None:
        """Forget the samples (after a pause or reset)."""
        self._samples.clear()

    def add(self, now: float, t_sim: float) -> None:
        """Record simulated time ``t_sim`` (s) at wall-clock ``now`` (s)."""
        self._samples.append((now, t_sim))
        while len(self._samples) > 2 and now - self._samples[0][0] > self.span:
            self._samples.popleft()

    def rate(self) -> float:
        """The real-time factor, 1 (nan with fewer than two samples)."""
        if len(self._samples) < 2:
            return math.nan
        (w0, s0), (w1, s1) = self._samples[0], self._samples[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else math.nan


class History:
    """A thread-safe ring of the latest rows (``hha_experiments.results.RESULT_DTYPE``)."""

    def __init__(self, capacity: int) -> None:
        """capacity: rows kept (>= 2)."""
        if not (isinstance(capacity, int) and capacity >= 2):
            raise ValueError(f"History capacity must be an integer >= 2, got {capacity!r}")
        self._data = np.zeros(capacity, dtype=RESULT_DTYPE)
        self._count = 0
        self._lock = threading.Lock()

    @property
    def capacity(self) -> int:
        """Rows kept."""
        return len(self._data)

    @property
    def count(self) -> int:
        """Rows appended since the last clear (may exceed the capacity)."""
        return self._count

    def clear(self) -> None:
        """Drop all rows."""
        with self._lock:
            self._count = 0

    def append(self, row: tuple[float, ...] | np.void) -> None:
        """Add one row (values in the order of COLUMNS, or a row of RESULT_DTYPE)."""
        with self._lock:
            self._data[self._count % len(self._data)] = row
            self._count += 1

    def last(self, rows: int | None = None) -> np.ndarray:
        """A copy of the latest ``rows`` rows (all kept if None), oldest first."""
        with self._lock:
            n = min(self._count, len(self._data))
            if rows is not None:
                n = min(n, max(int(rows), 0))
            end = self._count % len(self._data)
            idx = (np.arange(end - n, end)) % len(self._data)
            return self._data[idx].copy()

    def latest(self) -> np.void | None:
        """A copy of the latest row, or None when empty."""
        with self._lock:
            if self._count == 0:
                return None
            return self._data[(self._count - 1) % len(self._data)].copy()


class SimulationThread(threading.Thread):
    """Runs the co-simulation against ``store``'s settings until shutdown (a daemon)."""

    def __init__(
        self,
        store: SettingsStore,
        config: SimulationConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """store: the settings and run requests; config: step, history, pacing."""
        super().__init__(name="hha-cosimulation", daemon=True)
        self.store = store
        self.config = config or SimulationConfig()
        self.history = History(self.config.capacity)
        self._clock = clock
        self._pacer = Pacer(self.config.max_lag)
        self._meter = RateMeter()
        self._run_id = 0
        self._processed_version = -1
        self._in_use: DashboardSettings | None = None
        self._last_apply = -math.inf
        self._last_status = -math.inf
        self._seen: tuple[int, DashboardSettings] | None = None

    # -- thread body -------------------------------------------------------------------
    def run(self) -> None:
        """Start runs until shutdown; never lets an exception end the thread."""
        while not self.store.shutdown_requested:
            try:
                message = self._one_run()
            except Exception as exc:  # the thread must survive anything a run does
                message = f"error: {type(exc).__name__}: {exc}"
            if message is None:
                continue  # reset or shutdown: start again / leave
            self.store.publish(state=RunState.STOPPED, message=message)
            while not self.store.shutdown_requested and not self.store.take_reset():
                self.store.wait_for_request(0.1)

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the thread to end and wait up to ``timeout`` s."""
        self.store.request_shutdown()
        if self.is_alive():
            self.join(timeout)

    def _one_run(self) -> str | None:
        """One co-simulation; returns why it stopped, or None on reset/shutdown."""
        self.store.take_reset()
        self.history.clear()
        self._pacer.reanchor()
        self._meter.clear()
        self._run_id += 1
        version, settings = self._seen = self.store.snapshot()
        self._processed_version = version
        self._last_apply = self._clock()
        controller, refused = self._build(settings)
        if controller is None or self.config.fmu_path is None:
            refused = refused or "no FMU given (SimulationConfig.fmu_path)"
            self.store.publish(
                state=RunState.STOPPED, refused=refused, run_id=self._run_id, time=0.0,
                applied_version=version, controller="", controller_config=None,
            )  # fmt: skip
            return f"cannot start: {refused}"
        self._in_use = settings
        plant = plant_settings(settings)
        self.store.publish(
            state=RunState.RUNNING, message="", refused="", time=0.0, run_id=self._run_id,
            controller=controller.name, controller_config=controller.config, plant=plant,
            applied_version=version, applied_time=0.0, real_time_factor=math.nan,
        )  # fmt: skip
        cfg = run_settings(settings, step=self.config.step).cosim_config(math.inf, record=False)
        with CoSimulation(self.config.fmu_path, controller, cfg) as sim:
            while sim.step():
                self.history.append(sim.last_row)  # type: ignore[arg-type]
                if not self._after_step(sim):
                    return None
        if self.store.shutdown_requested or self.store.take_reset():
            return None
        return sim.message

    def _build(self, settings: DashboardSettings) -> tuple[SlidingModeController | None, str]:
        """A controller for ``settings``, or (None, why the library refused it)."""
        return build_controller(settings, self.config.step)

    # -- per step ----------------------------------------------------------------------
    def _after_step(self, sim: CoSimulation) -> bool:
        """Everything between two steps; False to end the run (reset or shutdown)."""
        store = self.store
        now = self._clock()
        t_next = sim.time
        store.progress(t_next)
        if store.shutdown_requested or store.reset_requested:
            return False
        if store.paused:
            if not self._wait_paused(t_next):
                return False
            now = self._clock()
        if now - self._last_status >= self.config.status_interval:
            self._last_status = now
            self._meter.add(now, t_next - self.config.step)  # at this cadence: enough for it
            store.publish(
                state=RunState.PAUSED if store.paused else RunState.RUNNING,
                time=t_next, real_time_factor=self._meter.rate(),
            )  # fmt: skip
        version, settings = self._latest_settings()
        if version != self._processed_version and now - self._last_apply >= (
            self.config.apply_interval
        ):
            self._apply(sim, version, settings, t_next)
        self._pace(t_next, settings.speed, now)
        return True

    def _latest_settings(self) -> tuple[int, DashboardSettings]:
        """(version, settings) as of now: a new snapshot (a lock) only when the version,
        one attribute read, says the settings changed; not one per step."""
        seen = self._seen
        if seen is None or seen[0] != self.store.version:
            seen = self._seen = self.store.snapshot()
        return seen

    def _pace(self, t_next: float, speed: float, now: float) -> None:
        """Sleep until simulated time ``t_next`` (s) is due at ``speed``."""
        store = self.store
        wait = self._pacer.delay(t_next, speed, now)
        while wait > 0:
            time.sleep(min(wait, 0.02))
            if store.shutdown_requested or store.paused:
                break
            wait = self._pacer.delay(t_next, speed, self._clock())

    def _wait_paused(self, t_next: float) -> bool:
        """Block while paused; False on a reset or shutdown request."""
        self.store.publish(state=RunState.PAUSED, time=t_next)
        while not self.store.wait_for_run(0.1):
            if self.store.shutdown_requested or self.store.reset_requested:
                return False
        self._pacer.reanchor()
        self._meter.clear()
        return True

    def _apply(
        self, sim: CoSimulation, version: int, settings: DashboardSettings, t_next: float
    ) -> None:
        """Apply changed settings to ``sim`` from ``t_next`` (s) on, and say so."""
        self._processed_version = version
        in_use = self._in_use
        assert in_use is not None
        new_controller = None
        refused = ""
        if settings.control_fields() != in_use.control_fields():
            new_controller, refused = self._build(settings)
        plant: PlantSettings = plant_settings(settings)
        plant_changed = plant != plant_settings(in_use)
        # what is in use now: the new control settings if accepted, the plant always
        kept = in_use if new_controller is None else settings
        self._in_use = DashboardSettings(
            **{
                **{f: getattr(kept, f) for f in _CONTROL_FIELDS},
                **{f: getattr(settings, f) for f in _OTHER_FIELDS},
            }
        )
        changes: dict[str, object] = {
            "applied_version": version, "refused": refused, "applied_time": t_next,
            "time": t_next,
        }  # fmt: skip
        if new_controller is not None:
            sim.set_controller(new_controller)
            changes.update(controller=new_controller.name, controller_config=new_controller.config)
        if plant_changed:
            sim.set_plant(plant)
            changes["plant"] = plant
        self.store.publish(**changes)
        # the interval runs from the end of this application (not from the step, nor from
        # its start): two builds are then at least apply_interval apart, however long one
        # build or a descheduled thread takes
        self._last_apply = self._clock()


_CONTROL_FIELDS = (
    "controller", "surface_gain", "smc_switching_gain", "eso_switching_gain", "reaching_gain",
    "eso_bandwidth", "reading", "boundary_layer", "extra",
)  # fmt: skip
_OTHER_FIELDS = ("disturbance_gain", "payload_mass", "speed", "t_end")
assert set(_CONTROL_FIELDS + _OTHER_FIELDS) == set(DashboardSettings.__dataclass_fields__)
assert COLUMNS[0] == "time"
