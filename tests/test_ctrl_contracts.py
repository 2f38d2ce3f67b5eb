"""The control law's contracts: exact refusals of bad input (the whole message a user reads),
limits of the stability checks, what a step logs, and the trajectory's and sliding
functions' edges. Written to kill the mutants that the mutation run found alive
(``docs/mutation.md``); every expected value is stated here, not computed by the code."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from hha_ctrl.config import ControllerConfig, FixedGain
from hha_ctrl.controllers import SlidingModeController, make_controller, validate_step
from hha_ctrl.eso import (
    EsoConfig,
    UnstableObserverWarning,
    bandwidth_gains,
    discretize,
    is_hurwitz,
    validate_observer,
)
from hha_ctrl.fuzzy import FuzzySchedulerConfig
from hha_ctrl.sliding import commanded_acceleration, switching_function
from hha_ctrl.trajectory import CallableTrajectory, SinusoidalTrajectory, paper_trajectory

H = 1e-3
#: Where a warning must not point (it is about the caller's configuration).
LIBRARY_FILES = {"eso.py", "controllers.py", "warnings.py"}


def SmcConfig(**kw: object) -> ControllerConfig:  # noqa: N802 (reads like the config type)
    """The paper's SMC with changes."""
    return ControllerConfig(**kw)  # type: ignore[arg-type]


def SmcEsoConfig(**kw: object) -> ControllerConfig:  # noqa: N802
    """The paper's SMC-ESO with changes."""
    kw.setdefault("switching", FixedGain((3.0, 7.0, 4.0)))
    kw.setdefault("observer", EsoConfig())
    return ControllerConfig(**kw)  # type: ignore[arg-type]


def FsmcEsoConfig(**kw: object) -> ControllerConfig:  # noqa: N802
    """The paper's FSMC-ESO with changes."""
    kw.setdefault("switching", FuzzySchedulerConfig())
    kw.setdefault("observer", EsoConfig())
    return ControllerConfig(**kw)  # type: ignore[arg-type]


def _raises(exc: type[Exception], message: str):
    """pytest.raises for exactly this message (the whole text)."""
    return pytest.raises(exc, match="^" + re.escape(message) + "$")


# --- controller configurations ---------------------------------------------------------


def test_gain_refusals_name_the_config_field_joint_and_unit() -> None:
    with _raises(ValueError, "ControllerConfig.surface_gain[2] (joint 3) must be a finite "
                 "number > 0 1/s, got 0.0"):  # fmt: skip
        SmcConfig(surface_gain=(30.0, 30.0, 0.0))
    with _raises(ValueError, "FixedGain.switching_gain[0] (joint 1) must be a finite number "
                 "> 0 m/s^2, got -3.0"):  # fmt: skip
        FixedGain((-3.0, 7.0, 4.0))
    with _raises(ValueError, "ControllerConfig.reaching_gain[1] (joint 2) must be a finite "
                 "number > 0 1/s, got inf"):  # fmt: skip
        FsmcEsoConfig(reaching_gain=(5.0, math.inf, 5.0))
    with _raises(ValueError, "ControllerConfig.reaching_gain must have 3 entries (one per "
                 "joint), got (5.0, 5.0)"):  # fmt: skip
        SmcConfig(reaching_gain=(5.0, 5.0))
    # small positive gains are legal (the check is > 0, not > 1)
    SmcConfig(surface_gain=(0.5, 0.5, 0.5), switching=FixedGain((0.5, 0.5, 0.5)))


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf])
def test_boundary_layer_refusal(bad: float) -> None:
    with _raises(ValueError, f"ControllerConfig.boundary_layer must be a finite number >= 0 "
                 f"m/s, got {bad!r}"):  # fmt: skip
        SmcEsoConfig(boundary_layer=bad)
    SmcEsoConfig(boundary_layer=0.0)


@pytest.mark.parametrize("bad", [0.0, -1e-3, math.nan, math.inf])
def test_step_refusal(bad: float) -> None:
    with _raises(ValueError, f"controller.step must be a finite number > 0 s, got {bad!r}"):
        validate_step(SmcConfig(), bad)
    with _raises(ValueError, f"controller.step must be a finite number > 0 s, got {bad!r}"):
        discretize(bandwidth_gains(80.0), bad)


