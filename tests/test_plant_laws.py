"""Physical laws the plant must obey, checked independently of the generated code."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hha_plant as hp

P = hp.ArmParams()
(Q1_LO, Q1_HI), (Q2_LO, Q2_HI), (Q3_LO, Q3_HI) = P.stroke_ranges


def poses(margin: float = 1e-4) -> st.SearchStrategy[tuple[float, float, float]]:
    """Poses inside the stroke box, ``margin`` (m) from its faces for finite differences."""
    return st.tuples(
        st.floats(Q1_LO + margin, Q1_HI - margin),
        st.floats(Q2_LO + margin, Q2_HI - margin),
        st.floats(Q3_LO + margin, Q3_HI - margin),
    )


def velocities() -> st.SearchStrategy[tuple[float, float, float]]:
    v = st.floats(-2.0, 2.0)
    return st.tuples(v, v, v)


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


@settings(max_examples=300, deadline=None)
@given(q=poses())
def test_loop_closures_hold(q: tuple[float, float, float]) -> None:
    pts = hp.points_upper_arm_frame(q, P)
    assert _dist(pts["A"], pts["B"]) == pytest.approx(P.l2, abs=1e-12)
    assert _dist(pts["B"], pts["C"]) == pytest.approx(P.l6, abs=1e-12)
    assert _dist(pts["R"], pts["C"]) == pytest.approx(P.l3, abs=1e-12)
    assert _dist(pts["C"], pts["D"]) == pytest.approx(P.l5, abs=1e-12)
    assert _dist(pts["D"], pts["E"]) == pytest.approx(P.l10, abs=1e-12)
    assert _dist(pts["E"], pts["F"]) == pytest.approx(P.l11, abs=1e-12)
    assert _dist(pts["D"], pts["I"]) == pytest.approx(P.l15, abs=1e-12)
    assert _dist(pts["G"], pts["F"]) == pytest.approx(q[2], abs=1e-12)
    assert _dist(pts["O"], pts["Q"]) == pytest.approx(P.l0, abs=1e-12)
    assert _dist(pts["O"], pts["A"]) == pytest.approx(q[1], abs=1e-12)
    assert _dist(pts["Q"], pts["C"]) == pytest.approx(q[0], abs=1e-12)
    # right angle at R (|RB| follows from it) and F on the forearm line C-D
    rb = np.subtract(pts["B"], pts["R"])
    rc = np.subtract(pts["C"], pts["R"])
    assert float(rb @ rc) == pytest.approx(0.0, abs=1e-12)
    cd = np.subtract(pts["D"], pts["C"])
    cf = np.subtract(pts["F"], pts["C"])
    assert float(cd[0] * cf[1] - cd[1] * cf[0]) == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(q=poses())
def test_mass_matrix_symmetric_positive_definite(q: tuple[float, float, float]) -> None:
    m = np.array(hp.mass_matrix(q, P))
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0


def test_mass_matrix_positive_definite_on_dense_grid() -> None:
    worst = math.inf
    for q1 in np.linspace(Q1_LO, Q1_HI, 15):
        for q2 in np.linspace(Q2_LO, Q2_HI, 15):
            for q3 in np.linspace(Q3_LO, Q3_HI, 9):
                worst = min(worst, np.linalg.eigvalsh(np.array(hp.mass_matrix((q1, q2, q3), P)))[0])
    assert worst > 0.1  # kg: the smallest eigenvalue stays well clear of zero


# Bodies as listed in hha_plant/README.md, rebuilt from the named points only:
# (centre-of-mass function, mass, rotational inertia about the centre, angle function)
def _bodies(p: hp.ArmParams):
    k = p.mass_scale

    def mid(a: str, b: str):
        return lambda pts: ((pts[a][0] + pts[b][0]) / 2, (pts[a][1] + pts[b][1]) / 2)

    def ang(a: str, b: str):
        return lambda pts: math.atan2(pts[b][1] - pts[a][1], pts[b][0] - pts[a][0])

    def at(a: str):
        return lambda pts: pts[a]

    def rod(a: str, b: str, rho: float, length: float):
        m = k * rho * length
        return (mid(a, b), m, m * length**2 / 12, ang(a, b))

    rb = math.sqrt(p.l6**2 - p.l3**2)
    m_s3 = k * p.m9
    return [
        (at("C"), k * p.rho4 * 2 * p.l1, 0.0, None),
        (at("A"), k * p.rho4 * 2 * p.l1, 0.0, None),
        rod("A", "B", p.rho2, p.l2),
        rod("C", "B", p.rho2, p.l6),
        rod("R", "B", p.rho2, rb),
        rod("C", "D", p.rho3, p.l5),
        (at("G"), k * p.motor3_mass, k * p.motor3_inertia, ang("C", "D")),
        (at("F"), m_s3, m_s3 * (2 * p.l30) ** 2 / 12, ang("C", "D")),
        rod("D", "E", p.rho_wrist, p.l10),
        rod("D", "I", p.rho_wrist, p.l15),
        (at("I"), p.payload_mass, 0.0, None),
        rod("E", "F", p.rho_wrist, p.l11),
    ]


def _kinetic_energy_from_points(q: np.ndarray, dq: np.ndarray, p: hp.ArmParams) -> float:
    eps = 1e-6
    plus = hp.points_upper_arm_frame(tuple(q + eps * dq), p)
    minus = hp.points_upper_arm_frame(tuple(q - eps * dq), p)
    energy = 0.0
    for com, mass, inertia, angle in _bodies(p):
        v = (np.subtract(com(plus), com(minus))) / (2 * eps)
        energy += 0.5 * mass * float(v @ v)
        if angle is not None:
            d = angle(plus) - angle(minus)
            d = (d + math.pi) % (2 * math.pi) - math.pi
            energy += 0.5 * inertia * (d / (2 * eps)) ** 2
    return energy


@settings(max_examples=60, deadline=None)
@given(q=poses(), dq=velocities())
def test_kinetic_energy_matches_point_velocities(q: tuple, dq: tuple) -> None:
    p = P.replace(payload_mass=0.3, mass_scale=1.3)
    qa, va = np.array(q), np.array(dq)
    m = np.array(hp.mass_matrix(q, p))
    expected = _kinetic_energy_from_points(qa, va, p)
    assert 0.5 * va @ m @ va == pytest.approx(expected, rel=1e-6, abs=1e-9)


def _mdot(q: np.ndarray, dq: np.ndarray, p: hp.ArmParams) -> np.ndarray:
    eps = 1e-6
    return (
        np.array(hp.mass_matrix(tuple(q + eps * dq), p))
        - np.array(hp.mass_matrix(tuple(q - eps * dq), p))
    ) / (2 * eps)


@settings(max_examples=200, deadline=None)
@given(q=poses(), dq=velocities())
def test_mdot_minus_2c_is_skew_symmetric(q: tuple, dq: tuple) -> None:
    qa, va = np.array(q), np.array(dq)
    n = _mdot(qa, va, P) - 2 * np.array(hp.coriolis_matrix(q, dq, P))
    scale = max(1.0, float(np.abs(_mdot(qa, va, P)).max()))
    assert np.abs(n + n.T).max() <= 1e-6 * scale


@settings(max_examples=200, deadline=None)
@given(q=poses())
def test_gravity_is_gradient_of_potential(q: tuple) -> None:
    eps = 1e-6
    g = hp.gravity_vector(q, P)
    for j in range(3):
        qp, qm = list(q), list(q)
        qp[j] += eps
        qm[j] -= eps
        fd = (hp.potential_energy(qp, P) - hp.potential_energy(qm, P)) / (2 * eps)
        assert g[j] == pytest.approx(fd, rel=1e-6, abs=1e-8)


@settings(max_examples=100, deadline=None)
@given(q=poses())
def test_wrist_jacobian_matches_finite_differences(q: tuple) -> None:
    eps = 1e-7
    jac = np.array(hp.wrist_jacobian(q, P))
    for j in range(3):
        qp, qm = list(q), list(q)
        qp[j] += eps
        qm[j] -= eps
        fd = np.array(hp.forward_kinematics(qp, P)["I"]) - np.array(
            hp.forward_kinematics(qm, P)["I"]
        )
        np.testing.assert_allclose(jac[:, j], fd / (2 * eps), rtol=1e-5, atol=1e-7)


def test_coriolis_from_lagrange_equations_numerically() -> None:
    """C(q, dq) dq equals dM/dt dq - 1/2 d(dq^T M dq)/dq (Euler-Lagrange), by differences."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        lo = np.array([Q1_LO, Q2_LO, Q3_LO]) + 0.01
        hi = np.array([Q1_HI, Q2_HI, Q3_HI]) - 0.01
        q = rng.uniform(lo, hi)
        dq = rng.uniform(-1, 1, 3)
        eps = 1e-6
        grad = np.zeros(3)
        for j in range(3):
            e = np.zeros(3)
            e[j] = eps
            tp = dq @ np.array(hp.mass_matrix(tuple(q + e), P)) @ dq
            tm = dq @ np.array(hp.mass_matrix(tuple(q - e), P)) @ dq
            grad[j] = (tp - tm) / (2 * eps)
        expected = _mdot(q, dq, P) @ dq - 0.5 * grad
        got = np.array(hp.coriolis_matrix(tuple(q), tuple(dq), P)) @ dq
        np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6)


