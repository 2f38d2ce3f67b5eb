"""Performance metrics of a run, per joint (SI units); pure functions of the result array.

Definitions (t: the ``time`` column, s; e = qd - q, m; tau, N):

* ``peak_error``: max |e| for t >= 0.2 s (after the first 0.2 s), m;
* ``rms_error``: sqrt(mean(e^2)) over 1 s <= t <= 4 s (clipped to the run), m;
* ``overshoot``: the largest excursion of e past zero to the side opposite its initial
  value, ``max(-sign(e(0)) e(t), 0)``, m (nan when e(0) = 0);
* ``settling_time``: the first t after which |e| <= 1 mm until the end, s (nan if the
  error is above 1 mm at the end);
* ``peak_thrust``: max |tau|, N;
* ``control_energy``: the integral of tau^2 dt over the run (trapezoid), N^2 s;
* ``chattering``: total variation of tau per second over 1 s <= t <= end,
  ``sum |tau[n+1] - tau[n]| / (t_end - 1 s)``, N/s. It counts every reversal of the
  switching term at full height, and after 1 s the smooth part of tau (the
  trajectory's thrust) adds only its own variation, about the same for every controller.
* ``estimate_rms_error`` (ESO runs only): RMS of ``-(M0 z3)_i - D_i`` over 1..4 s, N:
  the ESO's force-equivalent estimate of the eq. (20) disturbance against its truth.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from hha_plant import ArmParams, mass_matrix

SETTLING_BAND = 1e-3
"""Band of the settling time, m."""
PEAK_AFTER = 0.2
"""Start of the peak-error window, s."""
WINDOW = (1.0, 4.0)
"""RMS-error and chattering window, s."""


@dataclass(frozen=True)
class JointMetrics:
    """Metrics of one joint of one run (definitions in the module docstring)."""

    controller: str
    """Controller name."""
    joint: int
    """1, 2 or 3."""
    peak_error: float
    """m."""
    rms_error: float
    """m."""
    overshoot: float
    """m."""
    settling_time: float
    """s (nan: not settled)."""
    peak_thrust: float
    """N."""
    control_energy: float
    """N^2 s."""
    chattering: float
    """N/s."""
    estimate_rms_error: float
    """N (nan without an observer)."""

    def as_dict(self) -> dict[str, float | int | str]:
        """Field name -> value."""
        return asdict(self)


def estimated_disturbance(data: np.ndarray, nominal: ArmParams | None = None) -> np.ndarray:
    """The ESO's estimate of the eq. (20) force, ``-M0(q) z3`` per row, (n, 3) N.

    z3 estimates D = -M0^-1 (F + tau_d) (eq. 11, m/s^2), so ``-M0 z3`` estimates the
    force the FMU reports as D1..D3 (with the nominal model equal to the plant's).
    """
    p = nominal or ArmParams()
    out = np.full((len(data), 3), np.nan)
    q_rows = np.column_stack([data[f"q{i}"] for i in (1, 2, 3)]).tolist()
    z_rows = np.column_stack([data[f"z3{i}"] for i in (1, 2, 3)])
    rows = np.flatnonzero(np.isfinite(z_rows).all(axis=1))
    z_list = z_rows.tolist()
    values = []
    for n in rows.tolist():  # plain floats: no per-element numpy access
        z1, z2, z3 = z_list[n]
        (m11, m12, m13), (m21, m22, m23), (m31, m32, m33) = mass_matrix(q_rows[n], p)
        values.append((
            -(m11 * z1 + m12 * z2 + m13 * z3),
            -(m21 * z1 + m22 * z2 + m23 * z3),
            -(m31 * z1 + m32 * z2 + m33 * z3),
        ))  # fmt: skip
    if values:
        out[rows] = values  # one assignment, not one per row
    return out


def _window(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (t >= lo - 1e-12) & (t <= hi + 1e-12)


def joint_metrics(
    data: np.ndarray, controller: str, nominal: ArmParams | None = None
) -> tuple[JointMetrics, ...]:
    """Metrics of joints 1..3 from a result array (see :mod:`hha_experiments.results`)."""
    t = data["time"]
    if len(t) < 2:
        raise ValueError("metrics need a run of at least two rows")
    w = _Windows.of(t)
    has_eso = np.isfinite(data["z31"]).any()
    # the estimate only where it is compared (the window), one mass matrix per row
    dhat = estimated_disturbance(data[w.window], nominal) if has_eso else None
    return tuple(_joint(i, controller, data, w, dhat) for i in (1, 2, 3))


@dataclass(frozen=True)
class _Windows:
    """The time masks of one run's metrics, computed once for its three joints."""

    t: np.ndarray
    """The ``time`` column, s."""
    window: np.ndarray
    """Rows in the RMS and estimate window (``WINDOW``, clipped to the run), bool."""
    chat: np.ndarray
    """Rows from ``WINDOW[0]`` s on (the chattering index), bool."""
    after: np.ndarray
    """Rows from ``PEAK_AFTER`` s on (the peak error), bool."""
    span: float
    """The chattering index's span, end of the run - ``WINDOW[0]``, s."""

    @classmethod
    def of(cls, t: np.ndarray) -> _Windows:
        t_end = float(t[-1])
        return cls(
            t=t, window=_window(t, WINDOW[0], min(WINDOW[1], t_end)),
            chat=t >= WINDOW[0] - 1e-12, after=t >= PEAK_AFTER - 1e-12,
            span=t_end - WINDOW[0],
        )  # fmt: skip


def _joint(
    i: int, controller: str, data: np.ndarray, w: _Windows, dhat: np.ndarray | None
) -> JointMetrics:
    """Joint ``i``'s metrics, with the masks ``w`` and the estimate ``dhat`` of
    :func:`joint_metrics`."""
    t, window, span = w.t, w.window, w.span
    any_window = bool(window.any())
    e = data[f"e{i}"]
    tau = data[f"tau{i}"]
    abs_e = np.abs(e)
    e0 = float(e[0])
    overshoot = max(float(np.max(-np.sign(e0) * e)), 0.0) if e0 != 0 else math.nan
    outside = np.flatnonzero(abs_e > SETTLING_BAND)
    if len(outside) == 0:
        settling = float(t[0])
    elif outside[-1] == len(e) - 1:
        settling = math.nan
    else:
        settling = float(t[outside[-1] + 1])
    chattering = float(np.sum(np.abs(np.diff(tau[w.chat]))) / span) if span > 0 else math.nan
    est = math.nan
    if dhat is not None and any_window:
        err = dhat[:, i - 1] - data[f"D{i}"][window]
        est = float(np.sqrt(np.mean(err**2)))
    return JointMetrics(
        controller=controller,
        joint=i,
        peak_error=float(np.max(abs_e[w.after])) if w.after.any() else math.nan,
        rms_error=float(np.sqrt(np.mean(e[window] ** 2))) if any_window else math.nan,
        overshoot=overshoot,
        settling_time=settling,
        peak_thrust=float(np.max(np.abs(tau))),
        control_energy=float(np.trapezoid(tau**2, t)),
        chattering=chattering,
        estimate_rms_error=est,
    )


CHATTERING_WINDOW = 0.01
"""s: the centred moving average that :func:`chattering_amplitude` subtracts. The
trajectory's thrust (period 2 s) is nearly linear over 10 ms, so the average keeps it and
removes the switching, which reverses every few steps."""


def chattering_amplitude(data: np.ndarray, window: float = CHATTERING_WINDOW) -> np.ndarray:
    """RMS of tau minus its centred moving average over ``window`` s, over 1 s..end, per
    joint, N (3 values).

    The chattering index (total variation per second) counts every reversal, so it grows
    like 1/h when sgn(S) reverses every step; this amplitude does not depend on how often
    the thrust reverses, only on how far: for a step-rate square wave of height a it is a/2.
    """
    t = data["time"]
    h = float(t[1] - t[0])
    half = max(round(window / (2 * h)), 1)
    kernel = np.full(2 * half + 1, 1.0 / (2 * half + 1))
    out = np.full(3, np.nan)
    for i in (1, 2, 3):
        tau = data[f"tau{i}"]
        if len(tau) <= 2 * half:
            continue
        smooth = np.convolve(tau, kernel, mode="valid")
        centre = tau[half : len(tau) - half]
        keep = t[half : len(t) - half] >= WINDOW[0] - 1e-12
        if keep.any():
            out[i - 1] = float(np.sqrt(np.mean((centre - smooth)[keep] ** 2)))
    return out


#: Table columns: (field, header with unit, scale, format).
TABLE_COLUMNS: tuple[tuple[str, str, float, str], ...] = (
    ("peak_error", "peak abs(e), t >= 0.2 s (mm)", 1e3, "{:.3f}"),
    ("rms_error", "RMS e 1-4 s (mm)", 1e3, "{:.4f}"),
    ("overshoot", "overshoot (mm)", 1e3, "{:.3f}"),
    ("settling_time", "settling to 1 mm (s)", 1.0, "{:.3f}"),
    ("peak_thrust", "peak abs(tau) (N)", 1.0, "{:.1f}"),
    ("control_energy", "int tau^2 dt (N^2 s)", 1.0, "{:.4g}"),
    ("chattering", "TV(tau)/s 1-4 s (N/s)", 1.0, "{:.4g}"),
    ("estimate_rms_error", "RMS(-M0 z3 - D) 1-4 s (N)", 1.0, "{:.2f}"),
)


def metrics_markdown(rows: list[JointMetrics]) -> str:
    """A Markdown table, one line per controller and joint."""
    head = "| controller | joint | " + " | ".join(c[1] for c in TABLE_COLUMNS) + " |"
    sep = "|" + "---|" * (len(TABLE_COLUMNS) + 2)
    lines = [head, sep]
    for m in rows:
        cells = []
        for name, _, scale, fmt in TABLE_COLUMNS:
            v = getattr(m, name)
            cells.append("-" if not math.isfinite(v) else fmt.format(v * scale))
        lines.append(f"| {m.controller} | {m.joint} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def metrics_csv(rows: list[JointMetrics]) -> str:
    """CSV with a header; SI units (m, s, N, N^2 s, N/s) as in :class:`JointMetrics`."""
    names = list(rows[0].as_dict()) if rows else []
    lines = [",".join(names)]
    for m in rows:
        lines.append(",".join(str(v) for v in m.as_dict().values()))
    return "\n".join(lines) + "\n"