def test_sampled_loop_limit_names_joint_and_gains() -> None:
    """Joint 2 alone has a large K: only its sampled loop is unstable at h = 20 ms (spectral
    radius between 1 and 2, so the limit is >= 1, not >= 2)."""
    cfg = SmcConfig(surface_gain=(30.0, 120.0, 30.0))
    expected = (
        r"^the smc controller cannot run at step h = 0\.02 s: joint 2's linearized sampled "
        r"closed loop is unstable \(spectral radius 1\.\d{4} >= 1 with K = 120 1/s, k = 5 "
        r"1/s\); use a smaller step$"
    )
    with pytest.raises(ValueError, match=expected):
        validate_step(cfg, 0.02)
    validate_step(cfg, 1e-3)


def test_observer_gains_enter_the_sampled_loop_check() -> None:
    """The ESO's discretization and gains are part of the loop check: with zoh the observer
    itself is stable at w0 = 1500 rad/s and h = 1.5 ms, but the loop with it is not."""
    cfg = SmcEsoConfig(observer=EsoConfig.from_eso_bandwidth((1500.0, 60.0, 60.0), "zoh"))
    validate_observer(cfg.observer, 1.5e-3)
    with pytest.raises(ValueError, match=r"joint 1's linearized sampled closed loop"):
        validate_step(cfg, 1.5e-3)
    validate_step(SmcEsoConfig(observer=EsoConfig.from_eso_bandwidth((80.0, 60.0, 60.0), "zoh")),
                  1.5e-3)  # fmt: skip


def test_loop_check_uses_the_configured_discretization() -> None:
    """At w0 = 1000 rad/s and h = 1 ms the sampled loop is stable with the euler observer
    (spectral radius 0.995) and unstable with the zoh one (1.035): the check must use the
    configured one."""
    euler = SmcEsoConfig(observer=EsoConfig.from_eso_bandwidth((1000.0, 60.0, 60.0), "euler"))
    validate_step(euler, H)
    zoh = SmcEsoConfig(observer=EsoConfig.from_eso_bandwidth((1000.0, 60.0, 60.0), "zoh"))
    with pytest.raises(ValueError, match=r"joint 1's linearized sampled closed loop is unstable "
                       r"\(spectral radius 1\.03\d\d >= 1"):  # fmt: skip
        validate_step(zoh, H)


def test_controller_refuses_unknown_config_and_mismatched_name() -> None:
    with _raises(ValueError, "a controller needs a ControllerConfig, got 'smc'"):
        SlidingModeController("smc")  # type: ignore[arg-type]
    with _raises(ValueError, "the configuration is a 'smc' one, not a 'smc-eso' one"):
        make_controller("smc-eso", config=SmcConfig())


def test_make_controller_passes_step_trajectory_and_nominal_model() -> None:
    from hha_plant import ArmParams

    traj = SinusoidalTrajectory((0.25, 0.15, 0.09), (0.0, 0.0, 0.0), 0.0)
    nominal = ArmParams(payload_mass=0.3)
    c = make_controller("smc", step=2e-3, trajectory=traj, nominal=nominal)
    assert c.step_size == 2e-3 and c.trajectory is traj and c.nominal is nominal
    assert c.observer is None
    d = make_controller("smc")
    assert d.step_size == 1e-3 and d.nominal == ArmParams()
    assert d.trajectory.evaluate(0.3) == paper_trajectory().evaluate(0.3)
    # the nominal model is the one the thrust is computed with
    q, dq = (0.25, 0.15, 0.09), (0.0, 0.0, 0.0)
    assert (c.step(0.0, q, dq).thrust
            != make_controller("smc", trajectory=traj).step(0.0, q, dq).thrust)  # fmt: skip


