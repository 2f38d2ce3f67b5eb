"""The claims scorecard (``hha claims``): scoring rules on hand-made runs, the default rule,
bad input, the committed JSON reproduced by a live run, and the README table generated
from the committed JSON."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hha_cli import main
from hha_ctrl.fuzzy import DEFAULT_READING, DEFAULT_SHAPE, READINGS, SHAPES
from hha_ctrl.fuzzy import reading_output as _reading_output
from hha_experiments import claims
from hha_experiments.claims import (
    CLAIMS,
    choose_default,
    score_claims,
    select_presets,
)
from hha_experiments.claims_report import read_block, readme_block, replace_block
from hha_experiments.metrics import chattering_amplitude

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "hha_ctrl" / "results" / "claims.json"
README = ROOT / "hha_experiments" / "README.md"


def _run(controller: str, **over) -> dict:
    """A hand-made run summary that holds every claim (SI units)."""
    base = {
        "controller": controller, "preset": None, "step": 1e-3, "boundary_layer": 0.0,
        "completed": True, "message": "completed",
        "settling_time": [0.2, 0.2, 0.2], "overshoot": [1e-3, 1e-3, 1e-3],
        "chattering": [3e5, 3e5, 3e5], "max_thrust": [600.0, 700.0, 160.0],
        "eso_rms": [2.0, 2.0, 2.0], "eso_median": [0.5, 0.5, 0.5],
        "gain": {"start": [50.0, 50.0, 50.0], "late_mean": [20.0, 20.0, 20.0],
                 "late_min": [19.0] * 3, "late_max": [21.0] * 3},
    }  # fmt: skip
    base.update(over)
    return base


def _runs(**per_controller) -> dict:
    runs = {
        "smc": _run("smc", chattering=[5e5] * 3, overshoot=[2e-3] * 3),
        "smc-eso": _run("smc-eso", chattering=[4e5] * 3, overshoot=[3e-3] * 3),
        "fsmc-eso": _run("fsmc-eso", preset="tens/neighbour"),
    }
    for name, over in per_controller.items():
        runs[name.replace("_", "-")].update(over)
    return runs


def test_hand_made_runs_hold_every_claim():
    scored = score_claims(_runs())
    assert list(scored) == list(CLAIMS)
    assert all(c["holds"] for c in scored.values()), scored
    assert scored["converge"]["value"] == 0.2
    assert scored["fsmc_eso_chatters_least"]["value"] == [0.75, 0.75, 0.75]  # 3e5 / 4e5
    assert scored["smallest_overshoot"]["value"] == [0.5, 0.5, 0.5]  # 1 mm / 2 mm
    assert scored["peak_thrusts"]["value"] == [600.0, 700.0, 160.0]


@pytest.mark.parametrize(
    ("over", "claim", "holds"),
    [
        ({"smc_eso": {"settling_time": [0.2, 1.0, 0.2]}}, "converge", True),
        ({"smc_eso": {"settling_time": [0.2, 1.001, 0.2]}}, "converge", False),
        ({"smc": {"settling_time": [0.2, None, 0.2]}}, "converge", False),
        ({"fsmc_eso": {"overshoot": [1e-3, 2e-3, 1e-3]}}, "smallest_overshoot", False),
        ({"fsmc_eso": {"chattering": [3e5, 4e5, 3e5]}}, "fsmc_eso_chatters_least", False),
        ({"smc_eso": {"chattering": [4e5, 5e5, 4e5]}}, "smc_eso_chatters_less", False),
        ({"smc_eso": {"eso_rms": [2.0, 5.99, 2.0]}}, "eso_tracks_d", True),
        ({"fsmc_eso": {"eso_rms": [2.0, 6.0, 2.0]}}, "eso_tracks_d", False),
        ({"smc_eso": {"eso_median": [0.5, 1.5, 0.5]}}, "eso_tracks_d", False),
        ({"smc": {"max_thrust": [1000.0, 800.0, 200.0]}}, "peak_thrusts", True),
        ({"smc": {"max_thrust": [1000.1, 700.0, 160.0]}}, "peak_thrusts", False),
        ({"smc": {"max_thrust": [600.0, 700.0, 200.5]}}, "peak_thrusts", False),
        ({"fsmc_eso": {"max_thrust": [500.0, 700.0, 160.0]}}, "peak_thrusts", True),
        ({"smc_eso": {"max_thrust": [600.0, 600.0, 160.0]}}, "peak_thrusts", True),
    ],
)
def test_each_threshold_where_the_paper_puts_it(over, claim, holds):
    """Thresholds: settling <= 1 s; ESO RMS < 6 N, median < 1.5 N; Fig. 9's top tick
    intervals (500, 1000], (600, 800], (150, 200] N for the largest thrust of the three."""
    scored = score_claims(_runs(**over))
    assert scored[claim]["holds"] is holds, scored[claim]
    assert sum(not c["holds"] for c in scored.values()) == (0 if holds else 1)


def test_thrust_band_lower_edges():
    """The largest of the three must lie inside the band: at or below top - tick fails."""
    low = {name: {"max_thrust": [500.0, 600.0, 150.0]} for name in ("smc", "smc_eso", "fsmc_eso")}
    assert not score_claims(_runs(**low))["peak_thrusts"]["holds"]


@pytest.mark.parametrize(
    ("gain", "holds"),
    [
        ({"start": [40.01, 60.0, 50.0], "late_mean": [40.0, 20.0, 20.0]}, True),
        ({"start": [40.0, 60.0, 50.0], "late_mean": [20.0, 20.0, 20.0]}, False),  # not > 40
        ({"start": [50.0, 60.01, 50.0], "late_mean": [20.0, 20.0, 20.0]}, False),  # above 60
        ({"start": [50.0, 50.0, 50.0], "late_mean": [20.0, 40.01, 20.0]}, False),  # not lower
    ],
)
def test_gain_claim_uses_fig_8s_top_tick_interval(gain, holds):
    full = {**gain, "late_min": [0.0] * 3, "late_max": [0.0] * 3}
    assert score_claims(_runs(fsmc_eso={"gain": full}))["gain_starts_high"]["holds"] is holds


def test_a_run_that_did_not_complete_fails_every_claim_with_its_message():
    scored = score_claims(_runs(smc={"completed": False, "message": "diverged at t = 0.3 s"}))
    assert not any(c["holds"] for c in scored.values())
    assert "diverged at t = 0.3 s" in scored["converge"]["detail"]


def _entries(held: dict[str, int]) -> list[dict]:
    return [{"preset": p, "held": n} for p, n in held.items()]


def test_default_rule_most_claims_then_table_order():
    order = claims.preset_names()
    assert order[0] == "tens/neighbour"  # the default before the scorecard comes first
    assert choose_default(_entries({order[0]: 3, order[5]: 4, order[2]: 2})) == order[5]
    assert choose_default(_entries({order[6]: 4, order[0]: 4, order[3]: 4})) == order[0]
    assert choose_default(_entries({order[6]: 5, order[0]: 4, order[3]: 5})) == order[3]


def test_reading_selection_and_one_line_errors():
    assert select_presets("all") == tuple(f"{r}/{s}" for r in READINGS for s in SHAPES)
    assert select_presets("literal") == ("literal/neighbour", "literal/equal")
    assert select_presets("split-m2/equal") == ("split-m2/equal",)
    for bad in ("tenths", "tens/round", "tens/neighbour/x", ""):
        with pytest.raises(ValueError) as info:
            select_presets(bad)
        text = str(info.value)
        assert "\n" not in text and "allowed: all, tens, literal, split-m2, split-m50" in text
        assert "neighbour, equal" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--reading", "tenths"], "error: unknown reading 'tenths'; allowed: all, tens,"),
        (["--step", "0.0015"], "error: --step: each step must be a number > 0 s that divides"),
        # refused while parsing (hha_cli.args): "hha claims: error: argument ..."
        (["--step=-1e-3"], "error: argument --step: must be > 0"),
        (["--boundary-layer", "-0.1"], "error: argument --boundary-layer: must be >= 0"),
        (["--jobs", "0"], "error: argument --jobs: must be >= 1"),
        (["--from-json", "missing.json"], "error: argument --from-json: 'missing.json' does not"),
        (["--from-json", "x.json", "--reading", "tens"], "error: --from-json does not run, so "
         "--reading would be ignored"),
    ],
)
def test_bad_command_line_input_is_one_line(capsys, argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.json").write_text("{}")
    try:
        code = main(["claims", *argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_uncovered_output_or_input_universe_is_a_one_line_error_naming_what_is_allowed():
    from hha_ctrl.fuzzy import InputVariable, OutputVariable

    gap = ((0, 2, 8), (2, 8, 14), (8, 14, 20), (14, 20, 25), (30, 35, 40), (35, 40, 50),
           (40, 50, 60))  # fmt: skip
    with pytest.raises(ValueError) as info:
        OutputVariable((0.0, 60.0, 601), gap)
    assert "no set covers lambda = 25" in str(info.value)
    assert "allowed: sets whose (left, right) spans together reach over all of (0, 60)" in str(
        info.value
    )
    with pytest.raises(ValueError) as info:
        InputVariable((-1.0, 1.0), ((-1, -1, -0.5),) + ((0.5, 1, 1),) * 6)
    assert "no set covers x = -0.5" in str(info.value) and "[-1, 1]" in str(info.value)
    assert "\n" not in str(info.value)
    for r in READINGS:  # every preset covers its universe (the constructor checks it)
        for s in SHAPES:
            _reading_output(r, s)


def test_chattering_amplitude_of_a_square_wave_on_a_ramp():
    """tau = 100 t + a (-1)^n: the 10 ms moving average (2m + 1 = 11 points at 1 ms) keeps
    the ramp; the window around sample n holds 5 samples of its sign and 6 of the other
    (m = 5 is odd), so it averages the alternation to -a (-1)^n / 11 and the rest is
    a (1 + 1/11) (-1)^n: the RMS is a (1 + 1/11) exactly."""
    h, a = 1e-3, 7.0
    t = np.arange(4001) * h
    sign = np.where(np.arange(4001) % 2 == 0, 1.0, -1.0)
    data = np.zeros(4001, dtype=[("time", float), ("tau1", float), ("tau2", float),
                                 ("tau3", float)])  # fmt: skip
    data["time"] = t
    data["tau1"] = 100 * t + a * sign
    data["tau2"] = 100 * t
    data["tau3"] = -3.0 * sign
    amp = chattering_amplitude(data)
    m = 5  # half-window 5 ms at h = 1 ms: 11 points
    assert amp[0] == pytest.approx(a * (1 + 1 / (2 * m + 1)), rel=1e-9)
    assert amp[1] == pytest.approx(0.0, abs=1e-9)
    assert amp[2] == pytest.approx(3.0 * (1 + 1 / (2 * m + 1)), rel=1e-9)


# --- the committed scorecard ----------------------------------------------------------------


@pytest.fixture(scope="module")
def committed() -> dict:
    return json.loads(COMMITTED.read_text())


def test_committed_scorecard_shape_and_default(committed):
    assert committed["default"] == f"{DEFAULT_READING}/{DEFAULT_SHAPE}"
    assert committed["default"] == choose_default(committed["readings"])
    assert [r["preset"] for r in committed["readings"]] == list(claims.preset_names())
    for r in committed["readings"]:
        assert set(r) >= {"name", "peaks", "shape", "claims"}
        assert r["peaks"] == list(READINGS[r["name"]].peaks) and r["shape"] in SHAPES
        assert set(r["claims"]) == set(CLAIMS)
        for c in r["claims"].values():
            assert set(c) == {"holds", "value", "detail"} and isinstance(c["holds"], bool)
        assert r["held"] == sum(c["holds"] for c in r["claims"].values())
    assert committed["sampling"]["steps"] == list(claims.SAMPLING_STEPS)
    assert committed["thresholds"] == claims.thresholds()


def test_readme_table_is_the_one_the_committed_json_generates(committed):
    """The README's scorecard block is generated (``hha claims --from-json ... --readme``)."""
    assert read_block(README.read_text()) == readme_block(committed)


