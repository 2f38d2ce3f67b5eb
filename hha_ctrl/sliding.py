"""Sliding surface (eq. 5-6) and the acceleration that realises the exponential reaching
law (eq. 7), per joint: the functions the controllers' step calls.

``e = qd - q`` (m), ``S = e' + K e`` (m/s). The controllers command the nominal
acceleration ``a = qd'' + K e' + lambda sgn(S) + k S - z3`` (m/s^2): with the plant's
``q'' = a + D`` and an observer that tracks D (``z3 = D``), ``S' = qd'' - q'' + K e'`` is
the reaching law ``S' = -lambda sgn(S) - k S``. With a boundary layer ``phi > 0`` (m/s;
not in the paper, whose controllers use ``phi = 0``) ``sgn(S)`` is replaced by the
saturation ``sat(S / phi)``. Scalar functions: the controllers call them once per joint.
"""

from __future__ import annotations


def sliding_surface(e: float, de: float, surface_gain: float) -> float:
    """S = e' + K e, m/s. e: tracking error, m; de: its rate, m/s; K: 1/s."""
    return de + surface_gain * e


def switching_function(s: float, boundary_layer: float = 0.0) -> float:
    """sgn(S) for ``boundary_layer == 0`` (sgn(0) = 0), else sat(S / boundary_layer); 1."""
    if boundary_layer > 0.0:
        x = s / boundary_layer
        return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


def commanded_acceleration(
    desired_acceleration: float, de: float, s: float, surface_gain: float,
    switching_gain: float, reaching_gain: float, disturbance: float,
    boundary_layer: float = 0.0,
) -> float:  # fmt: skip
    """a = qd'' + K e' + lambda sgn(S) + k S - z3, m/s^2, summed left to right (eq. 8-10
    and 13-14 divided by M0).

    desired_acceleration qd'': m/s^2; de e': m/s; s S: m/s; surface_gain K: 1/s;
    switching_gain lambda: m/s^2; reaching_gain k: 1/s; disturbance z3 (the ESO's
    estimate of D, 0 without an observer): m/s^2; boundary_layer phi: m/s.
    """
    return (
        desired_acceleration
        + surface_gain * de
        + switching_gain * switching_function(s, boundary_layer)
        + reaching_gain * s
        - disturbance
    )
