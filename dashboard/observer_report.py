"""The python-control analysis of the observer settings, as Markdown for the GUI.

Runs ``hha_ctrl.analysis.analyze`` (about 0.2 s of many small numpy calls). The
dashboard calls :func:`analysis_markdown` in a separate worker process: in the server
process it would compete with the simulation thread for the interpreter lock and slow
both down by an order of magnitude. This module imports no GUI code, so the worker
starts quickly.
"""

from __future__ import annotations

import numpy as np

from dashboard.settings import DashboardSettings, controller_config
from hha_ctrl import analysis


def format_roots(values: np.ndarray, digits: int = 4) -> str:
    """Roots as text, equal ones (to ``digits`` significant digits) grouped: ``-80 (x3)``."""
    return analysis.format_roots(values, digits, group=True, imag_tol=1e-4)


def analysis_markdown(settings: DashboardSettings, step: float) -> str:
    """The python-control analysis (``hha_ctrl.analysis.analyze``) of the observer as text.

    Analyses the chosen controller, or the SMC-ESO with the same gains when the SMC
    (which has no observer) is chosen, so the ESO controls always show their effect.
    """
    from hha_ctrl.analysis import analyze

    name = settings.controller if settings.controller != "smc" else "smc-eso"
    results = analyze(controller_config(settings, name), step)
    lines = [
        f"python-control, {name}, h = {step * 1e3:g} ms, "
        f"{results[0].discretization} observer",
        "",
        "| joint | poles s (rad/s) | poles z | max abs z | loop radius |",
        "|---|---|---|---|---|",
    ]
    warnings = []
    for r in results:
        zmax = float(np.max(np.abs(r.observer_z_poles)))
        lines.append(
            f"| {r.joint} | {format_roots(r.observer_poles)} | "
            f"{format_roots(r.observer_z_poles)} | {zmax:.4f} | "
            f"{r.closed_loop_spectral_radius:.4f} |"
        )
        if not r.observer_discrete_stable:
            warnings.append(
                f"**Warning: joint {r.joint}'s discrete observer is UNSTABLE at h = "
                f"{step * 1e3:g} ms** (max abs z = {zmax:.3f} >= 1): lower its bandwidth."
            )
        elif r.closed_loop_spectral_radius >= 1:
            warnings.append(
                f"**Warning: joint {r.joint}'s sampled closed loop is UNSTABLE at h = "
                f"{step * 1e3:g} ms** (spectral radius {r.closed_loop_spectral_radius:.3f} "
                ">= 1): lower the observer bandwidth or the gains."
            )
    lines.append("")
    lines += warnings or ["Discrete observer and sampled loop stable at this step."]
    return "\n".join(lines)
