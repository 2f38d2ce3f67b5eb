"""Linear extended state observer (ESO), eq. (11)-(12), one per joint, and its discretization.

Per joint the augmented model is ``x1' = x2, x2' = x3 + v, x3' = h(t)`` with x1 = q (m),
x2 = q' (m/s), x3 = D (m/s^2; the total disturbance of eq. 11) and
``v = M0^-1 (tau - C0 q' - G0)`` (m/s^2) the nominal model's acceleration. The observer
is ::

    E1 = y - z1                     (y = measured q)
    z1' = z2 + beta1 E1
    z2' = z3 + beta2 E1 + v
    z3' = beta3 E1

i.e. ``z' = A z + B (y, v)`` with ``A = [[-b1, 1, 0], [-b2, 0, 1], [-b3, 0, 0]]`` and
``B = [[b1, 0], [b2, 1], [b3, 0]]``. Its error dynamics (eq. 15) have the characteristic
polynomial ``s^3 + b1 s^2 + b2 s + b3``; Gao's bandwidth form ``(3 w0, 3 w0^2, w0^3)``
places a triple pole at ``-w0`` (the paper's gains are w0 = 80, 60, 60 rad/s).

Discretization at the controller step ``h`` (s), chosen deliberately:

* ``"euler"`` (default): forward Euler, ``Ad = I + h A``, ``Bd = h B``. Chosen because it
  is *consistent* with the sampled plant: ``Ad + Bd[:, y] C = I + h A0`` (A0 the
  augmented model's shift matrix), so along any constant-velocity motion with a
  constant disturbance the estimate converges exactly, z3 -> D (tested). Its error
  poles are ``1 - w0 h``: 0.92 (joint 1) and 0.94 (joints 2, 3) at the paper's
  bandwidths and h = 1 ms, stable for ``w0 h < 2`` (checked before a run: an error
  beyond), ringing (negative real poles) for ``w0 h > 1``.
* ``"zoh"``: the exact zero-order-hold discretization of the linear observer with y
  and v held over the step, ``Ad = expm(A h)``, ``Bd = int_0^h expm(A s) ds B``. Its
  poles are exactly ``exp(-w0 h)`` (0.9231 at w0 = 80, h = 1 ms) and it is stable for
  every stable continuous design at every step, but holding y while q moves is not
  consistent with the plant: z3 is biased in proportion to the velocity, measured
  -0.0426 m/s^2 per m/s at w0 = 80 rad/s, h = 1 ms (tested; about -0.007 m/s^2 at the
  paper trajectory's 0.16 m/s). Kept as an option for comparison.

The update is the predictor form ``z[n+1] = Ad z[n] + Bd (y[n], v[n])``: the estimate
used by the controller at step n is based on the measurements up to step n - 1 and the
thrust applied over the previous step. Initial state: ``z1 = q(0), z2 = q'(0), z3 = 0``.
With either choice the estimate lags the plant by about h/2 (0.5 ms at h = 1 ms): the
measurement enters at the sample instant and the thrust is held over the step.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

from hha_plant import Vector3
from hha_plant.validators import finite_number, one_of

Gains = tuple[float, float, float]
Discretization = Literal["zoh", "euler"]
DISCRETIZATIONS: tuple[str, ...] = ("zoh", "euler")

#: Paper, Section 4, decoded in bandwidth form (see module docstring): per joint (b1, b2, b3).
PAPER_OBSERVER_GAINS: tuple[Gains, Gains, Gains] = (
    (240.0, 19200.0, 512000.0),
    (180.0, 10800.0, 216000.0),
    (180.0, 10800.0, 216000.0),
)


class UnstableObserverWarning(UserWarning):
    """Observer gains are legal (all > 0) but the continuous observer is not stable."""


def bandwidth_gains(bandwidth: float) -> Gains:
    """Gao's bandwidth parametrization (3 w0, 3 w0^2, w0^3) for w0 in rad/s.

    Units: b1 1/s, b2 1/s^2, b3 1/s^3. Raises ``ValueError`` unless w0 is finite and > 0.
    """
    w = finite_number("ESO", "bandwidth w0", bandwidth, above=0.0, unit="rad/s")
    return (3.0 * w, 3.0 * w * w, w * w * w)


def is_hurwitz(gains: Gains) -> bool:
    """True if ``s^3 + b1 s^2 + b2 s + b3`` has all roots in the open left half plane (Routh)."""
    b1, b2, b3 = gains
    return b1 > 0 and b2 > 0 and b3 > 0 and b1 * b2 > b3


@dataclass(frozen=True)
class EsoConfig:
    """Gains and discretization of the three per-joint observers."""

    gains: tuple[Gains, Gains, Gains] = PAPER_OBSERVER_GAINS
    """Per joint (beta1 1/s, beta2 1/s^2, beta3 1/s^3); default: the paper's Section 4."""
    discretization: Discretization = "euler"
    """``"euler"`` (forward Euler, default) or ``"zoh"`` (exact zero-order hold)."""

    def __post_init__(self) -> None:
        if len(self.gains) != 3:
            raise ValueError(f"EsoConfig.gains must hold 3 joints, got {len(self.gains)}")
        for joint, g in enumerate(self.gains, start=1):
            if len(g) != 3:
                raise ValueError(
                    f"EsoConfig.gains[{joint - 1}] must be (beta1, beta2, beta3), got {g!r}"
                )
            for k, value in enumerate(g, start=1):
                finite_number(
                    "EsoConfig.gains", f"beta{k} of joint {joint}", value, above=0.0,
                    unit=f"(1/s^{k})",
                )  # fmt: skip
        one_of("EsoConfig", "discretization", self.discretization, DISCRETIZATIONS)

    @classmethod
    def from_eso_bandwidth(
        cls, eso_bandwidth: tuple[float, float, float], discretization: Discretization = "euler"
    ) -> EsoConfig:
        """Observers with a triple pole at ``-w0_i`` per joint; ``eso_bandwidth`` is w0 per
        joint, rad/s (the knob's one name: the FMU's ``eso_bandwidth1..3``, the settings')."""
        if len(eso_bandwidth) != 3:
            raise ValueError(
                f"eso_bandwidth must be 3 values (rad/s), got {eso_bandwidth!r}"
            )
        return cls(
            gains=tuple(bandwidth_gains(w) for w in eso_bandwidth),  # type: ignore[arg-type]
            discretization=discretization,
        )

    @property
    def eso_bandwidth(self) -> tuple[float | None, float | None, float | None]:
        """w0 per joint (rad/s) if that joint's gains are in bandwidth form, else None."""
        out = []
        for b1, b2, b3 in self.gains:
            w = b1 / 3.0
            ok = math.isclose(b2, 3 * w * w, rel_tol=1e-9) and math.isclose(
                b3, w**3, rel_tol=1e-9
            )
            out.append(w if ok else None)
        return tuple(out)  # type: ignore[return-value]


