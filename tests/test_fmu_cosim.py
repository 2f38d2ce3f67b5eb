"""Co-simulating the HHA FMU through fmpy against the in-process hha_plant integrator.

The FMU's slave calls ``hha_plant.rk4_step`` with the same arguments as the reference
loops here, so the two must agree bit for bit, not just to a tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from hha_plant import (
    PAPER_INITIAL_POSITION,
    ArmParams,
    disturbance,
    gravity_vector,
    rk4_step,
)

H = 1e-3  # communication step, s
OUTPUTS = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3")
Vector3 = tuple[float, float, float]
Thrust = Callable[[float, Vector3, Vector3], Sequence[float]]


def reference(
    thrust: Thrust,
    n_steps: int,
    p: ArmParams | None = None,
    q0: Sequence[float] = PAPER_INITIAL_POSITION,
    substeps: int = 1,
    params_at: Callable[[int], ArmParams] | None = None,
    fmpy_steps: bool = False,
) -> np.ndarray:
    """In-process run: rows (q1..q3 m, dq1..dq3 m/s, D1..D3 N) at t = n H, n = 0..n_steps.

    ``fmpy_steps``: step by ``(n + 1) H - n H`` (the difference of the communication
    points, as ``fmpy.simulate_fmu`` does) instead of exactly ``H``.
    """
    p = ArmParams() if p is None else p
    q, dq = tuple(q0), (0.0, 0.0, 0.0)
    rows = [(*q, *dq, *disturbance(q, dq, p.disturbance_gain))]
    for n in range(n_steps):
        if params_at is not None:
            p = params_at(n)
        h = (n + 1) * H - n * H if fmpy_steps else H
        res = rk4_step(n * H, q, dq, thrust(n * H, q, dq), h, p, substeps)
        q, dq = res.q, res.dq
        rows.append((*q, *dq, *disturbance(q, dq, p.disturbance_gain)))
    return np.array(rows)


def fmu_run(instance, thrust: Thrust, n_steps: int, t0_step: int = 0) -> np.ndarray:
    """Step an initialized instance n_steps from t = t0_step H; rows as in ``reference``."""
    rows = [instance.get(*OUTPUTS)]
    for n in range(t0_step, t0_step + n_steps):
        q, dq = tuple(rows[-1][0:3]), tuple(rows[-1][3:6])
        instance.set(**dict(zip(("tau1", "tau2", "tau3"), thrust(n * H, q, dq), strict=True)))
        assert instance.step(n * H, H) == 0, instance.log
        rows.append(instance.get(*OUTPUTS))
    return np.array(rows)


def wobble(t: float, q: Vector3, dq: Vector3) -> Vector3:
    """Thrust (N): gravity compensation plus a PD pull towards a moving target, so every
    joint moves (up to about 0.1 m/s) and velocities change sign, inside the strokes."""
    g = gravity_vector(q, ArmParams())
    target = (0.25 + 0.03 * math.sin(5 * t), 0.15 - 0.03 * math.sin(4 * t),
              0.09 + 0.02 * math.cos(6 * t))  # fmt: skip
    return tuple(g[i] + 3000.0 * (target[i] - q[i]) - 80.0 * dq[i] for i in range(3))  # type: ignore[return-value]


def static_balance() -> Vector3:
    """G(q0) + D(q0, 0), N: the thrust that balances the arm at rest at the paper's q(0)."""
    g = gravity_vector(PAPER_INITIAL_POSITION, ArmParams())
    d = disturbance(PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0))
    return tuple(gi + di for gi, di in zip(g, d, strict=True))  # type: ignore[return-value]


def constant(tau: Sequence[float]) -> Thrust:
    """A thrust function that ignores time and state."""
    return lambda t, q, dq: tau


def test_simulate_fmu_default_experiment_matches_in_process(hha_fmu_path: Path) -> None:
    from fmpy import simulate_fmu

    tau = static_balance()
    result = simulate_fmu(
        str(hha_fmu_path), start_values=dict(zip(("tau1", "tau2", "tau3"), tau, strict=True)),
        output=list(OUTPUTS), output_interval=H,
    )  # fmt: skip
    # start and stop time come from the DefaultExperiment (0..4 s); fmpy picks its own
    # communication step unless given one, so it is given: 1 ms
    assert result.dtype.names == ("time", *OUTPUTS)
    assert len(result) == 4001 and result["time"][-1] == pytest.approx(4.0, abs=1e-12)
    np.testing.assert_array_equal(result["time"], np.arange(4001) * H)
    ref = reference(constant(tau), 4000, fmpy_steps=True)
    fmu = np.column_stack([result[name] for name in OUTPUTS])
    np.testing.assert_array_equal(fmu, ref)