def test_controller_defaults_and_its_own_scheduler() -> None:
    assert SlidingModeController(SmcConfig()).step_size == 1e-3
    from hha_ctrl.fuzzy import FuzzySchedulerConfig, default_output

    # output peaks moved up by 5: at e = e' = 0 only (ZO, ZO) -> M fires, lambda = the
    # centroid of M's triangle (19, 25, 35) = 79/3
    peaks = (7.0, 13.0, 19.0, 25.0, 35.0, 45.0, 55.0)
    sched = FuzzySchedulerConfig(output=default_output(peaks, (0.0, 60.0, 601), "neighbour"))
    c = make_controller("fsmc-eso", config=FsmcEsoConfig(switching=sched))
    qd, vd, _ = paper_trajectory().evaluate(0.0)
    assert c.step(0.0, qd, vd).switching_gain == pytest.approx((79 / 3,) * 3, abs=1e-9)


def test_validate_step_forwards_the_observer_warning_to_the_caller() -> None:
    cfg = SmcEsoConfig(observer=EsoConfig(gains=((1.0, 1.0, 5.0), *EsoConfig().gains[1:])))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        validate_step(cfg, H)
    assert len(caught) == 1
    assert caught[0].category is UnstableObserverWarning
    # it points at the caller, not into the library (the exact caller is this file; under
    # mutation testing a wrapper frame sits in between, so only the library is excluded)
    assert Path(caught[0].filename).name not in LIBRARY_FILES


# --- ESO configuration and checks ------------------------------------------------------


def test_eso_config_refusals() -> None:
    with _raises(ValueError, "EsoConfig.gains must hold 3 joints, got 2"):
        EsoConfig(gains=EsoConfig().gains[:2])  # type: ignore[arg-type]
    with _raises(ValueError, "EsoConfig.gains[1] must be (beta1, beta2, beta3), got (1.0, 2.0)"):
        EsoConfig(gains=((1.0, 2.0, 3.0), (1.0, 2.0), (1.0, 2.0, 3.0)))  # type: ignore[arg-type]
    with _raises(ValueError, "EsoConfig.gains.beta3 of joint 1 must be a finite number > 0 "
                 "(1/s^3), got -1.0"):  # fmt: skip
        EsoConfig(gains=((1.0, 2.0, -1.0), (1.0, 2.0, 1.0), (1.0, 2.0, 1.0)))
    with _raises(ValueError, "EsoConfig.discretization must be one of ('zoh', 'euler'), got "
                 "'tustin'"):  # fmt: skip
        EsoConfig(discretization="tustin")  # type: ignore[arg-type]
    with _raises(ValueError, "eso_bandwidth must be 3 values (rad/s), got (80.0, 60.0)"):
        EsoConfig.from_eso_bandwidth((80.0, 60.0))  # type: ignore[arg-type]
    with _raises(ValueError, "discretization must be one of ('zoh', 'euler'), got 'tustin'"):
        discretize(bandwidth_gains(80.0), H, "tustin")  # type: ignore[arg-type]
    with _raises(ValueError, "ESO.bandwidth w0 must be a finite number > 0 rad/s, got -2.0"):
        bandwidth_gains(-2.0)
    assert bandwidth_gains(0.5) == (1.5, 0.75, 0.125)  # below 1 rad/s is legal


def test_eso_defaults_are_euler() -> None:
    assert EsoConfig.from_eso_bandwidth((80.0, 60.0, 60.0)).discretization == "euler"
    obs = discretize((3.0, 3.0, 1.0), 0.5)
    assert obs.discretization == "euler" and obs.step == 0.5
    assert obs.ad == ((-0.5, 0.5, 0.0), (-1.5, 1.0, 0.5), (-0.5, 0.0, 1.0))  # I + h A, by hand
    assert obs.bd == ((1.5, 0.0), (1.5, 0.5), (0.5, 0.0))  # h B
    assert discretize((3.0, 3.0, 1.0), 0.5, "zoh").discretization == "zoh"


def test_is_hurwitz_at_its_edges() -> None:
    """s^3 + b1 s^2 + b2 s + b3 is Hurwitz iff all b > 0 and b1 b2 > b3 (Routh)."""
    assert is_hurwitz((0.5, 0.5, 0.2))  # gains below 1 are fine
    assert not is_hurwitz((0.0, 1.0, 0.0))
    assert not is_hurwitz((1.0, 0.0, 0.0))
    assert not is_hurwitz((2.0, 1.0, 0.0))  # a root at 0
    assert not is_hurwitz((2.0, 1.0, 2.0))  # b1 b2 = b3: roots on the imaginary axis
    assert is_hurwitz((2.0, 1.0, 1.999))
    assert np.max(np.roots([1.0, 2.0, 1.0, 2.0]).real) == pytest.approx(0.0, abs=1e-12)


