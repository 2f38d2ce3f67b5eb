"""Robustness sweeps and Monte Carlo runs: many FMU co-simulations, in parallel on Dask.

A sweep is a :class:`SweepSpec`: one or more controllers, grid axes (every combination
of their values) and random axes (``samples`` draws from a seeded generator), over the
parameters of :data:`PARAMETERS` (plant: payload, mass scale, disturbance gain, initial
state; controller: K, Lambda, k, ESO bandwidth, fuzzy output scale). Cases are the
product controllers x grid points x samples. Each case is one run of
:func:`hha_ctrl.cosim.run_cosimulation` followed by :func:`hha_ctrl.metrics.joint_metrics`;
its outcome is one row of the results table (CSV, :data:`FIXED_COLUMNS`, the parameter
columns, then the per-joint metrics ``<metric>_<joint>``).

Choices written down here (the issue is silent on them):

* Case ids are a hash of what the run depends on (controller, effective parameter values
  as ``repr`` floats, t_end, step), never of the case's position in the sweep. A
  parameter that does not apply to a controller (Lambda for ``fsmc-eso``, the ESO
  bandwidth for ``smc``, the fuzzy scale for the two others) is dropped from that
  controller's cases, so cases that would only repeat each other collapse into one, and
  its column is left empty. Resume matches ids, so a sweep can grow (more grid values,
  more samples) and only the new cases run.
* Random draws: sample ``i`` of parameter ``name`` comes from
  ``numpy.random.default_rng([seed, i, crc32(name)])``, so a draw depends only on
  (seed, sample, name): adding samples or parameters leaves earlier draws unchanged,
  and all controllers see the same sampled plants (common random numbers).
* Status of a case: ``completed`` (reached t_end), ``diverged`` (the run stopped early:
  the plant left a stroke, went non-finite or the FMU refused a step; metrics are then
  nan and ``t_reached`` says when) or ``error`` (an exception: e.g. a gain the controller
  rejects for the step, or a lost worker), with the message in ``message``. No case is
  dropped and none stops the sweep. Resume skips ``completed`` and ``diverged`` cases
  (deterministic outcomes) and, with ``retry_errors``, reruns ``error`` ones.
* Execution: :class:`distributed.LocalCluster` with one worker process per core and
  ``threads_per_worker=1`` (a pythonfmu FMU runs Python code: threads would only share
  one GIL), started for the run and closed after it; or an existing cluster by scheduler
  address. The FMU is read once on the client and sent to every worker once, inside a
  :class:`FmuPlugin` (a ``WorkerPlugin``; the scheduler also hands it to workers that
  join later). The plugin writes the bytes to the worker's local directory under their
  SHA-256 and each task only carries that hash. Building on the workers instead would
  need pythonfmu there and could produce a different FMU; scattering the bytes as data
  would not reach workers that join later without a transfer per worker on first use.
  Workers need ``hha-cosim`` installed (the code, not the FMU, is theirs).
* The table on disk is appended to and flushed after every case (an interrupted sweep
  loses at most the running cases) and rewritten at the end, one row per case id (the
  latest), spec order first, then rows of cases the spec no longer names.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
import time
import warnings
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from distributed.diagnostics.plugin import WorkerPlugin

from hha_ctrl.controllers import CONTROLLER_NAMES

if TYPE_CHECKING:
    from hha_ctrl.controllers import ControllerConfig
    from hha_ctrl.cosim import CosimConfig

# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class SweepParameter:
    """One parameter a sweep can vary."""

    name: str
    """Name in specs, on the command line and as the results column."""
    unit: str
    """SI unit of the value."""
    description: str
    """What it sets."""
    controllers: tuple[str, ...] = CONTROLLER_NAMES
    """Controllers it applies to (for the others it is dropped, column left empty)."""


def _joint_parameters(
    name: str, unit: str, what: str, controllers: tuple[str, ...] = CONTROLLER_NAMES
) -> tuple[SweepParameter, ...]:
    return (
        SweepParameter(name, unit, f"{what}, all three joints", controllers),
        *(SweepParameter(f"{name}{j}", unit, f"{what}, joint {j}", controllers) for j in (1, 2, 3)),
    )


_ESO = ("smc-eso", "fsmc-eso")
_FIXED_LAMBDA = ("smc", "smc-eso")

#: Every parameter a sweep may vary, by name.
PARAMETERS: dict[str, SweepParameter] = {
    p.name: p
    for p in (
        SweepParameter("payload_mass", "kg", "payload at the hand (plant, >= 0)"),
        SweepParameter("mass_scale", "1", "scale on the structural masses (plant, > 0)"),
        SweepParameter("disturbance_gain", "1", "gain on the eq. (20) disturbance (plant, >= 0)"),
        *(SweepParameter(f"q{j}_0", "m", f"initial position of joint {j}") for j in (1, 2, 3)),
        *(SweepParameter(f"dq{j}_0", "m/s", f"initial velocity of joint {j}") for j in (1, 2, 3)),
        *_joint_parameters("K", "1/s", "sliding-surface slope K"),
        *_joint_parameters("Lambda", "m/s^2", "fixed switching gain Lambda", _FIXED_LAMBDA),
        *_joint_parameters("k", "1/s", "exponential reaching gain k"),
        *_joint_parameters("eso_bandwidth", "rad/s", "ESO bandwidth w0 (Gao's form)", _ESO),
        SweepParameter(
            "fuzzy_scale", "1", "factor on the fuzzy scheduler's output sets and universe",
            ("fsmc-eso",),
        ),
    )
}
_GROUPS = ("K", "Lambda", "k", "eso_bandwidth")
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "loguniform", "normal")


def _check_parameter_name(owner: str, name: str) -> None:
    if name not in PARAMETERS:
        raise ValueError(
            f"{owner}: unknown parameter {name!r}; allowed: {', '.join(PARAMETERS)}"
        )


def _finite(owner: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{owner} must be a finite number, got {value!r}")
    return float(value)


# --------------------------------------------------------------------------- spec


@dataclass(frozen=True)
class GridAxis:
    """A parameter taking each of a list of values (every combination with other axes)."""

    name: str
    """Parameter name (a key of :data:`PARAMETERS`)."""
    values: tuple[float, ...]
    """Values in the parameter's unit, at least one, all finite, no repeats."""

    def __post_init__(self) -> None:
        _check_parameter_name("GridAxis.name", self.name)
        if not self.values:
            raise ValueError(f"GridAxis {self.name}: needs at least one value")
        values = tuple(_finite(f"GridAxis {self.name} value", v) for v in self.values)
        if len(set(values)) != len(values):
            raise ValueError(f"GridAxis {self.name}: repeated values in {values}")
        object.__setattr__(self, "values", values)


