"""SMC (eq. 8-10), SMC-ESO (eq. 13-14) and FSMC-ESO behind one interface.

All three compute, per joint i, with e = qd - q (m), e' = qd' - q' (m/s) and
``S = e' + K e`` (eq. 6), the commanded nominal acceleration (m/s^2)

    a_i = qd_i'' + K_i e_i' + lambda_i sgn(S_i) + k_i S_i - z3_i

and the thrust ``tau = M0(q) a + C0(q, q') q' + G0(q)`` (N), i.e.
``tau_eq + tau_sw (+ tau_ESO)`` of eq. (8)-(10) and (13)-(14) with
``tau_eq = M0 qd'' + M0 K e' + C0 q' + G0``, ``tau_sw = M0 Lambda sgn(S) + M0 k S``,
``tau_ESO = -M0 z3``. M0, C0, G0 are the *nominal* model given to the controller (never
the plant's truth, :mod:`hha_ctrl.nominal`): by default the plant package's model with
:class:`hha_plant.ArmParams` through ``hha_plant.inverse_dynamics``, or a decoupled
mass-damper-load model for other plants. Variants:

* ``smc``: no observer (z3 = 0), fixed Lambda = diag(16, 21, 18) m/s^2;
* ``smc-eso``: the ESO of :mod:`hha_ctrl.eso` supplies z3, Lambda = diag(3, 7, 4);
* ``fsmc-eso``: as smc-eso, Lambda from the fuzzy scheduler of :mod:`hha_ctrl.fuzzy`.

K = diag(30, 30, 30) 1/s and k = diag(5, 5, 5) 1/s for all (Section 4). The ESO's input
``M0^-1 (tau - C0 q' - G0)`` of eq. (12) equals ``a`` exactly for the thrust sent, so the
observer is fed ``a`` (no matrix inverse). ``sgn(0) = 0``; an optional boundary layer
(not in the paper, default 0) replaces sgn by a saturation.

Interface: ``step(t, q, dq) -> tau`` once per controller step at ``t = t0 + n h``;
``signals`` then holds what that step used (qd, e, S, z1..z3, lambda, tau) for logging;
``reset(q, dq)`` sets the observer state. State is explicit: ``observer_state``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

from hha_ctrl.eso import EsoConfig, discretize, observer_update, validate_observer
from hha_ctrl.fuzzy import FuzzyScheduler, FuzzySchedulerConfig
from hha_ctrl.linear_model import sampled_closed_loop, spectral_radius
from hha_ctrl.nominal import NominalModel, nominal_inverse_dynamics
from hha_ctrl.sliding import switching_function
from hha_ctrl.trajectory import Trajectory, Vector3, paper_trajectory
from hha_plant import ArmParams

CONTROLLER_NAMES: tuple[str, ...] = ("smc", "smc-eso", "fsmc-eso")
NAN3: Vector3 = (math.nan, math.nan, math.nan)


def _check_gains(owner: str, name: str, value: tuple[float, ...], unit: str) -> None:
    if len(value) != 3:
        raise ValueError(f"{owner}.{name} must have 3 entries (one per joint), got {value!r}")
    for joint, v in enumerate(value, start=1):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(
                f"{owner}.{name}[{joint - 1}] (joint {joint}) must be a finite number > 0 {unit}, "
                f"got {v!r}"
            )


def _check_boundary_layer(owner: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{owner}.boundary_layer must be a finite number >= 0 m/s, got {value!r}")


def _check_sliding_config(config: SmcConfig | SmcEsoConfig | FsmcEsoConfig) -> None:
    """The checks every controller config shares: K, k (and Lambda where fixed) > 0, phi >= 0."""
    owner = type(config).__name__
    _check_gains(owner, "surface_gain", config.surface_gain, "1/s")
    if hasattr(config, "switching_gain"):
        _check_gains(owner, "switching_gain", config.switching_gain, "m/s^2")
    _check_gains(owner, "reaching_gain", config.reaching_gain, "1/s")
    _check_boundary_layer(owner, config.boundary_layer)


@dataclass(frozen=True)
class SmcConfig:
    """Conventional SMC, eq. (8)-(10); defaults: Section 4 of the paper."""

    surface_gain: Vector3 = (30.0, 30.0, 30.0)
    """K, sliding-surface slope per joint, 1/s (> 0)."""
    switching_gain: Vector3 = (16.0, 21.0, 18.0)
    """Lambda, switching gain per joint, m/s^2 (> 0)."""
    reaching_gain: Vector3 = (5.0, 5.0, 5.0)
    """k, exponential reaching gain per joint, 1/s (> 0)."""
    boundary_layer: float = 0.0
    """phi, m/s: 0 = sgn(S) as in the paper, > 0 = sat(S / phi)."""

    name = "smc"

    def __post_init__(self) -> None:
        _check_sliding_config(self)


@dataclass(frozen=True)
class SmcEsoConfig:
    """SMC with the ESO's disturbance compensation, eq. (13)-(14); Section 4 defaults."""

    surface_gain: Vector3 = (30.0, 30.0, 30.0)
    """K, 1/s (> 0)."""
    switching_gain: Vector3 = (3.0, 7.0, 4.0)
    """Lambda, m/s^2 (> 0)."""
    reaching_gain: Vector3 = (5.0, 5.0, 5.0)
    """k, 1/s (> 0)."""
    boundary_layer: float = 0.0
    """phi, m/s: 0 = sgn(S) as in the paper."""
    observer: EsoConfig = field(default_factory=EsoConfig)
    """ESO gains (paper: bandwidths 80, 60, 60 rad/s) and discretization."""

    name = "smc-eso"

    def __post_init__(self) -> None:
        _check_sliding_config(self)


