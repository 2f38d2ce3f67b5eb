"""Rolling-window traces (viser's uPlot) and the readout metrics of the last window.

Data preparation is pure (:func:`trace_arrays`, :func:`window_metrics` take a history
slice, a structured array of ``hha_experiments.results.RESULT_DTYPE``);
:class:`TracePanel` only pushes the arrays into uPlot handles. The high-rate traces
(tau, lambda, S, and e) are decimated by min/max per plot column (:func:`minmax_decimate`):
each column of ``columns`` across the window draws its lowest and highest value, so the
1 kHz bang-bang chattering shows as the band it is at any zoom (plain sampling every
n-th step aliases it into a slow wave). The disturbance chart, smooth and costly (a mass
matrix per point for the ESO estimate), samples every ``sample_every`` steps. The
metrics use every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

from dashboard.colours import JOINT_RGB, css
from hha_experiments.metrics import WINDOW, JointMetrics, estimated_disturbance, joint_metrics

BAND_ALPHA = 0.3
"""Opacity of a joint's min/max band (its edges are drawn opaque): where joints overlap,
each stays visible through the others."""


@dataclass(frozen=True)
class PlotConfig:
    """What the traces show."""

    window: float = 4.0
    """Rolling window, simulated s (> 0)."""
    sample_every: int = 10
    """One plotted point per this many communication steps (integer >= 1)."""
    height: int = 165
    """Height of each chart, CSS px."""
    columns: int = 400
    """Min/max columns across the window (about the chart's width in px; integer >= 1)."""

    def __post_init__(self) -> None:
        w = self.window
        if not (isinstance(w, int | float) and math.isfinite(w) and w > 0):
            raise ValueError(f"PlotConfig.window must be a finite number > 0 s, got {w!r}")
        if not (isinstance(self.sample_every, int) and self.sample_every >= 1):
            raise ValueError(
                f"PlotConfig.sample_every must be an integer >= 1, got {self.sample_every!r}"
            )
        if not (isinstance(self.columns, int) and self.columns >= 1):
            raise ValueError(f"PlotConfig.columns must be an integer >= 1, got {self.columns!r}")


@dataclass(frozen=True)
class TraceSpec:
    """One chart: a title and which columns (times ``scale``) it draws."""

    key: str
    """Identifier."""
    title: str
    """Chart title with the unit."""
    labels: tuple[str, ...]
    """Legend label of each series."""
    scale: float = 1.0
    """Factor from the SI column to the plotted unit."""
    envelope: bool = True
    """Decimate by min/max per column (False: sample every ``sample_every`` steps)."""


TRACES: tuple[TraceSpec, ...] = (
    TraceSpec("e", "tracking error e = qd - q (mm)", ("e1", "e2", "e3"), 1e3),
    TraceSpec("tau", "thrust tau (N)", ("tau1", "tau2", "tau3")),
    TraceSpec("lambda", "switching gain lambda (m/s^2)", ("lambda1", "lambda2", "lambda3")),
    TraceSpec("S", "sliding surface S (m/s)", ("S1", "S2", "S3")),
    TraceSpec(
        "D",
        "disturbance D (N): plant (solid), ESO -M0 z3 (dashed; 0 if no ESO)",
        ("D1", "D2", "D3", "est1", "est2", "est3"),
        envelope=False,
    ),
)


def step_index(rows: np.ndarray, step: float) -> np.ndarray:
    """The communication-step number ``round(t / h)`` of each row (integers)."""
    return np.rint(np.asarray(rows["time"]) / step).astype(np.int64)


def sampled(rows: np.ndarray, every: int, step: float) -> np.ndarray:
    """The rows whose step number is a multiple of ``every`` (stable as the window moves)."""
    if len(rows) == 0:
        return rows
    return rows[step_index(rows, step) % every == 0]


def minmax_decimate(
    index: np.ndarray, time: np.ndarray, series: list[np.ndarray], width: int
) -> tuple[np.ndarray, ...]:
    """(time, low1, high1, low2, high2, ...): one point per column of ``width`` steps at
    the column's middle time, with each series' lowest and highest value in it.

    ``index`` are the rows' step numbers (columns are ``index // width``, fixed as the
    window moves, so the picture does not flicker); ``width`` >= 1. Every value's column
    keeps its extremes: a band (chattering) stays a band, a spike stays visible.
    """
    if len(index) == 0:
        return (time, *(v for values in series for v in (values, values)))
    column = index // max(int(width), 1)
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])
    ends = np.r_[starts[1:], len(index)] - 1
    out = [(time[starts] + time[ends]) / 2]
    for values in series:
        out.append(np.minimum.reduceat(values, starts))
        out.append(np.maximum.reduceat(values, starts))
    return tuple(out)