def test_unstable_observer_warning_text_and_every_joint_is_checked() -> None:
    bad = (1.0, 2.0, 5.0)
    cfg = EsoConfig(gains=(bad, (180.0, 10800.0, 216000.0), bad))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        validate_observer(cfg, H)
    assert [str(w.message) for w in caught] == [
        f"ESO joint {j}: gains (1.0, 2.0, 5.0) give an unstable continuous observer (needs "
        "beta1 beta2 > beta3: 2 <= 5); the estimate will diverge"
        for j in (1, 3)
    ]
    assert all(Path(w.filename).name not in LIBRARY_FILES for w in caught)


def test_discrete_instability_messages() -> None:
    msg = ("ESO joint 2: bandwidth w0 = 2500 rad/s makes the euler observer unstable at step "
           "h = 0.001 s (discrete spectral radius {}) >= 1); with euler the bandwidth must "
           "satisfy w0 h < 2, i.e. w0 < 2000 rad/s; use a smaller step, a lower bandwidth or "
           "discretization='zoh'")  # fmt: skip
    with pytest.raises(ValueError) as info:
        validate_observer(EsoConfig.from_eso_bandwidth((80.0, 2500.0, 60.0)), H)
    text = str(info.value)
    rho = re.search(r"radius (\d+\.\d{4})", text).group(1)  # type: ignore[union-attr]
    assert text == msg.format(rho).replace(") >=", " >=")
    assert float(rho) == pytest.approx(2.5 - 1, abs=0.01)  # Euler pole 1 - w0 h = -1.5
    # gains not in bandwidth form are named by their values
    g = (7000.0, 1.2e7, 5e9)
    assert is_hurwitz(g)
    with pytest.raises(ValueError, match=r"^ESO joint 1: gains \(7000\.0, 12000000\.0, "
                       r"5000000000\.0\) makes the euler observer unstable"):  # fmt: skip
        validate_observer(EsoConfig(gains=(g, *EsoConfig().gains[1:])), H)


def test_zoh_instability_has_no_euler_hint() -> None:
    """An observer stable in continuous time is stable under zoh at any step; the euler hint
    is not given for zoh. Its spectral radius is exp(-w0 h) < 1."""
    validate_observer(EsoConfig.from_eso_bandwidth((80.0, 60.0, 60.0), "zoh"), 0.5)


# --- controller step: what it logs ----------------------------------------------------


def test_step_logs_what_it_used() -> None:
    c = make_controller("smc-eso")
    q, dq = (0.23, 0.16, 0.11), (0.01, -0.02, 0.03)
    z = ((0.231, 0.011, 0.5), (0.159, -0.021, -0.6), (0.111, 0.031, 0.7))
    assert c.observer.state is None
    c.reset(q, dq)
    assert c.observer.state == ((0.23, 0.01, 0.0), (0.16, -0.02, 0.0), (0.11, 0.03, 0.0))
    c.observer.state = z
    sig = c.step(0.3, q, dq)
    qd, _, _ = paper_trajectory().evaluate(0.3)
    assert sig.desired == qd
    assert sig.position_estimate == (0.231, 0.159, 0.111)
    assert sig.velocity_estimate == (0.011, -0.021, 0.031)
    assert sig.disturbance_estimate == (0.5, -0.6, 0.7)
    assert sig.switching_gain == (3.0, 7.0, 4.0)
    smc = make_controller("smc").step(0.3, q, dq)
    assert all(math.isnan(x) for x in (*smc.position_estimate, *smc.velocity_estimate,
                                       *smc.disturbance_estimate))  # fmt: skip
    assert smc.switching_gain == (16.0, 21.0, 18.0)