@dataclass(frozen=True)
class FsmcEsoConfig:
    """SMC-ESO with the fuzzy switching gain of Section 3.3; Section 4 defaults."""

    surface_gain: Vector3 = (30.0, 30.0, 30.0)
    """K, 1/s (> 0)."""
    reaching_gain: Vector3 = (5.0, 5.0, 5.0)
    """k, 1/s (> 0)."""
    boundary_layer: float = 0.0
    """phi, m/s: 0 = sgn(S) as in the paper."""
    observer: EsoConfig = field(default_factory=EsoConfig)
    """ESO gains and discretization."""
    scheduler: FuzzySchedulerConfig = field(default_factory=FuzzySchedulerConfig)
    """Membership functions and rules giving lambda_i(e_i, e_i')."""

    name = "fsmc-eso"

    def __post_init__(self) -> None:
        _check_sliding_config(self)


ControllerConfig = SmcConfig | SmcEsoConfig | FsmcEsoConfig


def default_config(name: str) -> ControllerConfig:
    """The paper's configuration for ``name`` in CONTROLLER_NAMES."""
    factories: dict[str, Callable[[], ControllerConfig]] = {
        "smc": SmcConfig,
        "smc-eso": SmcEsoConfig,
        "fsmc-eso": FsmcEsoConfig,
    }
    if name not in factories:
        raise ValueError(f"unknown controller {name!r}; choose one of {CONTROLLER_NAMES}")
    return factories[name]()


def validate_step(config: ControllerConfig, step: float) -> None:
    """Check that ``config`` can run at controller step ``h`` (s) before a run.

    Raises ``ValueError`` for a non-positive/non-finite step, for an observer that the
    discretization makes unstable at h, and for a step at which the linearized sampled
    closed loop (:mod:`hha_ctrl.linear_model`) is unstable. Warns
    (:class:`hha_ctrl.eso.UnstableObserverWarning`) for legal observer gains whose
    continuous observer is unstable.
    """
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise ValueError(f"controller step must be a finite number > 0 s, got {step!r}")
    observer = getattr(config, "observer", None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if observer is not None:
            validate_observer(observer, step)
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)
    if caught:
        return  # an unstable continuous observer: the loop check would only repeat it
    for joint in range(3):
        K, k = config.surface_gain[joint], config.reaching_gain[joint]
        gains = observer.gains[joint] if observer is not None else None
        disc = observer.discretization if observer is not None else "zoh"
        rho = spectral_radius(sampled_closed_loop(K, k, gains, step, disc)[0])
        if rho >= 1.0:
            raise ValueError(
                f"the {config.name} controller cannot run at step h = {step:g} s: joint "
                f"{joint + 1}'s linearized sampled closed loop is unstable (spectral radius "
                f"{rho:.4f} >= 1 with K = {K:g} 1/s, k = {k:g} 1/s); use a smaller step"
            )


class ControlSignals(NamedTuple):
    """What one controller step used and produced (for logging)."""

    qd: Vector3
    """Desired positions, m."""
    e: Vector3
    """Tracking errors qd - q, m."""
    de: Vector3
    """Error rates qd' - q', m/s."""
    s: Vector3
    """Sliding variables S = e' + K e, m/s."""
    z1: Vector3
    """ESO position estimates, m (nan without observer)."""
    z2: Vector3
    """ESO velocity estimates, m/s (nan without observer)."""
    z3: Vector3
    """ESO disturbance estimates D, m/s^2 (nan without observer)."""
    lam: Vector3
    """Switching gains lambda, m/s^2."""
    tau: Vector3
    """Thrusts sent to the plant, N."""