@dataclass(frozen=True)
class RandomAxis:
    """A parameter drawn at random once per sample."""

    name: str
    """Parameter name (a key of :data:`PARAMETERS`)."""
    distribution: str
    """``uniform``, ``loguniform`` (uniform in log) or ``normal``."""
    arguments: tuple[float, float]
    """(low, high) for uniform (low < high) and loguniform (0 < low < high), in the
    parameter's unit; (mean, standard deviation > 0) for normal."""

    def __post_init__(self) -> None:
        _check_parameter_name("RandomAxis.name", self.name)
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(
                f"RandomAxis {self.name}: distribution must be one of {DISTRIBUTIONS}, "
                f"got {self.distribution!r}"
            )
        if len(self.arguments) != 2:
            raise ValueError(f"RandomAxis {self.name}: needs 2 arguments, got {self.arguments!r}")
        a, b = (_finite(f"RandomAxis {self.name} argument", v) for v in self.arguments)
        object.__setattr__(self, "arguments", (a, b))
        if self.distribution == "normal":
            if not b > 0:
                raise ValueError(f"RandomAxis {self.name}: normal std must be > 0, got {b}")
        elif not a < b or (self.distribution == "loguniform" and not a > 0):
            lower = "0 < low < high" if self.distribution == "loguniform" else "low < high"
            raise ValueError(
                f"RandomAxis {self.name}: {self.distribution} needs {lower}, got ({a}, {b})"
            )

    def draw(self, seed: int, sample: int) -> float:
        """The value of sample ``sample`` (from ``default_rng([seed, sample, crc32(name)])``)."""
        rng = np.random.default_rng([seed, sample, zlib.crc32(self.name.encode())])
        a, b = self.arguments
        if self.distribution == "uniform":
            return float(rng.uniform(a, b))
        if self.distribution == "loguniform":
            return float(math.exp(rng.uniform(math.log(a), math.log(b))))
        return float(rng.normal(a, b))


