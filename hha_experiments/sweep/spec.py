"""What a sweep runs: its parameters, grid and random axes, the spec, its cases and parsing.

The parameters are the plant's (payload, mass scale, disturbance gain, initial state)
and the controller overrides of :data:`hha_ctrl.config.OVERRIDES` (numeric ones), one
registry :data:`PARAMETERS`. A case's controller configuration is
``apply_overrides(default_config(controller), values)``, the helper the command line and
the dashboard use too. Choices (case ids, random draws): see the package docstring.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hha_ctrl.config import (
    CONTROLLER_NAMES,
    OVERRIDES,
    ControllerConfig,
    applies,
    apply_overrides,
    canonical_preset,
    default_config,
)
from hha_experiments.cosim import CosimConfig, PlantSettings
from hha_plant import ArmParams
from hha_plant.validators import ParameterError, is_number
from hha_vocabulary import PAPER_STEP, PAPER_T_END, PLANT_TUNABLES


@dataclass(frozen=True)
class SweepParameter:
    """One parameter a sweep can vary (and a key of a settings file)."""

    name: str
    """Name in specs, on the command line and as the results column."""
    unit: str
    """SI unit of the value."""
    description: str
    """What it sets."""
    controllers: tuple[str, ...] = CONTROLLER_NAMES
    """Controllers it applies to (for the others it is dropped, column left empty)."""
    low: float = -math.inf
    """Smallest value accepted, in ``unit`` (``-inf``: no bound)."""
    high: float = math.inf
    """Largest value accepted, in ``unit`` (``inf``: no bound)."""
    low_open: bool = False
    """True if ``low`` itself is refused (``> low``), False if accepted (``>= low``)."""

    @property
    def range_text(self) -> str:
        """The accepted range, e.g. ``> 0``, ``>= 0`` or ``[0.06, 0.28]``, or ``any``."""
        if math.isfinite(self.low) and math.isfinite(self.high):
            return f"[{self.low:g}, {self.high:g}]"
        if math.isfinite(self.low):
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        return "any"

    def check(self, value: object, owner: str = "settings") -> float:
        """``value`` as a float if it is a finite number in range; ParameterError naming
        the parameter, its range and unit otherwise."""
        ok = is_number(value) and math.isfinite(value)  # type: ignore[arg-type]
        if ok:
            v = float(value)  # type: ignore[arg-type]
            ok = (v > self.low if self.low_open else v >= self.low) and v <= self.high
        if not ok:
            unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
            bound = ""  # no bound: "a finite number m/s"
            if math.isfinite(self.high):
                bound = f" in {self.range_text}"
            elif math.isfinite(self.low):
                bound = f" {self.range_text}"
            raise ParameterError(
                self.name,
                f"{owner}: {self.name} must be a finite number{bound}{unit}, got {value!r}",
            )
        return float(value)  # type: ignore[arg-type]


_STROKES = ArmParams().stroke_ranges

#: The plant's parameters (set on the FMU / the initial state) by name.
PLANT_PARAMETERS: tuple[SweepParameter, ...] = (
    SweepParameter("payload_mass", "kg", "payload at the hand (plant)", low=0.0),
    SweepParameter(
        "mass_scale", "1", "scale on the structural masses (plant)", low=0.0, low_open=True
    ),
    SweepParameter("disturbance_gain", "1", "gain on the eq. (20) disturbance (plant)", low=0.0),
    *(
        SweepParameter(
            f"q{j}_0", "m", f"initial position of joint {j} (its stroke)",
            low=_STROKES[j - 1][0], high=_STROKES[j - 1][1],
        )
        for j in (1, 2, 3)
    ),
    *(SweepParameter(f"dq{j}_0", "m/s", f"initial velocity of joint {j}") for j in (1, 2, 3)),
)

#: Lower bound of the numeric controller overrides: > 0, except phi >= 0.
_OVERRIDE_LOW_OPEN: dict[str, bool] = {"boundary_layer": False}

#: Every parameter a sweep may vary, by name: the plant's, then the controller overrides.
PARAMETERS: dict[str, SweepParameter] = {
    p.name: p
    for p in (
        *PLANT_PARAMETERS,
        *(
            SweepParameter(
                o.name, o.unit, o.description, o.controllers, low=0.0,
                low_open=_OVERRIDE_LOW_OPEN.get(o.name, True),
            )
            for o in OVERRIDES.values()
            if o.numeric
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
        values = tuple(PARAMETERS[self.name].check(v, f"GridAxis {self.name}") for v in self.values)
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
    t_end: float = PAPER_T_END
    """End time of each co-simulation, s (metrics windows: see hha_experiments.metrics)."""
    step: float = PAPER_STEP
    """Communication = controller step, s."""
    base: tuple[tuple[str, float], ...] = ()
    """(name, value) of the base case (a settings file): every case starts from these
    values and the axes vary them; an axis on the same name wins."""
    reading: str = ""
    """The fuzzy preset of Fig. 5(c) for the ``fsmc-eso`` cases, ``READING[/SHAPE]``
    (kept as ``READING/SHAPE``); empty = the default preset."""

    def __post_init__(self) -> None:
        self._check_controllers()
        self._check_axes()
        for name, value in self.base:
            _check_parameter_name("SweepSpec.base", name)
            PARAMETERS[name].check(value, "SweepSpec.base")
        if self.reading:
            try:
                object.__setattr__(self, "reading", canonical_preset(self.reading))
            except ParameterError as exc:
                raise ParameterError("reading", f"SweepSpec.{exc}") from None
        for name, value in (("samples", self.samples), ("seed", self.seed)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"SweepSpec.{name} must be an integer >= 0, got {value!r}")
        if self.random and self.samples < 1:
            raise ValueError("SweepSpec.samples must be >= 1 when there are random parameters")
        if self.samples and not self.random:
            raise ValueError("SweepSpec.samples > 0 needs at least one random parameter")
        CosimConfig(t_end=self.t_end, step=self.step)  # ValueError for a bad t_end / step

    def left_out(self) -> dict[str, tuple[str, ...]]:
        """Per controller of the sweep, the keys of the base case and the axes (and the
        reading) that do not apply to it, so its cases leave them out (only controllers
        with such keys)."""
        keys = ["reading"] if self.reading else []
        keys += [k for k, _ in self.base] + [a.name for a in (*self.grid, *self.random)]
        keys = list(dict.fromkeys(keys))
        out = {}
        for controller in self.controllers:
            dropped = tuple(k for k in keys if not applies_to(k, controller))
            if dropped:
                out[controller] = dropped
        return out

    def _check_controllers(self) -> None:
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

    def _check_axes(self) -> None:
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

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Swept parameters, in :data:`PARAMETERS` order."""
        names = {a.name for a in (*self.grid, *self.random)} | {n for n, _ in self.base}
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
    reading: str = ""
    """The fuzzy reading (``fsmc-eso`` only; empty = the default)."""

    @property
    def values(self) -> dict[str, float]:
        """Parameter name -> value."""
        return dict(self.parameters)