def test_replace_block_round_trip(committed):
    text = "before\n" + readme_block(committed) + "\nafter\n"
    changed = copy.deepcopy(committed)
    changed["readings"][0]["held"] = 99
    out = replace_block(text, readme_block(changed))
    assert out.startswith("before\n") and out.endswith("\nafter\n") and "| 99/7 |" in out
    with pytest.raises(ValueError, match="no claims block"):
        replace_block("no markers", "x")


def _close(a, b, where: str) -> None:
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _close(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{k}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-6, abs=1e-12) or (math.isnan(a) and math.isnan(b)), (
            where, a, b)  # fmt: skip
    elif isinstance(a, str) and isinstance(b, str):
        return  # details carry the same numbers, formatted
    else:
        assert a == b, (where, a, b)


def test_a_live_run_reproduces_the_committed_default_entry(committed, tmp_path, capsys):
    """``hha claims`` on the default preset at 1 ms (six co-simulations) gives the committed
    JSON's entry for it: every number on the scorecard comes from a run."""
    out = tmp_path / "claims.json"
    argv = ["claims", "--reading", committed["default"], "--jobs", "1", "--json", str(out)]
    assert main(argv) == 0
    assert f"default: {committed['default']}" in capsys.readouterr().out
    live = json.loads(out.read_text())
    entry = next(r for r in committed["readings"] if r["preset"] == committed["default"])
    _close(live["readings"][0], entry, committed["default"])
    assert live["thresholds"] == committed["thresholds"]


