"""Convergence order of the stick-slip integrator at several disturbance gains.

Run ``python scripts/stick_slip_order.py`` for the table in hha_plant/README.md: the
paper's trajectory from q(0) at rest under a computed-torque law that does not compensate
eq. (20) (tubes released at t = 0, reversing, sticking and breaking away), 2 s at a 10 ms
communication step split into 1, 4 and 16 RK4 substeps, each against 64 substeps. The
same run is ``tests/test_plant_integrator.py::test_stick_slip_convergence_order_at_every_gain``.
"""

from __future__ import annotations

import math

import numpy as np

import hha_plant as hp

GAINS = (0.0, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0)
SUBSTEPS = (1, 4, 16)


def computed_torque_run(substeps: int, p: hp.ArmParams, h: float = 1e-2,
                        t_end: float = 2.0) -> np.ndarray:  # fmt: skip
    """Rows (q1, q2, q3, dq1, dq2, dq3) at t = n h of the computed-torque run, m and m/s."""
    w = math.pi
    q, dq = hp.PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    rows = [(*q, *dq)]
    for n in range(round(t_end / h)):
        t = n * h
        s, c = math.sin(w * t), math.cos(w * t)
        qd = (0.25 - 0.05 * s, 0.15 + 0.05 * s, 0.09 + 0.03 * c)
        vd = (-0.05 * w * c, 0.05 * w * c, -0.03 * w * s)
        ad = (0.05 * w * w * s, -0.05 * w * w * s, -0.03 * w * w * c)
        acc = [ad[i] + 400 * (qd[i] - q[i]) + 40 * (vd[i] - dq[i]) for i in range(3)]
        res = hp.rk4_step(t, q, dq, hp.inverse_dynamics(q, dq, acc, p), h, p, substeps)
        q, dq = res.q, res.dq
        rows.append((*q, *dq))
    return np.array(rows)


def main() -> None:
    print("| gain | max abs q error, 1 / 4 / 16 substeps vs 64 (m) "
          "| order 1->4, 4->16 (worst joint) |")
    print("|---|---|---|")
    for gain in GAINS:
        p = hp.ArmParams(disturbance_gain=gain)
        fine = computed_torque_run(64, p)
        errors = np.array(
            [np.abs(computed_torque_run(n, p)[:, :3] - fine[:, :3]).max(axis=0) for n in SUBSTEPS]
        )
        order = (np.log(errors[:-1] / errors[1:]) / np.log(4.0)).min(axis=1)
        e = errors.max(axis=1)
        print(f"| {gain} | {e[0]:.1e} / {e[1]:.1e} / {e[2]:.1e} | {order[0]:.2f}, {order[1]:.2f} |")


if __name__ == "__main__":
    main()
