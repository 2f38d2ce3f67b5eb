"""The arm's dynamics ``M(q) q'' + C(q, q') q' + G(q) + F + tau_d = tau`` (SI units).

Pure functions of plain Python floats (no numpy: the FMU runs this code and must
not import numpy). Matrices are returned as tuples of rows; ``numpy.array`` of
the result gives the usual 3x3 array.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from hha_plant import generated_dynamics as gen
from hha_plant.params import ArmParams, check_in_stroke

Vector3 = tuple[float, float, float]
Matrix3 = tuple[Vector3, Vector3, Vector3]

#: Eq. (20) of the paper, per joint: (constant N, viscous N s/m, sin(q) N, Coulomb N).
#: The paper writes ``sin(q_i)`` with q_i in metres; we keep that literally.
DISTURBANCE_COEFFICIENTS: tuple[tuple[float, float, float, float], ...] = (
    (10.0, 20.0, 20.0, 5.0),
    (10.0, 20.0, 20.0, 5.0),
    (8.0, 15.0, 15.0, 3.0),
)


def sign(x: float) -> float:
    """sgn(x): 1, -1, or 0 at 0 (the Coulomb sign of a velocity)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def mass_matrix(q: Sequence[float], p: ArmParams) -> Matrix3:
    """Inertia matrix M(q), kg (symmetric positive definite inside the stroke).

    q: slip-tube positions (q1, q2, q3), m.
    """
    check_in_stroke(q, p)
    m11, m12, m13, m22, m23, m33 = gen.mass_entries(q[0], q[1], q[2], p.coefficients)
    return ((m11, m12, m13), (m12, m22, m23), (m13, m23, m33))


def coriolis_matrix(q: Sequence[float], dq: Sequence[float], p: ArmParams) -> Matrix3:
    """Coriolis/centripetal matrix C(q, q') from the Christoffel symbols of M, kg/s.

    q: positions, m; dq: velocities, m/s. ``dM/dt - 2 C`` is skew-symmetric.
    """
    check_in_stroke(q, p)
    e = gen.coriolis_entries(q[0], q[1], q[2], dq[0], dq[1], dq[2], p.coefficients)
    return ((e[0], e[1], e[2]), (e[3], e[4], e[5]), (e[6], e[7], e[8]))


def gravity_vector(q: Sequence[float], p: ArmParams) -> Vector3:
    """Gravity force G(q) = dV/dq on each slip tube, N. q: positions, m."""
    check_in_stroke(q, p)
    return gen.gravity_entries(q[0], q[1], q[2], p.coefficients)


def potential_energy(q: Sequence[float], p: ArmParams) -> float:
    """Gravitational potential energy V(q), J. q: positions, m."""
    check_in_stroke(q, p)
    return gen.potential_energy(q[0], q[1], q[2], p.coefficients)[0]


def total_energy(q: Sequence[float], dq: Sequence[float], p: ArmParams) -> float:
    """Kinetic plus potential energy, J. q: positions, m; dq: velocities, m/s."""
    m = mass_matrix(q, p)
    kinetic = 0.5 * sum(dq[i] * m[i][j] * dq[j] for i in range(3) for j in range(3))
    return kinetic + potential_energy(q, p)


def disturbance(q: Sequence[float], dq: Sequence[float], gain: float = 1.0) -> Vector3:
    """Lumped uncertainty and disturbance force ``F + tau_d`` of eq. (20), N per joint.

    ``10 + 20 q1' + 20 sin(q1) + 5 sgn(q1')`` (joint 2 alike), and
    ``8 + 15 q3' + 15 sin(q3) + 3 sgn(q3')``; ``gain`` scales all of it (1 = paper).
    q: positions, m; dq: velocities, m/s.
    """
    return tuple(  # type: ignore[return-value]
        gain * (a + b * dq[i] + c * math.sin(q[i]) + d * sign(dq[i]))
        for i, (a, b, c, d) in enumerate(DISTURBANCE_COEFFICIENTS)
    )


