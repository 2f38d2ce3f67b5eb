"""The shared checks of every validated config (``hha_plant/validators.py``): what each one
accepts, where its bounds lie, the exact one-line message and the field it names. The
expected messages are typed here from the module's documented wording."""

from __future__ import annotations

import math
import re

import pytest

from hha_plant.validators import (
    ParameterError,
    finite_number,
    integer,
    is_number,
    one_of,
    outside_stroke,
    vector3,
)


def _refused(field: str, message: str):
    """Context manager: a ParameterError naming ``field`` with exactly ``message``."""
    return pytest.raises(ParameterError, match="^" + re.escape(message) + "$")


def _check_field(info: pytest.ExceptionInfo, field: str) -> None:
    assert info.value.field == field
    assert isinstance(info.value, ValueError)


def test_parameter_error_keeps_field_and_message() -> None:
    err = ParameterError("payload_mass", "one line")
    assert err.field == "payload_mass"
    assert str(err) == "one line"
    assert err.args == ("one line",)


def test_is_number_accepts_ints_and_floats_only() -> None:
    for yes in (0, 3, -2.5, math.nan, math.inf):
        assert is_number(yes) is True, yes
    for no in (True, False, "1", None, 1j, [1.0]):
        assert is_number(no) is False, no


def test_finite_number_returns_a_float() -> None:
    got = finite_number("Owner", "x", 3)
    assert got == 3.0 and type(got) is float
    assert finite_number("Owner", "x", -2.5) == -2.5
    assert finite_number("Owner", "x", True) == 1.0  # a bool passes, as documented


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "1.0", None])
def test_finite_number_refuses_what_is_not_a_finite_number(value: object) -> None:
    with _refused("x", f"Owner.x must be a finite number, got {value!r}") as info:
        finite_number("Owner", "x", value)
    _check_field(info, "x")


def test_finite_number_bounds_and_their_wording() -> None:
    assert finite_number("Owner", "x", 0.5001, above=0.5) == 0.5001
    with _refused("x", "Owner.x must be a finite number > 0.5 kg, got 0.5") as info:
        finite_number("Owner", "x", 0.5, above=0.5, unit="kg")
    _check_field(info, "x")
    with _refused("x", "Owner.x must be a finite number > 0, got nan"):
        finite_number("Owner", "x", math.nan, above=0.0)
    assert finite_number("Owner", "y", 0.0, at_least=0.0) == 0.0  # the bound is included
    with _refused("y", "Owner.y must be a finite number >= 0 m/s, got -1e-09") as info:
        finite_number("Owner", "y", -1e-9, at_least=0.0, unit="m/s")
    _check_field(info, "y")
    with _refused("y", "Owner.y must be a finite number >= 2, got inf"):
        finite_number("Owner", "y", math.inf, at_least=2.0)
    # above wins over at_least when both are given
    with _refused("z", "Owner.z must be a finite number > 1, got 1"):
        finite_number("Owner", "z", 1, above=1.0, at_least=1.0)


def test_vector3_returns_three_floats() -> None:
    got = vector3("Owner", "gain", [1, 2.5, -3])
    assert got == (1.0, 2.5, -3.0)
    assert all(type(v) is float for v in got)
    assert vector3("Owner", "gain", (0.0, -1.0, 0.0)) == (0.0, -1.0, 0.0)  # not positive
    assert vector3("Owner", "gain", (1e-9, 2.0, 3.0), positive=True) == (1e-9, 2.0, 3.0)


@pytest.mark.parametrize("value", [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), ()])
def test_vector3_needs_three_entries(value: tuple) -> None:
    with _refused("gain", f"Owner.gain must have 3 entries (one per joint), got {value!r}") as info:
        vector3("Owner", "gain", value)
    _check_field(info, "gain")


def test_vector3_names_the_bad_joint() -> None:
    with _refused("gain", "Owner.gain[1] (joint 2) must be a finite number 1/s, got nan") as info:
        vector3("Owner", "gain", (1.0, math.nan, 3.0), unit="1/s")
    _check_field(info, "gain")
    with _refused("gain", "Owner.gain[0] (joint 1) must be a finite number, got '1'"):
        vector3("Owner", "gain", ("1", 2.0, 3.0))
    with _refused("gain", "Owner.gain[2] (joint 3) must be a finite number > 0 m, got 0.0"):
        vector3("Owner", "gain", (1.0, 2.0, 0.0), positive=True, unit="m")
    with _refused("gain", "Owner.gain[2] (joint 3) must be a finite number > 0, got -0.5"):
        vector3("Owner", "gain", (1.0, 2.0, -0.5), positive=True)
    with _refused("gain", "Owner.gain[0] (joint 1) must be a finite number > 0, got inf"):
        vector3("Owner", "gain", (math.inf, 2.0, 3.0), positive=True)


def test_integer_bounds_and_types() -> None:
    assert integer("Owner", "n", 1, at_least=1) == 1  # the bound is included
    assert integer("Owner", "n", 0) == 0  # default bound 0
    for bad in (0, -3, True, 2.0, "2", None):
        with _refused("n", f"Owner.n must be an integer >= 1, got {bad!r}") as info:
            integer("Owner", "n", bad, at_least=1)
        _check_field(info, "n")
    with _refused("n", "Owner.n must be an integer >= 0, got -1"):
        integer("Owner", "n", -1)


def test_one_of_lists_the_allowed_values() -> None:
    one_of("Owner", "kind", "zoh", ["euler", "zoh"])
    with _refused("kind", "Owner.kind must be one of ('euler', 'zoh'), got 'ZOH'") as info:
        one_of("Owner", "kind", "ZOH", ["euler", "zoh"])
    _check_field(info, "kind")


RANGES = ((0.1, 0.2), (1.0, 2.0), (-1.0, 0.0))


def test_outside_stroke_is_the_closed_range_rule() -> None:
    assert outside_stroke((0.1, 1.0, -1.0), RANGES) is None  # both ends are inside
    assert outside_stroke((0.2, 2.0, 0.0), RANGES) is None
    assert outside_stroke((0.15, 1.5, -0.5), RANGES) is None
    assert outside_stroke((0.0999, 1.5, -0.5), RANGES) == 0
    assert outside_stroke((0.15, 2.0001, -0.5), RANGES) == 1
    assert outside_stroke((0.15, 1.5, math.nan), RANGES) == 2
    assert outside_stroke((0.3, 3.0, 1.0), RANGES) == 0  # the first joint that is out
    assert outside_stroke((0.15, 3.0, 1.0), RANGES) == 1


def test_outside_stroke_needs_one_range_per_joint() -> None:
    with pytest.raises(ValueError, match="zip"):
        outside_stroke((0.15, 1.5), RANGES)
