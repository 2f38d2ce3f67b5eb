"""The plant against references written here from the paper or from first principles.

Nothing below takes its expected value from the code under test: the paper's numbers
(Section 4, eq. 20) are typed from the paper, the potential energy is summed here from
the named points of ``forward_kinematics`` and masses typed here, and the reference
trajectory is integrated by scipy from a right-hand side written here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hha_plant as hp

P = hp.ArmParams()

# --- Section 4 of the paper, typed from its text -------------------------------------

PAPER_SECTION_4 = {
    "l0": 0.5, "l1": 0.09, "l2": 0.15, "l3": 0.09, "l4": 0.05, "l6": 0.103, "l10": 0.065,
    "l11": 0.19, "l15": 0.28, "l30": 0.19, "rho2": 1.5, "rho3": 2.0, "rho4": 1.0, "m9": 0.5,
    "g": 9.8,
}  # fmt: skip
PAPER_INCLINE_DEG = 20.0  # Section 2.1: "the upward inclination of the upper arm is about 20°"


def test_arm_params_defaults_are_the_papers_section_4_numbers() -> None:
    for name, value in PAPER_SECTION_4.items():
        assert getattr(P, name) == value, name
    assert math.degrees(P.incline) == pytest.approx(PAPER_INCLINE_DEG, abs=1e-12)
    # the paper's arm: no extra payload, no scaling, eq. (20) as printed
    assert (P.payload_mass, P.mass_scale, P.disturbance_gain) == (0.0, 1.0, 1.0)


# --- Eq. (20), typed from the paper ----------------------------------------------------


def _sgn(x: float) -> float:
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def eq20(q: tuple, dq: tuple) -> np.ndarray:
    """F + tau_d of eq. (20), N, written out joint by joint as printed."""
    return np.array([
        10 + 20 * dq[0] + 20 * math.sin(q[0]) + 5 * _sgn(dq[0]),
        10 + 20 * dq[1] + 20 * math.sin(q[1]) + 5 * _sgn(dq[1]),
        8 + 15 * dq[2] + 15 * math.sin(q[2]) + 3 * _sgn(dq[2]),
    ])  # fmt: skip


# Poses and velocities with every q' non-zero, of both signs, and of different sizes, so
# that each of the twelve coefficients changes the result on its own.
STATES = [
    ((0.25, 0.15, 0.09), (0.3, -0.2, 0.4)),
    ((0.21, 0.19, 0.12), (-0.7, 0.05, -0.25)),
    ((0.30, 0.10, 0.05), (0.02, 1.1, -0.9)),
]


@pytest.mark.parametrize(("q", "dq"), STATES)
def test_disturbance_is_eq20_for_all_joints_and_coefficients(q: tuple, dq: tuple) -> None:
    np.testing.assert_allclose(hp.disturbance(q, dq), eq20(q, dq), rtol=1e-14, atol=1e-13)
    np.testing.assert_allclose(hp.disturbance(q, dq, gain=0.4), 0.4 * eq20(q, dq), rtol=1e-14)


@pytest.mark.parametrize(("q", "dq"), STATES)
def test_forward_dynamics_subtracts_eq20(q: tuple, dq: tuple) -> None:
    """The plant's acceleration is M^-1 (tau - C q' - G - eq. 20) with eq. (20) typed here
    (the integrator and the FMU use this path, not ``disturbance``)."""
    tau = (3.0, -2.0, 7.0)
    m = np.array(hp.mass_matrix(q, P))
    c = np.array(hp.coriolis_matrix(q, dq, P))
    g = np.array(hp.gravity_vector(q, P))
    expected = np.linalg.solve(m, np.array(tau) - c @ np.array(dq) - g - eq20(q, dq))
    got = hp.forward_dynamics(q, dq, tau, P)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    # and inverse_dynamics with the disturbance undoes it
    back = hp.inverse_dynamics(q, dq, got, P, include_disturbance=True)
    np.testing.assert_allclose(back, tau, rtol=1e-9, atol=1e-9)


# --- Gravity from a potential summed here ----------------------------------------------

# Moving bodies of hha_plant/README.md: (centre of mass as the named point or the middle of
# two named points, mass in kg). Paper masses: rho4 = 1 kg/m on S1, S2 (length 2 l1 =
# 0.18 m); rho2 = 1.5 kg/m on the handspike's leg AB (0.15 m), bar CB (0.103 m) and bar RB
# (sqrt(0.103^2 - 0.09^2) m); m9 = 0.5 kg for S3. rho3 = 2 kg/m on the forearm beam CD of
# the chosen length 0.30 m. Chosen (README table): motor M3 1.0 kg at G; wrist links at
# 1 kg/m: crank DE 0.065 m, rod EF 0.19 m, hand DI 0.28 m.
RB = math.sqrt(0.103**2 - 0.09**2)
BODIES: list[tuple[tuple[str, ...], float]] = [
    (("C",), 1.0 * 0.18),
    (("A",), 1.0 * 0.18),
    (("A", "B"), 1.5 * 0.15),
    (("C", "B"), 1.5 * 0.103),
    (("R", "B"), 1.5 * RB),
    (("C", "D"), 2.0 * 0.30),
    (("G",), 1.0),
    (("F",), 0.5),
    (("D", "E"), 1.0 * 0.065),
    (("E", "F"), 1.0 * 0.19),
    (("D", "I"), 1.0 * 0.28),
]


def potential(q: tuple, payload: float = 0.0) -> float:
    """V = g sum m z of the bodies' centres (z0 up, from forward_kinematics), J."""
    pts = hp.forward_kinematics(q, P)
    v = payload * pts["I"][2]
    for names, mass in BODIES:
        v += mass * sum(pts[n][2] for n in names) / len(names)
    return 9.8 * v


