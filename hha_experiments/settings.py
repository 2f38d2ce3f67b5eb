"""One settings file (TOML) for ``hha simulate``, ``hha sweep run`` and the dashboard.

Its keys are the sweep parameter names (:data:`hha_experiments.sweep.spec.PARAMETERS`,
listed with unit and range by ``hha sweep params``) plus ``controller``, ``reading``,
``t_end`` and ``step``. It is a thin layer over the one override helper: the controller
comes from :func:`hha_experiments.sweep.spec.controller_config` (that is,
:func:`hha_ctrl.config.apply_overrides` on the paper's configuration), the plant and the
initial state from :func:`hha_experiments.sweep.spec.scenario_config`, exactly as a
sweep case. Every error is a :class:`hha_plant.validators.ParameterError` whose
``field`` is the key and whose one-line message names the allowed values or range.

Each knob has one name. An old spelling of a knob (:data:`RENAMED_KEYS`: the ESO bandwidth
was ``observer_bandwidth`` in the dashboard's code and ``bandwidths`` in ``EsoConfig``) is
refused, with a line naming the one name (``eso_bandwidth1``), not accepted: every settings
file this project wrote already used ``eso_bandwidth1..3``, and a second accepted name would
be the second name again. ``hha simulate/analyze --eso-bandwidths`` is refused the same way.

Example::

    controller = "fsmc-eso"
    reading = "split-m2/equal"
    t_end = 4.0
    step = 0.001
    payload_mass = 0.5
    K1 = 25.0
    boundary_layer = 0.01
"""

from __future__ import annotations

import dataclasses
import math
import shlex
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from hha_ctrl.config import CONTROLLER_NAMES, ControllerConfig, canonical_preset
from hha_experiments.cosim import CosimConfig
from hha_experiments.sweep.spec import (
    PARAMETERS,
    applies_to,
    controller_config,
    left_out_note,
    scenario_config,
)
from hha_plant.validators import ParameterError, is_number
from hha_vocabulary import PAPER_STEP, PAPER_T_END

#: Keys that are not sweep parameters.
RUN_KEYS: tuple[str, ...] = ("controller", "reading", "t_end", "step")
#: Every key a settings file may hold, in the order files are written.
SETTINGS_KEYS: tuple[str, ...] = (*RUN_KEYS, *PARAMETERS)


