"""Linearized per-joint models of the observer and of the sampled closed loop (numpy only).

With the nominal model exact, each joint of the arm under the controllers of this
package reduces to ``q'' = v + D`` (v: the commanded nominal acceleration, m/s^2; D: the
total disturbance, m/s^2, eq. 11). Regulating ``qd = 0`` with the linear part of the
control law (the switching term ``lambda sgn(S)`` is left out: it is the nonlinear,
bounded part; a boundary layer phi > 0 adds ``lambda / phi`` to the reaching gain k
inside the layer) gives ``v = -K k q - (K + k) q' - z3`` (with an ESO) or without z3
(SMC). Sampled at the controller step h with the thrust held (zero-order hold), the
state ``X = (q, q', z1, z2, z3)`` (or ``(q, q')``) evolves as ``X[n+1] = Phi X[n] +
Gamma D[n]``. These matrices decide whether a controller can run at a given step and
feed the python-control analysis in :mod:`hha_ctrl.analysis`.
"""

from __future__ import annotations

import numpy as np

from hha_ctrl.eso import Gains, discretize


def plant_zoh(step: float) -> tuple[np.ndarray, np.ndarray]:
    """Double integrator ``q'' = u`` held over ``h``: (Phi 2x2, Gamma 2x1); h in s."""
    h = step
    return np.array([[1.0, h], [0.0, 1.0]]), np.array([[0.5 * h * h], [h]])


def sampled_closed_loop(
    surface_gain: float,
    reaching_gain: float,
    observer_gains: Gains | None,
    step: float,
    discretization: str = "euler",
) -> tuple[np.ndarray, np.ndarray]:
    """(Phi_cl, Gamma_D) of one joint's linearized sampled closed loop (module docstring).

    surface_gain K and reaching_gain k in 1/s; observer_gains per joint (1/s, 1/s^2,
    1/s^3) or None for the SMC; step h in s. States (q m, q' m/s[, z1 m, z2 m/s, z3
    m/s^2]); input D, m/s^2.
    """
    K, k = surface_gain, reaching_gain
    phi, gamma = plant_zoh(step)
    fx = np.array([[-K * k, -(K + k)]])
    if observer_gains is None:
        return phi + gamma @ fx, gamma
    obs = discretize(observer_gains, step, discretization)  # type: ignore[arg-type]
    ad, bd = np.array(obs.ad), np.array(obs.bd)
    fz = np.array([[0.0, 0.0, -1.0]])
    c = np.array([[1.0, 0.0]])
    top = np.hstack([phi + gamma @ fx, gamma @ fz])
    bottom = np.hstack([bd[:, :1] @ c + bd[:, 1:] @ fx, ad + bd[:, 1:] @ fz])
    return np.vstack([top, bottom]), np.vstack([gamma, np.zeros((3, 1))])


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue magnitude, 1."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))