@dataclass(frozen=True)
class SweepSpec:
    """What to run: controllers x grid points x random samples."""

    controllers: tuple[str, ...] = CONTROLLER_NAMES
    """Controller names (from ``smc``, ``smc-eso``, ``fsmc-eso``), at least one."""
    grid: tuple[GridAxis, ...] = ()
    """Grid axes; cases take every combination of their values."""
    random: tuple[RandomAxis, ...] = ()
    """Random axes, drawn ``samples`` times."""
    samples: int = 0
    """Number of random samples (>= 1 exactly when there are random axes)."""
    seed: int = 0
    """Seed of the random draws (integer >= 0)."""
    t_end: float = 4.0
    """End time of each co-simulation, s (metrics windows: see hha_ctrl.metrics)."""
    step: float = 1e-3
    """Communication = controller step, s."""

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ValueError("SweepSpec.controllers: name at least one controller")
        for name in self.controllers:
            if name not in CONTROLLER_NAMES:
                raise ValueError(
                    f"SweepSpec.controllers: unknown controller {name!r}; "
                    f"choose from {CONTROLLER_NAMES}"
                )
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"SweepSpec.controllers: repeated names in {self.controllers}")
        names = [a.name for a in (*self.grid, *self.random)]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"SweepSpec: parameter(s) {repeated} given more than once")
        for group in _GROUPS:
            per_joint = [f"{group}{j}" for j in (1, 2, 3) if f"{group}{j}" in names]
            if group in names and per_joint:
                raise ValueError(
                    f"SweepSpec: {group} (all joints) and {per_joint} (one joint) both given; "
                    "use either the common value or per-joint values"
                )
        for name, value in (("samples", self.samples), ("seed", self.seed)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"SweepSpec.{name} must be an integer >= 0, got {value!r}")
        if self.random and self.samples < 1:
            raise ValueError("SweepSpec.samples must be >= 1 when there are random parameters")
        if self.samples and not self.random:
            raise ValueError("SweepSpec.samples > 0 needs at least one random parameter")
        from hha_ctrl.cosim import CosimConfig

        CosimConfig(t_end=self.t_end, step=self.step)  # ValueError for a bad t_end / step

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Swept parameters, in :data:`PARAMETERS` order."""
        names = {a.name for a in (*self.grid, *self.random)}
        return tuple(n for n in PARAMETERS if n in names)


@dataclass(frozen=True)
class SweepCase:
    """One co-simulation of a sweep."""

    case_id: str
    """Stable id: a hash of controller, parameters, t_end and step."""
    controller: str
    """Controller name."""
    parameters: tuple[tuple[str, float], ...]
    """(name, value) of the parameters that apply to this controller, sorted by name."""
    t_end: float
    """End time, s."""
    step: float
    """Communication step, s."""

    @property
    def values(self) -> dict[str, float]:
        """Parameter name -> value."""
        return dict(self.parameters)


def case_id(
    controller: str, parameters: Mapping[str, float], t_end: float, step: float
) -> str:
    """The stable id of a case: ``c`` + 16 hex digits of a SHA-256 of its definition."""
    canonical = json.dumps(
        {
            "controller": controller,
            "parameters": {k: repr(float(v)) for k, v in sorted(parameters.items())},
            "t_end": repr(float(t_end)),
            "step": repr(float(step)),
        },
        sort_keys=True,
    )
    return "c" + hashlib.sha256(canonical.encode()).hexdigest()[:16]


def expand_cases(spec: SweepSpec) -> tuple[SweepCase, ...]:
    """All cases of ``spec`` (controllers x grid points x samples), duplicates removed."""
    grid_points = list(itertools.product(*(a.values for a in spec.grid)))
    samples = [
        {a.name: a.draw(spec.seed, i) for a in spec.random} for i in range(spec.samples)
    ] or [{}]
    cases: dict[str, SweepCase] = {}
    for controller in spec.controllers:
        for point in grid_points:
            for drawn in samples:
                values = {a.name: v for a, v in zip(spec.grid, point, strict=True)} | drawn
                applying = {
                    k: v for k, v in values.items() if controller in PARAMETERS[k].controllers
                }
                cid = case_id(controller, applying, spec.t_end, spec.step)
                if cid not in cases:
                    cases[cid] = SweepCase(
                        cid, controller, tuple(sorted(applying.items())), spec.t_end, spec.step
                    )
    return tuple(cases.values())


# --------------------------------------------------------------------------- spec parsing

_SPEC_KEYS = ("controllers", "grid", "random", "samples", "seed", "t_end", "step")


def parse_grid_option(text: str) -> GridAxis:
    """``NAME=V1,V2,...`` (values) or ``NAME=START:STOP:NUM`` (NUM evenly spaced values,
    both ends included) -> :class:`GridAxis`."""
    name, _, body = text.partition("=")
    name = name.strip()
    if not body:
        raise ValueError(f"--grid {text!r}: expected NAME=V1,V2,... or NAME=START:STOP:NUM")
    try:
        if ":" in body:
            parts = body.split(":")
            if len(parts) != 3:
                raise ValueError("START:STOP:NUM has three parts")
            return GridAxis(name, linspace(float(parts[0]), float(parts[1]), int(parts[2])))
        return GridAxis(name, tuple(float(v) for v in body.split(",")))
    except ValueError as exc:
        raise ValueError(f"--grid {text!r}: {exc}") from exc


def parse_random_option(text: str) -> RandomAxis:
    """``NAME=uniform:LOW:HIGH``, ``NAME=loguniform:LOW:HIGH`` or ``NAME=normal:MEAN:STD``."""
    name, _, body = text.partition("=")
    parts = body.split(":")
    if len(parts) != 3:
        raise ValueError(
            f"--random {text!r}: expected NAME=DIST:A:B with DIST in {DISTRIBUTIONS}"
        )
    try:
        return RandomAxis(name.strip(), parts[0].strip(), (float(parts[1]), float(parts[2])))
    except ValueError as exc:
        raise ValueError(f"--random {text!r}: {exc}") from exc


def linspace(start: float, stop: float, num: int) -> tuple[float, ...]:
    """``num`` >= 2 evenly spaced values from start to stop, both exact; 1 -> (start,)."""
    if not isinstance(num, int) or num < 1:
        raise ValueError(f"number of grid values must be an integer >= 1, got {num!r}")
    if num == 1:
        return (float(start),)
    return tuple(
        float(stop) if i == num - 1 else start + (stop - start) * i / (num - 1) for i in range(num)
    )


def spec_from_mapping(data: Mapping[str, Any], source: str = "spec") -> SweepSpec:
    """A :class:`SweepSpec` from a parsed TOML/JSON document.

    Keys: ``controllers`` (list or one name), ``t_end``, ``step``, ``samples``, ``seed``,
    ``grid`` (name -> list of values, one value, or ``{start, stop, num}``) and
    ``random`` (name -> ``{distribution, low, high}`` or ``{distribution = "normal",
    mean, std}``). Unknown keys raise ValueError.
    """
    unknown = sorted(set(data) - set(_SPEC_KEYS))
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {unknown}; allowed: {_SPEC_KEYS}")
    kwargs: dict[str, Any] = {}
    if "controllers" in data:
        c = data["controllers"]
        kwargs["controllers"] = (c,) if isinstance(c, str) else tuple(c)
    for key in ("samples", "seed", "t_end", "step"):
        if key in data:
            kwargs[key] = data[key]
    grid = []
    for name, value in dict(data.get("grid", {})).items():
        if isinstance(value, Mapping):
            extra = sorted(set(value) - {"start", "stop", "num"})
            if extra or len(value) != 3:
                raise ValueError(f"{source}: grid.{name} needs exactly start, stop, num")
            grid.append(GridAxis(name, linspace(value["start"], value["stop"], value["num"])))
        elif isinstance(value, list | tuple):
            grid.append(GridAxis(name, tuple(value)))
        else:
            grid.append(GridAxis(name, (value,)))
    random = []
    for name, value in dict(data.get("random", {})).items():
        if not isinstance(value, Mapping) or "distribution" not in value:
            raise ValueError(f"{source}: random.{name} needs a table with 'distribution'")
        dist = value["distribution"]
        keys = ("mean", "std") if dist == "normal" else ("low", "high")
        if set(value) != {"distribution", *keys}:
            raise ValueError(
                f"{source}: random.{name} ({dist}) needs exactly distribution, {', '.join(keys)}"
            )
        random.append(RandomAxis(name, dist, (value[keys[0]], value[keys[1]])))
    kwargs["grid"], kwargs["random"] = tuple(grid), tuple(random)
    return SweepSpec(**kwargs)


def load_spec(path: Path | str) -> SweepSpec:
    """Read a spec from a ``.toml`` or ``.json`` file (see :func:`spec_from_mapping`)."""
    path = Path(path)
    if path.suffix == ".toml":
        import tomllib

        data = tomllib.loads(path.read_text(encoding="utf-8"))
    elif path.suffix == ".json":
        data = json.loads(path.read_text(encoding="utf-8"))
    else:
        raise ValueError(f"spec file {path}: expected a .toml or .json file")
    return spec_from_mapping(data, source=str(path))


# --------------------------------------------------------------------------- one case


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case (small: travels back from a worker)."""

    case: SweepCase
    """The case."""
    status: str
    """``completed``, ``diverged`` or ``error``."""
    message: str
    """The run's message, the error, and any warning."""
    t_reached: float
    """Time of the last recorded step, s (nan if the run never started)."""
    metrics: tuple[Any, ...] | None
    """Per joint :class:`hha_ctrl.metrics.JointMetrics` (completed runs only)."""
    elapsed: float
    """Wall time of the case, s."""


