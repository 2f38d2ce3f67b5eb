"""Unit and property tests of hha_ctrl's pure parts (no FMU)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hha_ctrl.analysis import analyze
from hha_ctrl.config import ControllerConfig, FixedGain, default_config
from hha_ctrl.controllers import make_controller, validate_step
from hha_ctrl.eso import (
    EsoConfig,
    ExtendedStateObserver,
    UnstableObserverWarning,
    bandwidth_gains,
    discretize,
    observer_update,
    validate_observer,
)
from hha_ctrl.sliding import commanded_acceleration, sliding_surface, switching_function
from hha_ctrl.trajectory import paper_trajectory

H = 1e-3


# --- ESO ------------------------------------------------------------------------------

def test_paper_gains_are_bandwidth_form_80_60_60():
    assert EsoConfig().eso_bandwidth == (80.0, 60.0, 60.0)
    assert bandwidth_gains(80) == (240.0, 19200.0, 512000.0)
    assert bandwidth_gains(60) == (180.0, 10800.0, 216000.0)


def test_analysis_eso_triple_pole_at_minus_80_and_minus_60():
    results = analyze(default_config("smc-eso"), H)
    for r, w0 in zip(results, (80.0, 60.0, 60.0), strict=True):
        # characteristic polynomial is exactly (s + w0)^3 ...
        poly = np.poly(np.diag(np.ones(2), 1) - np.outer([*r.observer_gains], [1, 0, 0]))
        np.testing.assert_allclose(poly, [1, 3 * w0, 3 * w0**2, w0**3], rtol=1e-12)
        # ... so the three poles sit at -w0 (a triple root: numerically within ~1e-3 rad/s)
        np.testing.assert_allclose(r.observer_poles, -w0, atol=2e-3)
        np.testing.assert_allclose(r.observer_damping, 1.0, atol=1e-6)
        np.testing.assert_allclose(r.observer_natural_frequency, w0, atol=2e-3)
        # z3/D = w0^3/(s+w0)^3: |G| = 10^(-3/20) at w0 sqrt(10^(1/10) - 1)
        assert r.estimate_bandwidth == pytest.approx(w0 * math.sqrt(10**0.1 - 1), rel=1e-4)
        np.testing.assert_allclose(r.observer_z_poles, 1 - w0 * H, atol=1e-4)  # Euler
        assert r.observer_discrete_stable
        np.testing.assert_allclose(r.tracking_poles, [-30.0, -5.0])
        assert r.closed_loop_spectral_radius < 1


@pytest.mark.parametrize("w0", [10.0, 80.0, 500.0])
def test_discrete_observer_poles_zoh_and_euler(w0):
    g = bandwidth_gains(w0)
    zoh = discretize(g, H, "zoh")
    euler = discretize(g, H, "euler")
    # the triple eigenvalue is defective: numerical spread ~ eps^(1/3)
    np.testing.assert_allclose(np.linalg.eigvals(np.array(zoh.ad)), math.exp(-w0 * H), atol=1e-4)
    np.testing.assert_allclose(np.linalg.eigvals(np.array(euler.ad)), 1 - w0 * H, atol=1e-4)


def test_euler_unstable_bandwidth_is_an_error_zoh_is_not():
    with pytest.raises(ValueError, match=r"w0 = 2500 rad/s.*euler.*w0 < 2000"):
        validate_observer(EsoConfig.from_eso_bandwidth((2500, 60, 60), "euler"), H)
    validate_observer(EsoConfig.from_eso_bandwidth((2500, 60, 60), "zoh"), H)
    validate_observer(EsoConfig.from_eso_bandwidth((1999, 60, 60), "euler"), H)
    assert discretize(bandwidth_gains(2500), H, "zoh").spectral_radius < 1


def test_non_hurwitz_positive_gains_warn_before_the_run():
    cfg = ControllerConfig(
        switching=FixedGain((3.0, 7.0, 4.0)),
        observer=EsoConfig(gains=((1.0, 1.0, 5.0), *EsoConfig().gains[1:])),
    )
    with pytest.warns(UnstableObserverWarning, match="joint 1"):
        validate_step(cfg, H)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_bad_observer_gain(bad):
    with pytest.raises(ValueError, match=r"beta2 of joint 3"):
        EsoConfig(gains=(*EsoConfig().gains[:2], (180.0, bad, 216000.0)))
    with pytest.raises(ValueError, match="bandwidth"):
        bandwidth_gains(bad)


def _observe(method: str, velocity0: float, d: float, v_amplitude: float, steps: int = 2000):
    """Sampled x'' = v + D (v held per step, exact) observed by the discrete ESO, w0 = 80."""
    obs = discretize(bandwidth_gains(80.0), H, method)
    x, xd = 0.0, velocity0
    z = (0.0, velocity0, 0.0)
    for n in range(steps):
        v = -v_amplitude * math.sin(2 * n * H)
        z = observer_update(*z, x, v, obs)
        x, xd = x + xd * H + 0.5 * (v + d) * H * H, xd + (v + d) * H
    return z, x, xd


def test_the_observers_update_is_ad_z_plus_bd_u_per_joint():
    # reference: numpy's matrix products on the discretized matrices of each joint
    eso = ExtendedStateObserver(EsoConfig.from_eso_bandwidth((80.0, 60.0, 40.0), "zoh"), H)
    rng = np.random.default_rng(3)
    eso.reset(tuple(rng.normal(size=3)), tuple(rng.normal(size=3)))
    for _ in range(5):
        y, v = tuple(rng.normal(size=3)), tuple(rng.normal(size=3))
        before = np.array(eso.state)
        eso.update(y, v)
        for j, joint in enumerate(eso.joints):
            expected = np.array(joint.ad) @ before[j] + np.array(joint.bd) @ (y[j], v[j])
            np.testing.assert_allclose(eso.state[j], expected, rtol=1e-13, atol=1e-15)
            assert observer_update(*before[j], y[j], v[j], joint) == eso.state[j]


def test_euler_eso_estimates_a_constant_disturbance_exactly():
    z, x, xd = _observe("euler", 0.0, 3.0, 0.0)  # constant acceleration, D = 3 m/s^2
    assert z[2] == pytest.approx(3.0, abs=1e-9)
    assert z[0] == pytest.approx(x, abs=1e-5)
    assert z[1] == pytest.approx(xd, abs=3.0 * H)  # the h/2 lag: D h / 2
    z, x, xd = _observe("euler", 1.0, 0.0, 0.0)  # constant velocity, no disturbance
    assert z[2] == pytest.approx(0.0, abs=1e-9)
    z, x, xd = _observe("euler", 0.0, 3.0, 2.0)  # with a known, varying v
    assert z[2] == pytest.approx(3.0, abs=5e-3)


def test_zoh_eso_bias_is_proportional_to_velocity_as_documented():
    """The exact-ZOH observer holds y over the step: z3 is biased by about
    -0.0426 m/s^2 per m/s of velocity (w0 = 80 rad/s, h = 1 ms), as eso.py documents."""
    z1v, _, _ = _observe("zoh", 1.0, 0.0, 0.0)
    z2v, _, _ = _observe("zoh", 2.0, 0.0, 0.0)
    assert z1v[2] == pytest.approx(-0.0426, abs=5e-4)
    assert z2v[2] == pytest.approx(2 * z1v[2], rel=1e-6)


# --- sliding surface / reaching law ----------------------------------------------------

@given(
    st.floats(-1, 1), st.floats(-10, 10), st.floats(0.1, 100),
    st.floats(0.1, 100), st.floats(0.1, 100), st.floats(-100, 100), st.floats(-100, 100),
)  # fmt: skip
def test_the_commanded_acceleration_realises_the_reaching_law(e, de, K, lam, k, ad, D):
    """With q'' = a + D and z3 = D, S' = qd'' - q'' + K e' is -lambda sgn(S) - k S (eq. 7),
    so V = S^2/2 decreases: S S' < 0 (signs compared: S S' may underflow)."""
    s = sliding_surface(e, de, K)
    assert s == de + K * e
    a = commanded_acceleration(ad, de, s, K, lam, k, D)
    sdot = ad - (a + D) + K * de
    scale = abs(ad) + K * abs(de) + lam + k * abs(s) + abs(D)  # the terms' size: round-off
    assert sdot == pytest.approx(-lam * switching_function(s) - k * s, abs=1e-13 * scale)
    if s != 0:
        assert (sdot < 0) if s > 0 else (sdot > 0)
    assert switching_function(0.0) == 0.0


def test_the_commanded_acceleration_sums_left_to_right():
    """The order the controllers' outputs depend on, bit for bit: ((((qd'' + K e') +
    lambda sgn(S)) + k S) - z3). Subtracting the reaching law S' = -lambda sgn(S) - k S
    instead rounds differently here."""
    ad, de, s, K, lam, k, z3 = 0.1, 0.9, -0.2, 1.6, 1.2, 1.9, -0.6
    a = commanded_acceleration(ad, de, s, K, lam, k, z3)
    assert a == (((ad + K * de) - lam) + k * s) - z3 == 0.5600000000000003
    assert (ad + K * de) - (lam - k * s) - z3 == 0.5600000000000002


def test_boundary_layer_saturates():
    assert switching_function(0.05, 0.1) == pytest.approx(0.5)
    assert switching_function(-3.0, 0.1) == -1.0


# --- trajectory -------------------------------------------------------------------------

@given(st.floats(0, 10))
def test_paper_trajectory_values_and_derivatives(t):
    traj = paper_trajectory()
    (q1, q2, q3), v, a = traj.evaluate(t)
    assert q1 == pytest.approx(0.25 - 0.05 * math.sin(math.pi * t), abs=1e-12)
    assert q2 == pytest.approx(0.15 + 0.05 * math.sin(math.pi * t), abs=1e-12)
    assert q3 == pytest.approx(0.09 + 0.03 * math.cos(math.pi * t), abs=1e-12)
    dt = 1e-6
    qp, vp, _ = traj.evaluate(t + dt)
    qm, vm, _ = traj.evaluate(t - dt)
    for i in range(3):
        assert v[i] == pytest.approx((qp[i] - qm[i]) / (2 * dt), abs=1e-7)
        assert a[i] == pytest.approx((vp[i] - vm[i]) / (2 * dt), abs=1e-6)


# --- controllers ------------------------------------------------------------------------

def test_configs_have_the_paper_defaults():
    assert default_config("smc").fixed_gain == (16.0, 21.0, 18.0)
    assert default_config("smc-eso").fixed_gain == (3.0, 7.0, 4.0)
    assert default_config("fsmc-eso").fixed_gain is None
    for name in ("smc", "smc-eso", "fsmc-eso"):
        cfg = default_config(name)
        assert cfg.name == name
        assert cfg.surface_gain == (30.0, 30.0, 30.0)
        assert cfg.reaching_gain == (5.0, 5.0, 5.0)


@pytest.mark.parametrize("bad", [0.0, -5.0, math.nan])
def test_bad_gains_are_errors(bad):
    with pytest.raises(ValueError, match=r"FixedGain.switching_gain\[1\] \(joint 2\)"):
        FixedGain((16.0, bad, 18.0))
    with pytest.raises(ValueError, match=r"ControllerConfig\.reaching_gain"):
        dataclasses.replace(default_config("fsmc-eso"), reaching_gain=(bad, 5.0, 5.0))


def test_unknown_controller_and_impossible_step():
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        default_config("pid")
    with pytest.raises(ValueError, match=r"cannot run at step h = 0\.1 s"):
        make_controller("smc", step=0.1)
    for bad in (0.0, -1e-3, math.inf):
        with pytest.raises(ValueError, match="step"):
            make_controller("smc-eso", step=bad)


def test_smc_thrust_is_eq_8_to_10():
    from hha_plant import ArmParams, coriolis_matrix, gravity_vector, mass_matrix

    c = make_controller("smc")
    q, dq, t = (0.23, 0.16, 0.11), (0.01, -0.02, 0.03), 0.3
    signals = c.step(t, q, dq)
    tau = signals.thrust
    qd, vd, ad = paper_trajectory().evaluate(t)
    p = ArmParams()
    m, cm, g = mass_matrix(q, p), coriolis_matrix(q, dq, p), gravity_vector(q, p)
    e = [qd[i] - q[i] for i in range(3)]
    de = [vd[i] - dq[i] for i in range(3)]
    s = [de[i] + 30 * e[i] for i in range(3)]
    lam = (16, 21, 18)
    a = [ad[i] + 30 * de[i] + lam[i] * math.copysign(1, s[i]) + 5 * s[i] for i in range(3)]
    expected = [
        sum(m[i][j] * a[j] + cm[i][j] * dq[j] for j in range(3)) + g[i] for i in range(3)
    ]
    np.testing.assert_allclose(tau, expected, rtol=1e-12)
    np.testing.assert_allclose(signals.surface, s)
    assert all(math.isnan(z) for z in signals.disturbance_estimate)


def test_eso_controller_subtracts_m0_z3():
    from hha_plant import ArmParams, mass_matrix

    c = make_controller("smc-eso")
    q, dq = (0.23, 0.16, 0.11), (0.0, 0.0, 0.0)
    c.reset(q, dq)
    tau0 = c.step(0.0, q, dq).thrust
    c.observer.state = tuple((q[i], dq[i], 1.0) for i in range(3))
    tau1 = c.step(0.0, q, dq).thrust
    m = mass_matrix(q, ArmParams())
    np.testing.assert_allclose(np.subtract(tau1, tau0), -np.array(m) @ np.ones(3), rtol=1e-9)


def test_no_warning_for_the_paper_configs():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in ("smc", "smc-eso", "fsmc-eso"):
            validate_step(default_config(name), H)