@dataclass(frozen=True)
class RunSettings:
    """One run: controller, fuzzy reading, duration, step and parameter values."""

    controller: str = "fsmc-eso"
    """Controller name (``smc``, ``smc-eso``, ``fsmc-eso``)."""
    reading: str = ""
    """Fuzzy preset of Fig. 5(c), ``READING[/SHAPE]`` (``fsmc-eso`` only; kept as
    ``READING/SHAPE``); empty = the default (``hha_ctrl.fuzzy.DEFAULT_READING``/``SHAPE``)."""
    t_end: float = PAPER_T_END
    """End time, s (> 0, a multiple of ``step``)."""
    step: float = PAPER_STEP
    """Communication = controller step, s (> 0)."""
    values: tuple[tuple[str, float], ...] = ()
    """(name, value) of the parameters set, in :data:`PARAMETERS` order; others keep the
    paper's values."""
    left_out: tuple[tuple[str, object], ...] = ()
    """(key, value) a settings file gave that do not apply to ``controller`` and were
    left out (see :meth:`left_out_note`; a later ``--set controller=...`` may take them
    back); not part of :meth:`mapping`."""

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLER_NAMES:
            raise ParameterError(
                "controller",
                f"settings: controller must be one of {', '.join(CONTROLLER_NAMES)}, "
                f"got {self.controller!r}",
            )
        if self.reading:
            try:
                object.__setattr__(self, "reading", canonical_preset(self.reading))
            except ParameterError as exc:
                raise ParameterError("reading", f"settings: {exc}") from None
        if self.reading and self.controller != "fsmc-eso":
            raise ParameterError(
                "reading", f"settings: reading applies to fsmc-eso only, not {self.controller}"
            )
        for key in ("t_end", "step"):
            v = getattr(self, key)
            if not (is_number(v) and math.isfinite(v) and v > 0):
                raise ParameterError(
                    key, f"settings: {key} must be a finite number > 0 s, got {v!r}"
                )
        for name, value in self.values:
            if name not in PARAMETERS:
                raise ParameterError(name, _unknown(name))
            PARAMETERS[name].check(value)
        self.cosim_config()  # t_end a multiple of step
        self.controller_config()  # names that do not apply, refused gains

    def left_out_note(self, source: str = "settings") -> str:
        """One line naming the keys left out for this controller, e.g. ``settings:
        reading applies to fsmc-eso only; left out for smc`` ("" when none were)."""
        return left_out_note([k for k, _ in self.left_out], self.controller, source)

    @property
    def parameters(self) -> dict[str, float]:
        """Parameter name -> value."""
        return dict(self.values)

    def controller_config(self) -> ControllerConfig:
        """The controller's configuration (the paper's with the values applied)."""
        values = self.parameters
        for name in values:
            if self.controller not in PARAMETERS[name].controllers:
                raise ParameterError(
                    name,
                    f"settings: {name} does not apply to the {self.controller} controller "
                    f"(only to {', '.join(PARAMETERS[name].controllers)})",
                )
        return controller_config(self.controller, values, self.reading)

    def cosim_config(self, t_end: float | None = None, record: bool = True) -> CosimConfig:
        """The co-simulation's scenario (``t_end`` overrides the settings' end time)."""
        return scenario_config(
            self.parameters, self.t_end if t_end is None else t_end, self.step, record
        )

    def mapping(self) -> dict[str, object]:
        """The settings as ``{key: value}`` (the reading only when one is named)."""
        out: dict[str, object] = {"controller": self.controller}
        if self.reading:
            out["reading"] = self.reading
        out.update(t_end=float(self.t_end), step=float(self.step))
        out.update(self.values)
        return out

    def to_toml(self) -> str:
        """The settings file's text (floats as ``repr``: they read back exactly)."""
        lines = []
        for key, value in self.mapping().items():
            text = f'"{value}"' if isinstance(value, str) else repr(float(value))  # type: ignore[arg-type]
            lines.append(f"{key} = {text}")
        return "\n".join(lines) + "\n"

    def command_line(self, settings_file: str | None = None) -> str:
        """The equivalent ``hha simulate ...`` (with ``--set`` for every value, or the file)."""
        words = ["hha", "simulate"]
        if settings_file is not None:
            return shlex.join([*words, "--settings", settings_file])
        for key, value in self.mapping().items():
            text = value if isinstance(value, str) else repr(float(value))  # type: ignore[arg-type]
            words += ["--set", f"{key}={text}"]
        return shlex.join(words)

    def replace(self, changes: Mapping[str, object]) -> RunSettings:
        """These settings with ``changes`` (settings keys) applied, validated."""
        return settings_from_mapping({**self.mapping(), **changes})


#: Old spellings of a knob (a per-joint name takes the joint's digit along), refused with
#: the one name: the ESO bandwidth is ``eso_bandwidth`` (``eso_bandwidth1..3``) everywhere.
RENAMED_KEYS: dict[str, str] = {
    "observer_bandwidth": "eso_bandwidth", "bandwidths": "eso_bandwidth",
    "eso_bandwidths": "eso_bandwidth",
}  # fmt: skip


def _unknown(key: str) -> str:
    stem, joint = key.rstrip("123"), key[len(key.rstrip("123")):]
    if stem in RENAMED_KEYS and len(joint) <= 1:
        return f"settings: {key!r} is now called {RENAMED_KEYS[stem] + joint!r}"
    return (
        f"settings: unknown key {key!r}; allowed: {', '.join(RUN_KEYS)} and the parameters "
        "of `hha sweep params`"
    )


def _text(key: str, value: object) -> str:
    if not isinstance(value, str):
        raise ParameterError(key, f"settings: {key} must be a text value, got {value!r}")
    return value


def settings_from_mapping(
    data: Mapping[str, object], source: str = "settings", fit: bool = False
) -> RunSettings:
    """:class:`RunSettings` from ``{key: value}`` (a parsed TOML file or ``--set`` pairs).

    Unknown keys, wrong types and out-of-range values raise ParameterError naming the key.
    ``fit`` (a settings file): keys that do not apply to the file's controller are left
    out and named in :attr:`RunSettings.left_out`, instead of being refused.
    """
    if fit:
        return _fitted(data, source)
    try:
        return _settings(data)
    except ParameterError as exc:
        if source == "settings":
            raise
        raise ParameterError(exc.field, f"{source}: {exc}") from exc