def controller_config(controller: str, values: Mapping[str, float]) -> ControllerConfig:
    """The paper's configuration of ``controller`` with the sweep's ``values`` applied
    (parameters that do not apply to it are ignored)."""
    from hha_ctrl.controllers import default_config
    from hha_ctrl.eso import EsoConfig
    from hha_ctrl.fuzzy import OutputVariable

    config = default_config(controller)
    changes: dict[str, Any] = {}
    for field_name, group in (
        ("surface_gain", "K"), ("switching_gain", "Lambda"), ("reaching_gain", "k"),
    ):  # fmt: skip
        if hasattr(config, field_name):
            changes[field_name] = _per_joint(getattr(config, field_name), values, group)
    observer = getattr(config, "observer", None)
    if observer is not None and any(k.startswith("eso_bandwidth") for k in values):
        base = observer.bandwidths
        if any(w is None for w in base):
            raise ValueError("the default observer gains are not in bandwidth form")
        bandwidths = _per_joint(base, values, "eso_bandwidth")  # type: ignore[arg-type]
        changes["observer"] = EsoConfig.from_bandwidths(bandwidths, observer.discretization)
    scheduler = getattr(config, "scheduler", None)
    if scheduler is not None and "fuzzy_scale" in values:
        s = values["fuzzy_scale"]
        if not s > 0:
            raise ValueError(f"fuzzy_scale must be > 0, got {s!r}")
        out = scheduler.output
        lo, hi, n = out.universe
        scaled = OutputVariable(
            universe=(lo * s, hi * s, n),
            sets=tuple((a * s, b * s, c * s) for a, b, c in out.sets),
            labels=out.labels,
        )
        changes["scheduler"] = dataclasses.replace(scheduler, output=scaled)
    return dataclasses.replace(config, **changes)


def _per_joint(
    base: tuple[float, float, float], values: Mapping[str, float], group: str
) -> tuple[float, float, float]:
    out = [float(v) for v in base]
    for j in range(3):
        if group in values:
            out[j] = values[group]
        if f"{group}{j + 1}" in values:
            out[j] = values[f"{group}{j + 1}"]
    return (out[0], out[1], out[2])