def continuous_matrices(gains: Gains) -> tuple[list[list[float]], list[list[float]]]:
    """Continuous observer ``z' = A z + B (y, v)``: (A 3x3, B 3x2) as nested lists."""
    b1, b2, b3 = gains
    a = [[-b1, 1.0, 0.0], [-b2, 0.0, 1.0], [-b3, 0.0, 0.0]]
    b = [[b1, 0.0], [b2, 1.0], [b3, 0.0]]
    return a, b


@dataclass(frozen=True)
class DiscreteObserver:
    """One joint's discrete observer ``z[n+1] = Ad z[n] + Bd (y[n], v[n])``."""

    ad: tuple[tuple[float, float, float], ...]
    """Ad, 3x3 rows, 1 (mixed units of the state z1 m, z2 m/s, z3 m/s^2 times 1/s^k)."""
    bd: tuple[tuple[float, float], ...]
    """Bd, 3x2 rows: columns for y (m) and v (m/s^2)."""
    step: float
    """Sample time h, s."""
    discretization: str
    """``"zoh"`` or ``"euler"``."""

    @property
    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of ``Ad``, 1: the discrete observer is stable iff it is < 1.

        The output injection is already inside ``A`` (``A = A0 - L C``), so the homogeneous
        part of the discrete estimation error ``E = x - z`` evolves with ``Ad`` itself.
        """
        import numpy as np

        return float(max(abs(np.linalg.eigvals(np.array(self.ad)))))


def discretize(
    gains: Gains, step: float, discretization: Discretization = "euler"
) -> DiscreteObserver:
    """Discretize one joint's observer at step ``h`` (s); see the module docstring."""
    finite_number("controller", "step", step, above=0.0, unit="s")
    a, b = continuous_matrices(gains)
    if discretization == "euler":
        ad = tuple(
            tuple((1.0 if i == j else 0.0) + step * a[i][j] for j in range(3)) for i in range(3)
        )
        bd = tuple(tuple(step * b[i][j] for j in range(2)) for i in range(3))
    elif discretization == "zoh":
        import numpy as np
        from scipy.linalg import expm

        aug = np.zeros((5, 5))
        aug[:3, :3] = a
        aug[:3, 3:] = b
        phi = expm(aug * step)
        ad = tuple(tuple(float(x) for x in row) for row in phi[:3, :3])
        bd = tuple(tuple(float(x) for x in row) for row in phi[:3, 3:])
    else:
        raise ValueError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
    return DiscreteObserver(ad=ad, bd=bd, step=float(step), discretization=discretization)


