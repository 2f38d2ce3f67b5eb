"""One controller model: :class:`ControllerConfig`, the paper's defaults, and NAME=VALUE overrides.

A controller is the sliding surface K, the reaching gain k, a switching gain that is
either fixed (:class:`FixedGain`, Lambda) or scheduled by the fuzzy system
(:class:`hha_ctrl.fuzzy.FuzzySchedulerConfig`), and optionally the ESO
(:class:`hha_ctrl.eso.EsoConfig`). The paper's three controllers are three values of
this one type; the name is derived from what is in it, never from a class:

============  ==================  ===========
name          switching           observer
============  ==================  ===========
``smc``       FixedGain           None
``smc-eso``   FixedGain           EsoConfig
``fsmc-eso``  fuzzy scheduler     EsoConfig
============  ==================  ===========

A fuzzy switching gain without the observer is refused (the paper has no such
controller; allowing it would need a fourth name and its own defaults).

:func:`apply_overrides` is the one place where a ``{"NAME": value}`` mapping (the command
line, the sweeps, the dashboard, a settings file) changes a configuration. The names are
:data:`OVERRIDES` (``hha sweep params`` lists them with the plant's).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from hha_ctrl.eso import DISCRETIZATIONS, EsoConfig
from hha_ctrl.fuzzy import (
    DEFAULT_READING,
    DEFAULT_SHAPE,
    SHAPES,
    FuzzySchedulerConfig,
    OutputVariable,
    parse_preset,
    reading_names,
    reading_output,
)
from hha_plant import Vector3
from hha_plant.validators import ParameterError, finite_number, one_of, vector3
from hha_vocabulary import CONTROLLER_NAMES


@dataclass(frozen=True)
class FixedGain:
    """A constant switching gain Lambda (SMC and SMC-ESO)."""

    switching_gain: Vector3
    """Lambda per joint, m/s^2 (> 0)."""

    def __post_init__(self) -> None:
        vector3("FixedGain", "switching_gain", self.switching_gain, positive=True, unit="m/s^2")


Switching = FixedGain | FuzzySchedulerConfig


@dataclass(frozen=True)
class ControllerConfig:
    """Gains of one sliding-mode controller; defaults: the paper's SMC (Section 4)."""

    surface_gain: Vector3 = (30.0, 30.0, 30.0)
    """K, sliding-surface slope per joint, 1/s (> 0)."""
    reaching_gain: Vector3 = (5.0, 5.0, 5.0)
    """k, exponential reaching gain per joint, 1/s (> 0)."""
    switching: Switching = field(default_factory=lambda: FixedGain((16.0, 21.0, 18.0)))
    """Lambda: fixed (m/s^2) or the fuzzy scheduler's lambda_i(e_i, e_i')."""
    observer: EsoConfig | None = None
    """The ESO (gains 1/s, 1/s^2, 1/s^3 and discretization), or None (plain SMC)."""
    boundary_layer: float = 0.0
    """phi, m/s: 0 = sgn(S) as in the paper, > 0 = sat(S / phi)."""

    def __post_init__(self) -> None:
        owner = "ControllerConfig"
        vector3(owner, "surface_gain", self.surface_gain, positive=True, unit="1/s")
        vector3(owner, "reaching_gain", self.reaching_gain, positive=True, unit="1/s")
        finite_number(owner, "boundary_layer", self.boundary_layer, at_least=0.0, unit="m/s")
        if not isinstance(self.switching, FixedGain | FuzzySchedulerConfig):
            raise ParameterError(
                "switching",
                f"{owner}.switching must be a FixedGain or a FuzzySchedulerConfig, "
                f"got {self.switching!r}",
            )
        if self.observer is not None and not isinstance(self.observer, EsoConfig):
            raise ParameterError(
                "observer", f"{owner}.observer must be an EsoConfig or None, got {self.observer!r}"
            )
        if self.fuzzy is not None and self.observer is None:
            raise ParameterError(
                "observer",
                f"{owner}: a fuzzy switching gain needs the observer (the paper's FSMC-ESO); "
                "give observer=EsoConfig()",
            )

    @property
    def name(self) -> str:
        """``smc``, ``smc-eso`` or ``fsmc-eso`` (from the switching and the observer)."""
        if self.observer is None:
            return "smc"
        return "fsmc-eso" if self.fuzzy is not None else "smc-eso"

    @property
    def fixed_gain(self) -> Vector3 | None:
        """Lambda, m/s^2, when it is fixed; None with the fuzzy scheduler."""
        return self.switching.switching_gain if isinstance(self.switching, FixedGain) else None

    @property
    def fuzzy(self) -> FuzzySchedulerConfig | None:
        """The fuzzy scheduler's configuration, or None for a fixed Lambda."""
        return self.switching if isinstance(self.switching, FuzzySchedulerConfig) else None