def test_low_level_loop_matches_in_process(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize()
    np.testing.assert_array_equal(fmu_run(instance, wobble, 1000), reference(wobble, 1000))


def test_start_values_and_substeps_reach_the_plant(hha_instance) -> None:
    instance = hha_instance()
    q0 = (0.25, 0.15, 0.09)
    instance.initialize(q1_0=q0[0], q2_0=q0[1], q3_0=q0[2], substeps=4, payload_mass=0.8,
                        mass_scale=1.2, disturbance_gain=0.5)  # fmt: skip
    p = ArmParams().replace(payload_mass=0.8, mass_scale=1.2, disturbance_gain=0.5)
    expected = reference(wobble, 300, p, q0=q0, substeps=4)
    np.testing.assert_array_equal(fmu_run(instance, wobble, 300), expected)
    assert expected[0, 6:].tolist() == list(disturbance(q0, (0.0, 0.0, 0.0), 0.5))


def test_tunable_parameters_act_from_the_next_step(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize()
    first = fmu_run(instance, wobble, 100)
    instance.set(payload_mass=1.5, disturbance_gain=0.0)
    second = fmu_run(instance, wobble, 100, t0_step=100)
    changed = ArmParams().replace(payload_mass=1.5, disturbance_gain=0.0)
    ref = reference(wobble, 200, params_at=lambda n: ArmParams() if n < 100 else changed)
    np.testing.assert_array_equal(np.vstack([first, second[1:]])[:, :6], ref[:, :6])
    np.testing.assert_array_equal(second[1:, 6:], 0.0)  # disturbance off


def test_gravity_balance_holds_still(hha_instance) -> None:
    """With eq. (20) off, the thrust G(q0) holds the arm at q0 to round-off for 1 s."""
    instance = hha_instance()
    instance.initialize(disturbance_gain=0.0)
    tau = gravity_vector(PAPER_INITIAL_POSITION, ArmParams())
    run = fmu_run(instance, constant(tau), 1000)
    assert np.max(np.abs(run[:, :3] - PAPER_INITIAL_POSITION)) < 1e-12
    assert np.max(np.abs(run[:, 3:6])) < 1e-12


def test_static_balance_with_disturbance_holds_still(hha_instance) -> None:
    """With eq. (20) on, G(q0) + D(q0, 0) balances the arm at rest; the Coulomb term holds
    it there (the integrator's Filippov treatment of sgn(0), see hha_plant/README.md)."""
    instance = hha_instance()
    instance.initialize()
    tau = static_balance()
    run = fmu_run(instance, constant(tau), 1000)
    np.testing.assert_array_equal(run, reference(constant(tau), 1000))
    assert np.max(np.abs(run[:, :3] - PAPER_INITIAL_POSITION)) < 1e-12
    assert np.max(np.abs(run[:, 3:6])) < 1e-12


def test_two_instances_are_independent(hha_instance) -> None:
    a, b = hha_instance("a"), hha_instance("b")
    a.initialize(q1_0=0.25, q2_0=0.15, q3_0=0.09)
    b.initialize(disturbance_gain=0.0)

    def other(t: float, q: Vector3, dq: Vector3) -> Vector3:
        return wobble(t + 0.4, q, dq)

    rows_a, rows_b = [a.get(*OUTPUTS)], [b.get(*OUTPUTS)]
    for n in range(300):  # interleaved: each step of one between steps of the other
        for instance, rows, thrust in ((a, rows_a, wobble), (b, rows_b, other)):
            q, dq = tuple(rows[-1][0:3]), tuple(rows[-1][3:6])
            tau = thrust(n * H, q, dq)
            instance.set(**dict(zip(("tau1", "tau2", "tau3"), tau, strict=True)))
        assert a.step(n * H, H) == 0 and b.step(n * H, H) == 0
        rows_a.append(a.get(*OUTPUTS))
        rows_b.append(b.get(*OUTPUTS))
    np.testing.assert_array_equal(rows_a, reference(wobble, 300, q0=(0.25, 0.15, 0.09)))
    np.testing.assert_array_equal(rows_b, reference(other, 300, ArmParams(disturbance_gain=0.0)))


def test_get_set_state_rolls_back_bit_identically(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize()
    fmu_run(instance, wobble, 200)
    state = instance.slave.getFMUstate()
    first = fmu_run(instance, wobble, 150, t0_step=200)
    instance.slave.setFMUstate(state)
    again = fmu_run(instance, wobble, 150, t0_step=200)
    np.testing.assert_array_equal(again, first)
    assert not [m for s, m in instance.log if s > 0]  # no time-mismatch warning either
    instance.slave.freeFMUstate(state)


def test_serialized_state_restores_in_another_instance(hha_instance) -> None:
    a, b = hha_instance("a"), hha_instance("b")
    a.initialize(payload_mass=0.3)
    fmu_run(a, wobble, 120)
    state = a.slave.getFMUstate()
    serialized = a.slave.serializeFMUstate(state)
    first = fmu_run(a, wobble, 100, t0_step=120)

    b.initialize()
    restored = b.slave.deSerializeFMUstate(serialized)
    b.slave.setFMUstate(restored)
    assert b.get("payload_mass") == [0.3]
    np.testing.assert_array_equal(fmu_run(b, wobble, 100, t0_step=120), first)
    assert bytes(b.slave.serializeFMUstate(b.slave.getFMUstate())) == bytes(
        a.slave.serializeFMUstate(a.slave.getFMUstate())
    )


def test_reset_returns_to_the_initial_state(hha_instance) -> None:
    instance = hha_instance()
    instance.initialize(q1_0=0.25, payload_mass=1.0)
    fmu_run(instance, wobble, 100)
    instance.slave.reset()
    assert instance.get("q1_0", "payload_mass") == [0.22, ArmParams().payload_mass]
    instance.initialize()
    np.testing.assert_array_equal(fmu_run(instance, wobble, 100), reference(wobble, 100))
