"""Where the time of a closed loop or of a sweep case goes: cProfile, summed by part.

``hha bench`` prints these for every speed target it misses. :func:`loop_profile` runs
one co-simulation of a controller through an FMU under ``cProfile`` and splits the
run's time into parts (:func:`loop_parts`); :func:`case_profile` does the same for one
sweep case (:func:`case_parts`). A part's time is the cumulative time of the functions
that make it (callees included), less the parts it calls, so the parts add up to the
run. cProfile's own cost falls mostly on Python
calls, so Python parts come out larger than without it: read the shares as where to
look, not as timings (the bench's timings are measured without the profiler).
"""

from __future__ import annotations

import cProfile
import pstats
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hha_vocabulary import PAPER_T_END

#: Where each measured function lives: key -> (file name ends with, function names), each
#: "a|b" for alternatives (the nominal model's thrust is Python's or the compiled core's).
_FUNCTIONS: dict[str, tuple[str, str]] = {
    "do_step": ("fmi2.py", "fmi2DoStep"),
    "get_set": ("fmi2.py", "fmi2GetReal|fmi2SetReal"),
    "nominal": ("dynamics.py|native_core.py", "thrust"),
    "fuzzy": ("scheduler.py", "evaluate"),
    "eso": ("eso.py", "update"),
    "trajectory": ("trajectory.py", "evaluate"),
    "controller": ("controllers.py", "step"),
    "master": ("cosim.py", "step"),
    "construction": ("controllers.py", "__init__"),
    "lifecycle": ("cosim.py", "__enter__|__exit__"),
    "metrics": ("metrics.py", "joint_metrics"),
}


@dataclass(frozen=True)
class Profile:
    """Time by part of one profiled run."""

    what: str
    """What ran."""
    total_s: float
    """Profiled wall time of the whole run, s (with cProfile's own cost)."""
    parts: tuple[tuple[str, float], ...]
    """(part, s) in the order of the part table, the callers' time net of their callees'."""

    def text(self) -> str:
        """A few indented lines: share and time of each part."""
        lines = [f"  where the time went: {self.what} (cProfile, {self.total_s:.2f} s)"]
        for name, seconds in self.parts:
            share = 100 * seconds / self.total_s if self.total_s > 0 else 0.0
            lines.append(f"    {share:5.1f} %  {seconds:7.3f} s  {name}")
        return "\n".join(lines)


#: Parts counted only where the master's steps call them (key -> the cosim.py callers):
#: the FMU's start values go through the same fmi2SetReal outside the steps.
_FROM_STEPS: dict[str, frozenset[str]] = {
    "do_step": frozenset({"_advance"}),
    "get_set": frozenset({"read", "_advance"}),
}


def cumulative_time(stats: pstats.Stats, key: str) -> float:
    """Cumulative time (callees included) of the functions ``_FUNCTIONS[key]``, s (for
    the keys of ``_FROM_STEPS`` only the calls from the master's steps)."""
    file_ends, names = _FUNCTIONS[key]
    wanted, ends = set(names.split("|")), tuple(file_ends.split("|"))
    callers = _FROM_STEPS.get(key)
    total = 0.0
    for (filename, _line, name), entry in stats.stats.items():  # type: ignore[attr-defined]
        if name in wanted and filename.endswith(ends):
            if callers is None:
                total += entry[3]
            else:
                total += sum(
                    edge[3] for (f, _l, caller), edge in entry[4].items()
                    if caller in callers and f.endswith("cosim.py")
                )  # fmt: skip
    return total


def loop_parts(stats: pstats.Stats, total: float) -> tuple[tuple[str, float], ...]:
    """A co-simulation's time by part, s: the callees' time taken out of their callers'."""
    c = {key: cumulative_time(stats, key) for key in _FUNCTIONS}
    inside = c["nominal"] + c["fuzzy"] + c["eso"] + c["trajectory"]
    return (
        ("plant FMU step (fmi2DoStep)", c["do_step"]),
        ("FMU value exchange (fmi2GetReal, fmi2SetReal)", c["get_set"]),
        ("controller: nominal model M0 a + C0 q' + G0", c["nominal"]),
        ("controller: fuzzy scheduler", c["fuzzy"]),
        ("controller: ESO update", c["eso"]),
        ("controller: trajectory", c["trajectory"]),
        ("controller: the rest of its step", max(c["controller"] - inside, 0.0)),
        ("master: state check, recording, the rest of a step",
         max(c["master"] - c["controller"] - c["do_step"] - c["get_set"], 0.0)),
        ("outside the steps (FMU setup, teardown)", max(total - c["master"], 0.0)),
    )  # fmt: skip


def case_parts(stats: pstats.Stats, total: float) -> tuple[tuple[str, float], ...]:
    """A sweep case's time by part, s."""
    c = {key: cumulative_time(stats, key) for key in _FUNCTIONS}
    named = c["construction"] + c["lifecycle"] + c["master"] + c["metrics"]
    return (
        ("controller construction (gain checks, ESO discretization)", c["construction"]),
        ("FMU initialization and reset", c["lifecycle"]),
        ("co-simulation steps", c["master"]),
        ("metrics", c["metrics"]),
        ("the rest of the case", max(total - named, 0.0)),
    )


def profiled(run: Callable[[], object]) -> tuple[pstats.Stats, float]:
    """Run ``run()`` under cProfile; (its stats, its profiled wall time in s)."""
    import time

    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    try:
        run()
    finally:
        profiler.disable()
    return pstats.Stats(profiler), time.perf_counter() - start


def loop_profile(fmu_path: Path, controller: str, t_end: float = 1.0) -> Profile:
    """One co-simulation of ``controller`` (paper's gains and scenario, to ``t_end`` s)
    through the FMU at ``fmu_path``, by part (:func:`loop_parts`)."""
    from hha_experiments.cosim import CosimConfig, simulate

    stats, total = profiled(lambda: simulate(controller, fmu_path, CosimConfig(t_end=t_end)))
    return Profile(f"{controller} loop, {t_end:g} s", total, loop_parts(stats, total))


def case_profile(
    fmu_path: Path, controller: str = "fsmc-eso", t_end: float = PAPER_T_END
) -> Profile:
    """One sweep case of the paper scenario in this process, by part (:func:`case_parts`)."""
    from hha_experiments.sweep.run import run_case
    from hha_experiments.sweep.spec import SweepSpec, expand_cases

    (case,) = expand_cases(SweepSpec(controllers=(controller,), t_end=t_end))
    stats, total = profiled(lambda: run_case(case, fmu_path))
    return Profile(f"one {controller} sweep case, {t_end:g} s", total, case_parts(stats, total))
