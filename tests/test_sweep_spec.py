"""The sweep's parameter registry, axes, spec, case ids and spec parsing, exactly.

Fast unit tests (no FMU): every refusal is checked by its whole message and field (the
user reads them), every accepted form by the exact value it produces, case ids against a
SHA-256 the test computes itself from the documented definition.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import zlib
from pathlib import Path

import numpy as np
import pytest
from helpers import run_in_c_locale

from hha_ctrl.config import default_config
from hha_ctrl.fuzzy import reading_output
from hha_experiments.cosim import CosimConfig, PlantSettings
from hha_experiments.sweep import PARAMETERS, GridAxis, RandomAxis, SweepCase, SweepSpec
from hha_experiments.sweep import spec as sw
from hha_experiments.sweep.spec import case_id, linspace, load_spec, parse_grid_option
from hha_plant.validators import ParameterError

ALLOWED = (
    "payload_mass, mass_scale, disturbance_gain, q1_0, q2_0, q3_0, dq1_0, dq2_0, dq3_0, "
    "K, K1, K2, K3, Lambda, Lambda1, Lambda2, Lambda3, k, k1, k2, k3, eso_bandwidth, "
    "eso_bandwidth1, eso_bandwidth2, eso_bandwidth3, fuzzy_scale, boundary_layer"
)


def _raises(message: str, exc: type[Exception] = ValueError):
    """pytest.raises for exactly this message (the whole text)."""
    return pytest.raises(exc, match="^" + re.escape(message) + "$")


def _field(call, field: str, message: str) -> None:
    with _raises(message, ParameterError) as info:
        call()
    assert info.value.field == field


# --------------------------------------------------------------- the parameter registry


def test_registry_names_in_order() -> None:
    assert ", ".join(PARAMETERS) == ALLOWED


@pytest.mark.parametrize(
    ("name", "value", "owner", "message"),
    [
        ("mass_scale", 0.0, None, "settings: mass_scale must be a finite number > 0, got 0.0"),
        ("payload_mass", -1e-9, "X", "X: payload_mass must be a finite number >= 0 kg, got -1e-09"),
        ("q1_0", 0.3151, "X", "X: q1_0 must be a finite number in [0.185, 0.315] m, got 0.3151"),
        ("q3_0", 0.0399, "X", "X: q3_0 must be a finite number in [0.04, 0.14] m, got 0.0399"),
        ("dq2_0", math.inf, "X", "X: dq2_0 must be a finite number m/s, got inf"),
        ("dq1_0", math.nan, "X", "X: dq1_0 must be a finite number m/s, got nan"),
        ("boundary_layer", True, "X",
         "X: boundary_layer must be a finite number >= 0 m/s, got True"),
        ("K", "30", "X", "X: K must be a finite number > 0 1/s, got '30'"),
        ("fuzzy_scale", -2.0, "X", "X: fuzzy_scale must be a finite number > 0, got -2.0"),
    ],
)
def test_parameter_refusal_names_parameter_range_unit_and_value(
    name: str, value: object, owner: str | None, message: str
) -> None:
    check = PARAMETERS[name].check
    _field((lambda: check(value)) if owner is None else (lambda: check(value, owner)),
           name, message)  # fmt: skip


def test_parameter_bounds_are_the_documented_ones() -> None:
    p = PARAMETERS
    assert p["mass_scale"].check(1e-12) == 1e-12  # > 0: just above is accepted
    assert p["payload_mass"].check(0) == 0.0 and type(p["payload_mass"].check(0)) is float
    assert p["boundary_layer"].check(0.0) == 0.0  # >= 0
    assert p["q1_0"].check(0.185) == 0.185 and p["q1_0"].check(0.315) == 0.315  # closed
    assert p["dq3_0"].check(-1e6) == -1e6
    for name in ("K", "Lambda2", "k3", "eso_bandwidth", "fuzzy_scale", "mass_scale"):
        with pytest.raises(ParameterError):
            p[name].check(0.0)
    texts = {n: (q.unit, q.range_text) for n, q in p.items()}
    assert texts["q2_0"] == ("m", "[0.085, 0.215]") and texts["dq1_0"] == ("m/s", "any")
    assert texts["boundary_layer"] == ("m/s", ">= 0") and texts["K2"] == ("1/s", "> 0")
    assert texts["eso_bandwidth3"] == ("rad/s", "> 0") and texts["Lambda"] == ("m/s^2", "> 0")


# --------------------------------------------------------------------------- the axes


def test_grid_axis_values_become_floats_and_refusals_name_the_axis() -> None:
    axis = GridAxis("K", (20, 30))
    assert axis.values == (20.0, 30.0) and all(type(v) is float for v in axis.values)
    with _raises(f"GridAxis.name: unknown parameter 'Q'; allowed: {ALLOWED}"):
        GridAxis("Q", (1.0,))
    with _raises("GridAxis K: needs at least one value"):
        GridAxis("K", ())
    _field(lambda: GridAxis("k", (1.0, -1.0)), "k",
           "GridAxis k: k must be a finite number > 0 1/s, got -1.0")  # fmt: skip
    with _raises("GridAxis K: repeated values in (20.0, 30.0, 20.0)"):
        GridAxis("K", (20, 30.0, 20.0))


def test_random_axis_arguments_and_refusals() -> None:
    axis = RandomAxis("K", "uniform", [1, 2])  # type: ignore[arg-type]
    assert axis.arguments == (1.0, 2.0) and all(type(v) is float for v in axis.arguments)
    assert type(axis.arguments) is tuple
    with _raises(f"RandomAxis.name: unknown parameter 'Q'; allowed: {ALLOWED}"):
        RandomAxis("Q", "uniform", (1.0, 2.0))
    with _raises("RandomAxis K: distribution must be one of ('uniform', 'loguniform', "
                 "'normal'), got 'gauss'"):  # fmt: skip
        RandomAxis("K", "gauss", (1.0, 2.0))
    with _raises("RandomAxis K: needs 2 arguments, got (1.0, 2.0, 3.0)"):
        RandomAxis("K", "uniform", (1.0, 2.0, 3.0))  # type: ignore[arg-type]
    for bad in (math.nan, math.inf, True, "1"):
        with _raises(f"RandomAxis K argument must be a finite number, got {bad!r}"):
            RandomAxis("K", "uniform", (1.0, bad))  # type: ignore[arg-type]
    with _raises("RandomAxis K: normal std must be > 0, got 0.0"):
        RandomAxis("K", "normal", (30.0, 0.0))
    assert RandomAxis("K", "normal", (-1.0, 1e-9)).arguments == (-1.0, 1e-9)  # any mean
    with _raises("RandomAxis K: uniform needs low < high, got (2.0, 2.0)"):
        RandomAxis("K", "uniform", (2.0, 2.0))
    assert RandomAxis("K", "uniform", (-2.0, 2.0)).arguments == (-2.0, 2.0)
    with _raises("RandomAxis K: loguniform needs 0 < low < high, got (3.0, 3.0)"):
        RandomAxis("K", "loguniform", (3.0, 3.0))
    for low in (0.0, -1.0):
        with _raises(f"RandomAxis K: loguniform needs 0 < low < high, got ({low}, 2.0)"):
            RandomAxis("K", "loguniform", (low, 2.0))


@pytest.mark.parametrize(
    ("distribution", "a", "b"),
    [("uniform", 3.0, 5.0), ("loguniform", 1e3, 1e4), ("normal", 100.0, 1e-6)],
)
def test_draws_follow_the_documented_stream_and_stay_in_range(
    distribution: str, a: float, b: float
) -> None:
    axis = RandomAxis("payload_mass", distribution, (a, b))
    for seed, sample in ((0, 0), (7, 3), (12345, 11)):
        # the package docstring: default_rng([seed, i, crc32(name)])
        rng = np.random.default_rng([seed, sample, zlib.crc32(b"payload_mass")])
        u = rng.uniform() if distribution != "normal" else rng.standard_normal()
        expected = {
            "uniform": a + (b - a) * u,
            "loguniform": math.exp(math.log(a) + (math.log(b) - math.log(a)) * u),
            "normal": a + b * u,
        }[distribution]
        got = axis.draw(seed, sample)
        assert got == pytest.approx(expected, rel=1e-12)
        if distribution == "normal":
            assert abs(got - a) < 10 * b
        else:
            assert a <= got < b


# --------------------------------------------------------------------------- the spec


def test_spec_base_reading_and_counts_are_checked() -> None:
    spec = SweepSpec(base=(("payload_mass", 0.5), ("K", 25.0)), reading="literal")
    assert spec.reading == "literal/equal"  # canonical READING/SHAPE
    assert spec.parameter_names == ("payload_mass", "K")
    assert SweepSpec(reading="split-m50/neighbour").reading == "split-m50/neighbour"
    assert SweepSpec().reading == ""
    with _raises(f"SweepSpec.base: unknown parameter 'mass'; allowed: {ALLOWED}"):
        SweepSpec(base=(("mass", 1.0),))
    _field(lambda: SweepSpec(base=(("q2_0", 0.3),)), "q2_0",
           "SweepSpec.base: q2_0 must be a finite number in [0.085, 0.215] m, got 0.3")  # fmt: skip
    with pytest.raises(ParameterError) as info:
        SweepSpec(reading="nope")
    assert info.value.field == "reading" and str(info.value).startswith("SweepSpec.reading: ")
    for name in ("samples", "seed"):
        for bad in (-1, 1.0, True):
            with _raises(f"SweepSpec.{name} must be an integer >= 0, got {bad!r}"):
                SweepSpec(**{name: bad})  # type: ignore[arg-type]
    axis = RandomAxis("K", "uniform", (1.0, 2.0))
    with _raises("SweepSpec.samples must be >= 1 when there are random parameters"):
        SweepSpec(random=(axis,))
    with _raises("SweepSpec.samples > 0 needs at least one random parameter"):
        SweepSpec(samples=2)
    assert SweepSpec(random=(axis,), samples=1, seed=0).samples == 1


def test_spec_refuses_a_bad_end_time_or_step() -> None:
    _field(lambda: SweepSpec(t_end=-1.0), "t_end",
           "CosimConfig.t_end must be > t_start = 0.0 s, got -1.0")  # fmt: skip
    _field(lambda: SweepSpec(step=0.0), "step",
           "CosimConfig.step must be a finite number > 0 s, got 0.0")  # fmt: skip


def test_spec_controller_and_axis_refusals() -> None:
    with _raises("SweepSpec.controllers: name at least one controller"):
        SweepSpec(controllers=())
    with _raises("SweepSpec.controllers: unknown controller 'pid'; "
                 "choose from ('smc', 'smc-eso', 'fsmc-eso')"):  # fmt: skip
        SweepSpec(controllers=("smc", "pid"))
    with _raises("SweepSpec.controllers: repeated names in ('smc', 'smc')"):
        SweepSpec(controllers=("smc", "smc"))
    g = GridAxis("K", (20.0,))
    r = RandomAxis("K", "uniform", (1.0, 2.0))
    with _raises("SweepSpec: parameter(s) ['K'] given more than once"):
        SweepSpec(grid=(g,), random=(r,), samples=1)
    with _raises("SweepSpec: parameter(s) ['K'] given more than once"):
        SweepSpec(grid=(g, GridAxis("K", (30.0,))))
    for joint in ("K2", "K3"):
        with _raises(f"SweepSpec: K (all joints) and ['{joint}'] (one joint) both given; "
                     "use either the common value or per-joint values"):  # fmt: skip
            SweepSpec(grid=(g, GridAxis(joint, (20.0,))))


# ------------------------------------------------------------------- cases and their ids


def _sha_id(definition: dict) -> str:
    text = json.dumps(definition, sort_keys=True)
    return "c" + hashlib.sha256(text.encode()).hexdigest()[:16]


def test_case_id_is_the_documented_hash() -> None:
    definition = {"controller": "smc", "parameters": {"K": "20.0", "payload_mass": "0.5"},
                  "t_end": "4.0", "step": "0.001"}  # fmt: skip
    cid = case_id("smc", {"payload_mass": 0.5, "K": 20}, 4, 1e-3)
    assert cid == _sha_id(definition) and len(cid) == 17
    # ids of earlier result tables stay valid: the worst cases quoted in docs/sweeps.md
    plant = {"payload_mass": 0.5, "mass_scale": 0.8}
    assert case_id("smc-eso", plant, 4.0, 1e-3) == "ca9ca149c6bf48ec2"
    assert case_id("fsmc-eso", plant, 4.0, 1e-3) == "cbe765c1ff30e7922"
    assert case_id("smc", plant | {"payload_mass": 1.5}, 4.0, 1e-3) == "c036c8fd0b0f77e5b"
    with_reading = case_id("fsmc-eso", {}, 2.0, 2e-3, "literal/equal")
    assert with_reading == _sha_id({"controller": "fsmc-eso", "parameters": {}, "t_end": "2.0",
                                    "step": "0.002", "reading": "literal/equal"})  # fmt: skip


def test_cases_carry_end_time_step_and_the_fuzzy_reading() -> None:
    spec = SweepSpec(controllers=("smc", "fsmc-eso"), grid=(GridAxis("K", (20.0,)),),
                     t_end=2.0, step=2e-3, reading="literal")  # fmt: skip
    smc, fsmc = sw.expand_cases(spec)
    assert smc == SweepCase(case_id("smc", {"K": 20.0}, 2.0, 2e-3), "smc", (("K", 20.0),),
                            2.0, 2e-3, "")  # fmt: skip
    assert fsmc == SweepCase(case_id("fsmc-eso", {"K": 20.0}, 2.0, 2e-3, "literal/equal"),
                             "fsmc-eso", (("K", 20.0),), 2.0, 2e-3, "literal/equal")  # fmt: skip
    assert fsmc.case_id != case_id("fsmc-eso", {"K": 20.0}, 2.0, 2e-3)


def test_controller_config_applies_the_reading() -> None:
    cfg = sw.controller_config("fsmc-eso", {"payload_mass": 1.0, "Lambda": 3.0}, "tens/neighbour")
    assert cfg.fuzzy.output == reading_output("tens", "neighbour")
    assert sw.controller_config("fsmc-eso", {}) == default_config("fsmc-eso")


def test_scenario_config_maps_the_plant_parameters_and_initial_state() -> None:
    values = {"q2_0": 0.2, "dq1_0": -0.1, "dq3_0": 0.05, "payload_mass": 0.5,
              "mass_scale": 1.1, "disturbance_gain": 0.3, "K": 30.0}  # fmt: skip
    expected = CosimConfig(
        t_end=2.0, step=2e-3, initial_position=(0.22, 0.2, 0.10),
        initial_velocity=(-0.1, 0.0, 0.05),
        plant=PlantSettings(payload_mass=0.5, mass_scale=1.1, disturbance_gain=0.3),
        record=True,
    )  # fmt: skip
    assert sw.scenario_config(values, 2.0, 2e-3) == expected
    few = sw.scenario_config({"q1_0": 0.3, "q3_0": 0.05, "dq2_0": 0.2}, 1.0, 1e-3, record=False)
    assert few == CosimConfig(t_end=1.0, initial_position=(0.3, 0.17, 0.05),
                              initial_velocity=(0.0, 0.2, 0.0), record=False)  # fmt: skip
    assert few.plant == PlantSettings()
    (case,) = sw.expand_cases(SweepSpec(controllers=("smc",), grid=(GridAxis("q2_0", (0.2,)),),
                                     t_end=2.0, step=2e-3))  # fmt: skip
    assert sw.cosim_config(case) == CosimConfig(t_end=2.0, step=2e-3,
                                             initial_position=(0.22, 0.2, 0.10))  # fmt: skip


# ------------------------------------------------------------------------ parsing


def test_linspace_ends_are_exact() -> None:
    assert linspace(2.0, 3.0, 1) == (2.0,)
    assert linspace(0.2, 0.9, 2) == (0.2, 0.9)  # 0.2 + (0.9 - 0.2) is not 0.9 in floats
    three = linspace(0.3, 0.9, 3)
    assert three[0] == 0.3 and three[1] == pytest.approx(0.6, abs=1e-15) and three[2] == 0.9
    assert linspace(1.0, -1.0, 5) == (1.0, 0.5, 0.0, -0.5, -1.0)
    for bad in (0, -1, 2.0):
        with _raises(f"number of grid values must be an integer >= 1, got {bad!r}"):
            linspace(0.0, 1.0, bad)  # type: ignore[arg-type]


def test_grid_option_forms_and_messages() -> None:
    assert parse_grid_option(" K =20,30") == GridAxis("K", (20.0, 30.0))
    assert parse_grid_option("payload_mass=0:1:3").values == (0.0, 0.5, 1.0)
    with _raises("--grid 'K': expected NAME=V1,V2,... or NAME=START:STOP:NUM"):
        parse_grid_option("K")
    with _raises("--grid 'K=1:2': START:STOP:NUM has three parts"):
        parse_grid_option("K=1:2")
    with _raises("--grid 'K=1=2': could not convert string to float: '1=2'"):
        parse_grid_option("K=1=2")
    with _raises("--grid 'K=1;2': could not convert string to float: '1;2'"):
        parse_grid_option("K=1;2")


def test_random_option_forms_and_messages() -> None:
    assert sw.parse_random_option(" k = normal :5:0.5") == RandomAxis("k", "normal", (5.0, 0.5))
    with _raises("--random 'k=uniform:1': expected NAME=DIST:A:B with DIST in "
                 "('uniform', 'loguniform', 'normal')"):  # fmt: skip
        sw.parse_random_option("k=uniform:1")
    with _raises("--random 'k=uniform:1:2=3': could not convert string to float: '2=3'"):
        sw.parse_random_option("k=uniform:1:2=3")
    with _raises("--random 'k=uniform:2:1': RandomAxis k: uniform needs low < high, "
                 "got (2.0, 1.0)"):  # fmt: skip
        sw.parse_random_option("k=uniform:2:1")


def test_spec_document_keys_reach_the_spec() -> None:
    spec = sw.spec_from_mapping({
        "controllers": "smc-eso", "samples": 2, "seed": 9, "t_end": 2.0, "step": 2e-3,
        "reading": "literal", "grid": {"K": 25, "k": [4, 6], "payload_mass":
                                       {"start": 0.0, "stop": 1.0, "num": 2}},
        "random": {"q1_0": {"distribution": "normal", "mean": 0.22, "std": 0.001},
                   "Lambda": {"distribution": "loguniform", "low": 1, "high": 10}},
    })  # fmt: skip
    assert spec == SweepSpec(
        controllers=("smc-eso",), samples=2, seed=9, t_end=2.0, step=2e-3, reading="literal",
        grid=(GridAxis("K", (25.0,)), GridAxis("k", (4.0, 6.0)),
              GridAxis("payload_mass", (0.0, 1.0))),
        random=(RandomAxis("q1_0", "normal", (0.22, 0.001)),
                RandomAxis("Lambda", "loguniform", (1.0, 10.0))),
    )  # fmt: skip


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"colour": 1, "grid": {}}, "spec: unknown key(s) ['colour']; allowed: ('controllers', "
         "'grid', 'random', 'samples', 'seed', 't_end', 'step', 'reading')"),
        ({"grid": {"K": {"start": 1, "stop": 2, "count": 3}}},
         "doc: grid.K needs exactly start, stop, num"),
        ({"grid": {"K": {"start": 1, "stop": 2}}}, "doc: grid.K needs exactly start, stop, num"),
        ({"random": {"K": [1, 2]}}, "doc: random.K needs a table with 'distribution'"),
        ({"random": {"K": {"low": 1, "high": 2}}},
         "doc: random.K needs a table with 'distribution'"),
        ({"random": {"K": {"distribution": "normal", "low": 1, "high": 2}}},
         "doc: random.K (normal) needs exactly distribution, mean, std"),
        ({"random": {"K": {"distribution": "uniform", "mean": 1, "std": 2}}},
         "doc: random.K (uniform) needs exactly distribution, low, high"),
    ],
)
def test_spec_document_refusals(data: dict, message: str) -> None:
    source = {} if "colour" in data else {"source": "doc"}
    with _raises(message):
        sw.spec_from_mapping(data, **source)


def test_spec_files_toml_and_json(tmp_path: Path) -> None:
    doc = {"controllers": ["smc"], "grid": {"K": [20, 30]}, "t_end": 1.0}
    (tmp_path / "s.json").write_text(json.dumps(doc), encoding="utf-8")
    (tmp_path / "s.toml").write_text(
        '# sweep of K (\u00b5 and \u03bb in a comment)\ncontrollers = ["smc"]\nt_end = 1.0\n'
        "[grid]\nK = [20, 30]\n", encoding="utf-8")  # fmt: skip
    expected = SweepSpec(controllers=("smc",), grid=(GridAxis("K", (20.0, 30.0)),), t_end=1.0)
    assert load_spec(tmp_path / "s.json") == expected
    assert load_spec(str(tmp_path / "s.toml")) == expected
    (tmp_path / "s.yaml").write_text("{}", encoding="utf-8")
    with _raises(f"spec file {tmp_path / 's.yaml'}: expected a .toml or .json file"):
        load_spec(tmp_path / "s.yaml")
    (tmp_path / "bad.json").write_text('{"grid": {"K": {"start": 1}}}', encoding="utf-8")
    with _raises(f"{tmp_path / 'bad.json'}: grid.K needs exactly start, stop, num"):
        load_spec(tmp_path / "bad.json")


def test_spec_files_are_read_as_utf8_whatever_the_locale(tmp_path: Path) -> None:
    """A spec file is UTF-8 (TOML's own rule), also where the locale's encoding is not
    (here ASCII: the C locale without coercion, in a child interpreter)."""
    toml, js = tmp_path / "s.toml", tmp_path / "s.json"
    toml.write_text("# \u00b5 = 1e-6\nt_end = 1.0\n", encoding="utf-8")
    js.write_text('{"grid": {"\u03bb": [1.0]}}', encoding="utf-8")
    assert load_spec(toml).t_end == 1.0
    with pytest.raises(ValueError, match="unknown parameter '\u03bb'"):
        load_spec(js)
    code = (
        "import sys\nfrom hha_experiments.sweep.spec import load_spec\n"
        "print(load_spec(sys.argv[1]).t_end)\n"
        "try:\n    load_spec(sys.argv[2])\n"
        "except ValueError as exc:\n    print(type(exc).__name__, '\\u03bb' in str(exc))\n"
    )
    assert run_in_c_locale(code, str(toml), str(js)) == ["1.0", "ValueError True"]


def test_left_out_names_per_controller_what_does_not_apply_in_order() -> None:
    """The reading first, then the base case's keys, then the axes, each once; only the
    controllers that leave something out appear."""
    spec = SweepSpec(
        controllers=("smc", "smc-eso", "fsmc-eso"), reading="tens/neighbour",
        base=(("Lambda", 3.0), ("payload_mass", 0.2)),
        grid=(GridAxis("eso_bandwidth", (50.0, 60.0)), GridAxis("Lambda", (2.0,))),
        random=(RandomAxis("fuzzy_scale", "uniform", (0.9, 1.1)),), samples=2,
    )  # fmt: skip
    assert spec.left_out() == {
        "smc": ("reading", "eso_bandwidth", "fuzzy_scale"),
        "smc-eso": ("reading", "fuzzy_scale"),
        "fsmc-eso": ("Lambda",),
    }
    plain = SweepSpec(controllers=("smc",), base=(("payload_mass", 0.2),))
    assert plain.left_out() == {}


def test_left_out_note_groups_the_keys_by_the_controllers_they_apply_to() -> None:
    assert sw.left_out_note(("reading", "eso_bandwidth", "fuzzy_scale"), "smc") == (
        "settings: reading, fuzzy_scale apply to fsmc-eso only; eso_bandwidth applies to "
        "smc-eso, fsmc-eso only; left out for smc"
    )
    assert sw.left_out_note(["Lambda"], "fsmc-eso", "--set") == (
        "--set: Lambda applies to smc, smc-eso only; left out for fsmc-eso"
    )
    assert sw.left_out_note([], "smc") == ""
