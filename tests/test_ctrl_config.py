"""The controller configuration, its NAME=VALUE overrides and the nominal models, exactly.

Fast unit tests: refusals by their whole message and field, the override registry and
the ``hha sweep params`` listing against tables typed here, each override against the
configuration it must produce.
"""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from hha_cli import main
from hha_ctrl.config import (
    DEFAULT_PRESET,
    OVERRIDES,
    ControllerConfig,
    FixedGain,
    Override,
    apply_overrides,
    canonical_preset,
    default_config,
    joint_overrides,
    preset_names,
)
from hha_ctrl.controllers import make_controller
from hha_ctrl.eso import EsoConfig
from hha_ctrl.fuzzy import (
    PAPER_RULE_TABLE,
    FuzzySchedulerConfig,
    OutputVariable,
    reading_output,
)
from hha_ctrl.nominal import MassDamperLoad
from hha_plant.validators import ParameterError

ALL = ("smc", "smc-eso", "fsmc-eso")
PRESETS = (
    "tens/neighbour", "tens/equal", "literal/neighbour", "literal/equal",
    "split-m2/neighbour", "split-m2/equal", "split-m50/neighbour", "split-m50/equal",
)  # fmt: skip

UNKNOWN_PRESET = (
    "unknown fuzzy preset 'tens/round'; allowed: READING or READING/SHAPE with READING one "
    "of tens, literal, split-m2, split-m50 and SHAPE one of neighbour, equal"
)


def _field(call, field: str, message: str) -> ParameterError:
    with pytest.raises(ParameterError, match="^" + re.escape(message) + "$") as info:
        call()
    assert info.value.field == field
    return info.value


# ------------------------------------------------------------------ ControllerConfig


def test_controller_config_refusals_name_the_field() -> None:
    _field(lambda: ControllerConfig(switching=(1.0, 2.0, 3.0)), "switching",  # type: ignore[arg-type]
           "ControllerConfig.switching must be a FixedGain or a FuzzySchedulerConfig, "
           "got (1.0, 2.0, 3.0)")  # fmt: skip
    _field(lambda: ControllerConfig(observer="eso"), "observer",  # type: ignore[arg-type]
           "ControllerConfig.observer must be an EsoConfig or None, got 'eso'")  # fmt: skip
    _field(lambda: ControllerConfig(switching=FuzzySchedulerConfig()), "observer",
           "ControllerConfig: a fuzzy switching gain needs the observer (the paper's "
           "FSMC-ESO); give observer=EsoConfig()")  # fmt: skip
    cfg = ControllerConfig(boundary_layer=0.01)
    assert make_controller("smc", config=cfg).config is cfg  # kept, not rebuilt
    _field(lambda: default_config("pid"), "controller",
           "unknown controller 'pid'; choose one of ('smc', 'smc-eso', 'fsmc-eso')")  # fmt: skip


# ------------------------------------------------------------ the override registry


def test_joint_overrides_are_the_common_name_and_three_joints() -> None:
    assert joint_overrides("K", "1/s", "slope K", ALL) == (
        Override("K", "1/s", "slope K, all three joints", ALL, "K", None),
        Override("K1", "1/s", "slope K, joint 1", ALL, "K", 0),
        Override("K2", "1/s", "slope K, joint 2", ALL, "K", 1),
        Override("K3", "1/s", "slope K, joint 3", ALL, "K", 2),
    )
    assert OVERRIDES["Lambda2"] == Override(
        "Lambda2", "m/s^2", "fixed switching gain Lambda, joint 2", ("smc", "smc-eso"),
        "Lambda", 1,
    )  # fmt: skip


