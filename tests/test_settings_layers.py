"""The settings layering (``hha_experiments.settings``): a file (``--settings``) under the
``--set`` pairs, keys that do not apply to the chosen controller left out and named, the
file's and the options' words, and every refusal's exact line. No FMU."""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import pytest

from hha_ctrl.config import default_config
from hha_experiments.settings import (
    RUN_KEYS,
    SETTINGS_KEYS,
    RunSettings,
    fit_to_controller,
    load_settings,
    merged_settings,
    parse_set_option,
    parse_settings,
    settings_from_mapping,
)
from hha_experiments.sweep.spec import PARAMETERS
from hha_plant.validators import ParameterError
from hha_vocabulary import PAPER_STEP, PAPER_T_END

FILE = ('controller = "smc-eso"\nt_end = 0.5\nstep = 0.002\nLambda1 = 9.0\n'
        'eso_bandwidth2 = 60.0\nK = 22.0\npayload_mass = 0.1\n')  # fmt: skip


def _refused(call, field: str, message: str) -> None:
    with pytest.raises(ParameterError) as err:
        call()
    assert err.value.field == field
    assert str(err.value) == message


def test_the_defaults_are_the_papers_fsmc_eso_run() -> None:
    s = RunSettings()
    assert (s.controller, s.reading, s.t_end, s.step) == ("fsmc-eso", "", PAPER_T_END, PAPER_STEP)
    assert s.values == () and s.left_out == () and s.parameters == {}
    assert s.mapping() == {"controller": "fsmc-eso", "t_end": 4.0, "step": 0.001}
    assert s.left_out_note() == ""
    assert RUN_KEYS == ("controller", "reading", "t_end", "step")
    assert (*RUN_KEYS, *PARAMETERS) == SETTINGS_KEYS


def test_the_mapping_file_text_and_command_line_of_a_run() -> None:
    s = settings_from_mapping({"controller": "fsmc-eso", "reading": "split-m2", "t_end": 1,
                               "K1": 25.5, "payload_mass": 0.25, "step": 0.001})  # fmt: skip
    # parameters in registry order, whatever the order given; numbers as floats
    assert s.values == (("payload_mass", 0.25), ("K1", 25.5))
    assert s.mapping() == {"controller": "fsmc-eso", "reading": "split-m2/equal", "t_end": 1.0,
                           "step": 0.001, "payload_mass": 0.25, "K1": 25.5}  # fmt: skip
    assert type(s.mapping()["t_end"]) is float
    assert s.to_toml() == ('controller = "fsmc-eso"\nreading = "split-m2/equal"\nt_end = 1.0\n'
                           "step = 0.001\npayload_mass = 0.25\nK1 = 25.5\n")  # fmt: skip
    assert s.command_line() == ("hha simulate --set controller=fsmc-eso --set "
                                "reading=split-m2/equal --set t_end=1.0 --set step=0.001 "
                                "--set payload_mass=0.25 --set K1=25.5")  # fmt: skip
    assert s.command_line("my run.toml") == "hha simulate --settings 'my run.toml'"
    assert shlex.split(s.command_line())[2:4] == ["--set", "controller=fsmc-eso"]
    assert parse_settings(s.to_toml()) == s
    smc = RunSettings(controller="smc")
    assert smc.to_toml() == 'controller = "smc"\nt_end = 4.0\nstep = 0.001\n'


def test_the_run_reaches_the_scenario_and_the_controller() -> None:
    s = parse_settings(FILE)
    cosim = s.cosim_config()
    assert (cosim.t_end, cosim.step, cosim.record) == (0.5, 0.002, True)
    assert cosim.plant.payload_mass == 0.1
    assert s.cosim_config(t_end=0.01, record=False).t_end == 0.01
    assert s.cosim_config(record=False).record is False
    config = s.controller_config()
    assert config.switching.switching_gain[0] == 9.0  # type: ignore[union-attr]
    assert config.surface_gain == (22.0, 22.0, 22.0) and config.observer.eso_bandwidth[1] == 60.0
    assert RunSettings().controller_config() == default_config("fsmc-eso")