GRAVITY_POSES = [
    (0.25, 0.15, 0.09),
    (0.22, 0.17, 0.10),
    (0.20, 0.20, 0.06),
    (0.30, 0.10, 0.12),
    (0.19, 0.21, 0.045),
    (0.31, 0.09, 0.135),
]


def test_total_moving_mass_is_the_documented_3_45_kg() -> None:
    assert sum(m for _, m in BODIES) == pytest.approx(3.45, abs=0.005)


@pytest.mark.parametrize("q", GRAVITY_POSES)
def test_gravity_is_the_gradient_of_the_potential_summed_from_the_points(q: tuple) -> None:
    eps = 1e-6
    numeric = []
    for j in range(3):
        qp, qm = list(q), list(q)
        qp[j] += eps
        qm[j] -= eps
        numeric.append((potential(tuple(qp)) - potential(tuple(qm))) / (2 * eps))
    np.testing.assert_allclose(hp.gravity_vector(q, P), numeric, rtol=1e-6, atol=1e-6)


def test_payload_weighs_on_the_gradient_too() -> None:
    q, eps, mass = (0.24, 0.16, 0.08), 1e-6, 0.7
    heavy = P.replace(payload_mass=mass)
    for j in range(3):
        qp, qm = list(q), list(q)
        qp[j] += eps
        qm[j] -= eps
        fd = (potential(tuple(qp), mass) - potential(tuple(qm), mass)) / (2 * eps)
        assert hp.gravity_vector(q, heavy)[j] == pytest.approx(fd, rel=1e-6, abs=1e-6)


def test_gravity_direction_against_the_20_degree_incline() -> None:
    """Pushing both upper-arm tubes in antiphase translates the elbow along the upper
    arm: the gravity force along that motion is the total weight of what moves with it
    times sin(20°). Gravity tilted by another angle fails this directly."""
    q = (0.25, 0.15, 0.09)
    g = hp.gravity_vector(q, P)
    # d/dq1 - d/dq2 moves every point behind C by -1 along x1 (away from Q), S2 by -1 too;
    # d(z0)/ds of a translation by -1 along x1 is -sin(20°).
    moving = sum(m for _, m in BODIES)
    assert g[0] - g[1] == pytest.approx(-9.8 * math.sin(math.radians(20.0)) * moving, rel=1e-9)


# --- solve_ivp reference with eq. (20) on ----------------------------------------------

Q0 = (0.24, 0.16, 0.08)
DQ0 = (0.05, -0.04, 0.03)


