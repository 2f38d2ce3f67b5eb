"""The fixed-step integrator: energy, static balance, agreement with scipy, bad input."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hha_plant as hp

P = hp.ArmParams()
NO_DIST = P.replace(disturbance_gain=0.0)
Q_MID = (0.25, 0.15, 0.09)


def _relative_energy_drift(p: hp.ArmParams, tau: tuple, dq0: tuple, t_end: float) -> tuple:
    """Largest |E(t) - E(0)| over the run, relative to the largest kinetic energy, and how
    far the arm moved (m). E = T + V - tau.q: a constant thrust is a conservative force."""

    def energy(q: tuple, dq: tuple) -> float:
        return hp.total_energy(q, dq, p) - sum(t * x for t, x in zip(tau, q, strict=True))

    traj = hp.simulate_open_loop(Q_MID, dq0, lambda t: tau, t_end, 1e-3, p)
    energies = np.array([energy(q, dq) for _, q, dq in traj])
    kinetic = np.array([energy(q, dq) - energy(q, (0, 0, 0)) for _, q, dq in traj])
    moved = max(abs(traj[-1][1][j] - Q_MID[j]) for j in range(3))
    return float(np.abs(energies - energies[0]).max() / kinetic.max()), moved


def test_energy_conserved_coasting_without_thrust() -> None:
    """tau = 0, no disturbance, no damping (and no gravity, so the arm coasts through the
    stroke instead of falling out of it): over 2 s the linkage's inertia changes by tens of
    percent and kinetic energy is traded between the tubes, yet T stays constant. RK4 at
    1 ms has a local error O(h^5) on time scales of ~0.1 s: drift well below 1e-9."""
    weightless = NO_DIST.replace(g=0.0)
    drift, moved = _relative_energy_drift(weightless, (0.0, 0.0, 0.0), (0.02, 0.0, -0.02), 2.0)
    assert moved > 0.03
    assert drift < 1e-9, f"relative energy drift {drift:.2e}"


def test_energy_conserved_under_gravity_and_constant_thrust() -> None:
    """With gravity, the pose held by tau = G(q) is unstable (the forearm points up); a small
    initial velocity grows into a motion of centimetres within 1 s. E = T + V - tau.q is
    conserved to the same accuracy."""
    tau = hp.gravity_vector(Q_MID, NO_DIST)
    drift, moved = _relative_energy_drift(NO_DIST, tau, (1e-3, -1e-3, 1e-3), 1.0)
    assert moved > 0.01
    assert drift < 1e-9, f"relative energy drift {drift:.2e}"


def test_static_balance_holds_still() -> None:
    for q0 in [Q_MID, (0.2, 0.2, 0.05), (0.3, 0.1, 0.13)]:
        tau = hp.gravity_vector(q0, NO_DIST)
        traj = hp.simulate_open_loop(q0, (0, 0, 0), lambda t, tau=tau: tau, 1.0, 1e-3, NO_DIST)
        q_end, dq_end = traj[-1][1], traj[-1][2]
        assert max(abs(a - b) for a, b in zip(q_end, q0, strict=True)) < 1e-12
        assert max(abs(v) for v in dq_end) < 1e-12


def _thrust_profile(t: float) -> tuple[float, float, float]:
    g = hp.gravity_vector(Q_MID, NO_DIST)
    return (
        g[0] + 1.0 * math.sin(2 * math.pi * t),
        g[1] - 1.0 * math.sin(3 * t),
        g[2] + 0.2 * math.sin(5 * t),
    )


def _reference(q0: tuple, t_end: float, h: float, p: hp.ArmParams) -> np.ndarray:
    """DOP853 at rtol 1e-10 with the same zero-order-hold thrust per step."""
    x = np.array([*q0, 0.0, 0.0, 0.0])
    out = [x[:3].copy()]
    for n in range(round(t_end / h)):
        tau = _thrust_profile(n * h)

        def rhs(t: float, y: np.ndarray, tau: tuple = tau) -> np.ndarray:
            a = hp.forward_dynamics(tuple(y[:3]), tuple(y[3:]), tau, p)
            return np.array([*y[3:], *a])

        sol = solve_ivp(rhs, (n * h, (n + 1) * h), x, method="DOP853", rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1]
        out.append(x[:3].copy())
    return np.array(out)


def test_integrator_agrees_with_solve_ivp() -> None:
    """Open-loop thrust profile, 0.5 s at 1 ms: the largest position difference from a
    DOP853 (rtol 1e-10) reference is stated in the README; here it must stay below 1e-9 m."""
    ref = _reference(Q_MID, 0.5, 1e-3, NO_DIST)
    traj = hp.simulate_open_loop(Q_MID, (0, 0, 0), _thrust_profile, 0.5, 1e-3, NO_DIST)
    ours = np.array([q for _, q, _ in traj])
    assert np.abs(ours - ref).max() < 1e-9
    assert np.abs(ours[-1] - np.array(Q_MID)).max() > 1e-3  # it actually moved


def test_time_grid_is_t0_plus_n_h() -> None:
    traj = hp.simulate_open_loop(Q_MID, (0, 0, 0), lambda t: hp.gravity_vector(Q_MID, NO_DIST),
                                 0.4, 1e-3, NO_DIST, t0=0.1)  # fmt: skip
    times = [t for t, _, _ in traj]
    assert times == [0.1 + n * 1e-3 for n in range(301)]


def test_substeps_converge() -> None:
    """More substeps approach the same solution (RK4: error shrinks about 16x per halving)."""
    tau = (0.0, 0.0, 0.0)
    q0, dq0 = Q_MID, (0.1, -0.1, 0.2)
    errs = []
    fine = hp.rk4_step(0.0, q0, dq0, tau, 0.02, NO_DIST, substeps=64).q
    for n in (1, 2, 4):
        q = hp.rk4_step(0.0, q0, dq0, tau, 0.02, NO_DIST, substeps=n).q
        errs.append(max(abs(a - b) for a, b in zip(q, fine, strict=True)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[0] / errs[1] > 8


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_bad_step_size_raises(h: float) -> None:
    with pytest.raises(ValueError, match="step size"):
        hp.rk4_step(0.0, Q_MID, (0, 0, 0), (0, 0, 0), h, P)


def test_bad_substeps_raises() -> None:
    with pytest.raises(ValueError, match="substeps"):
        hp.rk4_step(0.0, Q_MID, (0, 0, 0), (0, 0, 0), 1e-3, P, substeps=0)


def test_non_finite_thrust_raises_with_time() -> None:
    with pytest.raises(ValueError, match=r"t = 0\.250000"):
        hp.rk4_step(0.25, Q_MID, (0, 0, 0), (math.nan, 0, 0), 1e-3, P)


def test_nan_state_raises_with_time() -> None:
    with pytest.raises(hp.PlantDivergenceError, match=r"t = 1\.001000"):
        hp.rk4_step(1.0, (0.25, 0.15, math.nan), (0, 0, 0), (0, 0, 0), 1e-3, P)


def test_leaving_stroke_raises_with_joint_and_time() -> None:
    with pytest.raises(hp.StrokeRangeError, match=r"q1 .* stroke range .* t = "):
        q, dq = Q_MID, (0.0, 0.0, 0.0)
        for n in range(2000):
            r = hp.rk4_step(n * 1e-3, q, dq, (2000.0, 0.0, 0.0), 1e-3, P)
            q, dq = r.q, r.dq


def test_static_balance_with_eq20_sticks_at_rest() -> None:
    """At rest eq. (20) is 10 + 20 sin(q) plus a Coulomb force of up to 5 N (3 N) that holds
    the tube while the rest of the forces are within it (Filippov's sgn(0) in [-1, 1])."""
    rest = hp.disturbance(Q_MID, (0, 0, 0))
    balance = [g + d for g, d in zip(hp.gravity_vector(Q_MID, P), rest, strict=True)]
    for push in (0.0, 4.9, -4.9):  # within the 5 N Coulomb force on tube 1: it stays
        tau = (balance[0] + push, balance[1], balance[2])
        traj = hp.simulate_open_loop(Q_MID, (0, 0, 0), lambda t, tau=tau: tau, 0.5, 1e-3, P)
        assert traj[-1][1] == Q_MID
        assert traj[-1][2] == (0.0, 0.0, 0.0)
    tau = (balance[0] + 5.5, balance[1], balance[2])  # beyond it: tube 1 breaks away, forward
    traj = hp.simulate_open_loop(Q_MID, (0, 0, 0), lambda t: tau, 0.1, 1e-3, P)
    assert traj[-1][2][0] > 0.0


def _computed_torque_run(substeps: int, p: hp.ArmParams, h: float = 1e-3,
                         t_end: float = 2.0) -> np.ndarray:  # fmt: skip
    """The paper's trajectory from q(0) at rest under tau = M (qd'' + 400 e + 40 e') + C q'
    + G with no compensation of eq. (20): the tubes are released at t = 0, reverse, stick
    and break away many times. Rows (q1, q2, q3, dq1, dq2, dq3) at t = n h."""
    w = math.pi
    q, dq = hp.PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    rows = [(*q, *dq)]
    for n in range(round(t_end / h)):
        t = n * h
        qd = (
            0.25 - 0.05 * math.sin(w * t),
            0.15 + 0.05 * math.sin(w * t),
            0.09 + 0.03 * math.cos(w * t),
        )
        vd = (-0.05 * w * math.cos(w * t), 0.05 * w * math.cos(w * t), -0.03 * w * math.sin(w * t))
        ad = (
            0.05 * w * w * math.sin(w * t),
            -0.05 * w * w * math.sin(w * t),
            -0.03 * w * w * math.cos(w * t),
        )
        acc = [ad[i] + 400 * (qd[i] - q[i]) + 40 * (vd[i] - dq[i]) for i in range(3)]
        tau = hp.inverse_dynamics(q, dq, acc, p)
        res = hp.rk4_step(t, q, dq, tau, h, p, substeps)
        q, dq = res.q, res.dq
        rows.append((*q, *dq))
    return np.array(rows)


def test_stick_slip_keeps_fourth_order_accuracy() -> None:
    """Located reversals and breakaways: 1 substep is within 1e-10 m of 16 substeps (a plain
    RK4 step across sgn(q') was first-order here: 1e-5 m)."""
    fine = _computed_torque_run(16, P)
    coarse = _computed_torque_run(1, P)
    assert np.abs(coarse[:, :3] - fine[:, :3]).max() < 1e-10
    # the scenario does exercise the friction: velocities change sign many times
    assert (np.diff(np.sign(fine[:, 3:]), axis=0) != 0).sum() > 10


@pytest.mark.parametrize("gain", [0.0, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0])
def test_stick_slip_convergence_order_at_every_gain(gain: float) -> None:
    """Fourth order at every disturbance gain and on every joint. A 10 ms communication step
    (so the errors stand well above round-off) split into 1, 4 and 16 RK4 substeps, each
    against 64 substeps: a fourth-order method shrinks the error 4^4 = 256 times per
    4-fold refinement; the largest error over 2 s on each joint must shrink at least
    4^3.5 = 128 times per refinement (order >= 3.5). With the tubes released at rest one by
    one (issue #13) it was first order at gains below 1: about 4 times."""
    p = P.replace(disturbance_gain=gain)
    h = 1e-2
    fine = _computed_torque_run(64, p, h)
    errors = np.array(
        [np.abs(_computed_torque_run(n, p, h)[:, :3] - fine[:, :3]).max(axis=0) for n in (1, 4, 16)]
    )
    order = np.log(errors[:-1] / errors[1:]) / np.log(4.0)
    assert (errors[-1] > 1e-15).all(), errors  # still above round-off at 16 substeps
    assert (order >= 3.5).all(), f"orders {order.round(2).tolist()}, errors {errors.tolist()}"
    if gain > 0:  # every tube reverses and sticks in this run
        velocity = fine[:, 3:]
        assert ((np.diff(np.sign(velocity), axis=0) != 0).sum(axis=0) >= 3).all()
        assert ((velocity == 0.0).sum(axis=0) >= 2).all()


@pytest.mark.parametrize("gain", [0.0, 0.1, 0.5, 2.0])
def test_stick_slip_order_over_the_first_second(gain: float) -> None:
    """The convergence test above in small: the first 1 s of the same run (the release at
    rest, the first reversals, sticking and breakaways), 1 and 4 substeps against 16.
    Measured orders 3.98-4.13 on every joint at these gains; it must stay >= 3.5. It takes
    a tenth of the time of the 2 s run, so that the mutation run can afford it for every
    integrator mutant (see ``[tool.mutmut]`` in pyproject.toml)."""
    p = P.replace(disturbance_gain=gain)
    fine = _computed_torque_run(16, p, 1e-2, 1.0)
    errors = np.array(
        [np.abs(_computed_torque_run(n, p, 1e-2, 1.0)[:, :3] - fine[:, :3]).max(axis=0)
         for n in (1, 4)]
    )  # fmt: skip
    order = np.log(errors[0] / errors[1]) / np.log(4.0)
    assert (errors[1] > 1e-15).all(), errors
    assert (order >= 3.5).all(), f"orders {order.round(2).tolist()}, errors {errors.tolist()}"
    velocity = fine[:, 3:]
    reversals = (np.diff(np.sign(velocity), axis=0) != 0).sum(axis=0)
    if gain > 0:  # every tube reverses, and tubes 1 and 2 stick (v = 0 after the start)
        assert (reversals >= 1).all(), reversals
        assert ((velocity[1:, :2] == 0.0).sum(axis=0) >= 1).all(), velocity


def test_tube_released_at_rest_that_reverses_in_the_same_substep() -> None:
    """A state the computed-torque run at 10 ms and gain 0.1 passes through: tubes 1 and 2
    at rest are released (tube 1 forwards, tube 2 backwards) and tube 1 reverses 8.8 ms
    into the 10 ms step (and sticks).
    Its reversal has no bracket at the release (v = 0); located anyway, the step stays
    fourth order: halving the substep shrinks the error 2^3..2^5 times (a reversal found
    at the start instead left dq wrong by 7e-6 m/s with one substep)."""
    q = (0.2006480371880262, 0.19918306644295924, 0.08895778646704243)
    dq = (0.0, 0.0, -0.09581656224429258)
    tau = (-34.51334517841559, -24.195457020860943, 3.0975000731070805)
    p = P.replace(disturbance_gain=0.1)
    ref, errors = _errors_against_256_substeps(q, dq, tau, p)
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert ((order > 3) & (order < 5)).all(), (errors, order)
    assert ref.dq[0] == 0.0  # tube 1 reversed and then stuck


def test_open_loop_run_of_one_step_is_one_rk4_step() -> None:
    """The defaults: one RK4 substep per step, the run starting at t = 0; a run of a single
    step is allowed and is exactly ``rk4_step``."""
    tau = (1.0, -2.0, 0.5)
    dq0 = (0.1, -0.1, 0.2)
    traj = hp.simulate_open_loop(Q_MID, dq0, lambda t: tau, 1e-3, 1e-3, NO_DIST)
    assert len(traj) == 2
    assert traj[0] == (0.0, Q_MID, dq0)
    one = hp.rk4_step(0.0, Q_MID, dq0, tau, 1e-3, NO_DIST, substeps=1)
    two = hp.rk4_step(0.0, Q_MID, dq0, tau, 1e-3, NO_DIST, substeps=2)
    assert one.q != two.q  # the substep count shows in the last bits
    assert traj[1] == (1e-3, one.q, one.dq)
    traj = hp.simulate_open_loop(Q_MID, dq0, lambda t: tau, 1e-3, 1e-3, NO_DIST, substeps=2)
    assert traj[1] == (1e-3, two.q, two.dq)


def test_open_loop_run_must_span_a_positive_multiple_of_h() -> None:
    hold = hp.gravity_vector(Q_MID, NO_DIST)
    for t0, t_end in ((0.0, 0.0), (0.5, 0.4), (0.5, 0.5015)):
        with pytest.raises(ValueError, match=r"\(t_end - t0\) = -?0\.\d+ s must be a positive "
                                             r"multiple of h = 0\.001 s"):  # fmt: skip
            hp.simulate_open_loop(Q_MID, (0, 0, 0), lambda t: hold, t_end, 1e-3, NO_DIST, t0=t0)
    # the end may miss t0 + n h by 1e-9 s, relative to t_end beyond 1 s
    for t_end, n in ((0.5 + 0.9e-9, 1), (2.0 + 1.9e-9, 4)):
        traj = hp.simulate_open_loop(Q_MID, (0, 0, 0), lambda t: hold, t_end, 0.5, NO_DIST)
        assert [t for t, _, _ in traj] == [0.5 * k for k in range(n + 1)]
    for t_end in (0.5 + 1.1e-9, 2.0 + 2.1e-9):
        with pytest.raises(ValueError, match=r"positive multiple of h = 0\.5 s"):
            hp.simulate_open_loop(Q_MID, (0, 0, 0), lambda t: hold, t_end, 0.5, NO_DIST)


@pytest.mark.parametrize(
    ("name", "span", "root", "most"),
    [
        ("exp rising", 1.0, 0.3, 29), ("exp falling", 1.0, 0.7, 29), ("exp negated", 1.0, 0.3, 29),
        ("cubic", 1.0, 0.4, 15), ("steep tanh", 1.0, 0.3, 26), ("short span", 0.01, 0.0061, 11),
        ("short and steep", 0.01, 0.0061, 29), ("kinked", 1.0, 0.3, 40),
        ("kinked", 0.01, 0.0061, 42), ("square root", 1.0, 0.3, 26),
    ],
)  # fmt: skip
def test_event_time_finds_the_root_past_it_in_few_evaluations(
    name: str, span: float, root: float, most: int
) -> None:
    """The event search (Illinois regula falsi) on functions with a known root: it returns a
    time within 1e-12 of the span at or past the root (f there has the end's sign, or is 0),
    in at most ``most`` evaluations (the counts measured; plain regula falsi keeps one end
    fixed on a convex function and never narrows the bracket, and a lost halving slows the
    search down; the kinked function takes the bisection fallback)."""
    from hha_plant.integrator import event_time

    f = {
        "exp rising": lambda t: math.exp(20 * t) - math.exp(20 * root),
        "exp falling": lambda t: math.exp(-20 * t) - math.exp(-20 * root),
        "exp negated": lambda t: math.exp(20 * root) - math.exp(20 * t),
        "cubic": lambda t: (t - root) ** 3 + 1e-3 * (t - root),
        "steep tanh": lambda t: math.tanh(1e6 * (t - root)),
        "short span": lambda t: 0.3 * ((t - root) / span) + 20 * ((t - root) / span) ** 3,
        "short and steep": lambda t: math.tanh(1e9 * (t - root)),
        # 1e20 times steeper below the root: the secant point rounds to the end of the
        # bracket, and the search halves the bracket instead
        "kinked": lambda t: 1e20 * (t - root) if t < root else t - root,
        "square root": lambda t: math.copysign(math.sqrt(abs(t - root)), t - root),
    }[name]
    calls: list[float] = []

    def counted(t: float) -> float:
        calls.append(t)
        return f(t)

    t = event_time(f(0.0), f(span), span, counted)
    assert abs(t - root) <= 1e-12 * span, (t, root)
    assert f(t) == 0.0 or (f(t) > 0) == (f(span) > 0), (t, f(t))
    assert 0 < len(calls) <= most, len(calls)
    assert all(0.0 < c < span for c in calls)  # only inside the bracket


def test_rk4_step_defaults_to_one_substep() -> None:
    tau, dq0 = (1.0, -2.0, 0.5), (0.1, -0.1, 0.2)
    one = hp.rk4_step(0.0, Q_MID, dq0, tau, 1e-3, NO_DIST, substeps=1)
    assert hp.rk4_step(0.0, Q_MID, dq0, tau, 1e-3, NO_DIST) == one


def test_non_finite_initial_velocity_is_refused_at_t0() -> None:
    hold = hp.gravity_vector(Q_MID, NO_DIST)
    message = (
        "plant state is not finite at t = 0.200000 s: q = (0.25, 0.15, 0.09), "
        "dq = (nan, 0.0, 0.0)"
    )
    with pytest.raises(hp.PlantDivergenceError, match="^" + re.escape(message) + "$"):
        hp.simulate_open_loop(Q_MID, (math.nan, 0, 0), lambda t: hold, 0.3, 1e-3, NO_DIST, t0=0.2)


def test_leaving_the_stroke_names_the_tube_its_range_and_the_time() -> None:
    for joint, push in ((0, (2000.0, 0.0, 0.0)), (2, (0.0, 0.0, -2000.0))):
        q, dq = Q_MID, (0.0, 0.0, 0.0)
        lo, hi = P.stroke_ranges[joint]
        with pytest.raises(hp.StrokeRangeError) as info:
            for n in range(2000):
                r = hp.rk4_step(n * 1e-3, q, dq, push, 1e-3, P)
                q, dq = r.q, r.dq
        # the time is that of the first state outside: the end of step n
        assert re.fullmatch(
            rf"q{joint + 1} = \d\.\d{{6}} m left the stroke range \[{lo}, {hi}\] m of slip tube "
            rf"S{joint + 1} at t = {(n + 1) * 1e-3:.6f} s",
            str(info.value),
        ), str(info.value)


def test_a_linkage_that_cannot_be_assembled_names_the_substep_time() -> None:
    """A thrust of 1.6 kN on the wrist over a 20 ms step in two substeps: the first substep
    ends inside the stroke, the second one's RK4 stages leave the region where the wrist
    linkage closes. The error gives the start of that substep (t + dt) and its state."""
    with pytest.raises(hp.StrokeRangeError) as info:
        hp.rk4_step(0.25, Q_MID, (0.0, 0.0, 0.0), (0.0, 0.0, 1600.0), 0.02, NO_DIST, substeps=2)
    assert re.fullmatch(
        r"the linkage cannot be assembled during the step at t = 0\.260000 s "
        r"\(q = \(0\.\d+, 0\.\d+, 0\.\d+\)\): .+",
        str(info.value),
    ), str(info.value)
    assert isinstance(info.value.__cause__, ValueError)


@pytest.mark.parametrize("joint", [0, 1, 2])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_a_tube_at_rest_breaks_away_either_way(joint: int, direction: float) -> None:
    """All three tubes at rest, the others balanced: a push of 1.1 times the Coulomb force
    (5 N, 5 N, 3 N) moves that tube in the push's direction and no other; 0.9 times it
    holds every tube (each mode combination of the three, sliding backwards too, must be
    reachable)."""
    rest = hp.disturbance(Q_MID, (0, 0, 0))
    balance = [g + d for g, d in zip(hp.gravity_vector(Q_MID, P), rest, strict=True)]
    coulomb = (5.0, 5.0, 3.0)[joint]
    for factor in (0.9, 1.1):
        tau = list(balance)
        tau[joint] += direction * factor * coulomb
        r = hp.rk4_step(0.0, Q_MID, (0.0, 0.0, 0.0), tau, 1e-3, P)
        if factor < 1.0:
            assert r.q == Q_MID and r.dq == (0.0, 0.0, 0.0)
        else:
            assert r.dq[joint] * direction > 0.0, r.dq
            # the push beyond the Coulomb force accelerates it; the others' share is small
            assert abs(r.dq[joint]) > 10 * max(abs(v) for i, v in enumerate(r.dq) if i != joint)


def test_tube_2_released_forwards_that_reverses_in_the_same_substep() -> None:
    """As above for tube 2 (gain 0.1): tubes 2 and 3 at rest, tube 1 moving backwards; tube
    2 is pushed just past its Coulomb force, slides forwards by 7 nm, reverses and sticks
    within the 10 ms step. Its reversal (from rest, no bracket) is located on its own
    velocity: one substep is within 1e-10 of 256 substeps and each halving of the substep
    shrinks the error at least 6 times (a search on another tube's velocity, or on the
    bracket of a moving tube, was off by 4e-4)."""
    q, dq = (0.2, 0.2, 0.09), (-0.3, 0.0, 0.0)
    tau = (-21.2, -10.36, 4.57)
    p = P.replace(disturbance_gain=0.1)
    ref, errors = _errors_against_256_substeps(q, dq, tau, p)
    assert errors[0] < 1e-10, errors
    assert errors[0] > 6 * errors[1] > 36 * errors[2], errors
    assert ref.dq[1:] == (0.0, 0.0)  # tube 2 reversed and stuck, tube 3 held
    assert 1e-9 < ref.q[1] - 0.2 < 1e-7  # after sliding forwards


@pytest.mark.parametrize(
    ("gain", "dq", "tau", "joint", "direction"),
    [
        (1.0, (-0.6, 0.0, 0.0), (0.0, 12.850183784622885, 11.637243873284127), 1, -1.0),
        (1.0, (0.6, 0.0, 0.0), (0.0, -10.07673075910704, 5.59258142431494), 1, 1.0),
        (0.1, (0.0, 0.3, 0.0), (-11.996042194650954, 0.0, 6.99953228095918), 2, 1.0),
    ],
)
def test_a_held_tube_breaks_away_inside_the_step(gain, dq, tau, joint, direction) -> None:
    """One tube moving, the others held; the thrust holds ``joint`` at 0.999 of its Coulomb
    force at the start, and the moving tube's coupling pushes it past the limit within
    the 10 ms step. The breakaway is located and the tube slides off the way the friction
    it needed pointed (backwards, forwards): one substep is within 1e-6 of 256 substeps
    and each halving shrinks the error at least 8 times (measured orders 3.9-4.2; sliding
    off the wrong way, or staying held, was off by 7e-4 to 3e-2)."""
    q = (0.25, 0.15, 0.09)
    p = P.replace(disturbance_gain=gain)
    ref, errors = _errors_against_256_substeps(q, dq, tau, p)
    assert errors[0] < 1e-6, errors
    assert errors[0] > 8 * errors[1] > 64 * errors[2], errors
    assert ref.dq[joint] * direction > 0.0, ref.dq


def test_event_time_is_bounded_to_60_evaluations_and_never_early() -> None:
    """A function 1e20 times steeper above the root than below: each secant step lands
    just past the last point below, and the Illinois halving doubles that step only once
    per evaluation, so the search does not converge. It is bounded (at most 60
    evaluations) and then answers a time past the root (a late event, never an early one:
    now the end of the bracket)."""
    from hha_plant.integrator import event_time

    calls: list[float] = []

    def f(t: float) -> float:
        calls.append(t)
        return t - 0.3 if t < 0.3 else 1e20 * (t - 0.3)

    t = event_time(-0.3, 0.7e20, 1.0, f)
    assert 0.3 <= t <= 1.0
    assert 0 < len(calls) <= 60


def test_past_the_event_limit_the_substep_ends_with_the_modes_it_has(monkeypatch) -> None:
    """Past ``MAX_EVENTS_PER_SUBSTEP`` located events, the rest of the substep is one plain
    RK4 step with the modes it then has. With the limit at 0, the backward breakaway case
    above is one RK4 step with the modes decided at its start: tube 2 stays held (a finite
    state, no error), 2.8e-3 m/s off the located breakaway."""
    from hha_plant import integrator

    q, dq = (0.25, 0.15, 0.09), (-0.6, 0.0, 0.0)
    tau = (0.0, 12.850183784622885, 11.637243873284127)
    p = P.replace(disturbance_gain=1.0)
    full = hp.rk4_step(0.0, q, dq, tau, 0.01, p)
    monkeypatch.setattr(integrator, "MAX_EVENTS_PER_SUBSTEP", 0)
    cut = hp.rk4_step(0.0, q, dq, tau, 0.01, p)
    assert cut.dq[1] == 0.0 and cut.q[1] == q[1]  # held all along
    assert full.dq[1] < -1e-3  # where the located breakaway lets it slide off
    assert cut.dq[0] == pytest.approx(full.dq[0], abs=1e-2)


def test_tube_3_released_that_reverses_in_the_same_substep() -> None:
    """Tubes 2 and 3 at rest, tube 1 moving backwards at gain 0.1 (a state near the one
    above): both are released, and tube 3 reverses within the 10 ms step. One substep is
    within 1e-10 m (m/s) of 256 substeps, four within 1e-11 (searching tube 3's reversal
    on the wrong entry of the state failed outright)."""
    q = (0.2006480371880262, 0.19918306644295924, 0.08895778646704243)
    dq, tau = (-0.1, 0.0, 0.0), (-33.36964913918147, -21.86619527567933, 4.396419226662684)
    p = P.replace(disturbance_gain=0.1)
    ref = hp.rk4_step(0.0, q, dq, tau, 0.01, p, substeps=256)
    for n, bound in ((1, 1e-10), (4, 1e-11)):
        r = hp.rk4_step(0.0, q, dq, tau, 0.01, p, substeps=n)
        assert np.abs(np.array([*r.q, *r.dq]) - np.array([*ref.q, *ref.dq])).max() < bound
    assert ref.dq[1] != 0.0 and ref.dq[2] != 0.0  # both released


def _errors_against_256_substeps(q, dq, tau, p):
    """One 10 ms step with 256 substeps (the reference) and the largest state errors
    (m, m/s) of 1, 2 and 4 substeps against it."""
    ref = hp.rk4_step(0.0, q, dq, tau, 0.01, p, substeps=256)
    errors = []
    for n in (1, 2, 4):
        r = hp.rk4_step(0.0, q, dq, tau, 0.01, p, substeps=n)
        errors.append(np.abs(np.array([*r.q, *r.dq]) - np.array([*ref.q, *ref.dq])).max())
    return ref, errors