def test_a_file_keeps_keys_for_other_controllers_out_and_names_them(tmp_path: Path) -> None:
    text = ('controller = "smc"\nreading = "literal"\nfuzzy_scale = 2.0\n'
            "eso_bandwidth1 = 50.0\nK1 = 25.0\n")  # fmt: skip
    s = parse_settings(text, "run.toml")
    assert s.controller == "smc" and s.values == (("K1", 25.0),) and s.reading == ""
    assert s.left_out == (("reading", "literal"), ("fuzzy_scale", 2.0), ("eso_bandwidth1", 50.0))
    assert s.left_out_note() == ("settings: reading, fuzzy_scale apply to fsmc-eso only; "
                                 "eso_bandwidth1 applies to smc-eso, fsmc-eso only; left out "
                                 "for smc")  # fmt: skip
    assert s.left_out_note("run.toml").startswith("run.toml: reading, fuzzy_scale apply")
    assert "left_out" not in s.mapping() and "reading" not in s.mapping()
    path = tmp_path / "run.toml"
    path.write_text(text, encoding="utf-8")
    assert load_settings(path) == s
    # a file without a controller is the default controller's, and keeps everything
    assert parse_settings("fuzzy_scale = 2.0\n").values == (("fuzzy_scale", 2.0),)
    assert parse_settings("fuzzy_scale = 2.0\n").left_out == ()


def test_keys_a_file_leaves_out_are_still_checked() -> None:
    _refused(lambda: parse_settings('controller = "smc"\nfuzzy_scale = -1.0\n', "f.toml"),
             "fuzzy_scale", str(_error(lambda: PARAMETERS["fuzzy_scale"].check(-1.0))))
    _refused(lambda: parse_settings('controller = "smc"\nreading = "tenths"\n', "f.toml"),
             "reading", "f.toml: " + str(_error(lambda: RunSettings(reading="tenths"))))


def _error(call) -> ParameterError:
    with pytest.raises(ParameterError) as err:
        call()
    return err.value


def test_set_pairs_override_the_file_and_may_take_left_out_keys_back() -> None:
    base = parse_settings('controller = "smc"\nreading = "literal"\nK1 = 25.0\n'
                          "eso_bandwidth1 = 50.0\nt_end = 0.5\n")  # fmt: skip
    s = merged_settings(base, [("controller", "fsmc-eso"), ("K2", 12.0)])
    assert s.controller == "fsmc-eso" and s.reading == "literal/equal"
    assert s.parameters == {"K1": 25.0, "K2": 12.0, "eso_bandwidth1": 50.0}
    assert s.t_end == 0.5 and s.left_out == ()
    # a pair wins over the file's value
    assert merged_settings(base, [("K1", 30.0)]).parameters["K1"] == 30.0
    # the file's keys that do not apply to the new controller are left out and named
    s = merged_settings(parse_settings(FILE), [("controller", "smc")])
    assert s.left_out == (("eso_bandwidth2", 60.0),)
    assert s.parameters == {"Lambda1": 9.0, "K": 22.0, "payload_mass": 0.1}
    s = merged_settings(parse_settings(FILE), [("controller", "fsmc-eso")])
    assert s.left_out == (("Lambda1", 9.0),) and s.controller == "fsmc-eso"
    assert merged_settings(None, []) == RunSettings()
    assert merged_settings(None, [("K", 21.0)]).parameters == {"K": 21.0}
    # a pair that does not apply is refused, not left out
    _refused(lambda: merged_settings(base, [("fuzzy_scale", 2.0)]), "fuzzy_scale",
             "settings: fuzzy_scale does not apply to the smc controller (only to fsmc-eso)")


