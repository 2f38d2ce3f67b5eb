"""Linear analysis of the ESO and of the sampled closed loop with python-control.

Data first: :func:`analyze` returns one :class:`JointAnalysis` per joint; printing
(:func:`format_report`) and plotting (:func:`plot_bode`, :func:`plot_poles`) are
separate. Per joint:

* observer error dynamics (eq. 15) ``E' = A_E E + [0, 0, 1]^T h`` with
  ``A_E = [[-b1, 1, 0], [-b2, 0, 1], [-b3, 0, 0]]``: poles, damping, natural frequency;
* estimate transfer ``z3 / D = b3 / (s^3 + b1 s^2 + b2 s + b3)`` (continuous; exact
  when the nominal model is the plant's) and its -3 dB bandwidth;
* the same observer discretized at the controller step (``"zoh"`` or ``"euler"``, see
  :mod:`hha_ctrl.eso`): z-plane poles, stability, equivalent s-plane poles ``ln(z)/h``;
  and the discrete ``D -> z3`` transfer inside the sampled closed loop of
  :mod:`hha_ctrl.linear_model` with its bandwidth;
* closed-loop tracking-error dynamics: with the switching term left out,
  ``e'' + (K + k) e' + K k e = -(D - z3)``, poles ``-K`` and ``-k`` (continuous) and the
  sampled closed loop's z-plane poles and spectral radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np

from hha_ctrl.config import ControllerConfig
from hha_ctrl.eso import continuous_matrices, discretize, is_hurwitz
from hha_ctrl.linear_model import sampled_closed_loop, spectral_radius


@dataclass(frozen=True)
class JointAnalysis:
    """Linear analysis of one joint (see the module docstring); frequencies in rad/s."""

    joint: int
    """1, 2 or 3."""
    observer_gains: tuple[float, float, float] | None
    """(b1 1/s, b2 1/s^2, b3 1/s^3); None for the SMC (no observer)."""
    step: float
    """Controller step h, s."""
    discretization: str
    """``zoh`` or ``euler``."""
    observer_poles: np.ndarray
    """Continuous observer error poles, rad/s (complex)."""
    observer_damping: np.ndarray
    """Damping ratio of each observer pole, 1."""
    observer_natural_frequency: np.ndarray
    """Natural frequency of each observer pole, rad/s."""
    estimate_bandwidth: float
    """-3 dB bandwidth of the continuous D -> z3 transfer, rad/s."""
    observer_z_poles: np.ndarray
    """Discrete observer error poles (eigenvalues of Ad), 1."""
    observer_discrete_stable: bool
    """All |z| < 1."""
    observer_equivalent_poles: np.ndarray
    """ln(z)/h of the discrete observer poles, rad/s."""
    discrete_estimate_bandwidth: float
    """-3 dB bandwidth of the sampled closed loop's D -> z3 transfer, rad/s."""
    tracking_poles: np.ndarray
    """Continuous tracking-error poles (-K, -k), rad/s."""
    closed_loop_z_poles: np.ndarray
    """Sampled closed-loop poles (plant + controller + observer), 1."""
    closed_loop_spectral_radius: float
    """max |z| of the sampled closed loop, 1 (< 1: stable)."""
    estimate_tf: ct.TransferFunction | None
    """Continuous D -> z3 transfer."""
    discrete_estimate_ss: ct.StateSpace | None
    """Sampled closed loop, input D (m/s^2), output z3 (m/s^2), dt = h."""
    error_ss: ct.StateSpace
    """Sampled closed loop, input D (m/s^2), output e = -q (m), dt = h."""


