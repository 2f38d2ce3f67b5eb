"""Calibrate the reconstructed plant against the paper: thrusts along the desired motion
and the plain SMC's thrust peaks, next to Fig. 9's.

Run ``python scripts/calibration_report.py`` for the Markdown table in hha_plant/README.md.
"""

from __future__ import annotations

import numpy as np

from fmu.select import resolve_fmu
from hha_ctrl.trajectory import paper_trajectory
from hha_experiments.cosim import CosimConfig, simulate
from hha_plant import ArmParams, inverse_dynamics

#: Fig. 9's thrust peaks as read off the plot, N (M1, M2, M3).
PAPER_PEAK_THRUST = (1000.0, 800.0, 200.0)


def inverse_dynamics_range(p: ArmParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) per joint of tau = M qd'' + C qd' + G + F along the paper's qd(t), 0-4 s, N."""
    p = p or ArmParams()
    traj = paper_trajectory()
    taus = []
    for n in range(4001):
        t = n * 1e-3
        qd, vd, ad = traj.evaluate(t)
        taus.append(inverse_dynamics(qd, vd, ad, p, include_disturbance=True))
    arr = np.array(taus)
    return arr.min(axis=0), arr.max(axis=0)


def smc_peak_thrust() -> np.ndarray:
    """Peak |tau| per joint of the plain SMC (paper gains) on the paper's 4 s scenario, N."""
    result = simulate("smc", resolve_fmu("python"), CosimConfig(t_end=4.0))
    if not result.completed:
        raise RuntimeError(result.message)
    return np.abs(result.column("tau")).max(axis=0)


def report() -> str:
    """The calibration table as Markdown."""
    lo, hi = inverse_dynamics_range()
    peaks = smc_peak_thrust()
    lines = [
        "| motor | inverse dynamics along qd(t), N | plain SMC peak abs(tau), N "
        "| Fig. 9 peak, N | ratio |",
        "|---|---|---|---|---|",
    ]  # fmt: skip
    for j in range(3):
        ratio = peaks[j] / PAPER_PEAK_THRUST[j]
        lines.append(
            f"| M{j + 1} | {lo[j]:.1f} .. {hi[j]:.1f} | {peaks[j]:.0f} | "
            f"{PAPER_PEAK_THRUST[j]:.0f} | {ratio:.2f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(report())
