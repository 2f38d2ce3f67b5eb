"""What the user set, as a frozen snapshot behind a lock, and what the run reports back.

The GUI writes only here (:class:`SettingsStore`); the simulation thread reads a
:class:`DashboardSettings` snapshot once per step (a version number compare, no copy)
and publishes a :class:`RunStatus`. The mapping from settings to the library's objects
(:func:`controller_config`, :func:`plant_settings`) goes through the library's one
override helper, :func:`hha_ctrl.config.apply_overrides` (names ``K1``, ``Lambda2``,
``eso_bandwidth3``, ...): every gain keeps the meaning and validation it has there.

Defaults are the library's (the paper's Section 4): K, k and both fixed Lambdas from
``hha_ctrl.config.default_config``, the ESO bandwidths from ``hha_ctrl.eso.EsoConfig``,
payload and disturbance gain from ``hha_plant.ArmParams``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import warnings
from dataclasses import dataclass, field
from enum import Enum

from hha_ctrl.config import (
    CONTROLLER_NAMES,
    DEFAULT_PRESET,
    ControllerConfig,
    canonical_preset,
    default_config,
)
from hha_ctrl.controllers import SlidingModeController, make_controller
from hha_ctrl.eso import EsoConfig
from hha_experiments.cosim import PlantSettings
from hha_experiments.settings import RunSettings, settings_from_mapping
from hha_experiments.sweep.spec import PARAMETERS
from hha_plant import ArmParams, Vector3
from hha_plant.validators import ParameterError, finite_number, one_of, vector3

_SMC = default_config("smc")
_SMC_ESO = default_config("smc-eso")
_ESO = EsoConfig()
_ARM = ArmParams()

#: Slowest and fastest pacing the dashboard accepts, simulated s per wall-clock s.
SPEED_RANGE: tuple[float, float] = (0.01, 100.0)


def _check_vector(name: str, value: tuple[float, ...], unit: str) -> None:
    try:
        vector3("DashboardSettings", name, value, positive=True, unit=unit)
    except ParameterError as exc:
        raise ParameterError(
            name,
            f"DashboardSettings.{name} must be 3 finite numbers > 0 {unit} (one per joint), "
            f"got {value!r}",
        ) from exc


@dataclass(frozen=True)
class DashboardSettings:
    """Everything the user can change while the run goes on (SI units)."""

    controller: str = "fsmc-eso"
    """Controller name, one of ``hha_ctrl.controllers.CONTROLLER_NAMES``."""
    surface_gain: Vector3 = _SMC.surface_gain
    """K per joint, 1/s (> 0); shared by the three controllers."""
    smc_switching_gain: Vector3 = _SMC.fixed_gain  # type: ignore[assignment]
    """Lambda per joint of the SMC, m/s^2 (> 0)."""
    eso_switching_gain: Vector3 = _SMC_ESO.fixed_gain  # type: ignore[assignment]
    """Lambda per joint of the SMC-ESO, m/s^2 (> 0); FSMC-ESO schedules its own."""
    reaching_gain: Vector3 = _SMC.reaching_gain
    """k per joint, 1/s (> 0); shared by the three controllers."""
    eso_bandwidth: Vector3 = tuple(w for w in _ESO.eso_bandwidth)  # type: ignore[assignment]
    """ESO bandwidth w0 per joint, rad/s (> 0): gains (3 w0, 3 w0^2, w0^3)."""
    disturbance_gain: float = _ARM.disturbance_gain
    """Gain on the plant's eq. (20) disturbance, 1 (>= 0; 1 = the paper's)."""
    payload_mass: float = _ARM.payload_mass
    """Payload at the hand, kg (>= 0); the controller's nominal model does not know it."""
    speed: float = 1.0
    """Pacing, simulated s per wall-clock s, in SPEED_RANGE; inf = as fast as it goes."""
    reading: str = DEFAULT_PRESET
    """Fuzzy preset of Fig. 5(c) used by FSMC-ESO, ``READING/SHAPE``
    (``hha_ctrl.config.preset_names``; a bare ``READING`` takes the default shape)."""
    boundary_layer: float = 0.0
    """phi, m/s (>= 0): 0 = sgn(S) as in the paper, > 0 = sat(S / phi); all controllers."""
    extra: tuple[tuple[str, float], ...] = ()
    """Settings-file parameters without a control here (mass scale, initial state, fuzzy
    scale, ...): (name, value), kept and applied (the initial state from the next reset)."""
    t_end: float = 4.0
    """End time written into a saved settings file, s (> 0); the live run has none."""

    def __post_init__(self) -> None:
        one_of("DashboardSettings", "controller", self.controller, CONTROLLER_NAMES)
        object.__setattr__(self, "reading", canonical_preset(self.reading))
        finite_number("DashboardSettings", "boundary_layer", self.boundary_layer, at_least=0.0)
        finite_number("DashboardSettings", "t_end", self.t_end, above=0.0, unit="s")
        for name, value in self.extra:
            if name not in PARAMETERS or name in _CONTROLLED:
                raise ParameterError(
                    "extra", f"DashboardSettings.extra: {name!r} is not a settings parameter "
                    "without a dashboard control"
                )
            PARAMETERS[name].check(value, "DashboardSettings.extra")
        _check_vector("surface_gain", self.surface_gain, "1/s")
        _check_vector("smc_switching_gain", self.smc_switching_gain, "m/s^2")
        _check_vector("eso_switching_gain", self.eso_switching_gain, "m/s^2")
        _check_vector("reaching_gain", self.reaching_gain, "1/s")
        _check_vector("eso_bandwidth", self.eso_bandwidth, "rad/s")
        for name in ("disturbance_gain", "payload_mass"):
            finite_number("DashboardSettings", name, getattr(self, name), at_least=0.0)
        lo, hi = SPEED_RANGE
        s = self.speed
        if not (isinstance(s, int | float) and (s == math.inf or lo <= s <= hi)):
            raise ParameterError(
                "speed",
                f"DashboardSettings.speed must be in [{lo:g}, {hi:g}] (simulated s per s) or "
                f"inf, got {s!r}"
            )

    @property
    def switching_gain(self) -> Vector3 | None:
        """The fixed Lambda of the chosen controller, m/s^2 (None for FSMC-ESO)."""
        return {
            "smc": self.smc_switching_gain,
            "smc-eso": self.eso_switching_gain,
        }.get(self.controller)

    def control_fields(self) -> tuple[object, ...]:
        """The values the controller is built from (a change needs a new controller)."""
        return (
            self.controller, self.surface_gain, self.switching_gain, self.reaching_gain,
            self.eso_bandwidth if self.controller != "smc" else None,
            self.reading if self.controller == "fsmc-eso" else None, self.boundary_layer,
            self.extra,
        )  # fmt: skip