def test_first_step_without_reset_starts_the_observer_at_the_measurement() -> None:
    q, dq = (0.23, 0.16, 0.11), (0.01, -0.02, 0.03)
    a = make_controller("fsmc-eso")
    sig_a = a.step(0.1, q, dq)
    b = make_controller("fsmc-eso")
    b.reset(q, dq)
    assert sig_a.thrust == b.step(0.1, q, dq).thrust
    assert a.observer.state == b.observer.state
    assert sig_a.position_estimate == q and sig_a.velocity_estimate == dq
    assert sig_a.disturbance_estimate == (0.0, 0.0, 0.0)


def test_boundary_layer_reaches_every_joint() -> None:
    """With phi = 1 m/s and |S| < phi the switching term is lambda S / phi on each joint."""
    from hha_plant import ArmParams, mass_matrix

    q, dq, t = (0.2495, 0.1505, 0.1195), (-0.157, 0.157, 0.0), 0.0
    sharp = make_controller("smc").step(t, q, dq)
    soft = make_controller("smc", config=SmcConfig(boundary_layer=1.0)).step(t, q, dq)
    s = np.array(sharp.surface)
    assert np.all(np.abs(s) < 1.0) and np.all(s != 0)
    lam = np.array([16.0, 21.0, 18.0])
    m = np.array(mass_matrix(q, ArmParams()))
    np.testing.assert_allclose(np.subtract(sharp.thrust, soft.thrust),
                               m @ (lam * (np.sign(s) - s)), rtol=1e-9)  # fmt: skip


def test_each_joints_observer_state_feeds_its_own_joint() -> None:
    """Changing joint j's z3 changes the commanded acceleration of joint j alone by -dz3."""
    from hha_plant import ArmParams, mass_matrix

    q, dq = (0.23, 0.16, 0.11), (0.0, 0.0, 0.0)
    m = np.array(mass_matrix(q, ArmParams()))
    base_state = ((0.23, 0.0, 0.1), (0.16, 0.0, 0.2), (0.11, 0.0, 0.3))
    c = make_controller("smc-eso")
    c.reset(q, dq)
    c.observer.state = base_state
    tau0 = np.array(c.step(0.0, q, dq).thrust)
    z_next0 = c.observer.state
    for j in range(3):
        state = [list(x) for x in base_state]
        state[j][2] += 1.0
        c.reset(q, dq)
        c.observer.state = tuple(tuple(x) for x in state)
        tau = np.array(c.step(0.0, q, dq).thrust)
        np.testing.assert_allclose(tau - tau0, -m[:, j], rtol=1e-9, atol=1e-12)
        for i in range(3):  # the other joints' observers do not see it
            if i != j:
                np.testing.assert_allclose(c.observer.state[i], z_next0[i], rtol=1e-12)


# --- sliding functions -----------------------------------------------------------------


def test_switching_function_edges() -> None:
    assert switching_function(2.0) == 1.0 and switching_function(-2.0) == -1.0
    assert switching_function(1e-300) == 1.0 and switching_function(-1e-300) == -1.0
    phi = 0.1
    assert switching_function(0.1, phi) == pytest.approx(1.0)
    assert switching_function(0.15, phi) == 1.0
    assert switching_function(0.3, phi) == 1.0
    assert switching_function(-0.15, phi) == -1.0
    assert switching_function(-0.3, phi) == -1.0
    assert switching_function(-0.1, phi) == pytest.approx(-1.0)
    assert switching_function(-0.05, phi) == pytest.approx(-0.5)
    assert switching_function(0.0, phi) == 0.0


def test_commanded_acceleration_with_a_boundary_layer() -> None:
    """qd'' = e' = z3 = 0: a = lambda sat(S/phi) + k S, or lambda sgn(S) + k S."""
    assert commanded_acceleration(0.0, 0.0, 0.05, 30.0, 10.0, 2.0, 0.0, 0.1) == pytest.approx(
        10.0 * 0.5 + 2.0 * 0.05)  # fmt: skip
    assert commanded_acceleration(0.0, 0.0, 0.05, 30.0, 10.0, 2.0, 0.0) == pytest.approx(10.1)
    assert commanded_acceleration(0.0, 0.0, -0.5, 30.0, 10.0, 2.0, 0.0, 0.1) == -11.0