def case_id(
    controller: str, parameters: Mapping[str, float], t_end: float, step: float,
    reading: str = "",
) -> str:
    """The stable id of a case: ``c`` + 16 hex digits of a SHA-256 of its definition
    (the reading only when one is named, so ids of earlier tables stay valid)."""
    definition: dict[str, object] = {
        "controller": controller,
        "parameters": {k: repr(float(v)) for k, v in sorted(parameters.items())},
        "t_end": repr(float(t_end)),
        "step": repr(float(step)),
    }
    if reading:
        definition["reading"] = reading
    canonical = json.dumps(definition, sort_keys=True)
    return "c" + hashlib.sha256(canonical.encode()).hexdigest()[:16]


def expand_cases(spec: SweepSpec) -> tuple[SweepCase, ...]:
    """All cases of ``spec`` (controllers x grid points x samples), duplicates removed."""
    grid_points = list(itertools.product(*(a.values for a in spec.grid)))
    samples = [
        {a.name: a.draw(spec.seed, i) for a in spec.random} for i in range(spec.samples)
    ] or [{}]
    cases: dict[str, SweepCase] = {}
    base = dict(spec.base)
    for controller in spec.controllers:
        reading = spec.reading if controller == "fsmc-eso" else ""
        for point in grid_points:
            for drawn in samples:
                values = base | {a.name: v for a, v in zip(spec.grid, point, strict=True)} | drawn
                applying = {
                    k: v for k, v in values.items() if controller in PARAMETERS[k].controllers
                }
                cid = case_id(controller, applying, spec.t_end, spec.step, reading)
                if cid not in cases:
                    cases[cid] = SweepCase(
                        cid, controller, tuple(sorted(applying.items())), spec.t_end, spec.step,
                        reading,
                    )  # fmt: skip
    return tuple(cases.values())


# --------------------------------------------------------------------------- spec parsing