#: Settings-file parameters that have a control of their own in the dashboard.
_CONTROLLED: frozenset[str] = frozenset(
    (*(f"{g}{j}" for g in ("K", "k", "Lambda", "eso_bandwidth") for j in ("", 1, 2, 3)),
     "boundary_layer", "payload_mass", "disturbance_gain")
)  # fmt: skip


def run_settings(
    settings: DashboardSettings, name: str | None = None, step: float = 1e-3
) -> RunSettings:
    """The settings file's form (:class:`hha_experiments.settings.RunSettings`) of
    controller ``name`` (default: the chosen one): the one path from the dashboard's
    settings to a controller and a scenario, the same as ``hha simulate --settings``."""
    name = name or settings.controller
    t_end = max(1, round(settings.t_end / step)) * step  # a whole number of steps
    data: dict[str, object] = {"controller": name, "t_end": t_end, "step": step}
    if name == "fsmc-eso":
        data["reading"] = settings.reading
    fixed = {"smc": settings.smc_switching_gain, "smc-eso": settings.eso_switching_gain}
    for j in range(3):
        data[f"K{j + 1}"] = settings.surface_gain[j]
        data[f"k{j + 1}"] = settings.reaching_gain[j]
        if name in fixed:
            data[f"Lambda{j + 1}"] = fixed[name][j]
        if name != "smc":
            data[f"eso_bandwidth{j + 1}"] = settings.eso_bandwidth[j]
    data["boundary_layer"] = settings.boundary_layer
    data["payload_mass"] = settings.payload_mass
    data["disturbance_gain"] = settings.disturbance_gain
    data.update((k, v) for k, v in settings.extra if name in PARAMETERS[k].controllers)
    return settings_from_mapping(data)


