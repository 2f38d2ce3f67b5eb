"""The checks every validated config of the project uses, with the field that failed.

Every frozen config (plant parameters, controller gains, co-simulation scenario,
dashboard settings, FMU start values) validates its fields through these functions, so
one rule has one wording and a caller can tell *which* field was refused from
:attr:`ParameterError.field` instead of parsing the message (the FMU slave does so to
name the FMI variable). Standard library only: the FMU carries this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class ParameterError(ValueError):
    """A refused value; ``field`` names it (e.g. ``"payload_mass"``, ``"surface_gain"``)."""

    def __init__(self, field: str, message: str) -> None:
        """field: the refused field's name; message: the one-line explanation."""
        super().__init__(message)
        self.field = field


def is_number(value: object) -> bool:
    """True for an int or float that is not a bool (its finiteness is not checked)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def finite_number(
    owner: str,
    field: str,
    value: object,
    *,
    above: float | None = None,
    at_least: float | None = None,
    unit: str = "",
) -> float:
    """``value`` as a float if it is a finite number (and ``> above`` / ``>= at_least``).

    Raises :class:`ParameterError` with ``field`` and the message
    ``"{owner}.{field} must be a finite number[ > above| >= at_least][ unit], got ..."``.
    ``bool`` passes as a number here (``True`` is 1), as in the checks it replaces.
    """
    ok = isinstance(value, int | float) and math.isfinite(value)
    bound = ""
    if above is not None:
        ok = ok and value > above  # type: ignore[operator]
        bound = f" > {above:g}"
    elif at_least is not None:
        ok = ok and value >= at_least  # type: ignore[operator]
        bound = f" >= {at_least:g}"
    if not ok:
        suffix = f" {unit}" if unit else ""
        raise ParameterError(
            field, f"{owner}.{field} must be a finite number{bound}{suffix}, got {value!r}"
        )
    return float(value)  # type: ignore[arg-type]


def vector3(
    owner: str,
    field: str,
    value: Sequence[object],
    *,
    positive: bool = False,
    unit: str = "",
) -> tuple[float, float, float]:
    """``value`` as 3 floats if it holds 3 finite numbers (all ``> 0`` with ``positive``).

    Raises :class:`ParameterError` naming ``field`` (and the joint for a bad entry).
    """
    if len(value) != 3:
        raise ParameterError(
            field, f"{owner}.{field} must have 3 entries (one per joint), got {value!r}"
        )
    for joint, v in enumerate(value, start=1):
        good = isinstance(v, int | float) and math.isfinite(v) and (not positive or v > 0)
        if not good:
            bound = " > 0" if positive else ""
            suffix = f" {unit}" if unit else ""
            raise ParameterError(
                field,
                f"{owner}.{field}[{joint - 1}] (joint {joint}) must be a finite number{bound}"
                f"{suffix}, got {v!r}",
            )
    return (float(value[0]), float(value[1]), float(value[2]))  # type: ignore[arg-type]


def integer(owner: str, field: str, value: object, *, at_least: int = 0) -> int:
    """``value`` if it is an int (not a bool) ``>= at_least``; else :class:`ParameterError`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < at_least:
        raise ParameterError(
            field, f"{owner}.{field} must be an integer >= {at_least}, got {value!r}"
        )
    return value


def one_of(owner: str, field: str, value: object, allowed: Sequence[object]) -> None:
    """Raise :class:`ParameterError` unless ``value`` is in ``allowed``."""
    if value not in allowed:
        raise ParameterError(
            field, f"{owner}.{field} must be one of {tuple(allowed)}, got {value!r}"
        )


def outside_stroke(
    q: Sequence[float], ranges: Sequence[tuple[float, float]]
) -> int | None:
    """THE stroke rule: index (0, 1, 2) of the first joint with ``q_i`` (m) outside its
    closed range ``[lo, hi]`` (m) or not a number, or None if all are inside.

    Callers word the message for their context (a pose outside the stroke, a state that
    left it during a run, an FMU start value); the rule itself lives only here.
    """
    for joint, (value, (lo, hi)) in enumerate(zip(q, ranges, strict=True)):
        if not (lo <= value <= hi):
            return joint
    return None
