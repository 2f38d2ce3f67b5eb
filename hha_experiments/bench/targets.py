"""The speed targets of ``hha bench``: what each measures, its limit and sense, and the
settings its value depends on."""

from __future__ import annotations

from hha_ctrl.config import CONTROLLER_NAMES
from hha_experiments.bench_engine import ENGINE_TARGET_SETTINGS, ENGINE_TARGETS

#: Speed targets (JSON key, what, limit, "<=" or ">="); each is measured in one run.
#: Issue #11: the FMUs against their floors; issue #12: loops, real time, the sweep.
TARGETS = (
    ("pythonfmu_over_floor", "pythonfmu HHA FMU / pythonfmu floor (3 in, 9 out)", 2.0, "<="),
    ("native_over_floor", "HHA_native / native floor (3 in, 9 out)", 1.5, "<="),
    ("native_dostep_us", "one HHA_native fmi2DoStep, us", 3.0, "<="),
    *(
        target
        for name in CONTROLLER_NAMES
        for target in (
            (f"loop_over_floor.{name}", f"{name} loop via the FMU / floor", 6.0, "<="),
            (f"real_time_factor.{name}", f"{name} loop via the FMU, x real time", 20.0, ">="),
            (f"native_loop_us.{name}", f"{name} loop via HHA_native, us per step", 35.0, "<="),
            (f"closed_loop_over_floor.{name}", f"{name} loop of the two native FMUs (SSP "
             "master) / native floor", 3.0, "<="),
        )
    ),
    ("sweep_cases_per_s", "paper-scenario sweep on 2 workers, cases/s", 10.0, ">="),
    *ENGINE_TARGETS,
)

#: The settings a target's value depends on (beyond repeats and calls per repeat): a
#: per-step loop time counts the loop's set-up over its length, a sweep's rate its cases.
TARGET_SETTINGS: dict[str, tuple[str, ...]] = {
    "loop_over_floor": ("loop_t_end",),
    "real_time_factor": ("loop_t_end",),
    "native_loop_us": ("loop_t_end",),
    "sweep_cases_per_s": ("sweep_cases", "sweep_t_end"),
    **ENGINE_TARGET_SETTINGS,
}
#: What a target the run does not measure as the full run does prints instead of a verdict.
NOT_JUDGED = "quick: not judged"
