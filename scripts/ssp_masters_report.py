"""Run the closed-loop SSP with fmpy's ``simulate_ssp`` and with ``hha simulate --ssp``'s
master, and print how far apart they are (the table in fmu/README.md).

fmpy's master steps every component and then applies the connections (Jacobi), so the
plant gets each thrust one step late; ours is Gauss-Seidel, controller first.
Run ``python scripts/ssp_masters_report.py [--controller NAME]``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np


def main() -> None:
    """Build the SSP, run both masters over the paper's 4 s, print per-joint differences."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    from fmu.ssp import build_ssp
    from hha_experiments.ssp_master import KIND_NUMBERS, SspRun, run_ssp

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", choices=tuple(KIND_NUMBERS), default="fsmc-eso")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = build_ssp(Path(tmp) / "loop.ssp", "hha",
                         overrides={"controller.kind": KIND_NUMBERS[args.controller]})  # fmt: skip
        parameters = read_ssd(str(path)).system.parameterBindings[0].parameterValues[0]
        a = simulate_ssp(str(path), stop_time=4.0, step_size=1e-3, parameter_set=parameters)
        b = run_ssp(path, SspRun()).data
    n = len(b) - 1  # fmpy's row k holds the plant state at t_(k+1)
    print(f"{args.controller}, 4 s at 1 ms: fmpy.ssp.simulate_ssp (a) vs hha simulate --ssp (b)")
    print("| joint | max abs q(a) - q(b) | RMS e (1-4 s), a | RMS e (1-4 s), b | peak abs tau, a | "
          "peak abs tau, b |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for j in (1, 2, 3):
        dq = np.max(np.abs(a[f"plant.q{j}"][:n] - b[f"q{j}"][1 : n + 1]))
        e_a = a[f"controller.e{j}"][1:n][a["time"][1:n] >= 1.0]
        e_b = b[f"e{j}"][b["time"] >= 1.0]
        print(
            f"| {j} | {dq * 1e3:.3f} mm | {np.sqrt(np.mean(e_a**2)) * 1e3:.4f} mm | "
            f"{np.sqrt(np.mean(e_b**2)) * 1e3:.4f} mm | "
            f"{np.max(np.abs(a[f'controller.tau{j}'])):.1f} N | "
            f"{np.max(np.abs(b[f'tau{j}'])):.1f} N |"
        )


if __name__ == "__main__":
    main()