def test_fit_to_controller_keeps_what_the_user_typed() -> None:
    data = {"controller": "smc", "reading": "literal", "Lambda": 3.0, "fuzzy_scale": 2.0}
    kept, dropped = fit_to_controller(data, "fsmc-eso")
    assert kept == {"controller": "smc", "reading": "literal", "fuzzy_scale": 2.0}
    assert dropped == (("Lambda", 3.0),)
    kept, dropped = fit_to_controller(data, "smc", keep=["fuzzy_scale"])
    assert kept == {"controller": "smc", "Lambda": 3.0, "fuzzy_scale": 2.0}
    assert dropped == (("reading", "literal"),)


@pytest.mark.parametrize(
    ("data", "field", "message"),
    [({"controller": "pid"}, "controller",
      "settings: controller must be one of smc, smc-eso, fsmc-eso, got 'pid'"),
     ({"controller": 3}, "controller", "settings: controller must be a text value, got 3"),
     ({"reading": 2}, "reading", "settings: reading must be a text value, got 2"),
     ({"controller": "smc-eso", "reading": "literal"}, "reading",
      "settings: reading applies to fsmc-eso only, not smc-eso"),
     ({"t_end": 0.0}, "t_end", "settings: t_end must be a finite number > 0 s, got 0.0"),
     ({"t_end": math.inf}, "t_end", "settings: t_end must be a finite number > 0 s, got inf"),
     ({"step": True}, "step", "settings: step must be a finite number > 0 s, got True"),
     ({"step": -1e-3}, "step", "settings: step must be a finite number > 0 s, got -0.001"),
     ({"colour": 1}, "colour", "settings: unknown key 'colour'; allowed: controller, reading, "
      "t_end, step and the parameters of `hha sweep params`"),
     ({"controller": "smc", "fuzzy_scale": 2.0}, "fuzzy_scale",
      "settings: fuzzy_scale does not apply to the smc controller (only to fsmc-eso)")],
)  # fmt: skip
def test_each_refusal_is_one_line_naming_the_key(data: dict, field: str, message: str) -> None:
    _refused(lambda: settings_from_mapping(data), field, message)
    _refused(lambda: settings_from_mapping(data, "--set"), field, f"--set: {message}")


def test_values_given_directly_are_checked_too() -> None:
    _refused(lambda: RunSettings(values=(("colour", 1.0),)), "colour",
             "settings: unknown key 'colour'; allowed: controller, reading, t_end, step and "
             "the parameters of `hha sweep params`")  # fmt: skip
    _refused(lambda: RunSettings(values=(("K1", -1.0),)), "K1",
             str(_error(lambda: PARAMETERS["K1"].check(-1.0))))
    _refused(lambda: RunSettings(t_end=0.0105), "t_end", str(_error(
        lambda: settings_from_mapping({"t_end": 0.0105}))))  # fmt: skip
    assert "multiple" in str(_error(lambda: RunSettings(t_end=0.0105)))
    assert RunSettings(t_end=1, step=0.5).cosim_config().n_steps == 2


def test_replace_applies_changes_and_checks_them() -> None:
    s = parse_settings(FILE)
    r = s.replace({"K": 30.0, "t_end": 1.0})
    assert r.parameters["K"] == 30.0 and r.t_end == 1.0 and r.controller == "smc-eso"
    assert r.parameters["Lambda1"] == 9.0
    with pytest.raises(ParameterError, match="fuzzy_scale does not apply"):
        s.replace({"fuzzy_scale": 2.0})