def test_sampling_figure_from_the_committed_json(committed, tmp_path):
    from hha_experiments.claims_report import plot_sampling, sampling_markdown

    path = plot_sampling(committed, tmp_path / "s.png")
    assert path.stat().st_size > 10_000
    rows = sampling_markdown(committed).splitlines()[2:]
    assert len(rows) == len(committed["sampling"]["runs"])


def test_figures_take_a_reading(capsys, tmp_path):
    """``hha figures --reading``: FSMC-ESO's first gain is the preset's lambda(e(0), e'(0))."""
    from fmu.select import resolve_fmu
    from hha_ctrl.fuzzy import FuzzyScheduler, FuzzySchedulerConfig, parse_preset
    from hha_experiments.cosim import CosimConfig
    from hha_experiments.figures import run_paper_scenario

    assert main(["figures", "--reading", "tens/round", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown fuzzy preset 'tens/round'; allowed:") and (
        err.count("\n") == 1)  # fmt: skip
    assert parse_preset("literal") == ("literal", DEFAULT_SHAPE)
    cfg = CosimConfig(t_end=0.002)
    e0, de0 = (0.03, -0.02, 0.02), (-0.05 * math.pi, 0.05 * math.pi, 0.0)  # qd(0) - q(0), qd'(0)
    for preset in ("tens/neighbour", None):
        fuzzy = None if preset is None else FuzzySchedulerConfig.from_reading(*parse_preset(preset))
        runs = run_paper_scenario(resolve_fmu(None), cfg, fuzzy=fuzzy)
        lam0 = [float(runs["fsmc-eso"].data[f"lambda{i}"][0]) for i in (1, 2, 3)]
        expected = FuzzyScheduler(fuzzy or FuzzySchedulerConfig()).evaluate(e0, de0)
        assert lam0 == pytest.approx(expected, rel=1e-9), preset