def _thrust() -> tuple[float, float, float]:
    """Constant thrust: what holds the arm against gravity and eq. (20) at the start, plus a
    push along each initial velocity, so no q' reverses (checked) and sgn(q') is constant."""
    hold = np.array(hp.gravity_vector(Q0, P)) + eq20(Q0, DQ0)
    return tuple(hold + np.array([1.0, -1.0, 0.2]))  # type: ignore[return-value]


def _rhs(_t: float, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Written here: q'' = M^-1 (tau - C q' - G - eq. 20), M, C, G by the plant's functions
    (checked against energy, the Christoffel symbols and the potential above)."""
    q, dq = tuple(y[:3]), tuple(y[3:])
    m = np.array(hp.mass_matrix(q, P))
    c = np.array(hp.coriolis_matrix(q, dq, P))
    g = np.array(hp.gravity_vector(q, P))
    return np.concatenate([y[3:], np.linalg.solve(m, tau - c @ y[3:] - g - eq20(q, dq))])


T_END, H = 0.4, 1e-3


@pytest.fixture(scope="module")
def reference_solution():
    tau = np.array(_thrust())
    times = np.arange(round(T_END / H) + 1) * H
    sol = solve_ivp(
        _rhs, (0.0, T_END), [*Q0, *DQ0], args=(tau,), method="DOP853",
        rtol=1e-11, atol=1e-13, t_eval=times, dense_output=True,
    )  # fmt: skip
    assert sol.success
    # the sign of every q' is that of DQ0 over the whole interval (no Coulomb switch)
    fine = sol.sol(np.linspace(0.0, T_END, 4001))
    for j in range(3):
        assert np.all(np.sign(fine[3 + j]) == np.sign(DQ0[j])), j
    return sol.y.T


def test_integrator_matches_solve_ivp_with_eq20_on(reference_solution) -> None:
    """RK4 at h = 1 ms on a smooth piece (no sgn switch) has a global error of order
    h^4 times the motion's fourth derivative, about 1e-12 m here (measured 5.4e-13 m in
    position, 9e-12 m/s in velocity); the bounds 1e-9 m and 1e-8 m/s leave three orders of
    margin. A coefficient of eq. (20) off by 10 % moves the arm by far more (joint 3's
    viscous coefficient divided by ten runs S3 out of its stroke before 0.4 s)."""
    tau = _thrust()
    traj = hp.simulate_open_loop(Q0, DQ0, lambda t: tau, T_END, H, P)
    ours = np.array([(*q, *dq) for _, q, dq in traj])
    ref = reference_solution
    assert np.abs(ours[:, :3] - ref[:, :3]).max() < 1e-9
    assert np.abs(ours[:, 3:] - ref[:, 3:]).max() < 1e-8
    # it moved and the velocities changed, so eq. (20)'s terms acted
    assert np.abs(ref[-1, :3] - np.array(Q0)).min() > 5e-3


def test_fmu_matches_solve_ivp_with_eq20_on(reference_solution, hha_instance) -> None:
    """The FMU (fmpy, fixed communication step h) against the same reference."""
    tau = _thrust()
    inst = hha_instance()
    inst.initialize(q1_0=Q0[0], q2_0=Q0[1], q3_0=Q0[2], dq1_0=DQ0[0], dq2_0=DQ0[1],
                    dq3_0=DQ0[2])  # fmt: skip
    inst.set(tau1=tau[0], tau2=tau[1], tau3=tau[2])
    rows = [inst.get("q1", "q2", "q3", "dq1", "dq2", "dq3")]
    for n in range(round(T_END / H)):
        assert inst.step(n * H, H) == 0
        rows.append(inst.get("q1", "q2", "q3", "dq1", "dq2", "dq3"))
    ours = np.array(rows)
    assert np.abs(ours[:, :3] - reference_solution[:, :3]).max() < 1e-9
    assert np.abs(ours[:, 3:] - reference_solution[:, 3:]).max() < 1e-8
    d = inst.get("D1", "D2", "D3")
    np.testing.assert_allclose(d, eq20(tuple(ours[-1, :3]), tuple(ours[-1, 3:])), rtol=1e-9)


# --- Tubes held by friction, from M, C, G and eq. (20) written here --------------------

STUCK_CASES = [
    # (q, dq with the stuck tubes at rest, thrust, stuck, gain of eq. 20)
    ((0.25, 0.15, 0.09), (0.3, 0.0, -0.4), (3.0, -2.0, 7.0), (False, True, False), 0.7),
    ((0.21, 0.19, 0.12), (0.0, -0.6, 0.0), (-4.0, 6.0, 1.5), (True, False, True), 0.7),
    ((0.30, 0.10, 0.05), (0.0, 0.0, 0.8), (2.0, 1.0, -3.0), (True, True, False), 0.1),
    ((0.24, 0.16, 0.10), (0.2, -0.3, 0.5), (1.0, 2.0, 3.0), (False, False, False), 0.7),
]


@pytest.mark.parametrize(("q", "dq", "tau", "stuck", "k"), STUCK_CASES)
def test_stuck_tubes_from_the_equations_of_motion(q, dq, tau, stuck, k) -> None:
    """The integrator's model of a tube held by Coulomb friction (``accel_stuck``): the
    held tubes do not accelerate, the others follow M q'' + C q' + G + eq. (20) = tau with
    their Coulomb sign, and the friction a held tube needs (the unknown force in its own
    row) over the Coulomb force k*5 N (k*3 N) is the reported ratio (0 for a sliding
    tube). Solved here with numpy, with moving tubes of both signs so that every term
    acts, and with no tube held (the plain equations of motion)."""
    from hha_plant.dynamics import accel_stuck

    p = P.replace(disturbance_gain=k)
    m = np.array(hp.mass_matrix(q, p))
    rhs = np.array(tau) - np.array(hp.coriolis_matrix(q, dq, p)) @ np.array(dq)
    rhs -= np.array(hp.gravity_vector(q, p)) + k * eq20(q, dq)  # sgn(0) = 0 for held tubes
    free = [j for j in range(3) if not stuck[j]]
    acc = np.zeros(3)
    acc[free] = np.linalg.solve(m[np.ix_(free, free)], rhs[free])
    coulomb = k * np.array([5.0, 5.0, 3.0])
    ratio = np.zeros(3)
    for j in range(3):
        if stuck[j]:
            ratio[j] = (rhs[j] - m[j] @ acc) / coulomb[j]
    signs = [_sgn(v) for v in dq]
    got = accel_stuck(*q, *dq, *tau, p, *signs, stuck)
    np.testing.assert_allclose(got[:3], acc, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got[3:], ratio, rtol=1e-9, atol=1e-12)
    assert all(got[j] == 0.0 for j in range(3) if stuck[j])
    assert any(abs(r) > 0.05 for r in ratio) or not any(stuck)  # held tubes need friction


def test_a_held_tube_without_friction_cannot_stick() -> None:
    """With eq. (20) off there is no Coulomb force: the ratio of a held tube is infinite,
    signed like the force it would need (so any check |s*| <= 1 lets it go)."""
    from hha_plant.dynamics import accel_stuck

    p = P.replace(disturbance_gain=0.0)
    q, dq = (0.25, 0.15, 0.09), (0.0, 0.0, 0.0)
    g = hp.gravity_vector(q, p)
    for push, sign in ((1.0, 1.0), (-1.0, -1.0)):
        tau = (g[0] + push, g[1], g[2])
        got = accel_stuck(*q, *dq, *tau, p, 0.0, 0.0, 0.0, (True, False, False))
        assert got[3] == sign * math.inf
        assert got[0] == 0.0 and got[4:] == (0.0, 0.0)


@pytest.mark.parametrize(
    ("q", "dq"), [((0.25, 0.15, 0.09), (0.0, 0.0, 0.0)), ((0.22, 0.17, 0.1), (0.0, 0.3, 0.0))]
)
def test_forward_dynamics_at_rest_takes_sgn_0_as_0(q: tuple, dq: tuple) -> None:
    """eq. (20)'s sgn(q') is 0 for a tube at rest in the plain acceleration (the integrator
    decides sticking separately)."""
    tau = (3.0, -2.0, 7.0)
    m = np.array(hp.mass_matrix(q, P))
    c = np.array(hp.coriolis_matrix(q, dq, P))
    g = np.array(hp.gravity_vector(q, P))
    expected = np.linalg.solve(m, np.array(tau) - c @ np.array(dq) - g - eq20(q, dq))
    np.testing.assert_allclose(hp.forward_dynamics(q, dq, tau, P), expected, rtol=1e-9)
