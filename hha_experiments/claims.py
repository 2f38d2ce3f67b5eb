"""The claims scorecard: which reading of Fig. 5(c) reproduces which of the paper's claims.

:func:`run_study` co-simulates the paper scenario (Section 4: its trajectory, q(0) = (0.22,
0.17, 0.10) m at rest, 4 s, eq. (20) disturbance) with SMC, SMC-ESO and FSMC-ESO, the last
once per fuzzy preset (a reading of Fig. 5(c) crossed with a set shape,
:func:`hha_ctrl.fuzzy.reading_output`), and scores each of the paper's claims with the
number behind the verdict (:func:`score_claims`). The same runs, repeated at finer steps,
are the sampling study, and once more with a boundary layer they are the boundary-layer
column. Everything the scorecard says is in the returned JSON-ready dict; the tables are
made from it (:mod:`hha_experiments.claims_report`).

The thresholds are constants below, each with the reason it has that value. They are read
off the paper's figures and text, fixed before any reading was scored, and are the same for
every reading: none is tuned to make a reading win.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hha_ctrl.config import ControllerConfig, default_config
from hha_ctrl.controllers import SlidingModeController
from hha_ctrl.eso import EsoConfig
from hha_ctrl.fuzzy import READINGS, SHAPES, FuzzySchedulerConfig
from hha_experiments.cosim import CosimConfig, run_cosimulation
from hha_experiments.metrics import (
    PEAK_AFTER,
    SETTLING_BAND,
    WINDOW,
    chattering_amplitude,
    estimated_disturbance,
    joint_metrics,
)
from hha_vocabulary import PAPER_STEP, PAPER_T_END

# --- thresholds (read off the paper; the same for every reading) ---------------------------

CONVERGE_WITHIN = 1.0
"""s. Fig. 6 (time ticks every 1 s, error ticks every 10 mm): the errors have vanished at
the figure's scale before the first tick, "within about 1 s". A joint has converged when
it stays inside the project's settling band (1 mm, :data:`metrics.SETTLING_BAND`) from
this time on, for every controller and joint."""

ESO_RMS_BOUND = 6.0
"""N. Fig. 7 draws z3 on D at ticks of 20..50 N; "tracks" = RMS of -M0 z3 - D over
1..4 s below 6 N and median below :data:`ESO_MEDIAN_BOUND`, for SMC-ESO and FSMC-ESO on
every joint. The bounds are those of the project's claims test, which predates this
scorecard (D is 5..25 N; the RMS is dominated by the transients after the Coulomb jumps)."""
ESO_MEDIAN_BOUND = 1.5
"""N, see :data:`ESO_RMS_BOUND`."""

FIG8_AXIS = (0.0, 60.0, 20.0)
"""(bottom, top, tick) of Fig. 8's lambda axes, m/s^2. A plot's auto-scaled axis ends at
the first tick above the data, so a curve that "starts near 60" has its start inside the
top tick interval (40, 60], and one that "settles lower" has its late mean below it."""
START_WINDOW = PEAK_AFTER
"""s: lambda's start is its maximum over the first 0.2 s (the metrics' transient window)."""

FIG9_AXES = ((1000.0, 500.0), (800.0, 200.0), (200.0, 50.0))
"""(top, tick) of Fig. 9's thrust axes M1..M3, N (ticks as printed: -500..1000 step 500,
-400..800 step 200, -50..200 step 50). The three controllers share each axis, so by the
same auto-scale rule the largest thrust of the three lies in (top - tick, top]: (500,
1000], (600, 800], (150, 200] N, the "about 1000 / 800 / 200 N"."""

BOUNDARY_LAYER = 0.03
"""m/s: the boundary layer phi of the scorecard's extra column, phi = K * 1 mm (K = 30
1/s): inside the layer |S| <= phi keeps |e| <= phi / K = 1 mm in steady state, the band
the convergence claim uses, so the remedy is allowed exactly the error the claims allow.
It is also above lambda h for SMC's gains at 1 ms (21 m/s^2 * 1 ms = 0.021 m/s), so the
sampled saturation does not itself switch from one side to the other every step."""

"""s: the project's communication and controller step (1 kHz); the scorecard's step."""
SAMPLING_STEPS = (1e-3, 5e-4, 2e-4, 1e-4)
"""s: the steps of the sampling study."""

CLAIMS: dict[str, str] = {
    "converge": "all three converge, errors within about 1 s (Fig. 6)",
    "smallest_overshoot": "FSMC-ESO has the smallest overshoot (Fig. 6)",
    "eso_tracks_d": "the ESO tracks D (Fig. 7)",
    "gain_starts_high": "lambda starts near the top of Fig. 8's 0-60 axis, then settles lower",
    "smc_eso_chatters_less": "SMC-ESO chatters less than SMC (Fig. 9)",
    "fsmc_eso_chatters_least": "FSMC-ESO chatters least (Fig. 9)",
    "peak_thrusts": "peak thrusts about 1000 / 800 / 200 N (Fig. 9)",
}
"""Claim key -> the claim, in the order of the scorecard's columns."""