class SlidingModeController:
    """One of SMC / SMC-ESO / FSMC-ESO (chosen by the config's type) at a fixed step."""

    def __init__(
        self,
        config: ControllerConfig,
        step: float = 1e-3,
        trajectory: Trajectory | None = None,
        nominal: NominalModel | None = None,
    ) -> None:
        """config: gains; step: controller step h, s; trajectory: qd(t) (paper's by
        default); nominal: the model the controller believes (:mod:`hha_ctrl.nominal`;
        default: the arm's ``ArmParams()``)."""
        if not isinstance(config, SmcConfig | SmcEsoConfig | FsmcEsoConfig):
            raise ValueError(f"unknown controller configuration {config!r}")
        validate_step(config, step)
        self.config = config
        self.step_size = float(step)
        self.trajectory = trajectory or paper_trajectory()
        self.nominal = nominal or ArmParams()
        self._inverse_dynamics = nominal_inverse_dynamics(self.nominal)
        observer = getattr(config, "observer", None)
        self._observers = (
            tuple(discretize(g, step, observer.discretization) for g in observer.gains)
            if observer is not None
            else None
        )
        scheduler = getattr(config, "scheduler", None)
        self._scheduler = FuzzyScheduler(scheduler) if scheduler is not None else None
        self._fixed_lambda = getattr(config, "switching_gain", None)
        self.observer_state: tuple[Vector3, Vector3, Vector3] | None = None
        """Per joint (z1 m, z2 m/s, z3 m/s^2), or None without observer / before reset."""
        self.signals: ControlSignals | None = None

    @property
    def name(self) -> str:
        """``smc``, ``smc-eso`` or ``fsmc-eso``."""
        return self.config.name

    def reset(self, q: Vector3, dq: Vector3) -> None:
        """Start the observer at z1 = q (m), z2 = q' (m/s), z3 = 0."""
        self.signals = None
        if self._observers is not None:
            self.observer_state = tuple((float(q[i]), float(dq[i]), 0.0) for i in range(3))  # type: ignore[assignment]

    def step(self, t: float, q: Vector3, dq: Vector3) -> Vector3:
        """Thrust (N) for measured q (m), q' (m/s) at time t (s); updates the observer."""
        cfg = self.config
        (qd1, qd2, qd3), (vd1, vd2, vd3), (ad1, ad2, ad3) = self.trajectory.evaluate(t)
        q1, q2, q3 = q
        v1, v2, v3 = dq
        e = (qd1 - q1, qd2 - q2, qd3 - q3)
        de = (vd1 - v1, vd2 - v2, vd3 - v3)
        K1, K2, K3 = cfg.surface_gain
        k1, k2, k3 = cfg.reaching_gain
        s = (de[0] + K1 * e[0], de[1] + K2 * e[1], de[2] + K3 * e[2])
        lam = self._fixed_lambda or self._scheduler.evaluate(e, de)  # type: ignore[union-attr]
        phi = cfg.boundary_layer
        state = self.observer_state
        if self._observers is not None:
            if state is None:
                self.reset(q, dq)
                state = self.observer_state
            z3 = (state[0][2], state[1][2], state[2][2])  # type: ignore[index]
        else:
            z3 = (0.0, 0.0, 0.0)
        a = (
            ad1 + K1 * de[0] + lam[0] * switching_function(s[0], phi) + k1 * s[0] - z3[0],
            ad2 + K2 * de[1] + lam[1] * switching_function(s[1], phi) + k2 * s[1] - z3[1],
            ad3 + K3 * de[2] + lam[2] * switching_function(s[2], phi) + k3 * s[2] - z3[2],
        )
        tau = self._inverse_dynamics(q, dq, a)
        if self._observers is not None:
            o = self._observers
            self.observer_state = (
                observer_update(*state[0], q1, a[0], o[0]),  # type: ignore[index]
                observer_update(*state[1], q2, a[1], o[1]),  # type: ignore[index]
                observer_update(*state[2], q3, a[2], o[2]),  # type: ignore[index]
            )
            z1 = (state[0][0], state[1][0], state[2][0])  # type: ignore[index]
            z2 = (state[0][1], state[1][1], state[2][1])  # type: ignore[index]
        else:
            z1 = z2 = z3 = NAN3
        self.signals = ControlSignals((qd1, qd2, qd3), e, de, s, z1, z2, z3, tuple(lam), tau)
        return tau


def make_controller(
    name: str,
    step: float = 1e-3,
    config: ControllerConfig | None = None,
    trajectory: Trajectory | None = None,
    nominal: NominalModel | None = None,
) -> SlidingModeController:
    """A controller by name (``smc``, ``smc-eso``, ``fsmc-eso``) with the paper's gains
    unless ``config`` is given (its type must match ``name``); step in s."""
    base = default_config(name)
    if config is not None and config.name != name:
        raise ValueError(f"config of type {type(config).__name__} is not a {name!r} configuration")
    return SlidingModeController(config or base, step, trajectory, nominal)