def cosim_config(case: SweepCase, fmu_path: Path) -> CosimConfig:
    """The :class:`hha_ctrl.cosim.CosimConfig` of ``case`` with the FMU at ``fmu_path``."""
    from hha_ctrl.cosim import CosimConfig, PlantSettings

    v = case.values
    defaults = CosimConfig()
    q0 = tuple(v.get(f"q{j}_0", defaults.initial_position[j - 1]) for j in (1, 2, 3))
    dq0 = tuple(v.get(f"dq{j}_0", defaults.initial_velocity[j - 1]) for j in (1, 2, 3))
    plant = PlantSettings(
        **{k: v[k] for k in ("payload_mass", "mass_scale", "disturbance_gain") if k in v}
    )
    return CosimConfig(
        t_end=case.t_end, step=case.step, initial_position=q0, initial_velocity=dq0,  # type: ignore[arg-type]
        plant=plant, fmu_path=fmu_path, record=True,
    )  # fmt: skip


def run_case(case: SweepCase, fmu_path: Path) -> CaseResult:
    """Co-simulate one case with the FMU at ``fmu_path`` and compute its metrics.

    Never raises for a bad case: exceptions become ``status = "error"``.
    """
    start = time.perf_counter()
    try:
        from hha_ctrl.controllers import SlidingModeController
        from hha_ctrl.cosim import run_cosimulation
        from hha_ctrl.metrics import joint_metrics

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            config = cosim_config(case, Path(fmu_path))
            controller = SlidingModeController(
                controller_config(case.controller, case.values), step=case.step
            )
            result = run_cosimulation(controller, config)
        notes = "; ".join(f"{w.category.__name__}: {w.message}" for w in caught)
        message = result.message + (f" [{notes}]" if notes else "")
        t_reached = float(result.data["time"][-1]) if len(result.data) else math.nan
        if result.completed:
            metrics = joint_metrics(result.data, case.controller)
            return CaseResult(
                case, "completed", message, t_reached, metrics, time.perf_counter() - start
            )
        return CaseResult(case, "diverged", message, t_reached, None, time.perf_counter() - start)
    except Exception as exc:
        return CaseResult(
            case, "error", f"{type(exc).__name__}: {exc}", math.nan, None,
            time.perf_counter() - start,
        )  # fmt: skip


# --------------------------------------------------------------------------- FMU on workers

#: FMU files written by :class:`FmuPlugin` in this (worker) process: SHA-256 -> path.
_WORKER_FMUS: dict[str, Path] = {}


def fmu_digest(content: bytes) -> str:
    """SHA-256 of an FMU's bytes, hex."""
    return hashlib.sha256(content).hexdigest()


class FmuPlugin(WorkerPlugin):
    """Worker plugin that writes the FMU's bytes once into each worker's local directory.

    Registered with ``Client.register_plugin``; it is sent to every worker once (and by
    the scheduler to workers that join later). Tasks name the FMU by its SHA-256 only.
    """

    def __init__(self, content: bytes) -> None:
        """content: the FMU file's bytes."""
        self.content = content
        self.digest = fmu_digest(content)
        self.name = f"hha-fmu-{self.digest[:16]}"

    def setup(self, worker: Any) -> None:
        """Write ``<local_directory>/hha-fmu/<sha256>.fmu`` (atomically) if missing."""
        directory = Path(worker.local_directory) / "hha-fmu"
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / f"{self.digest}.fmu"
        if not path.is_file() or fmu_digest(path.read_bytes()) != self.digest:
            tmp = directory / f".{self.digest}.{os.getpid()}.tmp"
            tmp.write_bytes(self.content)
            os.replace(tmp, path)
        _WORKER_FMUS[self.digest] = path

    def teardown(self, worker: Any) -> None:
        """Forget the path (the worker's local directory is removed with the worker)."""
        _WORKER_FMUS.pop(self.digest, None)


def run_case_on_worker(case: SweepCase, digest: str) -> CaseResult:
    """:func:`run_case` with the FMU that :class:`FmuPlugin` placed on this worker."""
    path = _WORKER_FMUS.get(digest)
    if path is None:
        return CaseResult(
            case, "error", f"RuntimeError: FMU {digest[:16]} is not installed on this worker",
            math.nan, None, 0.0,
        )  # fmt: skip
    return run_case(case, path)


# --------------------------------------------------------------------------- results table

#: Columns before the parameters.
FIXED_COLUMNS: tuple[str, ...] = (
    "case_id", "controller", "status", "message", "t_end", "step", "t_reached",
    "elapsed_s", "fmu_sha256",
)  # fmt: skip
#: Per-joint metric fields (columns ``<field>_<joint>``), see hha_ctrl.metrics.
METRIC_FIELDS: tuple[str, ...] = (
    "peak_error", "rms_error", "overshoot", "settling_time", "peak_thrust",
    "control_energy", "chattering", "estimate_rms_error",
)  # fmt: skip
METRIC_COLUMNS: tuple[str, ...] = tuple(f"{m}_{j}" for m in METRIC_FIELDS for j in (1, 2, 3))
STRING_COLUMNS: frozenset[str] = frozenset(
    ("case_id", "controller", "status", "message", "fmu_sha256")
)
STATUSES: tuple[str, ...] = ("completed", "diverged", "error")