def _settings(data: Mapping[str, object]) -> RunSettings:
    """:func:`settings_from_mapping` without the source's name in the errors."""
    kwargs: dict[str, object] = {}
    values: dict[str, float] = {}
    for key, value in data.items():
        if key in ("controller", "reading"):
            kwargs[key] = _text(key, value)
        elif key in ("t_end", "step"):
            kwargs[key] = value
        elif key in PARAMETERS:
            values[key] = PARAMETERS[key].check(value)
        else:
            raise ParameterError(key, _unknown(key))
    kwargs["values"] = tuple((n, values[n]) for n in PARAMETERS if n in values)
    return RunSettings(**kwargs)  # type: ignore[arg-type]


def _fitted(data: Mapping[str, object], source: str) -> RunSettings:
    """:func:`settings_from_mapping` of a file: keys for other controllers left out."""
    data, dropped = fit_to_controller(data, str(data.get("controller", "fsmc-eso")))
    settings = settings_from_mapping(data, source)
    for key, value in dropped:  # left out, but still checked
        if key == "reading":
            settings_from_mapping({"reading": value}, source)
        else:
            PARAMETERS[key].check(value)
    return dataclasses.replace(settings, left_out=dropped) if dropped else settings


def fit_to_controller(
    data: Mapping[str, object], controller: str, keep: Iterable[str] = ()
) -> tuple[dict[str, object], tuple[tuple[str, object], ...]]:
    """The one rule for settings that do not apply to the chosen controller: ``data``
    without the keys that do not apply to ``controller`` (except those in ``keep``, which
    the user typed for this run and are refused later if they do not apply), and the
    (key, value) pairs left out, in order. ``hha simulate``, ``hha sweep run`` and the
    dashboard's load use it (through :func:`load_settings`, :func:`parse_settings` and
    :func:`merged_settings`)."""
    keep = set(keep)
    dropped = tuple(
        (k, v) for k, v in data.items() if k not in keep and not applies_to(k, controller)
    )
    names = {k for k, _ in dropped}
    return {k: v for k, v in data.items() if k not in names}, dropped


def load_settings(path: Path | str) -> RunSettings:
    """Read a settings file (TOML). OSError/ParameterError name the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(
            "settings", f"cannot read settings file {path}: {exc.strerror}"
        ) from exc
    except UnicodeDecodeError as exc:
        raise ParameterError("settings", f"settings file {path} is not UTF-8 text") from exc
    return parse_settings(text, str(path))


def parse_settings(text: str, source: str = "settings") -> RunSettings:
    """Parse a settings file's text (TOML)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("settings", f"{source}: not a valid TOML file ({exc})") from exc
    return settings_from_mapping(data, source, fit=True)


def parse_set_option(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of ``--set`` -> (name, value): text for ``controller``/``reading``,
    a float for the others."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError("set", f"--set {text!r}: expected NAME=VALUE")
    if name in ("controller", "reading"):
        return name, raw.strip()
    if name not in SETTINGS_KEYS:
        raise ParameterError(name, _unknown(name))
    try:
        return name, float(raw)
    except ValueError:
        raise ParameterError(name, f"--set {name}: expected a number, got {raw!r}") from None


def merged_settings(
    base: RunSettings | None, pairs: Iterable[tuple[str, object]]
) -> RunSettings:
    """``base`` (default: the paper's FSMC-ESO run) with the ``--set`` pairs applied.

    Keys of ``base`` that do not apply to the resulting controller are left out (and
    named in ``left_out``, with those the file itself left out); a pair that does not
    apply is refused."""
    data = {**dict(base.left_out), **base.mapping()} if base is not None else {}
    given = dict(pairs)
    controller = str(given.get("controller", data.get("controller", "fsmc-eso")))
    data, dropped = fit_to_controller(data, controller, keep=given)
    settings = settings_from_mapping({**data, **given})
    return dataclasses.replace(settings, left_out=dropped) if dropped else settings