def trace_arrays(
    rows: np.ndarray, spec: TraceSpec, estimate: np.ndarray | None = None
) -> tuple[tuple[np.ndarray, ...], bool]:
    """(time s, series...) for ``spec`` from history rows, and whether all are finite.

    For the disturbance chart the estimate series are ``-M0 z3`` of
    ``hha_experiments.metrics.estimated_disturbance`` (pass it as ``estimate``, (n, 3) N, to
    reuse values computed earlier); without an observer they are zeros (uPlot cannot
    range NaN, and changing the series would rebuild the chart) and the flag is False.
    """
    t = np.asarray(rows["time"], dtype=np.float64)
    if spec.key == "D":
        if estimate is None:
            estimate = estimated_disturbance(rows) if len(rows) else np.zeros((0, 3))
        est = estimate
        finite = bool(len(est) == 0 or np.isfinite(est).all())
        est = np.where(np.isfinite(est), est, 0.0)
        series = [rows[f"D{i}"] for i in (1, 2, 3)] + [est[:, i] for i in range(3)]
        return (t, *(np.asarray(s, dtype=np.float64) for s in series)), finite
    series = [np.asarray(rows[label], dtype=np.float64) * spec.scale for label in spec.labels]
    return (t, *series), True


def envelope_data(
    rows: np.ndarray, spec: TraceSpec, config: PlotConfig, step: float
) -> tuple[np.ndarray, ...]:
    """(time, series...) of chart ``spec``: :func:`minmax_decimate` of the window's rows
    into ``config.columns`` columns of ``ceil(window / step / columns)`` steps each."""
    width = max(1, math.ceil(config.window / step / config.columns))
    data, _ = trace_arrays(rows, spec)
    return minmax_decimate(step_index(rows, step), data[0], list(data[1:]), width)


def window_metrics(rows: np.ndarray, controller: str) -> tuple[JointMetrics, ...] | None:
    """``hha_experiments.metrics.joint_metrics`` of the last window of rows (None if
    too short).

    The library's RMS error and chattering index are defined over its fixed window
    ``WINDOW`` (1-4 s of a run); the dashboard applies them to the latest
    ``WINDOW[1] - WINDOW[0]`` simulated seconds by shifting that slice's time so it
    starts at ``WINDOW[0]``. Only time is shifted; the z3 columns are blanked so the
    (unused, costly) estimate error is skipped.
    """
    span = WINDOW[1] - WINDOW[0]
    if len(rows) < 3:
        return None
    t = rows["time"]
    recent = rows[t >= t[-1] - span - 1e-12].copy()
    if len(recent) < 3:
        return None
    recent["time"] = recent["time"] - recent["time"][0] + WINDOW[0]
    for i in (1, 2, 3):  # the estimate's RMS is not shown; it costs a mass matrix per row
        recent[f"z3{i}"] = np.nan
    return joint_metrics(recent, controller)


def _series(spec: TraceSpec) -> tuple[uplot.Series, ...]:
    """uPlot series of chart ``spec``: an envelope chart has a low and a high series per
    joint (its band, :func:`_bands`), the disturbance chart one line per series."""
    out: list[uplot.Series] = [uplot.Series(label="t (s)")]
    for n, label in enumerate(spec.labels):
        colour = css(JOINT_RGB[n % 3])
        if spec.envelope:
            for side in ("min", "max"):
                out.append(uplot.Series(label=f"{label} {side}", stroke=colour, width=1.0))
        elif n >= 3:  # the ESO estimates of the disturbance chart
            out.append(uplot.Series(label=label, stroke=colour, width=1.5, dash=(6.0, 4.0)))
        else:
            out.append(uplot.Series(label=label, stroke=colour, width=1.5))
    return tuple(out)