def settings_file_text(settings: DashboardSettings, step: float = 1e-3) -> str:
    """``settings`` as a settings file (TOML) for ``hha simulate --settings``."""
    return run_settings(settings, step=step).to_toml()


def from_run_settings(run: RunSettings) -> dict[str, object]:
    """The :class:`DashboardSettings` fields a loaded settings file sets (for
    ``SettingsStore.update``); the fixed Lambda of the other controller is kept."""
    config = run.controller_config()
    values = run.parameters
    changes: dict[str, object] = {
        "controller": run.controller, "reading": run.reading or DEFAULT_PRESET, "t_end": run.t_end,
        "surface_gain": config.surface_gain, "reaching_gain": config.reaching_gain,
        "boundary_layer": config.boundary_layer,
        "payload_mass": values.get("payload_mass", _ARM.payload_mass),
        "disturbance_gain": values.get("disturbance_gain", _ARM.disturbance_gain),
        "extra": tuple((k, v) for k, v in run.values if k not in _CONTROLLED),
    }  # fmt: skip
    if config.observer is not None:
        changes["eso_bandwidth"] = config.observer.eso_bandwidth
    if config.fixed_gain is not None:
        key = "smc_switching_gain" if run.controller == "smc" else "eso_switching_gain"
        changes[key] = config.fixed_gain
    return changes


def controller_config(settings: DashboardSettings, name: str | None = None) -> ControllerConfig:
    """The ``hha_ctrl`` configuration of controller ``name`` (default: the chosen one):
    the paper's, with the settings applied as overrides (:func:`run_settings`)."""
    return run_settings(settings, name).controller_config()


def build_controller(
    settings: DashboardSettings, step: float
) -> tuple[SlidingModeController | None, str]:
    """The controller for ``settings`` at step ``step`` (s), or (None, the library's reason
    for refusing it): the library's ``ValueError``, and its warnings (e.g. an observer
    unstable at the step) taken as refusals. The one check that both the simulation thread
    (before applying) and the GUI (before accepting a typed value) use."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            config = controller_config(settings)
            return make_controller(settings.controller, step, config), ""
    except (ValueError, Warning) as exc:
        return None, str(exc)


def plant_settings(settings: DashboardSettings) -> PlantSettings:
    """The FMU's tunable parameters for ``settings``."""
    return run_settings(settings).cosim_config(t_end=math.inf).plant


class RunState(Enum):
    """What the simulation thread is doing."""

    STARTING = "starting"
    RUNNING = "running"
    PAUSED = "paused"
    STOPPED = "stopped"


@dataclass(frozen=True)
class RunStatus:
    """What the simulation thread last reported (read by the GUI)."""

    state: RunState = RunState.STARTING
    """Running, paused, or stopped (diverged / could not start: see ``message``)."""
    message: str = ""
    """Why the run stopped, or an empty string."""
    refused: str = ""
    """Why the latest settings were not applied (the library refused them), or empty."""
    time: float = 0.0
    """Simulated time of the latest step, s."""
    real_time_factor: float = math.nan
    """Simulated s per wall-clock s over the last second of running, 1."""
    controller: str = ""
    """Name of the controller in use."""
    controller_config: ControllerConfig | None = None
    """The configuration the controller in use was built from."""
    plant: PlantSettings | None = None
    """The plant parameters in use."""
    run_id: int = 0
    """Number of the run (incremented by every reset)."""
    applied_version: int = -1
    """Settings version the run has applied (compare with SettingsStore.version)."""
    applied_time: float = 0.0
    """Simulated time from which the latest applied settings act, s."""


@dataclass
class _Requests:
    paused: bool = False
    step_credit: int = 0
    reset: bool = False
    shutdown: bool = False
    changed_at: float = field(default_factory=time.monotonic)


