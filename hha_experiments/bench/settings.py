"""How long each item of ``hha bench`` runs (:class:`BenchSettings`), the full run and
the quick one."""

from __future__ import annotations

from dataclasses import dataclass

from hha_experiments.bench.targets import TARGET_SETTINGS


@dataclass(frozen=True)
class BenchSettings:
    """How long each item runs."""

    steps: int = 20000
    """FMU / plant / controller calls per repeat."""
    repeats: int = 5
    """Repeats of each timing."""
    loop_t_end: float = 4.0
    """Simulated time of the full-loop runs, s."""
    fuzzy_evaluations: int = 2000
    """Evaluations per repeat of our fuzzy scheduler (scikit-fuzzy gets a tenth)."""
    fuzzy_points: int = 2000
    """Random (e, e') points (three joints each) of the timings."""
    fuzzy_check_points: int = 100
    """Of those, how many are compared with scikit-fuzzy on the fine universe (about 0.1 s
    per joint each)."""
    accuracy_t_end: float = 4.0
    """Simulated time of the accuracy runs, s."""
    sweep_cases: int = 42
    """Cases of the sweep of item 9 (0: item 9 is not run)."""
    sweep_t_end: float = 4.0
    """Simulated time of each sweep case, s."""
    engine_sweep_cases: int = 1002
    """Cases of item 11's sweep on the compiled engine (0: not run)."""
    profile_t_end: float = 4.0
    """Simulated time of a profiled loop (missed targets; the loops' own length, so that
    setup and steps weigh as in the timing), s."""

    @classmethod
    def quick(cls) -> BenchSettings:
        """Fewer repeats and calls, the same loops: the loop targets keep their meaning
        (a 4 s loop, set-up spread over 4000 steps as in the full run); the sweep's
        target is not judged (3 short cases; :meth:`judges`)."""
        return cls(
            steps=500, repeats=2, fuzzy_evaluations=30, fuzzy_points=100,
            fuzzy_check_points=5, accuracy_t_end=0.2, sweep_cases=3, sweep_t_end=0.2,
            profile_t_end=0.1, engine_sweep_cases=30,
        )  # fmt: skip

    def judges(self, target: str) -> bool:
        """Whether this run measures target ``target`` (a ``TARGETS`` key) as the full run
        does: the settings its value depends on (:data:`TARGET_SETTINGS`; the number of
        repeats and calls only changes the noise) are the full run's."""
        full = BenchSettings()
        names = TARGET_SETTINGS.get(target.split(".")[0], ())
        return all(getattr(self, n) == getattr(full, n) for n in names)