def _bands(spec: TraceSpec) -> tuple[uplot.Band, ...] | None:
    """The translucent fill between each joint's low and high series (envelope charts)."""
    if not spec.envelope:
        return None
    return tuple(
        uplot.Band(series=(2 * n + 2, 2 * n + 1), fill=css(JOINT_RGB[n % 3], BAND_ALPHA))
        for n in range(len(spec.labels))
    )


def _columns(spec: TraceSpec) -> int:
    """Data arrays of chart ``spec``: time and its series."""
    return 1 + len(spec.labels) * (2 if spec.envelope else 1)


def joint_key_html(column: float) -> str:
    """The colour key of the joints (HTML), shown once above the charts: the same
    colours as the slip tubes in the 3D view; ``column``: a plot column's span, s."""
    swatches = "".join(
        f"<span style='display:inline-block;width:1.6em;height:0.7em;margin:0 0.3em 0 0.8em;"
        f"background:{css(rgb)}'></span>joint {j + 1} (S{j + 1})"
        for j, rgb in enumerate(JOINT_RGB)
    )
    return (
        f"<div style='font-size:0.85em'>{swatches}</div><div style='font-size:0.75em;"
        "opacity:0.8;margin:0.2em 0 0 0.8em'>bands: each joint's lowest to highest value per "
        f"plot column ({column * 1e3:g} ms)</div>"
    )


class TracePanel:
    """The four uPlot charts of :data:`TRACES`, added to the current GUI container."""

    def __init__(
        self, server: viser.ViserServer, config: PlotConfig | None = None, step: float = 1e-3
    ) -> None:
        """server: where the charts go; config: window, sampling and chart height;
        step: the communication step, s."""
        self.config = config or PlotConfig()
        self.step = step
        self._estimates: dict[int, np.ndarray] = {}
        self.handles: dict[str, viser.GuiUplotHandle] = {}
        empty = np.zeros(2)
        column = max(1, math.ceil(self.config.window / step / self.config.columns)) * step
        self.key = server.gui.add_html(joint_key_html(column))
        for spec in TRACES:
            self.handles[spec.key] = server.gui.add_uplot(
                data=tuple(np.array([0.0, self.config.window]) if k == 0 else empty
                           for k in range(_columns(spec))),
                series=_series(spec),
                bands=_bands(spec),
                title=spec.title,
                scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
                # the joint colours are keyed once above the charts (joint_key_html);
                # the disturbance chart names its solid and dashed series
                legend=uplot.Legend(show=not spec.envelope),
                # room above the plot for the top tick label, and a y axis wide enough
                # for labels such as "-1,000" and "21.75"
                axes=(uplot.Axis(), uplot.Axis(size=64)),
                padding=(14, 8, 0, 0),
                height=self.config.height,
                aspect=2.0,
            )  # fmt: skip

    def update(self, rows: np.ndarray) -> None:
        """Redraw every chart from the rows of the rolling window (oldest first)."""
        if len(rows) < 2:
            return
        for spec in TRACES:
            self.handles[spec.key].data = self.chart_data(rows, spec)

    def chart_data(self, rows: np.ndarray, spec: TraceSpec) -> tuple[np.ndarray, ...]:
        """What chart ``spec`` draws for the window ``rows``: the min/max envelope per
        column, or every ``sample_every``-th step (the disturbance chart)."""
        if not spec.envelope:
            few = sampled(rows, self.config.sample_every, self.step)
            data, _ = trace_arrays(few, spec, self._estimate(few))
            return data
        return envelope_data(rows, spec, self.config, self.step)

    def _estimate(self, rows: np.ndarray) -> np.ndarray:
        """-M0 z3 per row (N), computed once per sampled step and cached for the window."""
        index = step_index(rows, self.step)
        new = np.array([n not in self._estimates for n in index], dtype=bool)
        if new.any():
            for n, value in zip(index[new], estimated_disturbance(rows[new]), strict=True):
                self._estimates[int(n)] = value
        keep = set(index.tolist())
        for n in [n for n in self._estimates if n not in keep]:
            del self._estimates[n]
        if len(rows) == 0:
            return np.zeros((0, 3))
        return np.array([self._estimates[int(n)] for n in index])