def default_config(name: str) -> ControllerConfig:
    """The paper's configuration (Section 4) of ``name`` in :data:`CONTROLLER_NAMES`."""
    if name == "smc":
        return ControllerConfig()
    if name == "smc-eso":
        return ControllerConfig(switching=FixedGain((3.0, 7.0, 4.0)), observer=EsoConfig())
    if name == "fsmc-eso":
        return ControllerConfig(switching=FuzzySchedulerConfig(), observer=EsoConfig())
    raise ParameterError(
        "controller", f"unknown controller {name!r}; choose one of {CONTROLLER_NAMES}"
    )


# --------------------------------------------------------------------------- overrides


@dataclass(frozen=True)
class Override:
    """One name :func:`apply_overrides` accepts."""

    name: str
    """The name (``K``, ``K2``, ``eso_bandwidth``, ``fuzzy_scale``, ...)."""
    unit: str
    """SI unit of the value."""
    description: str
    """What it sets."""
    controllers: tuple[str, ...]
    """Controllers it applies to (any other raises)."""
    group: str = ""
    """For a per-joint vector: the group (``K``, ``Lambda``, ``k``, ``eso_bandwidth``)."""
    joint: int | None = None
    """For a per-joint vector: the joint index 0..2, or None for all three."""
    numeric: bool = True
    """False for a text value (``eso_discretization``)."""


def _surface(c: ControllerConfig, v: Vector3) -> ControllerConfig:
    return dataclasses.replace(c, surface_gain=v)


def _reaching(c: ControllerConfig, v: Vector3) -> ControllerConfig:
    return dataclasses.replace(c, reaching_gain=v)


def _lambda(c: ControllerConfig, v: Vector3) -> ControllerConfig:
    return dataclasses.replace(c, switching=FixedGain(v))


def _bandwidth(c: ControllerConfig, v: Vector3) -> ControllerConfig:
    observer = c.observer
    assert observer is not None
    return dataclasses.replace(c, observer=EsoConfig.from_eso_bandwidth(v, observer.discretization))


def _bandwidth_base(c: ControllerConfig) -> Vector3:
    base = c.observer.eso_bandwidth  # type: ignore[union-attr]
    if any(w is None for w in base):
        raise ParameterError(
            "eso_bandwidth", "the observer gains are not in bandwidth form (3 w0, 3 w0^2, w0^3)"
        )
    return base  # type: ignore[return-value]


#: Per-joint groups: (current vector of a config, setter of the whole vector).
_GROUPS: dict[str, tuple[Callable[[ControllerConfig], Vector3],
                         Callable[[ControllerConfig, Vector3], ControllerConfig]]] = {
    "K": (lambda c: c.surface_gain, _surface),
    "Lambda": (lambda c: c.fixed_gain, _lambda),  # type: ignore[arg-type, return-value]
    "k": (lambda c: c.reaching_gain, _reaching),
    "eso_bandwidth": (_bandwidth_base, _bandwidth),
}  # fmt: skip