@settings(max_examples=200, deadline=None)
@given(q=poses(), dq=velocities())
def test_bias_force_equals_christoffel_coriolis(q: tuple, dq: tuple) -> None:
    """The integrator's h = sum_b J^T m (dJ/dt dq) and the public Christoffel C(q, dq) dq
    are two separate derivations of the same vector."""
    from hha_plant import generated_dynamics as gen

    h = np.array(gen.dynamics_terms(*q, *dq, P.coefficients)[6:9])
    c_dq = np.array(hp.coriolis_matrix(q, dq, P)) @ np.array(dq)
    np.testing.assert_allclose(h, c_dq, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(c_dq).max()))


@settings(max_examples=200, deadline=None)
@given(q=poses(0.0), dq=velocities(), ddq=velocities())
def test_inverse_dynamics_of_a_fixed_model_is_inverse_dynamics(q, dq, ddq) -> None:
    # the controllers' per-step form: the same numbers, bit for bit
    assert hp.inverse_dynamics_of(P)(q, dq, ddq) == hp.inverse_dynamics(q, dq, ddq, P)


@pytest.mark.parametrize("joint", [0, 1, 2])
@pytest.mark.parametrize("where", ["below", "above", "nan"])
def test_inverse_dynamics_of_refuses_a_pose_outside_a_stroke(joint: int, where: str) -> None:
    q = list(hp.PAPER_INITIAL_POSITION)
    lo, hi = P.stroke_ranges[joint]
    q[joint] = {"below": lo - 1e-9, "above": hi + 1e-9, "nan": math.nan}[where]
    with pytest.raises(hp.ParameterError, match=f"q{joint + 1} = .* outside the stroke") as exc:
        hp.inverse_dynamics_of(P)(tuple(q), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert exc.value.field == f"q{joint + 1}"