def table_columns(parameter_names: Iterable[str]) -> tuple[str, ...]:
    """Header of a results table with these parameter columns (in PARAMETERS order)."""
    names = set(parameter_names)
    return (*FIXED_COLUMNS, *(n for n in PARAMETERS if n in names), *METRIC_COLUMNS)


def result_row(result: CaseResult, fmu_sha256: str) -> dict[str, str | float]:
    """One table row (column -> value; parameters that do not apply are absent)."""
    c = result.case
    row: dict[str, str | float] = {
        "case_id": c.case_id, "controller": c.controller, "status": result.status,
        "message": result.message, "t_end": c.t_end, "step": c.step,
        "t_reached": result.t_reached, "elapsed_s": result.elapsed, "fmu_sha256": fmu_sha256,
    }  # fmt: skip
    row.update(c.values)
    for m in METRIC_FIELDS:
        for j in (1, 2, 3):
            row[f"{m}_{j}"] = getattr(result.metrics[j - 1], m) if result.metrics else math.nan
    return row


def _cell(value: str | float | None) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return repr(float(value))  # round-trips exactly


@dataclass(frozen=True)
class ResultTable:
    """A results table: a header and rows (column -> str for text columns, float else)."""

    columns: tuple[str, ...]
    """Header, :func:`table_columns` order."""
    rows: tuple[dict[str, str | float], ...]
    """One dict per case; numeric cells are floats (nan where empty)."""

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The parameter columns."""
        return tuple(c for c in self.columns if c in PARAMETERS)

    def column(
        self, name: str, rows: Sequence[dict[str, str | float]] | None = None
    ) -> np.ndarray:
        """A column as a numpy array (float, or object for text columns)."""
        source = self.rows if rows is None else rows
        values = [r.get(name, "" if name in STRING_COLUMNS else math.nan) for r in source]
        return np.array(values, dtype=object if name in STRING_COLUMNS else float)

    def select(self, **equal: str) -> tuple[dict[str, str | float], ...]:
        """Rows whose text columns equal the given values (e.g. ``controller="smc"``)."""
        return tuple(r for r in self.rows if all(r.get(k) == v for k, v in equal.items()))


def read_results(path: Path | str) -> ResultTable:
    """Read a results CSV; the last row of a case id wins."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        columns = tuple(reader.fieldnames or ())
        missing = [c for c in ("case_id", "status") if c not in columns]
        if missing:
            raise ValueError(f"{path} is not a sweep results table: no column(s) {missing}")
        rows: dict[str, dict[str, str | float]] = {}
        for raw in reader:
            row: dict[str, str | float] = {}
            for k, v in raw.items():
                if k is None:
                    raise ValueError(f"{path}: a row has more cells than the header")
                if k in STRING_COLUMNS:
                    row[k] = v or ""
                elif v not in ("", None):
                    row[k] = float(v)
            rows.pop(str(row["case_id"]), None)
            rows[str(row["case_id"])] = row
    return ResultTable(columns, tuple(rows.values()))