def _set_discretization(c: ControllerConfig, value: object) -> ControllerConfig:
    one_of("ControllerConfig.observer", "discretization", value, DISCRETIZATIONS)
    return dataclasses.replace(
        c, observer=dataclasses.replace(c.observer, discretization=value)  # type: ignore[arg-type]
    )


def _set_fuzzy_scale(c: ControllerConfig, value: object) -> ControllerConfig:
    s = finite_number("overrides", "fuzzy_scale", value, above=0.0)
    scheduler = c.fuzzy
    assert scheduler is not None
    out = scheduler.output
    lo, hi, n = out.universe
    scaled = OutputVariable(
        universe=(lo * s, hi * s, n),
        sets=tuple((a * s, b * s, c3 * s) for a, b, c3 in out.sets),
        labels=out.labels,
    )
    return dataclasses.replace(c, switching=dataclasses.replace(scheduler, output=scaled))


#: The fuzzy presets of Fig. 5(c) as ``READING/SHAPE`` (hha_ctrl.fuzzy.READINGS x SHAPES).
def preset_names() -> tuple[str, ...]:
    """Every fuzzy preset ``READING/SHAPE`` (the ``reading`` override's canonical values)."""
    return tuple(f"{r}/{s}" for r in reading_names() for s in SHAPES)


#: The default preset (``hha_ctrl.fuzzy.DEFAULT_READING`` / ``DEFAULT_SHAPE``).
DEFAULT_PRESET = f"{DEFAULT_READING}/{DEFAULT_SHAPE}"


def canonical_preset(value: object) -> str:
    """``READING`` or ``READING/SHAPE`` (``hha_ctrl.fuzzy.parse_preset``) as
    ``READING/SHAPE``; ParameterError (field ``reading``) naming the allowed values."""
    if not isinstance(value, str):
        raise ParameterError("reading", f"reading must be a text READING[/SHAPE], got {value!r}")
    try:
        reading, shape = parse_preset(value)
    except ValueError as exc:
        raise ParameterError("reading", f"reading: {exc}") from None
    return f"{reading}/{shape}"


def _set_reading(c: ControllerConfig, value: object) -> ControllerConfig:
    scheduler = c.fuzzy
    assert scheduler is not None
    output = reading_output(*parse_preset(canonical_preset(value)))
    return dataclasses.replace(c, switching=dataclasses.replace(scheduler, output=output))


def _set_boundary_layer(c: ControllerConfig, value: object) -> ControllerConfig:
    return dataclasses.replace(c, boundary_layer=value)  # type: ignore[arg-type]


#: Setters of the overrides that are not per-joint vectors.
_SCALARS: dict[str, Callable[[ControllerConfig, object], ControllerConfig]] = {
    "eso_discretization": _set_discretization,
    "reading": _set_reading,
    "fuzzy_scale": _set_fuzzy_scale,
    "boundary_layer": _set_boundary_layer,
}

_ALL = CONTROLLER_NAMES
_ESO = ("smc-eso", "fsmc-eso")
_FIXED = ("smc", "smc-eso")


def joint_overrides(
    group: str, unit: str, what: str, controllers: tuple[str, ...]
) -> tuple[Override, ...]:
    """The four names of a per-joint gain: ``group`` (all three joints) and ``group1`` ..
    ``group3``, each with ``unit`` and the description ``what``, for ``controllers``."""
    return (
        Override(group, unit, f"{what}, all three joints", controllers, group, None),
        *(
            Override(f"{group}{j}", unit, f"{what}, joint {j}", controllers, group, j - 1)
            for j in (1, 2, 3)
        ),
    )


