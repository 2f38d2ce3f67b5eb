"""What ``hha bench`` measured (:class:`BenchReport`, :class:`NativeBench`): the numbers,
the targets they meet and the JSON."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.targets import TARGETS
from hha_experiments.bench.timing import Timing
from hha_experiments.bench_engine import EngineBench
from hha_experiments.profile import Profile
from hha_experiments.sweep.throughput import SweepThroughput


@dataclass(frozen=True)
class NativeBench:
    """Item 8: the native FMUs."""

    fmu: str
    """The native HHA FMU measured (``fmu.select.describe_fmu``)."""
    floor_us_per_step: Timing
    """Native floor (HHA_native_floor) through fmpy: set 3, doStep, get 9, us per step."""
    fmu_us_per_step: Timing
    """HHA_native alone, as item 2, us per step."""
    floor_dostep_us: Timing
    """One fmi2DoStep of the native floor called through ctypes, us."""
    dostep_us: Timing
    """One fmi2DoStep of HHA_native called through ctypes, us."""
    loop_us_per_step: dict[str, Timing]
    """Full loop through HHA_native, us per 1 ms step."""
    real_time_factor: dict[str, float]
    """Simulated time / wall time of those loops."""
    controller_us_per_step: Timing | None = None
    """HHAController_native through fmpy: set q, dq (6), doStep, get tau (3), us per step."""
    closed_loop_us_per_step: dict[str, Timing] = field(default_factory=dict)
    """The two native FMUs (HHAController_native, HHA_native) in the native SSP through
    this project's SSP master, us per 1 ms step (the stepping loop: set-up excluded)."""
    closed_loop_over_floor: dict[str, float] = field(default_factory=dict)
    """Those loops / the native floor (set 3, doStep, get 9), measured in pairs: median of
    per-repeat ratios, 1."""

    def to_json(self) -> dict:
        """The ``native`` block of the JSON (medians, us)."""
        return {
            "fmu": self.fmu,
            "controller_us_per_step": None if self.controller_us_per_step is None
            else self.controller_us_per_step.median,
            "closed_loop_us_per_step": {k: v.median for k, v in
                                        self.closed_loop_us_per_step.items()},
            "closed_loop_over_floor": self.closed_loop_over_floor,
            "floor_us_per_step": self.floor_us_per_step.median,
            "fmu_us_per_step": self.fmu_us_per_step.median,
            "floor_dostep_us": self.floor_dostep_us.median,
            "dostep_us": self.dostep_us.median,
            "loop_us_per_step": {k: v.median for k, v in self.loop_us_per_step.items()},
            "real_time_factor": self.real_time_factor,
            "spread_us": {
                k: asdict(getattr(self, k)) for k in
                ("floor_us_per_step", "fmu_us_per_step", "floor_dostep_us", "dostep_us")
            },
        }  # fmt: skip