# --- trajectories ----------------------------------------------------------------------


@pytest.mark.parametrize("field", ["offset", "amplitude", "phase"])
def test_sinusoidal_trajectory_refusals(field: str) -> None:
    good = {"offset": (0.25, 0.15, 0.09), "amplitude": (0.05, 0.05, 0.03), "phase": (0, 0, 0)}
    unit = "rad" if field == "phase" else "m"
    cases = [
        ((0.1, 0.2), f"SinusoidalTrajectory.{field} must have 3 entries (one per joint), got "
         "(0.1, 0.2)"),
        ((0.1, math.nan, 0.2), f"SinusoidalTrajectory.{field}[1] (joint 2) must be a finite "
         f"number {unit}, got nan"),
        ((0.1, 0.2, math.inf), f"SinusoidalTrajectory.{field}[2] (joint 3) must be a finite "
         f"number {unit}, got inf"),
    ]  # fmt: skip
    for bad, message in cases:
        args = dict(good, **{field: bad})
        with _raises(ValueError, message):
            SinusoidalTrajectory(args["offset"], args["amplitude"], 1.0, args["phase"])
    SinusoidalTrajectory(**dict(good, **{field: (-0.1, 0.0, 0.1)}), angular_frequency=1.0)


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_angular_frequency_refusal(bad: float) -> None:
    with _raises(ValueError, "SinusoidalTrajectory.angular_frequency must be a finite number "
                 f">= 0 rad/s, got {bad!r}"):  # fmt: skip
        SinusoidalTrajectory((0.25, 0.15, 0.09), (0.05, 0.05, 0.03), bad)
    SinusoidalTrajectory((0.25, 0.15, 0.09), (0.05, 0.05, 0.03), 0.0)  # a constant is fine
    SinusoidalTrajectory((0.25, 0.15, 0.09), (0.05, 0.05, 0.03), 0.5)


def test_sinusoidal_phases_per_tube() -> None:
    """qd_i = o_i + a_i sin(w t + p_i), with its derivatives, each tube with its own phase."""
    traj = SinusoidalTrajectory((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), 2.0, (0.3, -0.7, 1.1))
    t = 0.4
    q, v, a = traj.evaluate(t)
    for i, (o, amp, p) in enumerate(((1.0, 0.1, 0.3), (2.0, 0.2, -0.7), (3.0, 0.3, 1.1))):
        assert q[i] == pytest.approx(o + amp * math.sin(2.0 * t + p), abs=1e-15)
        assert v[i] == pytest.approx(amp * 2.0 * math.cos(2.0 * t + p), abs=1e-15)
        assert a[i] == pytest.approx(-amp * 4.0 * math.sin(2.0 * t + p), abs=1e-15)


def test_callable_trajectory_passes_time_and_checks_each_output() -> None:
    traj = CallableTrajectory(
        position=lambda t: (t, 2 * t, 3 * t),
        velocity=lambda t: (1.0, 2.0, 3.0 + t),
        acceleration=lambda t: (0.0, 0.0, 1.0 + t),
    )
    assert traj.evaluate(0.5) == ((0.5, 1.0, 1.5), (1.0, 2.0, 3.5), (0.0, 0.0, 1.5))
    for name in ("position", "velocity", "acceleration"):
        for bad in [(1.0, 2.0), (1.0, math.nan, 2.0), (1.0, 2.0, 3.0, 4.0)]:
            fns = {"position": lambda t: (0.1, 0.1, 0.1), "velocity": lambda t: (0.0,) * 3,
                   "acceleration": lambda t: (0.0,) * 3}  # fmt: skip
            fns[name] = lambda t, bad=bad: bad
            with _raises(ValueError, f"CallableTrajectory.{name}(0.25) must return 3 finite "
                         f"numbers, got {bad!r}"):  # fmt: skip
                CallableTrajectory(**fns).evaluate(0.25)


# --- nominal models --------------------------------------------------------------------