DEFAULT_RULE = (
    "the preset that holds the most of the seven claims, each counting once; a tie goes to the "
    "first tied preset in the order of the readings table (readings, then shapes), which "
    "starts with tens/neighbour, the default before this scorecard: without evidence the "
    "default does not move"
)
"""How :func:`choose_default` picks the default preset."""


# --- presets and runs ----------------------------------------------------------------------


def preset_names() -> tuple[str, ...]:
    """Every fuzzy preset ``READING/SHAPE``, readings first, in :data:`READINGS` order."""
    return tuple(f"{r}/{s}" for r in READINGS for s in SHAPES)


def select_presets(choice: str) -> tuple[str, ...]:
    """Presets for ``--reading``: ``all``, a reading name (both shapes) or ``READING/SHAPE``;
    anything else is a one-line :class:`ValueError` naming the allowed values."""
    if choice == "all":
        return preset_names()
    if choice in READINGS:
        return tuple(f"{choice}/{s}" for s in SHAPES)
    if choice in preset_names():
        return (choice,)
    raise ValueError(
        f"unknown reading {choice!r}; allowed: all, {', '.join(READINGS)}, or READING/SHAPE "
        f"with SHAPE one of {', '.join(SHAPES)}"
    )


@dataclass(frozen=True)
class RunSpec:
    """One co-simulation of the study."""

    controller: str
    """smc, smc-eso or fsmc-eso."""
    preset: str | None
    """READING/SHAPE for fsmc-eso, None for the fixed gains."""
    step: float
    """Communication = controller step, s."""
    boundary_layer: float = 0.0
    """phi, m/s (0: sgn as in the paper)."""
    series: bool = False
    """Keep lambda(t) (for the figure of every reading's gain)."""

    @property
    def label(self) -> str:
        """Short text for progress lines."""
        bl = f" phi={self.boundary_layer:g}" if self.boundary_layer else ""
        return f"{self.preset or self.controller} h={self.step * 1e3:g}ms{bl}"

    def controller_config(self) -> ControllerConfig:
        """The paper's gains, the preset's scheduler, and the boundary layer."""
        if self.preset is None:
            base = default_config(self.controller)
        else:
            reading, shape = self.preset.split("/")
            base = ControllerConfig(
                switching=FuzzySchedulerConfig.from_reading(reading, shape),
                observer=EsoConfig(),
            )
        return ControllerConfig(
            surface_gain=base.surface_gain, reaching_gain=base.reaching_gain,
            switching=base.switching, observer=base.observer,
            boundary_layer=self.boundary_layer,
        )  # fmt: skip


def _finite(x: float) -> float | None:
    """JSON has no nan: None stands for it."""
    return float(x) if math.isfinite(x) else None


def _eso_errors(data: np.ndarray) -> tuple[list[float], list[float]]:
    """(RMS, median) of |-M0 z3 - D| over the metrics window per joint, N."""
    t = data["time"]
    window = (t >= WINDOW[0] - 1e-12) & (t <= WINDOW[1] + 1e-12)
    dhat = estimated_disturbance(data)
    rms, med = [], []
    for i in (1, 2, 3):
        err = dhat[window, i - 1] - data[f"D{i}"][window]
        rms.append(float(np.sqrt(np.mean(err**2))))
        med.append(float(np.median(np.abs(err))))
    return rms, med