def analyze(config: ControllerConfig, step: float = 1e-3) -> tuple[JointAnalysis, ...]:
    """Analyze the three joints of ``config`` at controller step ``step`` (s)."""
    observer = config.observer
    out = []
    for j in range(3):
        K, k = config.surface_gain[j], config.reaching_gain[j]
        gains = observer.gains[j] if observer is not None else None
        disc = observer.discretization if observer is not None else "zoh"
        phi_cl, gamma = sampled_closed_loop(K, k, gains, step, disc)
        n = phi_cl.shape[0]
        c_e = np.zeros((1, n))
        c_e[0, 0] = -1.0
        error_ss = ct.ss(phi_cl, gamma, c_e, 0.0, step)
        empty = np.array([], dtype=complex)
        if gains is not None:
            a, _ = continuous_matrices(gains)
            a_e = np.array(a)
            err_sys = ct.ss(a_e, [[0.0], [0.0], [1.0]], np.eye(3), np.zeros((3, 1)))
            wn, zeta, poles = ct.damp(err_sys, doprint=False)
            b1, b2, b3 = gains
            estimate_tf = ct.tf([b3], [1.0, b1, b2, b3])
            bw = float(ct.bandwidth(estimate_tf)) if is_hurwitz(gains) else math.nan
            obs = discretize(gains, step, disc)  # type: ignore[arg-type]
            zp = np.linalg.eigvals(np.array(obs.ad))
            c_z3 = np.zeros((1, n))
            c_z3[0, 4] = 1.0
            est_ss = ct.ss(phi_cl, gamma, c_z3, 0.0, step)
            stable_cl = spectral_radius(phi_cl) < 1
            dbw = _discrete_bandwidth(est_ss, step) if stable_cl else math.nan
            eq = np.log(zp.astype(complex)) / step
        else:
            wn = zeta = poles = zp = eq = empty
            estimate_tf = est_ss = None
            bw = dbw = math.nan
        out.append(
            JointAnalysis(
                joint=j + 1,
                observer_gains=gains,
                step=step,
                discretization=disc,
                observer_poles=np.asarray(poles),
                observer_damping=np.asarray(zeta),
                observer_natural_frequency=np.asarray(wn),
                estimate_bandwidth=bw,
                observer_z_poles=np.asarray(zp),
                observer_discrete_stable=bool(len(zp) and np.all(np.abs(zp) < 1)),
                observer_equivalent_poles=np.asarray(eq),
                discrete_estimate_bandwidth=dbw,
                tracking_poles=np.array([-K, -k], dtype=float),
                closed_loop_z_poles=np.linalg.eigvals(phi_cl),
                closed_loop_spectral_radius=spectral_radius(phi_cl),
                estimate_tf=estimate_tf,
                discrete_estimate_ss=est_ss,
                error_ss=error_ss,
            )
        )
    return tuple(out)


def _discrete_bandwidth(sys: ct.StateSpace, step: float) -> float:
    """First frequency (rad/s) where |G| falls 3 dB below its DC gain, up to Nyquist."""
    w = np.logspace(-1, math.log10(math.pi / step), 4000)
    mag = np.abs(np.squeeze(ct.frequency_response(sys, w).complex))
    dc = abs(complex(np.squeeze(ct.dcgain(sys))))
    below = np.nonzero(mag < dc * 10 ** (-3 / 20))[0]  # as control.bandwidth
    return float(w[below[0]]) if len(below) else math.nan


def format_roots(
    values: np.ndarray, digits: int = 4, group: bool = False, imag_tol: float = 1e-6
) -> str:
    """Roots (or any numbers) as text to ``digits`` significant digits; an imaginary part
    below ``imag_tol`` relative is dropped; ``group`` writes equal ones as ``-80 (x3)``."""
    parts: list[str] = []
    for v in np.atleast_1d(values):
        v = complex(v)
        if abs(v.imag) < imag_tol * max(1.0, abs(v)):
            parts.append(f"{v.real:.{digits}g}")
        else:
            parts.append(f"{v.real:.{digits}g}{v.imag:+.{digits}g}j")
    if not group:
        return ", ".join(parts)
    grouped = [(p, parts.count(p)) for p in dict.fromkeys(parts)]
    return ", ".join(p if n == 1 else f"{p} (x{n})" for p, n in grouped)


def _fmt(values: np.ndarray, digits: int = 4) -> str:
    return "[" + format_roots(values, digits) + "]"


