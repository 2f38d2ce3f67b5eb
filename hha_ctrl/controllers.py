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

The configuration is one type, :class:`hha_ctrl.config.ControllerConfig`; the variant
follows from its ``switching`` (fixed or fuzzy) and ``observer`` (ESO or None).

Interface: ``step(t, q, dq) -> ControlSignals`` once per controller step at
``t = t0 + n h`` (the thrust is ``.thrust``; the other fields are what the step used,
for logging); ``reset(q, dq)`` starts the observer. State is explicit: the observer is
an :class:`hha_ctrl.eso.ExtendedStateObserver` (``controller.observer``, its ``state``).
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

from hha_ctrl.config import CONTROLLER_NAMES, ControllerConfig, default_config
from hha_ctrl.eso import ExtendedStateObserver, validate_observer
from hha_ctrl.fuzzy import FuzzyScheduler
from hha_ctrl.linear_model import sampled_closed_loop, spectral_radius
from hha_ctrl.native import overall_core
from hha_ctrl.nominal import NominalModel, nominal_core
from hha_ctrl.sliding import commanded_acceleration, sliding_surface
from hha_ctrl.trajectory import Trajectory, paper_trajectory
from hha_plant import ArmParams, Vector3
from hha_plant.validators import ParameterError, finite_number

__all__ = [
    "CONTROLLER_NAMES",
    "ControlSignals",
    "ControllerConfig",
    "SlidingModeController",
    "default_config",
    "make_controller",
    "validate_step",
]

NAN3: Vector3 = (math.nan, math.nan, math.nan)
ZERO3: Vector3 = (0.0, 0.0, 0.0)


def validate_step(config: ControllerConfig, step: float) -> None:
    """Check that ``config`` can run at controller step ``h`` (s) before a run.

    Raises ``ValueError`` for a non-positive/non-finite step, for an observer that the
    discretization makes unstable at h, and for a step at which the linearized sampled
    closed loop (:mod:`hha_ctrl.linear_model`) is unstable. Warns
    (:class:`hha_ctrl.eso.UnstableObserverWarning`) for legal observer gains whose
    continuous observer is unstable.
    """
    finite_number("controller", "step", step, above=0.0, unit="s")
    observer = config.observer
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
            raise ParameterError(
                "step",
                f"the {config.name} controller cannot run at step h = {step:g} s: joint "
                f"{joint + 1}'s linearized sampled closed loop is unstable (spectral radius "
                f"{rho:.4f} >= 1 with K = {K:g} 1/s, k = {k:g} 1/s); use a smaller step",
            )


class ControlSignals(NamedTuple):
    """What one controller step used and produced."""

    desired: Vector3
    """Desired positions qd, m."""
    error: Vector3
    """Tracking errors e = qd - q, m."""
    error_rate: Vector3
    """Error rates e' = qd' - q', m/s."""
    surface: Vector3
    """Sliding variables S = e' + K e, m/s."""
    position_estimate: Vector3
    """ESO position estimates z1, m (nan without observer)."""
    velocity_estimate: Vector3
    """ESO velocity estimates z2, m/s (nan without observer)."""
    disturbance_estimate: Vector3
    """ESO disturbance estimates z3 (D of eq. 11), m/s^2 (nan without observer)."""
    switching_gain: Vector3
    """Switching gains lambda, m/s^2."""
    thrust: Vector3
    """Thrusts tau sent to the plant, N."""