class SettingsStore:
    """The lock-protected settings the GUI writes and the simulation thread reads.

    ``update`` validates through :class:`DashboardSettings` (ValueError names the field)
    and bumps ``version``; run requests (pause, single-step, reset, shutdown) wake a
    thread blocked in :meth:`wait_for_run`.
    """

    def __init__(self, initial: DashboardSettings | None = None) -> None:
        """initial: the starting settings (default: the library's defaults)."""
        self._lock = threading.Condition()
        self._settings = initial or DashboardSettings()
        self._version = 0
        self._requests = _Requests()
        self._status = RunStatus()
        self._time = self._status.time

    # -- settings ------------------------------------------------------------------------
    def snapshot(self) -> tuple[int, DashboardSettings]:
        """(version, settings) at this moment."""
        with self._lock:
            return self._version, self._settings

    @property
    def version(self) -> int:
        """Incremented by every accepted update."""
        return self._version

    def last_change(self) -> float:
        """``time.monotonic()`` of the latest accepted update, s."""
        with self._lock:
            return self._requests.changed_at

    def update(self, **changes: object) -> DashboardSettings:
        """Replace fields (names of DashboardSettings); returns the new settings."""
        with self._lock:
            new = dataclasses.replace(self._settings, **changes)
            if new != self._settings:
                self._settings = new
                self._version += 1
                self._requests.changed_at = time.monotonic()
                self._lock.notify_all()
            return new

    def set_joint(self, name: str, joint: int, value: float) -> DashboardSettings:
        """Set entry ``joint`` (0, 1, 2) of the 3-vector field ``name``."""
        if joint not in (0, 1, 2):
            raise ValueError(f"joint index must be 0, 1 or 2, got {joint!r}")
        with self._lock:
            vector = list(getattr(self._settings, name))
            vector[joint] = float(value)
            return self.update(**{name: tuple(vector)})

    # -- run requests --------------------------------------------------------------------
    def set_paused(self, paused: bool) -> None:
        """Pause (the thread blocks between steps) or resume."""
        with self._lock:
            self._requests.paused = bool(paused)
            self._requests.step_credit = 0
            self._lock.notify_all()

    @property
    def paused(self) -> bool:
        """True while the user asked for a pause."""
        return self._requests.paused

    def request_steps(self, count: int) -> None:
        """While paused: let ``count`` (>= 1) more communication steps run."""
        if not (isinstance(count, int) and count >= 1):
            raise ValueError(f"single-step count must be an integer >= 1, got {count!r}")
        with self._lock:
            self._requests.step_credit += count
            self._lock.notify_all()

    def request_reset(self) -> None:
        """Start a new run from the initial state with the current settings."""
        with self._lock:
            self._requests.reset = True
            self._lock.notify_all()

    def request_shutdown(self) -> None:
        """Ask the simulation thread to end."""
        with self._lock:
            self._requests.shutdown = True
            self._lock.notify_all()

    @property
    def shutdown_requested(self) -> bool:
        """True once :meth:`request_shutdown` was called."""
        return self._requests.shutdown

    @property
    def reset_requested(self) -> bool:
        """True while a reset request waits to be taken."""
        return self._requests.reset

    def take_reset(self) -> bool:
        """True (once) if a reset was requested since the last call."""
        with self._lock:
            wanted, self._requests.reset = self._requests.reset, False
            return wanted

    def wait_for_run(self, timeout: float) -> bool:
        """Block while paused without step credit; True if one step may run now.

        Returns False after ``timeout`` s, or at once on a reset/shutdown request, so
        the caller can handle those. Consumes one step credit when paused.
        """
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                r = self._requests
                if r.shutdown or r.reset:
                    return False
                if not r.paused:
                    return True
                if r.step_credit > 0:
                    r.step_credit -= 1
                    return True
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._lock.wait(left)

    def wait_for_request(self, timeout: float) -> None:
        """Block up to ``timeout`` s or until any update or request arrives."""
        with self._lock:
            self._lock.wait(timeout)

    # -- status --------------------------------------------------------------------------
    def publish(self, **changes: object) -> RunStatus:
        """Replace fields of the run status (called by the simulation thread)."""
        with self._lock:
            if "time" in changes:
                self._time = changes["time"]  # type: ignore[assignment]
            self._status = dataclasses.replace(self._status, **changes)
            return self._status

    def progress(self, t: float) -> None:
        """The simulated time reached, s, after every step: one attribute store, so the
        status's ``time`` never lags the history (the other fields are published at the
        status cadence)."""
        self._time = t

    def status(self) -> RunStatus:
        """The latest run status (its ``time`` as of the latest :meth:`progress`)."""
        with self._lock:
            if self._status.time != self._time:
                self._status = dataclasses.replace(self._status, time=self._time)
            return self._status