def solve_symmetric3(
    m11: float, m12: float, m13: float, m22: float, m23: float, m33: float,
    b1: float, b2: float, b3: float,
) -> Vector3:  # fmt: skip
    """Solve ``M x = b`` for symmetric 3x3 M by cofactors (plain floats, no numpy)."""
    c11 = m22 * m33 - m23 * m23
    c12 = m13 * m23 - m12 * m33
    c13 = m12 * m23 - m13 * m22
    det = m11 * c11 + m12 * c12 + m13 * c13
    c22 = m11 * m33 - m13 * m13
    c23 = m12 * m13 - m11 * m23
    c33 = m11 * m22 - m12 * m12
    inv = 1.0 / det
    return (
        (c11 * b1 + c12 * b2 + c13 * b3) * inv,
        (c12 * b1 + c22 * b2 + c23 * b3) * inv,
        (c13 * b1 + c23 * b2 + c33 * b3) * inv,
    )


def forward_dynamics(
    q: Sequence[float], dq: Sequence[float], tau: Sequence[float], p: ArmParams
) -> Vector3:
    """Accelerations q'' = M^-1 (tau - C q' - G - F - tau_d), m/s^2, of the full plant.

    The disturbance of eq. (20) is included, scaled by ``p.disturbance_gain``.
    q: m; dq: m/s; tau: motor thrusts, N.
    """
    check_in_stroke(q, p)
    return _accel(q[0], q[1], q[2], dq[0], dq[1], dq[2], tau[0], tau[1], tau[2], p)


def _accel(
    q1: float, q2: float, q3: float, v1: float, v2: float, v3: float,
    t1: float, t2: float, t3: float, p: ArmParams,
) -> Vector3:  # fmt: skip
    return accel_signed(
        q1, q2, q3, v1, v2, v3, t1, t2, t3, p, sign(v1), sign(v2), sign(v3)
    )  # fmt: skip


def accel_signed(
    q1: float, q2: float, q3: float, v1: float, v2: float, v3: float,
    t1: float, t2: float, t3: float, p: ArmParams, s1: float, s2: float, s3: float,
) -> Vector3:  # fmt: skip
    """Accelerations with the Coulomb signs of eq. (20) given (s_i in {-1, 0, 1}) instead of
    taken from v: the integrator holds them over an interval between velocity reversals."""
    m11, m12, m13, m22, m23, m33, h1, h2, h3, g1, g2, g3 = gen.dynamics_terms(
        q1, q2, q3, v1, v2, v3, p.coefficients
    )
    k = p.disturbance_gain
    if k:
        (a1, b1, c1, e1), (a2, b2, c2, e2), (a3, b3, c3, e3) = DISTURBANCE_COEFFICIENTS
        h1 += k * (a1 + b1 * v1 + c1 * math.sin(q1) + e1 * s1)
        h2 += k * (a2 + b2 * v2 + c2 * math.sin(q2) + e2 * s2)
        h3 += k * (a3 + b3 * v3 + c3 * math.sin(q3) + e3 * s3)
    return solve_symmetric3(
        m11, m12, m13, m22, m23, m33, t1 - h1 - g1, t2 - h2 - g2, t3 - h3 - g3
    )  # fmt: skip


def accel_stuck(
    q1: float, q2: float, q3: float, v1: float, v2: float, v3: float,
    t1: float, t2: float, t3: float, p: ArmParams, s1: float, s2: float, s3: float,
    stuck: tuple[bool, bool, bool],
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """Accelerations (m/s^2) with the ``stuck`` tubes held at rest by Coulomb friction,
    and for each stuck tube the sign ratio s* = (friction force needed) / (Coulomb force
    of eq. 20) (|s*| <= 1 while it can stick; 0 for tubes that slide with signs s_i)."""
    m11, m12, m13, m22, m23, m33, h1, h2, h3, g1, g2, g3 = gen.dynamics_terms(
        q1, q2, q3, v1, v2, v3, p.coefficients
    )
    k = p.disturbance_gain
    (a1, b1, c1, e1), (a2, b2, c2, e2), (a3, b3, c3, e3) = DISTURBANCE_COEFFICIENTS
    coulomb = (k * e1, k * e2, k * e3)
    signs = (s1, s2, s3)
    f = [
        t1 - h1 - g1 - k * (a1 + b1 * v1 + c1 * math.sin(q1)),
        t2 - h2 - g2 - k * (a2 + b2 * v2 + c2 * math.sin(q2)),
        t3 - h3 - g3 - k * (a3 + b3 * v3 + c3 * math.sin(q3)),
    ]
    rows = [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]]
    rhs = list(f)
    for j in range(3):
        if stuck[j]:
            rows[j] = [1.0 if i == j else 0.0 for i in range(3)]
            rhs[j] = 0.0
        else:
            rhs[j] -= coulomb[j] * signs[j]
    acc = _solve3(rows, rhs)
    full = ((m11, m12, m13), (m12, m22, m23), (m13, m23, m33))
    ratio = [0.0, 0.0, 0.0]
    for j in range(3):
        if stuck[j]:
            needed = f[j] - sum(full[j][i] * acc[i] for i in range(3))
            ratio[j] = needed / coulomb[j] if coulomb[j] > 0 else math.copysign(math.inf, needed)
    return (acc[0], acc[1], acc[2], ratio[0], ratio[1], ratio[2])