#: ``hha sweep params``: name, unit, range, description, controllers (typed here).
LISTING = [
    ("payload_mass", "kg", ">= 0", "payload at the hand (plant)", ALL),
    ("mass_scale", "1", "> 0", "scale on the structural masses (plant)", ALL),
    ("disturbance_gain", "1", ">= 0", "gain on the eq. (20) disturbance (plant)", ALL),
    ("q1_0", "m", "[0.185, 0.315]", "initial position of joint 1 (its stroke)", ALL),
    ("q2_0", "m", "[0.085, 0.215]", "initial position of joint 2 (its stroke)", ALL),
    ("q3_0", "m", "[0.04, 0.14]", "initial position of joint 3 (its stroke)", ALL),
    *((f"dq{j}_0", "m/s", "any", f"initial velocity of joint {j}", ALL) for j in (1, 2, 3)),
    *((name, unit, "> 0", f"{what}, {joints}", ctrls)
      for group, unit, what, ctrls in (
          ("K", "1/s", "sliding-surface slope K", ALL),
          ("Lambda", "m/s^2", "fixed switching gain Lambda", ("smc", "smc-eso")),
          ("k", "1/s", "exponential reaching gain k", ALL),
          ("eso_bandwidth", "rad/s", "ESO bandwidth w0 (Gao's form)", ("smc-eso", "fsmc-eso")),
      )
      for name, joints in ((group, "all three joints"), (f"{group}1", "joint 1"),
                           (f"{group}2", "joint 2"), (f"{group}3", "joint 3"))),
    ("fuzzy_scale", "1", "> 0", "factor on the fuzzy scheduler's output sets and universe",
     ("fsmc-eso",)),
    ("boundary_layer", "m/s", ">= 0", "boundary layer phi (0 = sgn as in the paper)", ALL),
]  # fmt: skip