class SlidingModeController:
    """One of SMC / SMC-ESO / FSMC-ESO (from the config's switching and observer)."""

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
        if not isinstance(config, ControllerConfig):
            raise ParameterError(
                "config", f"a controller needs a ControllerConfig, got {config!r}"
            )
        validate_step(config, step)
        self._config = config
        self.step_size = float(step)
        self._trajectory = trajectory or paper_trajectory()
        self._nominal = nominal or ArmParams()
        self._inverse_dynamics, nominal = nominal_core(self._nominal)
        self.observer = (
            ExtendedStateObserver(config.observer, step) if config.observer is not None else None
        )
        """The ESO (explicit state ``observer.state``), or None for the plain SMC."""
        fuzzy = config.fuzzy
        self._scheduler = FuzzyScheduler(fuzzy) if fuzzy is not None else None
        self.cores = {"nominal": nominal}
        """Which implementation runs each hot part: ``"c"`` or ``"python"`` per ``nominal``
        (the model's thrust) and ``fuzzy`` (FSMC-ESO's scheduler), :mod:`hha_ctrl.native`."""
        if self._scheduler is not None:
            self.cores["fuzzy"] = self._scheduler.core
        fixed = config.fixed_gain
        self._fixed_lambda = tuple(map(float, fixed)) if fixed is not None else None
        # looked up once, not at every step (config, trajectory and model are fixed)
        self._desired = self._trajectory.evaluate
        self._gains = (config.surface_gain, config.reaching_gain, config.boundary_layer)

    @property
    def config(self) -> ControllerConfig:
        """The gains (fixed for the controller's life: build a new one to change them)."""
        return self._config

    @property
    def trajectory(self) -> Trajectory:
        """qd(t) (fixed for the controller's life)."""
        return self._trajectory

    @property
    def nominal(self) -> NominalModel:
        """The model the controller believes (fixed for the controller's life)."""
        return self._nominal

    @property
    def core(self) -> str:
        """``"c"`` if every part in :attr:`cores` runs compiled, ``"python"`` if none does,
        else ``"mixed"``."""
        return overall_core(self.cores)

    @property
    def name(self) -> str:
        """``smc``, ``smc-eso`` or ``fsmc-eso``."""
        return self.config.name

    def reset(self, q: Vector3, dq: Vector3) -> None:
        """Start the observer at z1 = q (m), z2 = q' (m/s), z3 = 0."""
        if self.observer is not None:
            self.observer.reset(q, dq)

    def step(self, t: float, q: Vector3, dq: Vector3) -> ControlSignals:
        """Signals (thrust in N) for measured q (m), q' (m/s) at time t (s); advances the
        observer by one step."""
        (qd1, qd2, qd3), (vd1, vd2, vd3), (ad1, ad2, ad3) = self._desired(t)
        q1, q2, q3 = q
        v1, v2, v3 = dq
        (K1, K2, K3), (k1, k2, k3), phi = self._gains
        surface, acceleration = sliding_surface, commanded_acceleration
        e = e1, e2, e3 = (qd1 - q1, qd2 - q2, qd3 - q3)
        de = de1, de2, de3 = (vd1 - v1, vd2 - v2, vd3 - v3)
        s = s1, s2, s3 = (surface(e1, de1, K1), surface(e2, de2, K2), surface(e3, de3, K3))
        lam = self._fixed_lambda or self._scheduler.evaluate(e, de)  # type: ignore[union-attr]
        observer = self.observer
        if observer is not None:
            if observer.state is None:
                observer.reset(q, dq)
            state = observer.state
            z3 = (state[0][2], state[1][2], state[2][2])  # type: ignore[index]
        else:
            z3 = ZERO3
        a = (
            acceleration(ad1, de1, s1, K1, lam[0], k1, z3[0], phi),
            acceleration(ad2, de2, s2, K2, lam[1], k2, z3[1], phi),
            acceleration(ad3, de3, s3, K3, lam[2], k3, z3[2], phi),
        )
        tau = self._inverse_dynamics(q, dq, a)
        if observer is not None:
            observer.update(q, a)
            z1 = (state[0][0], state[1][0], state[2][0])  # type: ignore[index]
            z2 = (state[0][1], state[1][1], state[2][1])  # type: ignore[index]
        else:
            z1 = z2 = z3 = NAN3
        return ControlSignals((qd1, qd2, qd3), e, de, s, z1, z2, z3, lam, tau)  # type: ignore[arg-type]


def make_controller(
    name: str,
    step: float = 1e-3,
    config: ControllerConfig | None = None,
    trajectory: Trajectory | None = None,
    nominal: NominalModel | None = None,
) -> SlidingModeController:
    """A controller by name (``smc``, ``smc-eso``, ``fsmc-eso``) with the paper's gains
    unless ``config`` is given (its name must match ``name``); step in s."""
    base = default_config(name)
    if config is not None and config.name != name:
        raise ParameterError(
            "config", f"the configuration is a {config.name!r} one, not a {name!r} one"
        )
    return SlidingModeController(config or base, step, trajectory, nominal)