def _solve3(a: list[list[float]], b: list[float]) -> Vector3:
    """Solve a general 3x3 system by Cramer's rule (plain floats)."""
    (a11, a12, a13), (a21, a22, a23), (a31, a32, a33) = a
    c11 = a22 * a33 - a23 * a32
    c12 = a23 * a31 - a21 * a33
    c13 = a21 * a32 - a22 * a31
    inv = 1.0 / (a11 * c11 + a12 * c12 + a13 * c13)
    b1, b2, b3 = b
    return (
        (b1 * c11 + b2 * (a13 * a32 - a12 * a33) + b3 * (a12 * a23 - a13 * a22)) * inv,
        (b1 * c12 + b2 * (a11 * a33 - a13 * a31) + b3 * (a13 * a21 - a11 * a23)) * inv,
        (b1 * c13 + b2 * (a12 * a31 - a11 * a32) + b3 * (a11 * a22 - a12 * a21)) * inv,
    )


def inverse_dynamics(
    q: Sequence[float], dq: Sequence[float], ddq: Sequence[float], p: ArmParams,
    include_disturbance: bool = False,
) -> Vector3:  # fmt: skip
    """Thrust tau = M q'' + C q' + G (+ F + tau_d if asked) for a given motion, N.

    q: m; dq: m/s; ddq: m/s^2.
    """
    check_in_stroke(q, p)
    m11, m12, m13, m22, m23, m33, h1, h2, h3, g1, g2, g3 = gen.dynamics_terms(
        q[0], q[1], q[2], dq[0], dq[1], dq[2], p.coefficients
    )
    d = disturbance(q, dq, p.disturbance_gain) if include_disturbance else (0.0, 0.0, 0.0)
    a1, a2, a3 = ddq
    return (
        m11 * a1 + m12 * a2 + m13 * a3 + h1 + g1 + d[0],
        m12 * a1 + m22 * a2 + m23 * a3 + h2 + g2 + d[1],
        m13 * a1 + m23 * a2 + m33 * a3 + h3 + g3 + d[2],
    )


def inverse_dynamics_of(p: ArmParams) -> Callable[[Vector3, Vector3, Vector3], Vector3]:
    """``inverse_dynamics(q, dq, ddq, p)`` (disturbance off) for a fixed ``p``, as a
    function of the motion alone, N.

    The same arithmetic in the same order (without the zero disturbance's ``+ 0.0``, the
    results are bit-identical but for the sign of an exact zero); what it saves per call
    is the lookups of ``p``'s coefficients and stroke ranges, done once here, and the
    general stroke check, replaced by three chained comparisons (a q outside a stroke,
    or nan, still raises the ``ParameterError`` of :func:`check_in_stroke`). For a
    controller that evaluates its nominal model at every step.
    """
    coefficients = p.coefficients
    (lo1, hi1), (lo2, hi2), (lo3, hi3) = p.stroke_ranges
    terms = gen.dynamics_terms

    def thrust(q: Vector3, dq: Vector3, ddq: Vector3) -> Vector3:
        q1, q2, q3 = q
        if not (lo1 <= q1 <= hi1 and lo2 <= q2 <= hi2 and lo3 <= q3 <= hi3):
            check_in_stroke(q, p)  # raises, naming the joint
        m11, m12, m13, m22, m23, m33, h1, h2, h3, g1, g2, g3 = terms(
            q1, q2, q3, dq[0], dq[1], dq[2], coefficients
        )
        a1, a2, a3 = ddq
        return (
            m11 * a1 + m12 * a2 + m13 * a3 + h1 + g1,
            m12 * a1 + m22 * a2 + m23 * a3 + h2 + g2,
            m13 * a1 + m23 * a2 + m33 * a3 + h3 + g3,
        )

    return thrust