def test_mass_damper_load_model_by_hand() -> None:
    from hha_ctrl.nominal import MassDamperLoad, measurement_problem, nominal_inverse_dynamics

    model = MassDamperLoad(mass=(2.0, 3.0, 4.0), damping=(0.5, 0.0, 1.5), load=(-1.0, 2.0, 0.0))
    tau = nominal_inverse_dynamics(model)((9.0, -9.0, 0.0), (1.0, 2.0, -2.0), (0.1, -0.2, 0.3))
    assert tau == pytest.approx((2.0 * 0.1 + 0.5 * 1.0 - 1.0, 3.0 * -0.2 + 2.0, 4.0 * 0.3 - 3.0))
    assert MassDamperLoad().inverse_dynamics((0, 0, 0), (5.0, 5.0, 5.0), (1.0, 2.0, 3.0)) == (
        1.0, 2.0, 3.0,
    )  # fmt: skip
    assert measurement_problem(model, (9.0, -9.0, 100.0)) is None
    assert measurement_problem(hp_params(), (0.25, 0.15, 0.09)) is None
    assert measurement_problem(hp_params(), (0.4, 0.15, 0.09)) == (
        "nominal arm model: q1 = 0.4 m is outside the stroke range [0.185, 0.315] m of slip "
        "tube S1"
    )
    with _raises(ValueError, "MassDamperLoad.mass[1] (joint 2) must be a finite number > 0 kg, "
                 "got 0.0"):  # fmt: skip
        MassDamperLoad(mass=(1.0, 0.0, 1.0))
    with _raises(ValueError, "MassDamperLoad.damping must be >= 0 N s/m, got (0.0, -0.1, 0.0)"):
        MassDamperLoad(damping=(0.0, -0.1, 0.0))
    with _raises(ValueError, "MassDamperLoad.damping[2] (joint 3) must be a finite number N s/m, "
                 "got nan"):  # fmt: skip
        MassDamperLoad(damping=(0.0, 0.0, math.nan))
    with _raises(ValueError, "MassDamperLoad.load must have 3 entries (one per joint), got "
                 "(1.0,)"):  # fmt: skip
        MassDamperLoad(load=(1.0,))
    MassDamperLoad(load=(-5.0, 0.0, 5.0))  # any sign
    with _raises(ValueError, "unknown nominal model 'arm'; expected ArmParams or MassDamperLoad"):
        nominal_inverse_dynamics("arm")  # type: ignore[arg-type]


def test_controller_with_a_mass_damper_nominal_model() -> None:
    from hha_ctrl.nominal import MassDamperLoad

    model = MassDamperLoad(mass=(2.0, 3.0, 4.0), damping=(0.5, 0.0, 1.5), load=(-1.0, 2.0, 0.0))
    c = make_controller("smc", nominal=model)
    q, dq = (0.2, 0.1, 0.05), (0.01, 0.0, -0.02)
    sig = c.step(0.0, q, dq)
    s = np.array(sig.surface)
    _, _, ad = paper_trajectory().evaluate(0.0)
    a = np.array(ad) + 30 * np.array(sig.error_rate) + np.array([16, 21, 18]) * np.sign(s) + 5 * s
    expected = np.array([2.0, 3.0, 4.0]) * a + np.array([0.5, 0.0, 1.5]) * dq + [-1.0, 2.0, 0.0]
    np.testing.assert_allclose(sig.thrust, expected, rtol=1e-12)


def hp_params():
    from hha_plant import ArmParams

    return ArmParams()


# --- NAME=VALUE overrides ------------------------------------------------------------


