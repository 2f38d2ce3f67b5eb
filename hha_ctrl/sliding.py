"""Sliding surface (eq. 5-6) and exponential reaching law (eq. 7), per joint.

``e = qd - q`` (m), ``S = e' + K e`` (m/s), and the reaching law
``S' = -lambda sgn(S) - k S`` (m/s^2). With a boundary layer ``phi > 0`` (m/s; not in
the paper, whose controllers use ``phi = 0``) ``sgn(S)`` is replaced by the saturation
``sat(S / phi)``. Scalar functions: the controllers call them once per joint.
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


def reaching_law(
    s: float, switching_gain: float, reaching_gain: float, boundary_layer: float = 0.0
) -> float:
    """Desired S' = -lambda sgn(S) - k S, m/s^2 (eq. 7).

    s: m/s; switching_gain lambda: m/s^2; reaching_gain k: 1/s; boundary_layer: m/s.
    """
    return -switching_gain * switching_function(s, boundary_layer) - reaching_gain * s