def validate_observer(config: EsoConfig, step: float) -> None:
    """Check the observers before a run at step ``h`` (s).

    * continuous observer not Hurwitz (legal gains, all > 0, but ``b1 b2 <= b3``):
      :class:`UnstableObserverWarning`, the run may go ahead (and will diverge);
    * continuous observer stable but the discretized one unstable at ``h`` (e.g. Euler
      with ``w0 h >= 2``): ``ValueError`` naming the joint, the bandwidth and the limit.
    """
    for joint, g in enumerate(config.gains, start=1):
        if not is_hurwitz(g):
            warnings.warn(
                f"ESO joint {joint}: gains {g} give an unstable continuous observer "
                f"(needs beta1 beta2 > beta3: {g[0] * g[1]:.6g} <= {g[2]:.6g}); the estimate "
                "will diverge",
                UnstableObserverWarning,
                stacklevel=2,
            )
            continue
        rho = discretize(g, step, config.discretization).spectral_radius
        if rho >= 1.0:
            w = config.eso_bandwidth[joint - 1]
            what = f"bandwidth w0 = {w:g} rad/s" if w is not None else f"gains {g}"
            limit = (
                f"; with euler the bandwidth must satisfy w0 h < 2, i.e. w0 < {2 / step:g} rad/s"
                if config.discretization == "euler"
                else ""
            )
            raise ValueError(
                f"ESO joint {joint}: {what} makes the {config.discretization} observer unstable "
                f"at step h = {step:g} s (discrete spectral radius {rho:.4f} >= 1){limit}; use a "
                "smaller step, a lower bandwidth or discretization='zoh'"
            )


def observer_update(
    z1: float, z2: float, z3: float, y: float, v: float, observer: DiscreteObserver
) -> tuple[float, float, float]:
    """One step ``z[n+1] = Ad z[n] + Bd (y[n], v[n])``; y in m, v in m/s^2."""
    return _advance((z1, z2, z3), y, v, _flat_matrices(observer))


def _flat_matrices(observer: DiscreteObserver) -> tuple[float, ...]:
    """``Ad`` row by row, then ``Bd`` row by row: the 15 numbers of one joint's update."""
    return (*observer.ad[0], *observer.ad[1], *observer.ad[2],
            *observer.bd[0], *observer.bd[1], *observer.bd[2])  # fmt: skip


def _advance(z: Vector3, y: float, v: float, m: tuple[float, ...]) -> Vector3:
    """``Ad z + Bd (y, v)`` with ``m`` from :func:`_flat_matrices`."""
    z1, z2, z3 = z
    a11, a12, a13, a21, a22, a23, a31, a32, a33, b11, b12, b21, b22, b31, b32 = m
    return (
        a11 * z1 + a12 * z2 + a13 * z3 + b11 * y + b12 * v,
        a21 * z1 + a22 * z2 + a23 * z3 + b21 * y + b22 * v,
        a31 * z1 + a32 * z2 + a33 * z3 + b31 * y + b32 * v,
    )


class ExtendedStateObserver:
    """The three per-joint observers as one estimator with explicit state.

    ``state`` holds per joint (z1 m, z2 m/s, z3 m/s^2); :meth:`reset` starts it at
    ``z1 = q, z2 = q', z3 = 0``; :meth:`update` advances it one step with the measured
    positions ``y`` (m) and the nominal accelerations ``v`` (m/s^2) of that step.
    """

    def __init__(self, config: EsoConfig, step: float) -> None:
        """config: gains and discretization; step: sample time h, s."""
        self.config = config
        self.step_size = float(step)
        self.joints: tuple[DiscreteObserver, DiscreteObserver, DiscreteObserver] = tuple(
            discretize(g, step, config.discretization) for g in config.gains
        )  # type: ignore[assignment]
        # the matrices flattened once: unpacking nested tuples at every step cost more
        # than the update's arithmetic
        self._matrices = tuple(_flat_matrices(o) for o in self.joints)
        self.state: tuple[Vector3, Vector3, Vector3] | None = None
        """Per joint (z1 m, z2 m/s, z3 m/s^2); None before the first reset."""

    def reset(self, q: Vector3, dq: Vector3) -> None:
        """Start at z1 = q (m), z2 = q' (m/s), z3 = 0 (m/s^2)."""
        self.state = tuple((float(q[i]), float(dq[i]), 0.0) for i in range(3))  # type: ignore[assignment]

    def update(self, y: Vector3, v: Vector3) -> None:
        """``z[n+1] = Ad z[n] + Bd (y[n], v[n])`` for each joint; y in m, v in m/s^2."""
        s0, s1, s2 = self.state  # type: ignore[misc]
        m0, m1, m2 = self._matrices
        self.state = (
            _advance(s0, y[0], v[0], m0),
            _advance(s1, y[1], v[1], m1),
            _advance(s2, y[2], v[2], m2),
        )
