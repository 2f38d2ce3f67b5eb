"""The one settings file: keys, validation, the override helper behind it, and its users
(``hha simulate --settings/--set/--reading``, ``hha sweep run --settings``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hha_cli import main
from hha_ctrl.config import apply_overrides, default_config
from hha_ctrl.fuzzy import READINGS, reading_names
from hha_experiments.results import read_csv
from hha_experiments.settings import (
    SETTINGS_KEYS,
    RunSettings,
    load_settings,
    parse_set_option,
    parse_settings,
    settings_from_mapping,
)
from hha_experiments.sweep import SweepSpec, expand_cases
from hha_experiments.sweep.spec import PARAMETERS, cosim_config
from hha_plant import ArmParams
from hha_plant.validators import ParameterError


def test_keys_are_the_sweep_parameters_plus_the_run_keys() -> None:
    assert set(SETTINGS_KEYS) == {"controller", "reading", "t_end", "step", *PARAMETERS}
    assert "boundary_layer" in PARAMETERS


def test_file_round_trips_exactly_and_reaches_the_configuration(tmp_path: Path) -> None:
    text = (
        'controller = "fsmc-eso"\nreading = "split-m2"\nt_end = 0.3\nstep = 0.001\n'
        "payload_mass = 0.25\nq2_0 = 0.16\nK1 = 25.5\nboundary_layer = 0.02\n"
        "eso_bandwidth3 = 70\n"
    )
    settings = parse_settings(text)
    assert parse_settings(settings.to_toml()) == settings
    config = settings.controller_config()
    assert config.surface_gain == (25.5, 30.0, 30.0)
    assert config.boundary_layer == 0.02
    assert config.observer.eso_bandwidth[2] == 70.0
    peaks = sorted(s[1] for s in config.fuzzy.output.sets)
    assert tuple(peaks) == READINGS["split-m2"].peaks
    cosim = settings.cosim_config()
    assert cosim.plant.payload_mass == 0.25 and cosim.initial_position[1] == 0.16
    assert cosim.t_end == 0.3 and cosim.n_steps == 300
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    assert load_settings(path) == settings


@pytest.mark.parametrize(
    ("data", "field", "words"),
    [
        ({"colour": 1.0}, "colour", "unknown key"),
        ({"observer_bandwidth2": 70.0}, "observer_bandwidth2", "now called 'eso_bandwidth2'"),
        ({"bandwidths": 70.0}, "bandwidths", "now called 'eso_bandwidth'"),
        ({"eso_bandwidths12": 70.0}, "eso_bandwidths12", "unknown key"),
        ({"K1": "fast"}, "K1", "> 0"),
        ({"K1": -3.0}, "K1", "> 0"),
        ({"K1": math.nan}, "K1", "> 0"),
        ({"boundary_layer": -0.1}, "boundary_layer", ">= 0"),
        ({"payload_mass": True}, "payload_mass", ">= 0 kg"),
        ({"q1_0": 0.5}, "q1_0", "[0.185, 0.315] m"),
        ({"controller": "pid"}, "controller", "smc, smc-eso, fsmc-eso"),
        ({"controller": 3}, "controller", "text"),
        ({"reading": "tenths"}, "reading", ", ".join(reading_names())),
        ({"controller": "smc", "reading": "tens"}, "reading", "fsmc-eso only"),
        ({"Lambda1": 5.0}, "Lambda1", "does not apply"),
        ({"t_end": -1.0}, "t_end", "> 0"),
        ({"t_end": 0.0105}, "t_end", "multiple"),
        ({"step": "1ms"}, "step", "> 0"),
    ],
)
def test_bad_values_name_the_key_and_the_range(data: dict, field: str, words: str) -> None:
    with pytest.raises(ParameterError) as info:
        settings_from_mapping(data)
    assert info.value.field == field
    message = str(info.value)
    assert words in message and "\n" not in message


def test_settings_are_apply_overrides_on_the_paper_configuration() -> None:
    settings = settings_from_mapping({"controller": "smc-eso", "Lambda": 9.0, "k2": 4.0})
    expected = apply_overrides(default_config("smc-eso"), {"Lambda": 9.0, "k2": 4.0})
    assert settings.controller_config() == expected
    assert RunSettings().controller_config() == default_config("fsmc-eso")


def test_set_option_parsing() -> None:
    assert parse_set_option("K2=12.5") == ("K2", 12.5)
    assert parse_set_option("controller=smc") == ("controller", "smc")
    for bad in ("K2", "=3", "K2=abc", "nope=1"):
        with pytest.raises(ParameterError):
            parse_set_option(bad)


def test_sweep_base_case_and_reading() -> None:
    base = settings_from_mapping({"controller": "fsmc-eso", "payload_mass": 0.3, "K": 20.0})
    spec = SweepSpec(
        controllers=("smc", "fsmc-eso"), base=base.values, reading="literal", t_end=0.1,
    )  # fmt: skip
    cases = {c.controller: c for c in expand_cases(spec)}
    assert cases["fsmc-eso"].reading == "literal/equal" and cases["smc"].reading == ""
    assert cases["smc"].values == {"payload_mass": 0.3, "K": 20.0}
    assert cosim_config(cases["smc"]).plant.payload_mass == 0.3
    plain_spec = SweepSpec(controllers=("smc", "fsmc-eso"), base=base.values, t_end=0.1)
    plain = {c.controller: c for c in expand_cases(plain_spec)}
    assert plain["smc"].case_id == cases["smc"].case_id  # the reading only touches fsmc-eso
    assert plain["fsmc-eso"].case_id != cases["fsmc-eso"].case_id
    with pytest.raises(ParameterError, match="reading"):
        SweepSpec(reading="tenths")


def test_simulate_from_a_settings_file_equals_the_options(
    hha_fmu_path: Path, tmp_path: Path, capsys
) -> None:
    settings = tmp_path / "run.toml"
    settings.write_text(
        'controller = "smc-eso"\nt_end = 0.2\nLambda2 = 9.0\nboundary_layer = 0.01\n'
        "payload_mass = 0.2\nq3_0 = 0.11\n",
        encoding="utf-8",
    )
    fmu = str(hha_fmu_path)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["simulate", "--settings", str(settings), "--fmu", fmu, "--out", str(a)]) == 0
    sets = ["controller=smc-eso", "t_end=0.2", "Lambda2=9", "boundary_layer=0.01",
            "payload_mass=0.2", "q3_0=0.11"]  # fmt: skip
    argv = ["simulate", "--fmu", fmu, "--out", str(b)]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 0
    ra, rb = read_csv(a), read_csv(b)
    assert len(ra) == 201 and np.array_equal(ra, rb)
    assert ra["q3"][0] == 0.11
    capsys.readouterr()
    assert main(["simulate", "--settings", str(settings), "--set", "K=abc"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "K" in err and "number" in err


def test_sweep_params_lists_units_and_ranges(capsys) -> None:
    assert main(["sweep", "params"]) == 0
    out = capsys.readouterr().out
    lo, hi = ArmParams().q1_range
    assert f"[{lo:g}, {hi:g}]" in out
    line = next(row for row in out.splitlines() if row.startswith("boundary_layer"))
    assert "m/s" in line and ">= 0" in line
    assert "reading" in out