def format_report(results: tuple[JointAnalysis, ...], name: str) -> str:
    """Plain-text report of :func:`analyze`'s results for controller ``name``."""
    lines = [f"controller {name}, step h = {results[0].step:g} s"]
    for r in results:
        lines.append(f"joint {r.joint}:")
        if r.observer_gains is not None:
            b1 = r.observer_gains[0]
            lines += [
                f"  ESO gains (b1, b2, b3) = {r.observer_gains}  (bandwidth form w0 = {b1 / 3:g} "
                "rad/s if b2 = 3 w0^2, b3 = w0^3)",
                f"  continuous observer poles {_fmt(r.observer_poles)} rad/s, damping "
                f"{_fmt(r.observer_damping, 3)}, natural frequency "
                f"{_fmt(r.observer_natural_frequency)} rad/s",
                f"  D -> z3 bandwidth (-3 dB): {r.estimate_bandwidth:.4g} rad/s continuous, "
                f"{r.discrete_estimate_bandwidth:.4g} rad/s sampled closed loop",
                f"  {r.discretization} observer z-poles {_fmt(r.observer_z_poles, 6)}, "
                f"{'stable' if r.observer_discrete_stable else 'UNSTABLE'}; ln(z)/h = "
                f"{_fmt(r.observer_equivalent_poles)} rad/s",
            ]
        else:
            lines.append("  no observer (SMC)")
        lines += [
            f"  tracking-error poles (continuous, switching term left out) "
            f"{_fmt(r.tracking_poles)} rad/s",
            f"  sampled closed loop z-poles {_fmt(r.closed_loop_z_poles, 6)}, spectral radius "
            f"{r.closed_loop_spectral_radius:.6f} "
            f"({'stable' if r.closed_loop_spectral_radius < 1 else 'UNSTABLE'})",
        ]
    return "\n".join(lines) + "\n"


def plot_bode(results: tuple[JointAnalysis, ...], path: Path | str) -> Path:
    """Bode magnitude/phase of D -> z3 per joint (continuous and sampled) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    w = np.logspace(0, math.log10(math.pi / results[0].step * 0.999), 400)
    for r in results:
        if r.estimate_tf is None:
            continue
        for sys, style, label in (
            (r.estimate_tf, "-", "continuous"),
            (r.discrete_estimate_ss, "--", "sampled loop"),
        ):
            if sys is None:
                continue
            resp = ct.frequency_response(sys, w)
            mag = np.abs(np.squeeze(resp.complex))
            ph = np.unwrap(np.angle(np.squeeze(resp.complex)))
            ax_m.semilogx(w, 20 * np.log10(mag), style, label=f"joint {r.joint} {label}")
            ax_p.semilogx(w, np.degrees(ph), style)
    ax_m.axhline(-3, color="grey", lw=0.5)
    ax_m.set_ylabel("|z3 / D| (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    ax_m.set_title("ESO disturbance estimate, D -> z3")
    ax_m.legend(fontsize=7)
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_poles(results: tuple[JointAnalysis, ...], path: Path | str) -> Path:
    """Pole maps: continuous observer/tracking poles (s-plane), sampled poles (z-plane)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax_s, ax_z) = plt.subplots(1, 2, figsize=(10, 4.5))
    markers = ("o", "s", "^")
    for r, mk in zip(results, markers, strict=True):
        if len(r.observer_poles):
            ax_s.plot(r.observer_poles.real, r.observer_poles.imag, mk, mfc="none",
                      label=f"joint {r.joint} ESO")  # fmt: skip
            ax_z.plot(r.observer_z_poles.real, r.observer_z_poles.imag, mk, mfc="none",
                      label=f"joint {r.joint} ESO")  # fmt: skip
        ax_s.plot(r.tracking_poles, np.zeros(2), mk, label=f"joint {r.joint} tracking (-K, -k)")
        zc = r.closed_loop_z_poles
        ax_z.plot(zc.real, zc.imag, "x", label=f"joint {r.joint} sampled loop")
    ax_s.set_xlabel("Re s (rad/s)")
    ax_s.set_ylabel("Im s (rad/s)")
    ax_s.set_title("continuous poles")
    th = np.linspace(0, 2 * math.pi, 400)
    ax_z.plot(np.cos(th), np.sin(th), color="grey", lw=0.5)
    ax_z.set_xlim(0.85, 1.01)
    ax_z.set_ylim(-0.08, 0.08)
    ax_z.set_title(f"z-plane, h = {results[0].step:g} s (zoom near z = 1)")
    ax_z.set_xlabel("Re z")
    ax_z.set_ylabel("Im z")
    for ax in (ax_s, ax_z):
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


__all__ = ["JointAnalysis", "analyze", "format_report", "plot_bode", "plot_poles"]