@dataclass(frozen=True)
class BenchReport:
    """Everything ``hha bench`` measured, in one run on one machine."""

    machine: dict[str, str]
    """CPU model, cores, Python, numpy, fmpy, pythonfmu versions."""
    settings: BenchSettings
    """The run lengths used."""
    floor_us_per_step: Timing
    """Trivial pythonfmu FMU through fmpy: set, doStep, get, us per step."""
    fmu_us_per_step: Timing
    """HHA FMU alone, constant thrust, us per step."""
    inprocess_us_per_step: Timing
    """The same plant step in process, us per step."""
    controller_us: dict[str, Timing]
    """Each controller's step alone, us."""
    loop_us_per_step: dict[str, Timing]
    """Full loop through the FMU, us per 1 ms step."""
    real_time_factor: dict[str, float]
    """Simulated time / wall time of the full loop (median repeat)."""
    fuzzy_us: Timing
    """Our scheduler, three joints, us per evaluation."""
    skfuzzy_us: Timing
    """scikit-fuzzy, three joints (three scalar computes), us per evaluation."""
    fuzzy_max_abs_diff: float
    """Largest |ours - scikit-fuzzy on the fine universe| over the checked points, m/s^2."""
    max_position_error_m: float
    """Largest position difference from the reference over all controllers, m."""
    position_error_by_controller_m: dict[str, float] = field(default_factory=dict)
    """The same per controller, m."""
    fmu: str = ""
    """The FMU of items 2 and 5 (``fmu.select.describe_fmu``)."""
    fmu_core: str = ""
    """The plant step that FMU runs: ``c`` or ``python`` (its ``plant_core``)."""
    controller_core: str = ""
    """What runs the controllers' nominal model and fuzzy scheduler (``hha_ctrl.native``)."""
    native: NativeBench | None = None
    """Item 8, or None without a C compiler."""
    paired_ratios: dict[str, float] = field(default_factory=dict)
    """Item 9: FMU / its floor, median of per-repeat ratios (``TARGETS`` keys), 1."""
    sweep: SweepThroughput | None = None
    """Item 10, or None when it was not run."""
    sweep_fmu: str = ""
    """The FMU of item 10 (``fmu.select.describe_fmu``)."""
    profiles: tuple[Profile, ...] = ()
    """Where the time went, for each missed target of a loop or of the sweep."""
    engine: EngineBench | None = None
    """Item 11 (:mod:`hha_experiments.bench_engine`), or None when it was not run."""

    def target_values(self) -> dict[str, float]:
        """The measured value of every target of ``TARGETS`` that was measured."""
        floor = self.floor_us_per_step.median
        values: dict[str, float] = dict(self.paired_ratios)
        for name, t in self.loop_us_per_step.items():
            values[f"loop_over_floor.{name}"] = t.median / floor
            values[f"real_time_factor.{name}"] = self.real_time_factor[name]
        if self.native is not None:
            n = self.native
            values["native_dostep_us"] = n.dostep_us.median
            for name, t in n.loop_us_per_step.items():
                values[f"native_loop_us.{name}"] = t.median
            for name, ratio in n.closed_loop_over_floor.items():
                values[f"closed_loop_over_floor.{name}"] = ratio
        if self.sweep is not None:
            values["sweep_cases_per_s"] = self.sweep.cases_per_s
        if self.engine is not None:
            values.update(self.engine.targets)
        return values

    def targets(self) -> dict[str, dict[str, float | bool | str]]:
        """Each target of ``TARGETS``: its value, limit, sense and whether it is met (only
        those that were measured)."""
        values = self.target_values()
        return {
            key: {"what": what, "value": values[key], "limit": limit, "sense": sense,
                  "met": values[key] <= limit if sense == "<=" else values[key] >= limit,
                  "judged": self.settings.judges(key)}
            for key, what, limit, sense in TARGETS if key in values
        }  # fmt: skip

    @property
    def fmu_overhead_ratio(self) -> float:
        """HHA FMU step / in-process plant step."""
        return self.fmu_us_per_step.median / self.inprocess_us_per_step.median

    def _sweep_json(self) -> dict | None:
        block = None if self.sweep is None else {**self.sweep.to_json(), "fmu": self.sweep_fmu}
        return block if self.engine is None else self.engine.sweep_json(block)

    def to_json(self) -> dict:
        """A JSON-ready dict with the documented keys (timings as their medians, us)."""

        def med(x: Timing | dict) -> float | dict:
            return {k: v.median for k, v in x.items()} if isinstance(x, dict) else x.median

        return {
            "machine": self.machine,
            "settings": asdict(self.settings),
            "floor_us_per_step": med(self.floor_us_per_step),
            "fmu_us_per_step": med(self.fmu_us_per_step),
            "inprocess_us_per_step": med(self.inprocess_us_per_step),
            "fmu_overhead_ratio": self.fmu_overhead_ratio,
            "controller_us": med(self.controller_us),
            "loop_us_per_step": med(self.loop_us_per_step),
            "real_time_factor": self.real_time_factor,
            "fuzzy_us": med(self.fuzzy_us),
            "skfuzzy_us": med(self.skfuzzy_us),
            "fuzzy_speed_ratio": self.skfuzzy_us.median / self.fuzzy_us.median,
            "fuzzy_max_abs_diff": self.fuzzy_max_abs_diff,
            "max_position_error_m": self.max_position_error_m,
            "position_error_by_controller_m": self.position_error_by_controller_m,
            "fmu": self.fmu,
            "fmu_core": self.fmu_core,
            "controller_core": self.controller_core,
            "native": None if self.native is None else self.native.to_json(),
            "targets": self.targets(),
            "sweep": self._sweep_json(),
            "engine": None if self.engine is None else self.engine.to_json(),
            "profiles": [
                {"what": p.what, "total_s": p.total_s, "parts_s": dict(p.parts)}
                for p in self.profiles
            ],
            "spread_us": {
                "floor_us_per_step": asdict(self.floor_us_per_step),
                "fmu_us_per_step": asdict(self.fmu_us_per_step),
                "inprocess_us_per_step": asdict(self.inprocess_us_per_step),
                "controller_us": {k: asdict(v) for k, v in self.controller_us.items()},
                "loop_us_per_step": {k: asdict(v) for k, v in self.loop_us_per_step.items()},
                "fuzzy_us": asdict(self.fuzzy_us),
                "skfuzzy_us": asdict(self.skfuzzy_us),
            },
        }


def write_json(r: BenchReport, path: Path) -> Path:
    """Write ``r.to_json()`` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(r.to_json(), indent=2, allow_nan=True) + "\n")
    return path