def test_overrides_set_what_they_name() -> None:
    from hha_ctrl.config import applies, apply_overrides, default_config

    smc = apply_overrides(default_config("smc"), {"K": 20, "K2": 25.0, "Lambda3": 9.0,
                                                  "k1": 6.0, "boundary_layer": 0.2})  # fmt: skip
    assert smc.surface_gain == (20.0, 25.0, 20.0)
    assert smc.fixed_gain == (16.0, 21.0, 9.0)
    assert smc.reaching_gain == (6.0, 5.0, 5.0)
    assert smc.boundary_layer == 0.2
    eso = apply_overrides(default_config("smc-eso"),
                          {"eso_bandwidth": 50.0, "eso_bandwidth3": 70.0,
                           "eso_discretization": "zoh"})  # fmt: skip
    assert eso.observer.gains == (bandwidth_gains(50.0), bandwidth_gains(50.0),
                                  bandwidth_gains(70.0))  # fmt: skip
    assert eso.observer.discretization == "zoh"
    assert apply_overrides(default_config("smc-eso"), {"eso_bandwidth1": 90.0}).observer.gains[
        1:] == EsoConfig().gains[1:]  # fmt: skip
    fuzzy = apply_overrides(default_config("fsmc-eso"), {"fuzzy_scale": 2.0})
    base = default_config("fsmc-eso").fuzzy.output
    assert fuzzy.fuzzy.output.universe == (base.universe[0] * 2, base.universe[1] * 2,
                                           base.universe[2])  # fmt: skip
    assert fuzzy.fuzzy.output.sets == tuple(tuple(2 * x for x in s) for s in base.sets)
    assert fuzzy.fuzzy.output.labels == base.labels
    assert applies("Lambda", "smc") and not applies("Lambda", "fsmc-eso")
    assert not applies("nonsense", "smc") and applies("fuzzy_scale", "fsmc-eso")


def test_override_refusals() -> None:
    from hha_ctrl.config import OVERRIDES, apply_overrides, default_config

    with _raises(ValueError, f"unknown parameter 'Q'; allowed: {', '.join(OVERRIDES)}"):
        apply_overrides(default_config("smc"), {"Q": 1.0})
    with _raises(ValueError, "Lambda does not apply to the fsmc-eso controller (only to smc, "
                 "smc-eso)"):  # fmt: skip
        apply_overrides(default_config("fsmc-eso"), {"Lambda": 1.0})
    with _raises(ValueError, "overrides.K1 must be a finite number, got 'x'"):
        apply_overrides(default_config("smc"), {"K1": "x"})
    with _raises(ValueError, "K2: ControllerConfig.surface_gain[1] (joint 2) must be a finite "
                 "number > 0 1/s, got -1.0"):  # fmt: skip
        apply_overrides(default_config("smc"), {"K2": -1.0})
    with _raises(ValueError, "eso_discretization: ControllerConfig.observer.discretization "
                 "must be one of ('zoh', 'euler'), got 'tustin'"):  # fmt: skip
        apply_overrides(default_config("smc-eso"), {"eso_discretization": "tustin"})
    with _raises(ValueError, "fuzzy_scale: overrides.fuzzy_scale must be a finite number > 0, "
                 "got 0.0"):  # fmt: skip
        apply_overrides(default_config("fsmc-eso"), {"fuzzy_scale": 0.0})
    odd = SmcEsoConfig(observer=EsoConfig(gains=((1.0, 2.0, 0.5), *EsoConfig().gains[1:])))
    with _raises(ValueError, "eso_bandwidth2: the observer gains are not in bandwidth form "
                 "(3 w0, 3 w0^2, w0^3)"):  # fmt: skip
        apply_overrides(odd, {"eso_bandwidth2": 60.0})


def test_refusals_name_the_field() -> None:
    """The ParameterError of a refused step or configuration names what to change."""
    from hha_plant.validators import ParameterError

    with pytest.raises(ParameterError) as info:
        validate_step(SmcConfig(surface_gain=(30.0, 120.0, 30.0)), 0.02)
    assert info.value.field == "step"
    with pytest.raises(ParameterError) as info:
        SlidingModeController("smc")  # type: ignore[arg-type]
    assert info.value.field == "config"
    with pytest.raises(ParameterError) as info:
        make_controller("smc-eso", config=SmcConfig())
    assert info.value.field == "config"


def test_observer_object_keeps_its_config_and_step() -> None:
    from hha_ctrl.eso import ExtendedStateObserver

    cfg = EsoConfig.from_eso_bandwidth((50.0, 70.0, 90.0), "zoh")
    obs = ExtendedStateObserver(cfg, 2e-3)
    assert obs.config is cfg and obs.step_size == 2e-3 and obs.state is None
    assert [j.discretization for j in obs.joints] == ["zoh"] * 3
    assert [j.step for j in obs.joints] == [2e-3] * 3