def write_results(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Write a whole table (to a temporary name, then renamed)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(columns)
            for row in rows:
                writer.writerow([_cell(row.get(c)) for c in columns])
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


# --------------------------------------------------------------------------- running


@dataclass(frozen=True)
class ClusterConfig:
    """Where the cases run."""

    scheduler: str | None = None
    """Address of an existing Dask scheduler (e.g. ``tcp://host:8786``); None = start a
    LocalCluster for the run."""
    workers: int | None = None
    """Worker processes of the LocalCluster (one thread each); None = one per core;
    0 = no Dask, cases one after another in this process. Ignored with ``scheduler``."""

    def __post_init__(self) -> None:
        w = self.workers
        if w is not None and (isinstance(w, bool) or not isinstance(w, int) or w < 0):
            raise ValueError(f"ClusterConfig.workers must be an integer >= 0, got {w!r}")
        if self.scheduler is not None and not self.scheduler.strip():
            raise ValueError("ClusterConfig.scheduler must be an address, got an empty string")


@dataclass(frozen=True)
class SweepRunConfig:
    """How a sweep runs and where its table goes."""

    out: Path
    """Results table (CSV)."""
    cluster: ClusterConfig = field(default_factory=ClusterConfig)
    """Local cluster or an existing scheduler."""
    fmu_path: Path | None = None
    """The FMU; None = ``fmu.build.ensure_fmu()`` (builds build/HHA.fmu if needed)."""
    resume: bool = False
    """Continue an existing table: skip its completed and diverged cases. Without it an
    existing ``out`` is an error."""
    retry_errors: bool = False
    """With resume: run again the cases recorded with status ``error``."""


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did."""

    table: ResultTable
    """The final table (every recorded case)."""
    path: Path
    """Where it was written."""
    cases: int
    """Cases in the spec."""
    ran: int
    """Cases run now."""
    skipped: int
    """Cases found finished in the existing table."""
    workers: int
    """Worker processes used (0 = in this process)."""
    startup_seconds: float
    """Time to start (or connect to) the cluster and install the FMU, s."""
    run_seconds: float
    """Time from the first submission to the last result, s."""

    @property
    def cases_per_second(self) -> float:
        """Throughput of this run (``ran / run_seconds``), 1/s."""
        return self.ran / self.run_seconds if self.run_seconds > 0 else math.nan


ProgressCallback = Callable[[CaseResult, int, int], None]
"""Called after each case with (result, cases done, cases to do)."""


class ProgressBar:
    """A plain stderr bar for a sweep: cases done, diverged, errors, rate and ETA."""

    def __init__(self, stream: Any = None, interval: float = 0.2) -> None:
        """stream: where to write (stderr); interval: minimum time between redraws, s."""
        self.stream = stream or sys.stderr
        self.interval = interval
        self.start = time.monotonic()
        self.last = -math.inf
        self.counts = dict.fromkeys(STATUSES, 0)
        self.shown = False

    def __call__(self, result: CaseResult, done: int, total: int) -> None:
        """Count ``result`` and redraw (at most every ``interval``, always at the end)."""
        self.counts[result.status] += 1
        now = time.monotonic()
        if now - self.last < self.interval and done < total:
            return
        self.last, self.shown = now, True
        elapsed = now - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else math.inf
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        eta_text = f"ETA {eta:4.0f} s" if math.isfinite(eta) else "ETA    ? s"
        self.stream.write(
            f"\rsweep [{bar:<30s}] {done}/{total} cases, {self.counts['diverged']} diverged, "
            f"{self.counts['error']} errors, {rate:.2f} cases/s, {eta_text} "
        )
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line if it was drawn."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def run_sweep(
    spec: SweepSpec, run: SweepRunConfig, progress: ProgressCallback | None = None
) -> SweepOutcome:
    """Run every case of ``spec`` not yet in the table ``run.out`` and write the table.

    Raises ValueError for an existing table with rows without ``resume``, a table computed with a
    different FMU, or a missing FMU file. Cases never raise (see :func:`run_case`); a
    KeyboardInterrupt stops the sweep with every finished case on disk.
    """
    out = Path(run.out)
    fmu_path = _resolve_fmu(run.fmu_path)
    content = fmu_path.read_bytes()
    digest = fmu_digest(content)
    cases = expand_cases(spec)
    existing: tuple[dict[str, str | float], ...] = ()
    old_columns: tuple[str, ...] = ()
    if out.exists():
        table = read_results(out)
        if table.rows and not run.resume:
            raise ValueError(f"{out} exists; pass resume (--resume) to continue it")
        old_columns, existing = table.columns, table.rows
        other = sorted({str(r.get("fmu_sha256")) for r in existing} - {digest})
        if other:
            raise ValueError(
                f"{out} holds results of another FMU (sha256 {', '.join(o[:16] for o in other)}, "
                f"now {digest[:16]}); write the new sweep to another table"
            )
    done = {
        str(r["case_id"])
        for r in existing
        if r["status"] != "error" or not run.retry_errors
    }
    todo = [c for c in cases if c.case_id not in done]
    columns = table_columns(
        {*spec.parameter_names, *(c for c in old_columns if c in PARAMETERS)}
    )
    results: dict[str, dict[str, str | float]] = {str(r["case_id"]): dict(r) for r in existing}
    out.parent.mkdir(parents=True, exist_ok=True)
    write_results(out, columns, results.values())  # header (and any new column) up front
    startup = time.perf_counter()
    workers = 0
    run_start = startup
    with out.open("a", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)

        def record(result: CaseResult, n_done: int) -> None:
            row = result_row(result, digest)
            results[result.case.case_id] = row
            writer.writerow([_cell(row.get(c)) for c in columns])
            f.flush()
            if progress is not None:
                progress(result, n_done, len(todo))

        if todo and run.cluster.workers == 0 and run.cluster.scheduler is None:
            run_start = time.perf_counter()
            for n, case in enumerate(todo, start=1):
                record(run_case(case, fmu_path), n)
        elif todo:
            workers, run_start = _run_on_dask(todo, content, run.cluster, record)
    run_seconds = time.perf_counter() - run_start
    startup_seconds = run_start - startup
    order = [c.case_id for c in cases]
    ordered = [results[i] for i in order if i in results]
    ordered += [r for i, r in results.items() if i not in set(order)]
    write_results(out, columns, ordered)
    return SweepOutcome(
        table=ResultTable(columns, tuple(ordered)), path=out, cases=len(cases), ran=len(todo),
        skipped=len(cases) - len(todo), workers=workers, startup_seconds=startup_seconds,
        run_seconds=run_seconds,
    )  # fmt: skip


def _resolve_fmu(path: Path | None) -> Path:
    if path is None:
        from fmu.build import ensure_fmu

        return Path(ensure_fmu())
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"SweepRunConfig.fmu_path: no FMU file at {path}")
    return path


def _run_on_dask(
    todo: Sequence[SweepCase],
    content: bytes,
    cluster_config: ClusterConfig,
    record: Callable[[CaseResult, int], None],
) -> tuple[int, float]:
    """Run ``todo`` on Dask, calling ``record`` as results arrive; (workers, start time)."""
    from distributed import Client, LocalCluster, as_completed

    with contextlib.ExitStack() as stack:
        if cluster_config.scheduler is not None:
            client = stack.enter_context(Client(cluster_config.scheduler))
        else:
            n = cluster_config.workers or os.cpu_count() or 1
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
                )
            )
            client = stack.enter_context(Client(cluster))
        plugin = FmuPlugin(content)
        client.register_plugin(plugin)
        workers = len(client.scheduler_info(n_workers=-1)["workers"])
        start = time.perf_counter()
        futures = client.map(
            run_case_on_worker, list(todo), digest=plugin.digest, pure=False,
            key=[f"hha-case-{c.case_id}" for c in todo],
        )  # fmt: skip
        case_of = {fut.key: case for fut, case in zip(futures, todo, strict=True)}
        n_done = 0
        try:
            for fut in as_completed(futures):
                try:
                    result = fut.result()
                except Exception as exc:  # lost worker, unpicklable result, ...
                    result = CaseResult(
                        case_of[fut.key], "error", f"{type(exc).__name__}: {exc}",
                        math.nan, None, math.nan,
                    )  # fmt: skip
                n_done += 1
                record(result, n_done)
                fut.release()
        finally:
            client.cancel(futures)
    return workers, start


# --------------------------------------------------------------------------- summary


@dataclass(frozen=True)
class ControllerSummary:
    """The sweep's outcome for one controller."""

    controller: str
    """Controller name."""
    cases: int
    """Cases recorded."""
    completed: int
    """Cases that reached t_end."""
    diverged: int
    """Cases that stopped early."""
    errors: int
    """Cases that raised."""
    converged: int
    """Completed cases whose three joints settle to 1 mm (finite settling time)."""
    worst_case_id: str
    """Completed case with the largest RMS error over its joints ('' if none)."""
    worst_rms_error: float
    """That case's largest per-joint RMS error, m (nan if none)."""
    worst_parameters: tuple[tuple[str, float], ...]
    """That case's parameters."""
    median_rms_error: float
    """Median over completed cases of the largest per-joint RMS error, m."""
    max_chattering: float
    """Largest per-joint chattering index over completed cases, N/s."""

    @property
    def converged_share(self) -> float:
        """converged / cases (nan for no cases)."""
        return self.converged / self.cases if self.cases else math.nan


def worst_joint(
    table: ResultTable, metric: str, rows: Sequence[dict[str, str | float]] | None = None
) -> np.ndarray:
    """Per row the largest of ``metric_1..3`` (nan if all nan), numpy array."""
    stacked = np.column_stack([table.column(f"{metric}_{j}", rows) for j in (1, 2, 3)])
    out = np.full(len(stacked), np.nan)
    finite = np.isfinite(stacked).any(axis=1)
    out[finite] = np.nanmax(stacked[finite], axis=1)
    return out


def summarize(table: ResultTable) -> tuple[ControllerSummary, ...]:
    """One :class:`ControllerSummary` per controller in the table (CONTROLLER_NAMES order)."""
    present = {str(r["controller"]) for r in table.rows}
    names = [c for c in CONTROLLER_NAMES if c in present] + sorted(present - set(CONTROLLER_NAMES))
    out = []
    for name in names:
        rows = table.select(controller=name)
        status = [r["status"] for r in rows]
        done = [r for r in rows if r["status"] == "completed"]
        rms = worst_joint(table, "rms_error", done)
        chat = worst_joint(table, "chattering", done)
        settle = np.column_stack([table.column(f"settling_time_{j}", done) for j in (1, 2, 3)])
        converged = int(np.isfinite(settle).all(axis=1).sum()) if done else 0
        if done and np.isfinite(rms).any():
            k = int(np.nanargmax(rms))
            worst = done[k]
            worst_params = tuple(
                (p, float(worst[p])) for p in table.parameter_names if p in worst
            )
            worst_id, worst_rms = str(worst["case_id"]), float(rms[k])
        else:
            worst_id, worst_rms, worst_params = "", math.nan, ()
        finite_rms, finite_chat = rms[np.isfinite(rms)], chat[np.isfinite(chat)]
        out.append(
            ControllerSummary(
                controller=name, cases=len(rows), completed=status.count("completed"),
                diverged=status.count("diverged"), errors=status.count("error"),
                converged=converged, worst_case_id=worst_id, worst_rms_error=worst_rms,
                worst_parameters=worst_params,
                median_rms_error=float(np.median(finite_rms)) if len(finite_rms) else math.nan,
                max_chattering=float(np.max(finite_chat)) if len(finite_chat) else math.nan,
            )
        )
    return tuple(out)


def format_summary(summaries: Sequence[ControllerSummary]) -> str:
    """A short text report of :func:`summarize`'s result."""
    lines = []
    for s in summaries:
        lines.append(
            f"{s.controller}: {s.cases} cases, {s.completed} completed, {s.diverged} diverged, "
            f"{s.errors} errors; {s.converged} ({100 * s.converged_share:.0f}%) settle to 1 mm"
        )
        if s.worst_case_id:
            params = ", ".join(f"{k}={v:g}" for k, v in s.worst_parameters) or "paper defaults"
            lines.append(
                f"  worst RMS error {1e3 * s.worst_rms_error:.3f} mm ({s.worst_case_id}: "
                f"{params}); median {1e3 * s.median_rms_error:.3f} mm; max chattering "
                f"{s.max_chattering:.4g} N/s"
            )
    return "\n".join(lines) + "\n"