def _gain_summary(data: np.ndarray) -> dict[str, list[float]]:
    """lambda's start (max over the first 0.2 s) and its mean, min and max over 1..4 s."""
    t = data["time"]
    first = t <= START_WINDOW + 1e-12
    late = (t >= WINDOW[0] - 1e-12) & (t <= WINDOW[1] + 1e-12)
    lam = [data[f"lambda{i}"] for i in (1, 2, 3)]
    return {
        "start": [float(x[first].max()) for x in lam],
        "late_mean": [float(x[late].mean()) for x in lam],
        "late_min": [float(x[late].min()) for x in lam],
        "late_max": [float(x[late].max()) for x in lam],
    }


def summarize(data: np.ndarray, spec: RunSpec, completed: bool, message: str) -> dict[str, Any]:
    """The numbers the scorecard and the sampling study use from one run (SI units)."""
    out: dict[str, Any] = {
        "controller": spec.controller, "preset": spec.preset, "step": spec.step,
        "boundary_layer": spec.boundary_layer, "completed": completed, "message": message,
    }  # fmt: skip
    if len(data) < 2:
        return out
    rows = joint_metrics(data, spec.controller)
    for field_name in ("settling_time", "overshoot", "chattering", "rms_error", "peak_thrust"):
        out[field_name] = [_finite(getattr(m, field_name)) for m in rows]
    out["max_thrust"] = [float(data[f"tau{i}"].max()) for i in (1, 2, 3)]
    out["chattering_amplitude"] = [float(a) for a in chattering_amplitude(data)]
    if spec.controller != "smc":
        out["eso_rms"], out["eso_median"] = _eso_errors(data)
    out["gain"] = _gain_summary(data)
    if spec.series:
        out["series"] = {
            "time": data["time"].tolist(),
            "lambda": [data[f"lambda{i}"].tolist() for i in (1, 2, 3)],
        }
    return out


def run_one(spec: RunSpec, fmu_path: str) -> dict[str, Any]:
    """Run ``spec`` on the paper scenario at its step with the FMU at ``fmu_path``."""
    controller = SlidingModeController(spec.controller_config(), step=spec.step)
    result = run_cosimulation(fmu_path, controller, CosimConfig(step=spec.step))
    return summarize(result.data, spec, result.completed, result.message)


# --- scoring -------------------------------------------------------------------------------


def _claim(holds: bool, value: Any, detail: str) -> dict[str, Any]:
    return {"holds": bool(holds), "value": value, "detail": detail}


def _fmt(values: Sequence[float | None], scale: float = 1.0, spec: str = ".3g") -> str:
    return "/".join("n/a" if v is None else format(v * scale, spec) for v in values)