def test_sweep_params_listing_is_exact(capsys) -> None:
    assert main(["sweep", "params"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["name", "unit", "range", "description", "[controllers]"]
    expected = [f"{n:16s} {u:6s} {r:16s} {d} [{', '.join(c)}]" for n, u, r, d, c in LISTING]
    assert lines[1:-1] == expected
    assert lines[-1] == (
        "settings files also take: controller (smc, smc-eso, fsmc-eso), reading (fsmc-eso: "
        f"READING[/SHAPE], {', '.join(PRESETS)}), t_end (s, > 0), step (s, > 0)"
    )
    descriptions = {o.name: o.description for o in OVERRIDES.values()}
    assert descriptions["eso_discretization"] == "ESO discretization (euler or zoh)"


# ------------------------------------------------------------------ the overrides


def test_presets_and_their_canonical_names() -> None:
    assert preset_names() == PRESETS and DEFAULT_PRESET == "split-m2/equal"
    assert canonical_preset("literal") == "literal/equal"
    assert canonical_preset("tens/neighbour") == "tens/neighbour"
    _field(lambda: canonical_preset(2), "reading",
           "reading must be a text READING[/SHAPE], got 2")  # fmt: skip
    _field(lambda: canonical_preset("tens/round"), "reading", "reading: " + UNKNOWN_PRESET)


def test_reading_then_fuzzy_scale_reach_the_scheduler() -> None:
    fsmc = default_config("fsmc-eso")
    tens = apply_overrides(fsmc, {"reading": "tens/neighbour"})
    assert tens.fuzzy.output == reading_output("tens", "neighbour")
    assert tens.fuzzy.error == fsmc.fuzzy.error and tens.surface_gain == fsmc.surface_gain
    scaled = apply_overrides(fsmc, {"fuzzy_scale": 0.5, "reading": "literal"})
    lit = reading_output("literal", "equal")
    assert scaled.fuzzy.output.universe == (0.0, 3.0, 601)  # the reading's, then scaled
    assert scaled.fuzzy.output.sets == tuple(tuple(v * 0.5 for v in s) for s in lit.sets)
    _field(lambda: apply_overrides(fsmc, {"reading": "tens/round"}), "reading",
           "reading: " + UNKNOWN_PRESET)


def test_fuzzy_scale_keeps_labels_and_scales_both_universe_ends() -> None:
    base = reading_output("tens", "neighbour")
    labels = tuple(label.lower() for label in base.labels)  # a user's own set names
    custom = OutputVariable(universe=(2.0, 60.0, 59), sets=base.sets, labels=labels)
    rules = tuple(tuple(label.lower() for label in row) for row in PAPER_RULE_TABLE)
    cfg = dataclasses.replace(
        default_config("fsmc-eso"), switching=FuzzySchedulerConfig(output=custom, rules=rules)
    )
    out = apply_overrides(cfg, {"fuzzy_scale": 2.0}).fuzzy.output
    assert out.universe == (4.0, 120.0, 59) and out.labels == labels
    assert out.sets == tuple((2 * a, 2 * b, 2 * c) for a, b, c in base.sets)


def test_refused_overrides_name_the_override() -> None:
    smc, eso = default_config("smc"), default_config("smc-eso")
    _field(lambda: apply_overrides(smc, {"Q": 1.0}), "Q",
           f"unknown parameter 'Q'; allowed: {', '.join(OVERRIDES)}")  # fmt: skip
    _field(lambda: apply_overrides(smc, {"eso_bandwidth": 50.0}), "eso_bandwidth",
           "eso_bandwidth does not apply to the smc controller (only to smc-eso, fsmc-eso)")
    odd = dataclasses.replace(eso, observer=EsoConfig(gains=((1.0, 2.0, 3.0),) * 3))
    error = _field(lambda: apply_overrides(odd, {"eso_bandwidth2": 60.0}), "eso_bandwidth2",
                   "eso_bandwidth2: the observer gains are not in bandwidth form "
                   "(3 w0, 3 w0^2, w0^3)")  # fmt: skip
    assert isinstance(error.__cause__, ParameterError)
    assert error.__cause__.field == "eso_bandwidth"
    _field(lambda: apply_overrides(smc, {"boundary_layer": -0.1}), "boundary_layer",
           "boundary_layer: ControllerConfig.boundary_layer must be a finite number >= 0 m/s, "
           "got -0.1")  # fmt: skip
    assert apply_overrides(smc, {"boundary_layer": 0.05}).boundary_layer == 0.05
    assert apply_overrides(eso, {"Lambda": 2}).switching == FixedGain((2.0, 2.0, 2.0))


# ------------------------------------------------------------------ nominal models


def test_mass_damper_load_every_term_of_every_joint() -> None:
    model = MassDamperLoad(mass=(2.0, 3.0, 5.0), damping=(7.0, 11.0, 13.0),
                           load=(17.0, 19.0, 23.0))  # fmt: skip
    tau = model.inverse_dynamics((0.0, 0.0, 0.0), (1.0, 10.0, 100.0), (1000.0, 1e4, 1e5))
    # by hand: m a + c dq + f per joint
    assert tau == (2000.0 + 7.0 + 17.0, 30000.0 + 110.0 + 19.0, 500000.0 + 1300.0 + 23.0)


def test_mass_damper_load_refusals_name_the_field() -> None:
    _field(lambda: MassDamperLoad(damping=(0.0, -1.0, 0.0)), "damping",
           "MassDamperLoad.damping must be >= 0 N s/m, got (0.0, -1.0, 0.0)")  # fmt: skip
    _field(lambda: MassDamperLoad(load=(0.0, math.nan, 0.0)), "load",
           "MassDamperLoad.load[1] (joint 2) must be a finite number N, got nan")  # fmt: skip


def test_which_core_runs_is_reported(monkeypatch) -> None:
    from hha_ctrl.nominal import nominal_core, nominal_inverse_dynamics
    from hha_plant import ArmParams, inverse_dynamics

    monkeypatch.setenv("HHA_CTRL_CORE", "python")
    load = MassDamperLoad(mass=(2.0, 3.0, 4.0))
    assert nominal_core(load) == (load.inverse_dynamics, "python")
    thrust, core = nominal_core(ArmParams(payload_mass=0.2))
    q, dq, a = (0.22, 0.17, 0.10), (0.01, -0.02, 0.03), (1.0, -2.0, 0.5)
    expected = inverse_dynamics(q, dq, a, ArmParams(payload_mass=0.2))
    assert core == "python" and thrust(q, dq, a) == pytest.approx(expected, rel=1e-15)
    assert nominal_inverse_dynamics(load)((0, 0, 0), (0, 0, 0), (1, 1, 1)) == (2.0, 3.0, 4.0)
    fsmc = make_controller("fsmc-eso")
    assert fsmc.cores == {"nominal": "python", "fuzzy": "python"} and fsmc.core == "python"
    smc = make_controller("smc", nominal=load)
    assert smc.cores == {"nominal": "python"} and smc.core == "python"
    fsmc.cores = {"nominal": "c", "fuzzy": "python"}
    assert fsmc.core == "mixed"
    fsmc.cores = {"nominal": "c", "fuzzy": "c"}
    assert fsmc.core == "c"