_SPEC_KEYS = ("controllers", "grid", "random", "samples", "seed", "t_end", "step", "reading")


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
    for key in ("samples", "seed", "t_end", "step", "reading"):
        if key in data:
            kwargs[key] = data[key]
    kwargs["grid"] = tuple(_grid_axis(name, v, source) for name, v in data.get("grid", {}).items())
    kwargs["random"] = tuple(
        _random_axis(name, v, source) for name, v in data.get("random", {}).items()
    )
    return SweepSpec(**kwargs)


def _grid_axis(name: str, value: Any, source: str) -> GridAxis:
    """One ``grid`` entry of a spec document: a list, one value, or {start, stop, num}."""
    if isinstance(value, Mapping):
        extra = sorted(set(value) - {"start", "stop", "num"})
        if extra or len(value) != 3:
            raise ValueError(f"{source}: grid.{name} needs exactly start, stop, num")
        return GridAxis(name, linspace(value["start"], value["stop"], value["num"]))
    if isinstance(value, list | tuple):
        return GridAxis(name, tuple(value))
    return GridAxis(name, (value,))


def _random_axis(name: str, value: Any, source: str) -> RandomAxis:
    """One ``random`` entry of a spec document."""
    if not isinstance(value, Mapping) or "distribution" not in value:
        raise ValueError(f"{source}: random.{name} needs a table with 'distribution'")
    dist = value["distribution"]
    keys = ("mean", "std") if dist == "normal" else ("low", "high")
    if set(value) != {"distribution", *keys}:
        raise ValueError(
            f"{source}: random.{name} ({dist}) needs exactly distribution, {', '.join(keys)}"
        )
    return RandomAxis(name, dist, (value[keys[0]], value[keys[1]]))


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



def applies_to(key: str, controller: str) -> bool:
    """Whether the settings key ``key`` (a parameter name or ``reading``) applies to
    ``controller``; other keys (``controller``, ``t_end``, ``step``) always do."""
    if key == "reading":
        return controller == "fsmc-eso"
    return key not in PARAMETERS or controller in PARAMETERS[key].controllers


def left_out_note(keys: Sequence[str], controller: str, source: str = "settings") -> str:
    """The one line naming the settings ``keys`` left out for ``controller`` because they
    do not apply to it, grouped by the controllers they do apply to, e.g. ``settings:
    reading applies to fsmc-eso only; left out for smc`` ("" for no keys)."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for key in keys:
        owners = ("fsmc-eso",) if key == "reading" else PARAMETERS[key].controllers
        groups.setdefault(tuple(owners), []).append(key)
    if not groups:
        return ""
    parts = [
        f"{', '.join(names)} appl{'ies' if len(names) == 1 else 'y'} to {', '.join(owners)} only"
        for owners, names in groups.items()
    ]
    return f"{source}: {'; '.join(parts)}; left out for {controller}"


def controller_config(
    controller: str, values: Mapping[str, float], reading: str = ""
) -> ControllerConfig:
    """The paper's configuration of ``controller`` with the sweep's ``values`` applied
    (parameters that do not apply to it, and the plant's, are ignored), and the fuzzy
    ``reading`` when one is named (``fsmc-eso`` only)."""
    overrides: dict[str, object] = {k: v for k, v in values.items() if applies(k, controller)}
    if reading:
        overrides["reading"] = reading
    return apply_overrides(paper_config(controller), overrides)


@functools.cache
def paper_config(controller: str) -> ControllerConfig:
    """``default_config(controller)``, made once (a frozen config: shared safely; the
    fuzzy scheduler's takes about a millisecond to build, which every case would pay)."""
    return default_config(controller)


def scenario_config(
    values: Mapping[str, float], t_end: float, step: float, record: bool = True
) -> CosimConfig:
    """The :class:`hha_experiments.cosim.CosimConfig` of the plant parameters and
    initial state in ``values`` (others ignored; missing ones keep their defaults)."""
    v = values
    defaults = CosimConfig()
    q0 = tuple(v.get(f"q{j}_0", defaults.initial_position[j - 1]) for j in (1, 2, 3))
    dq0 = tuple(v.get(f"dq{j}_0", defaults.initial_velocity[j - 1]) for j in (1, 2, 3))
    plant = PlantSettings(
        **{k: v[k] for k in PLANT_TUNABLES if k in v}
    )
    return CosimConfig(
        t_end=t_end, step=step, initial_position=q0, initial_velocity=dq0,  # type: ignore[arg-type]
        plant=plant, record=record,
    )  # fmt: skip


def cosim_config(case: SweepCase) -> CosimConfig:
    """The :class:`hha_experiments.cosim.CosimConfig` of ``case``."""
    return scenario_config(case.values, case.t_end, case.step)