def _converge(runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    settle = {n: r.get("settling_time", [None] * 3) for n, r in runs.items()}
    unsettled = [n for n, r in runs.items() if not r["completed"] or None in settle[n]]
    worst = None if unsettled else max(max(s) for s in settle.values())
    holds = worst is not None and worst <= CONVERGE_WITHIN
    detail = "; ".join(f"{n} {_fmt(s, 1, '.3f')} s" for n, s in settle.items())
    return _claim(holds, worst, f"settling to {SETTLING_BAND * 1e3:g} mm: {detail} "
                  f"(needs <= {CONVERGE_WITHIN:g} s on every joint)")  # fmt: skip


def _less(runs: dict[str, dict[str, Any]], key: str, who: str, others: Sequence[str],
          unit: str, scale: float = 1.0) -> dict[str, Any]:  # fmt: skip
    """``who``'s ``key`` below every one of ``others``' on every joint; value: the ratio of
    ``who``'s to the smallest of the others' per joint."""
    mine = runs[who][key]
    theirs = [[runs[o][key][j] for o in others] for j in range(3)]
    ratio = [m / min(t) if min(t) > 0 else math.inf for m, t in zip(mine, theirs, strict=True)]
    holds = all(m < min(t) for m, t in zip(mine, theirs, strict=True))
    detail = "; ".join(f"{n} {_fmt(runs[n][key], scale)}" for n in (who, *others))
    return _claim(holds, [round(r, 4) for r in ratio], f"{detail} {unit} (joints 1/2/3)")


def _eso(runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    worst_rms = max(max(runs[n]["eso_rms"]) for n in ("smc-eso", "fsmc-eso"))
    worst_med = max(max(runs[n]["eso_median"]) for n in ("smc-eso", "fsmc-eso"))
    holds = worst_rms < ESO_RMS_BOUND and worst_med < ESO_MEDIAN_BOUND
    detail = "; ".join(
        f"{n} RMS {_fmt(runs[n]['eso_rms'])} median {_fmt(runs[n]['eso_median'])} N"
        for n in ("smc-eso", "fsmc-eso")
    )
    return _claim(holds, [round(worst_rms, 3), round(worst_med, 3)],
                  f"|-M0 z3 - D| over 1-4 s: {detail} (needs RMS < {ESO_RMS_BOUND:g} N "
                  f"and median < {ESO_MEDIAN_BOUND:g} N)")  # fmt: skip


def _gain(fsmc: dict[str, Any]) -> dict[str, Any]:
    _, top, tick = FIG8_AXIS
    g = fsmc["gain"]
    starts_high = all(top - tick < s <= top for s in g["start"])
    settles_lower = all(m <= top - tick for m in g["late_mean"])
    value = {"start": [round(s, 3) for s in g["start"]],
             "settles_at": [round(m, 3) for m in g["late_mean"]]}  # fmt: skip
    span = _fmt(g["late_min"]) + " .. " + _fmt(g["late_max"])
    return _claim(starts_high and settles_lower, value,
                  f"start (max over {START_WINDOW:g} s) {_fmt(g['start'])}, needs ({top - tick:g}, "
                  f"{top:g}]; settles at (mean 1-4 s) {_fmt(g['late_mean'])}, needs <= "
                  f"{top - tick:g}; range 1-4 s {span} m/s^2")  # fmt: skip


def _thrusts(runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    peaks = [max(r["max_thrust"][j] for r in runs.values()) for j in range(3)]
    holds = all(top - tick < p <= top for p, (top, tick) in zip(peaks, FIG9_AXES, strict=True))
    who = [max(runs, key=lambda n, j=j: runs[n]["max_thrust"][j]) for j in range(3)]
    bands = ", ".join(f"({t - d:g}, {t:g}]" for t, d in FIG9_AXES)
    return _claim(holds, [round(p, 1) for p in peaks],
                  f"largest thrust of the three controllers {_fmt(peaks, 1, '.0f')} N (from "
                  f"{'/'.join(who)}), needs {bands} N")  # fmt: skip


def score_claims(runs: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Claim key (:data:`CLAIMS`) -> {holds, value, detail} from the summaries of the three
    controllers' runs (``runs["smc"]``, ``runs["smc-eso"]``, ``runs["fsmc-eso"]``)."""
    if not all(r["completed"] for r in runs.values()):
        failed = "; ".join(f"{n}: {r['message']}" for n, r in runs.items() if not r["completed"])
        return {k: _claim(False, None, f"a run did not complete ({failed})") for k in CLAIMS}
    return {
        "converge": _converge(runs),
        "smallest_overshoot": _less(runs, "overshoot", "fsmc-eso", ("smc", "smc-eso"),
                                    "mm overshoot", 1e3),
        "eso_tracks_d": _eso(runs),
        "gain_starts_high": _gain(runs["fsmc-eso"]),
        "smc_eso_chatters_less": _less(runs, "chattering", "smc-eso", ("smc",), "N/s TV(tau)/s"),
        "fsmc_eso_chatters_least": _less(runs, "chattering", "fsmc-eso", ("smc", "smc-eso"),
                                         "N/s TV(tau)/s"),
        "peak_thrusts": _thrusts(runs),
    }


def choose_default(readings: Sequence[dict[str, Any]]) -> str:
    """The default preset by :data:`DEFAULT_RULE` from scored readings (JSON entries)."""
    best = max(r["held"] for r in readings)
    order = preset_names()
    return min((r["preset"] for r in readings if r["held"] == best), key=order.index)


# --- the study -----------------------------------------------------------------------------


@dataclass(frozen=True)
class StudySettings:
    """What :func:`run_study` runs."""

    presets: tuple[str, ...] = ()
    """READING/SHAPE presets to score (empty: all)."""
    steps: tuple[float, ...] = (PAPER_STEP,)
    """s; the scorecard is scored at the first, the sampling study covers all."""
    boundary_layer: float = BOUNDARY_LAYER
    """phi of the boundary-layer column, m/s (0: no column)."""
    jobs: int = 2
    """Worker processes."""

    def __post_init__(self) -> None:
        if not self.steps or not all(
            isinstance(h, float) and math.isfinite(h) and h > 0 and _divides(h)
            for h in self.steps
        ):
            raise ValueError(
                f"--step: each step must be a number > 0 s that divides 4 s, got {self.steps}"
            )
        if not (math.isfinite(self.boundary_layer) and self.boundary_layer >= 0):
            raise ValueError(f"--boundary-layer must be >= 0 m/s, got {self.boundary_layer}")
        if not (isinstance(self.jobs, int) and self.jobs >= 1):
            raise ValueError(f"--jobs must be an integer >= 1, got {self.jobs}")
        for p in self.presets:
            select_presets(p)

    def specs(self) -> list[RunSpec]:
        """Every run: fixed-gain controllers once per step, FSMC-ESO per preset and step,
        the boundary-layer runs at the scorecard's step; the longest first."""
        presets = self.presets or preset_names()
        h0 = self.steps[0]
        out = []
        for h in self.steps:
            out += [RunSpec("smc", None, h), RunSpec("smc-eso", None, h)]
            out += [RunSpec("fsmc-eso", p, h, series=h == h0) for p in presets]
        if self.boundary_layer > 0:
            phi = self.boundary_layer
            out += [RunSpec("smc", None, h0, phi), RunSpec("smc-eso", None, h0, phi)]
            out += [RunSpec("fsmc-eso", p, h0, phi) for p in presets]
        return sorted(out, key=lambda s: s.step)


def _divides(h: float) -> bool:
    n = round(PAPER_T_END / h)
    return n >= 1 and abs(n * h - PAPER_T_END) <= 1e-9


Progress = Callable[[int, int, str], None]


def run_specs(
    specs: Sequence[RunSpec], fmu_path: Path | str, jobs: int, progress: Progress | None = None
) -> list[dict[str, Any]]:
    """Run every spec (in ``jobs`` processes when > 1); summaries in the order of ``specs``.
    ``progress(done, total, label)`` is called after each run."""
    results: list[dict[str, Any] | None] = [None] * len(specs)
    if jobs == 1:
        for k, spec in enumerate(specs):
            results[k] = run_one(spec, str(fmu_path))
            if progress:
                progress(k + 1, len(specs), spec.label)
        return [r for r in results if r is not None]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {pool.submit(run_one, s, str(fmu_path)): k for k, s in enumerate(specs)}
        for done, fut in enumerate(as_completed(futures), start=1):
            k = futures[fut]
            results[k] = fut.result()
            if progress:
                progress(done, len(specs), specs[k].label)
    return [r for r in results if r is not None]


def _find(summaries: list[dict[str, Any]], controller: str, preset: str | None, step: float,
          phi: float = 0.0) -> dict[str, Any]:  # fmt: skip
    for s in summaries:
        if (s["controller"], s["preset"], s["step"], s["boundary_layer"]) == (
            controller, preset, step, phi,
        ):  # fmt: skip
            return s
    raise KeyError((controller, preset, step, phi))


def _layer_column(summaries: list[dict[str, Any]], preset: str, settings: StudySettings
                  ) -> dict[str, Any] | None:  # fmt: skip
    if settings.boundary_layer <= 0:
        return None
    h0, phi = settings.steps[0], settings.boundary_layer
    column: dict[str, Any] = {"phi": phi}
    for name, p in (("smc", None), ("smc-eso", None), ("fsmc-eso", preset)):
        s = _find(summaries, name, p, h0, phi)
        column[name] = {k: s.get(k) for k in ("completed", "chattering", "rms_error",
                                             "settling_time", "overshoot")}  # fmt: skip
    return column


def reading_entry(summaries: list[dict[str, Any]], preset: str, settings: StudySettings
                  ) -> dict[str, Any]:  # fmt: skip
    """One scored preset of the JSON: name, shape, peaks, universe, claims, held, the
    boundary-layer column and where lambda settles."""
    reading, shape = preset.split("/")
    h0 = settings.steps[0]
    runs = {"smc": _find(summaries, "smc", None, h0),
            "smc-eso": _find(summaries, "smc-eso", None, h0),
            "fsmc-eso": _find(summaries, "fsmc-eso", preset, h0)}  # fmt: skip
    claims = score_claims(runs)
    r = READINGS[reading]
    return {
        "name": reading, "shape": shape, "preset": preset, "peaks": list(r.peaks),
        "universe": list(r.universe[:2]), "claims": claims,
        "held": sum(c["holds"] for c in claims.values()),
        "boundary_layer": _layer_column(summaries, preset, settings),
    }  # fmt: skip


def _sampling(summaries: list[dict[str, Any]], settings: StudySettings) -> dict[str, Any]:
    """Every run without a boundary layer (all its numbers), and the claims scored at each
    step for each preset (does a verdict depend on the step?)."""
    runs = [s for s in summaries if s["boundary_layer"] == 0.0]
    verdicts = []
    for h in settings.steps:
        for p in settings.presets or preset_names():
            scored = score_claims({"smc": _find(runs, "smc", None, h),
                                   "smc-eso": _find(runs, "smc-eso", None, h),
                                   "fsmc-eso": _find(runs, "fsmc-eso", p, h)})  # fmt: skip
            holds = {k: c["holds"] for k, c in scored.items()}
            verdicts.append({"step": h, "preset": p, "holds": holds, "held": sum(holds.values())})
    return {"steps": list(settings.steps), "runs": runs, "verdicts": verdicts}


def study_json(summaries: list[dict[str, Any]], settings: StudySettings, fmu: str
               ) -> dict[str, Any]:  # fmt: skip
    """The scorecard's JSON: {"default", "readings": [...], ...} (see the module docstring)."""
    presets = settings.presets or preset_names()
    readings = [reading_entry(summaries, p, settings) for p in presets]
    return {
        "default": choose_default(readings),
        "default_rule": DEFAULT_RULE,
        "claims": CLAIMS,
        "scenario": {"t_end": PAPER_T_END, "step": settings.steps[0], "fmu": fmu},
        "thresholds": thresholds(),
        "readings": readings,
        "sampling": _sampling(summaries, settings),
    }


def thresholds() -> dict[str, Any]:
    """The scoring constants, as they go into the JSON."""
    return {
        "converge_within_s": CONVERGE_WITHIN, "settling_band_m": SETTLING_BAND,
        "eso_rms_bound_N": ESO_RMS_BOUND, "eso_median_bound_N": ESO_MEDIAN_BOUND,
        "fig8_axis_m_s2": list(FIG8_AXIS), "start_window_s": START_WINDOW,
        "fig9_axes_N": [list(a) for a in FIG9_AXES], "boundary_layer_m_s": BOUNDARY_LAYER,
    }  # fmt: skip


def run_study(
    fmu_path: Path | str, settings: StudySettings, fmu: str = "python",
    progress: Progress | None = None,
) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:  # fmt: skip
    """Run and score: (the JSON dict, lambda(t) per preset at the scorecard's step)."""
    specs = settings.specs()
    summaries = run_specs(specs, fmu_path, settings.jobs, progress)
    series = {s["preset"]: s.pop("series") for s in summaries if "series" in s}
    return study_json(summaries, settings, fmu), series


# --- the tuned-gains column ------------------------------------------------------------------


def tuned_entry(comparison: dict[str, Any], source: str) -> dict[str, Any]:
    """The scorecard's "tuned gains" column from ``hha tune --controller all``'s
    ``comparison.json`` (:mod:`hha_experiments.tune.compare`): the reading it was tuned
    at, the budget, and per operating point of SMC and SMC-ESO (``paper``,
    ``compromise``) whether some FSMC-ESO tuning chatters least and overshoots least on
    every joint, with the cheapest such trial's RMS error ratio or the closest miss."""
    answer = comparison.get("answer")
    if not isinstance(answer, dict) or "paper" not in answer or "compromise" not in answer:
        raise ValueError(f"{source} is not a comparison of hha tune --controller all")
    out: dict[str, Any] = {
        "source": source, "preset": comparison["preset"],
        "trials_per_controller": comparison["trials_per_controller"],
        "candidates": answer["candidates"],
    }  # fmt: skip
    for where in ("paper", "compromise"):
        a = answer[where]
        entry: dict[str, Any] = {"reached": bool(a["reached"]), "trials": len(a.get("trials", []))}
        if a.get("cheapest"):
            entry["rms_ratio"] = a["cheapest"]["rms_ratio_to_best_rival"]
        elif a.get("closest"):
            entry["worst_ratio"] = a["closest"]["worst_ratio"]
        out[where] = entry
    return out