#: Every name :func:`apply_overrides` accepts.
OVERRIDES: dict[str, Override] = {
    o.name: o
    for o in (
        *joint_overrides("K", "1/s", "sliding-surface slope K", _ALL),
        *joint_overrides("Lambda", "m/s^2", "fixed switching gain Lambda", _FIXED),
        *joint_overrides("k", "1/s", "exponential reaching gain k", _ALL),
        Override(
            "eso_discretization", "", "ESO discretization (euler or zoh)", _ESO, numeric=False
        ),
        *joint_overrides("eso_bandwidth", "rad/s", "ESO bandwidth w0 (Gao's form)", _ESO),
        Override(
            "reading", "", "fuzzy preset of Fig. 5(c): READING or READING/SHAPE (hha_ctrl.fuzzy)",
            ("fsmc-eso",), numeric=False,
        ),
        Override(
            "fuzzy_scale", "1", "factor on the fuzzy scheduler's output sets and universe",
            ("fsmc-eso",),
        ),
        Override("boundary_layer", "m/s", "boundary layer phi (0 = sgn as in the paper)", _ALL),
    )
}  # fmt: skip


def applies(name: str, controller: str) -> bool:
    """True if the override ``name`` applies to the controller named ``controller``."""
    return name in OVERRIDES and controller in OVERRIDES[name].controllers


def _checked(config: ControllerConfig, overrides: Mapping[str, object]) -> dict[str, object]:
    """The overrides with numeric values as floats; ParameterError for a bad name."""
    out: dict[str, object] = {}
    for name, value in overrides.items():
        spec = OVERRIDES.get(name)
        if spec is None:
            raise ParameterError(
                name, f"unknown parameter {name!r}; allowed: {', '.join(OVERRIDES)}"
            )
        if config.name not in spec.controllers:
            raise ParameterError(
                name,
                f"{name} does not apply to the {config.name} controller "
                f"(only to {', '.join(spec.controllers)})",
            )
        out[name] = finite_number("overrides", name, value) if spec.numeric else value
    return out


def _apply_group(
    config: ControllerConfig, group: str, values: Mapping[str, object]
) -> ControllerConfig:
    """One per-joint group at once: its common value first, then the joint values."""
    current, setter = _GROUPS[group]
    vector = [float(x) for x in current(config)]
    if group in values:
        vector = [float(values[group])] * 3  # type: ignore[arg-type]
    for j in range(3):
        if f"{group}{j + 1}" in values:
            vector[j] = float(values[f"{group}{j + 1}"])  # type: ignore[arg-type]
    return setter(config, (vector[0], vector[1], vector[2]))


def apply_overrides(config: ControllerConfig, overrides: Mapping[str, object]) -> ControllerConfig:
    """``config`` with ``{"NAME": value}`` applied (names of :data:`OVERRIDES`).

    A per-joint group (``K``/``K1..K3``, ``Lambda``, ``k``, ``eso_bandwidth``) is applied
    at once, the common value before the joint values; ``eso_discretization`` before the
    bandwidths; ``reading`` (a preset ``READING[/SHAPE]`` of
    :func:`hha_ctrl.fuzzy.parse_preset`) before ``fuzzy_scale``, which scales the reading's
    sets. The result is validated like any :class:`ControllerConfig`. Raises
    :class:`ParameterError` (``field`` = the name) for an unknown name, a name that does
    not apply to ``config.name`` (e.g. ``Lambda`` for ``fsmc-eso``), or a refused value.
    """
    values = _checked(config, overrides)
    steps: list[tuple[str, Callable[[ControllerConfig], ControllerConfig]]] = []
    if "eso_discretization" in values:
        steps.append(("eso_discretization",
                      lambda c: _set_discretization(c, values["eso_discretization"])))  # fmt: skip
    for group in _GROUPS:
        names = [n for n in values if OVERRIDES[n].group == group]
        if names:
            steps.append((names[0], lambda c, g=group: _apply_group(c, g, values)))
    for name in ("reading", "fuzzy_scale", "boundary_layer"):
        if name in values:
            steps.append((name, lambda c, n=name: _SCALARS[n](c, values[n])))
    for name, step in steps:
        try:
            config = step(config)
        except ParameterError as exc:
            text = str(exc)  # prefixed with the name once (canonical_preset's already is)
            prefix = f"{name}: "
            raise ParameterError(name, text if text.startswith(prefix) else prefix + text) from exc
    return config