def test_set_options_are_name_equals_value() -> None:
    assert parse_set_option(" K2 = 12.5 ") == ("K2", 12.5)
    assert parse_set_option("reading= literal ") == ("reading", "literal")
    assert parse_set_option("controller=smc=x") == ("controller", "smc=x")
    assert parse_set_option("t_end=1e-1") == ("t_end", 0.1)
    assert parse_set_option("step=2") == ("step", 2.0)
    assert type(parse_set_option("step=2")[1]) is float
    _refused(lambda: parse_set_option("K2"), "set", "--set 'K2': expected NAME=VALUE")
    _refused(lambda: parse_set_option(" =3"), "set", "--set ' =3': expected NAME=VALUE")
    _refused(lambda: parse_set_option("K2=abc"), "K2", "--set K2: expected a number, got 'abc'")
    _refused(lambda: parse_set_option("nope=1"), "nope",
             "settings: unknown key 'nope'; allowed: controller, reading, t_end, step and the "
             "parameters of `hha sweep params`")  # fmt: skip


def test_a_file_that_cannot_be_read_or_parsed_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    _refused(lambda: load_settings(missing), "settings",
             f"cannot read settings file {missing}: No such file or directory")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe")
    _refused(lambda: load_settings(binary), "settings",
             f"settings file {binary} is not UTF-8 text")
    bad = tmp_path / "bad.toml"
    bad.write_text("K1 = = 3\n", encoding="utf-8")
    with pytest.raises(ParameterError) as err:
        load_settings(str(bad))
    assert err.value.field == "settings"
    assert str(err.value).startswith(f"{bad}: not a valid TOML file (")
    _refused(lambda: parse_settings("colour = 1\n", "x.toml"), "colour",
             "x.toml: settings: unknown key 'colour'; allowed: controller, reading, t_end, "
             "step and the parameters of `hha sweep params`")  # fmt: skip
    _refused(lambda: parse_settings('controller = "pid"\n', "x.toml"), "controller",
             "x.toml: settings: controller must be one of smc, smc-eso, fsmc-eso, got 'pid'")


def test_a_parameter_for_other_controllers_names_them_all_and_the_reading_reaches_the_law(
) -> None:
    _refused(lambda: RunSettings(controller="fsmc-eso", values=(("Lambda1", 9.0),)), "Lambda1",
             "settings: Lambda1 does not apply to the fsmc-eso controller (only to smc, "
             "smc-eso)")  # fmt: skip
    from hha_ctrl.fuzzy import READINGS

    literal = RunSettings(reading="literal").controller_config()
    peaks = tuple(sorted(s[1] for s in literal.fuzzy.output.sets))  # type: ignore[union-attr]
    assert peaks == READINGS["literal"].peaks != READINGS["split-m2"].peaks


def test_the_default_source_adds_no_prefix_and_set_pairs_keep_the_files_controller() -> None:
    _refused(lambda: parse_settings('controller = "pid"\n'), "controller",
             "settings: controller must be one of smc, smc-eso, fsmc-eso, got 'pid'")
    base = parse_settings(FILE)  # smc-eso, with Lambda1 (smc, smc-eso) and eso_bandwidth2
    s = merged_settings(base, [("K", 30.0)])
    assert s.controller == "smc-eso" and s.left_out == ()
    assert s.parameters == {"Lambda1": 9.0, "eso_bandwidth2": 60.0, "K": 30.0,
                            "payload_mass": 0.1}  # fmt: skip


def test_settings_files_are_read_as_utf8_whatever_the_locale(tmp_path: Path) -> None:
    """A settings file is UTF-8 (TOML's own rule), also where the locale's encoding is not
    (here ASCII: the C locale without coercion, in a child interpreter)."""
    import os
    import subprocess
    import sys

    path = tmp_path / "s.toml"
    path.write_text("# \u00b5 = 1e-6\nK1 = 25.0\n", encoding="utf-8")
    code = ("import sys\nfrom hha_experiments.settings import load_settings\n"
            "print(load_settings(sys.argv[1]).parameters)\n")  # fmt: skip
    env = os.environ | {"LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0",
                        "PYTHONCOERCECLOCALE": "0"}  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code, str(path)], env=env, text=True,
                         capture_output=True, timeout=120, check=True).stdout  # fmt: skip
    assert out.strip() == "{'K1': 25.0}"
