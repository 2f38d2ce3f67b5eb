"""The command line as a newcomer meets it: help, refusals before the run, the settings
rule, progress lines, output names and the metrics a short run can support.

In process and fast (no co-simulation longer than a fraction of a second).
"""

from __future__ import annotations

import argparse
import io
import re
import zipfile
from pathlib import Path

import pytest
from helpers import leaf_parsers

from hha_cli import build_parser, main

#: A class name in a message (``SweepSpec``, ``CosimConfig.t_end``): CamelCase words.
CLASS_NAME = re.compile(r"\b[A-Z][a-z]+[A-Z][A-Za-z]*\b")
#: Every subcommand that runs the plant, with the arguments that make its run short.
FMU_COMMANDS = (
    ["simulate", "--t-end", "0.01"],
    ["figures", "--t-end", "0.01"],
    ["claims"],
    ["sweep", "run", "--dry-run"],
    ["bench", "--quick"],
    ["build-ssp"],
    ["dashboard", "--duration", "0.1"],
)


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code  # type: ignore[assignment]
    out = capsys.readouterr()
    return int(code or 0), out.out, out.err


def test_every_option_of_every_subcommand_has_help() -> None:
    missing = [
        f"hha {' '.join(words)} {action.option_strings or action.dest}"
        for words, parser in leaf_parsers(build_parser())
        for action in parser._actions
        if not isinstance(action, argparse._HelpAction) and not (action.help or "").strip()
    ]
    assert not missing, "options without help: " + ", ".join(missing)


def _fake_fmus(tmp: Path) -> list[Path]:
    text = tmp / "fake.fmu"
    text.write_text("not a zip", encoding="utf-8")
    empty = tmp / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("binaries/readme.txt", "no model description")
    return [text, empty]


@pytest.mark.parametrize("words", FMU_COMMANDS, ids=lambda w: " ".join(w[:2]))
def test_an_unreadable_fmu_is_refused_while_parsing(words, tmp_path: Path, capsys) -> None:
    for fake in _fake_fmus(tmp_path):
        code, out, err = _run([*words, "--fmu", str(fake)], capsys)
        assert code == 2, (code, out, err)
        assert err.count("\n") == 1 and "--fmu" in err and "Traceback" not in err, err
        assert "plant FMU:" not in out, out


def test_an_output_path_that_cannot_be_created_is_refused_while_parsing(capsys) -> None:
    if not Path("/proc/self").is_dir():
        pytest.skip("needs /proc")
    for argv in (
        ["simulate", "--out", "/proc/nope/x.csv"],
        ["bench", "--json", "/proc/nope/b.json"],
        ["figures", "--out", "/proc/nope/figs"],
        ["sweep", "run", "--plots", "/proc/nope/plots", "--dry-run"],
    ):
        code, out, err = _run(argv, capsys)
        option = argv[-2] if argv[-1] != "--dry-run" else argv[-3]
        assert code == 2 and option in err and err.count("\n") == 1, (argv, code, err)
        assert "plant FMU:" not in out


def test_geometry_writes_into_the_current_folder_under_a_clear_name(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, _ = _run(["geometry"], capsys)
    assert code == 0 and (tmp_path / "hha_geometry.png").is_file(), out
    assert not (tmp_path / "hha_plant").exists()


def test_a_progress_bar_writes_plain_lines_into_a_pipe() -> None:
    from hha_experiments.progress import ProgressBar

    stream = io.StringIO()  # not a terminal
    bar = ProgressBar("run", 100, delay=0.0, stream=stream)  # the default 0.2 s interval
    for done in range(1, 101):
        bar.update(done)
    bar.close()
    text = stream.getvalue()
    assert "\r" not in text and text.endswith("\n"), repr(text)
    lines = text.splitlines()  # the first and the last: a pipe gets a line every 2 s
    assert len(lines) == 2 and "  1.0%" in lines[0] and "100.0%" in lines[1], lines


def test_the_first_sweep_progress_line_shows_no_rate() -> None:
    from types import SimpleNamespace

    from hha_cli.commands.sweep import SweepProgress

    progress = SweepProgress(stream=io.StringIO())
    progress(SimpleNamespace(status="completed"), 1, 10)
    first = progress.bar.stream.getvalue()  # type: ignore[union-attr]
    assert "1/10 cases" in first and "cases/s" not in first, first


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["simulate", "--t-end", "1e6"], "--t-end"),
        (["simulate", "--set", "t_end=1e6"], "t_end"),
        (["figures", "--t-end", "1e6"], "--t-end"),
        (["sweep", "run", "--t-end", "1e6", "--workers", "0"], "--t-end"),
        (["claims", "--step", "1e-9"], "--step"),
    ],
)
def test_a_run_too_long_for_memory_is_refused_before_it_starts(argv, option, capsys) -> None:
    code, out, err = _run(argv, capsys)
    assert code == 2 and option in err and "memory" in err and err.count("\n") == 1, err
    assert "plant FMU:" not in out and "Traceback" not in err


def test_a_csv_too_large_for_the_disk_is_refused_before_the_run(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: usage(10**6, 10**6 - 1000, 1000))
    code, out, err = _run(["simulate", "--t-end", "1", "--out", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "--out" in err and "free" in err and err.count("\n") == 1, err
    assert "plant FMU:" not in out


#: What a run of the smc says it left out of :func:`_case`'s settings file.
LEFT_OUT_FOR_SMC = (
    "reading applies to fsmc-eso only; eso_bandwidth1 applies to smc-eso, fsmc-eso only; "
    "left out for smc"
)


def _case(tmp: Path, controller: str = "fsmc-eso") -> Path:
    path = tmp / "case.toml"
    path.write_text(
        f'controller = "{controller}"\nreading = "tens/neighbour"\nt_end = 0.05\n'
        "payload_mass = 0.5\neso_bandwidth1 = 70.0\n",
        encoding="utf-8",
    )
    return path


def test_simulate_applies_what_applies_and_names_what_it_left_out(
    tmp_path: Path, capsys
) -> None:
    code, out, err = _run(["simulate", "--settings", str(_case(tmp_path)),
                           "--controller", "smc"], capsys)  # fmt: skip
    assert code == 0, err
    lines = [line for line in (out + err).splitlines() if "left out" in line]
    assert lines == [f"settings: {LEFT_OUT_FOR_SMC}"], out + err


def test_a_settings_file_with_keys_for_another_controller_loads(tmp_path: Path) -> None:
    from hha_experiments.settings import load_settings

    run = load_settings(_case(tmp_path, "smc"))
    assert run.controller == "smc" and run.reading == "" and run.parameters == {
        "payload_mass": 0.5
    }
    assert run.left_out == (("reading", "tens/neighbour"), ("eso_bandwidth1", 70.0))
    assert run.left_out_note() == f"settings: {LEFT_OUT_FOR_SMC}"


def test_an_option_typed_for_the_run_that_does_not_apply_is_still_refused(capsys) -> None:
    code, _, err = _run(["simulate", "--controller", "smc", "--reading", "tens"], capsys)
    assert code == 2 and "reading" in err and err.count("\n") == 1, err


def test_a_sweep_names_the_settings_it_leaves_out(tmp_path: Path, capsys) -> None:
    code, out, err = _run(["sweep", "run", "--settings", str(_case(tmp_path)),
                           "--controllers", "smc", "fsmc-eso", "--dry-run"], capsys)  # fmt: skip
    assert code == 0, err
    notes = [line for line in (out + err).splitlines() if "left out" in line]
    assert notes == [f"sweep: {LEFT_OUT_FOR_SMC}"], out + err


def test_the_dashboard_load_uses_the_same_rule(tmp_path: Path, hha_fmu_path: Path) -> None:
    from dashboard.app import Dashboard, DashboardConfig
    from dashboard.sim_thread import SimulationConfig

    dash = Dashboard(DashboardConfig(port=0, simulation=SimulationConfig(fmu_path=hha_fmu_path)))
    try:  # not started: only the settings store and the controls
        settings = dash.load_settings(_case(tmp_path, "smc").read_text(), "case.toml")
    finally:
        dash.server.stop()
    assert settings.controller == "smc" and settings.payload_mass == 0.5
    assert dash.load_note == (
        "case.toml: reading applies to fsmc-eso only; eso_bandwidth1 applies to smc-eso, "
        "fsmc-eso only; left out for smc"
    )


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["sweep", "run", "--random", "payload_mass=uniform:0:1", "--dry-run"], "--samples"),
        (["sweep", "run", "--samples", "3", "--dry-run"], "--samples"),
        (["sweep", "run", "--grid", "Q=1,2", "--dry-run"], "--grid 'Q=1,2': unknown"),
        (["sweep", "run", "--random", "Q=uniform:0:1", "--samples", "2", "--dry-run"], "--random"),
        (["sweep", "run", "--grid", "K=1,1", "--dry-run"], "--grid 'K=1,1': repeated"),
        (["sweep", "run", "--random", "K=normal:1:-1", "--samples", "2", "--dry-run"], "std"),
        (["sweep", "run", "--controllers", "smc", "smc", "--dry-run"], "--controllers"),
        (["sweep", "run", "--t-end", "0.0015", "--dry-run"], "--t-end 0.0015 s"),
        (["simulate", "--t-end", "0.0015"], "--t-end 0.0015 s must be a positive multiple of"),
        (["simulate", "--step", "0.003"], "--step 0.003 s"),
        (["figures", "--t-end", "0.0015"], "--t-end"),
        (["simulate", "--eso-bandwidth", "1e9", "1", "1"], "--eso-discretization zoh"),
        (["simulate", "--set", "q1_0=0.5"], "q1_0"),
        (["simulate", "--eso-bandwidths", "80", "60", "60"], "now --eso-bandwidth"),
        (["analyze", "--eso-bandwidths", "80", "60", "60"], "now --eso-bandwidth"),
        (["simulate", "--set", "observer_bandwidth1=90"], "now called 'eso_bandwidth1'"),
    ],
)
def test_refusals_name_options_not_classes(argv, words, capsys) -> None:
    code, _, err = _run(argv, capsys)
    assert code == 2 and words in err and err.count("\n") == 1, err
    assert not CLASS_NAME.search(err), err


def test_a_short_run_prints_only_the_metrics_its_windows_cover(capsys) -> None:
    code, out, err = _run(["simulate", "--controller", "smc-eso", "--t-end", "1"], capsys)
    assert code == 0, err
    lines = [line for line in out.splitlines() if " joint " in line]
    assert len(lines) == 3, out
    for line in lines:
        assert "nan" not in line and "RMS e(1-4s)" not in line and "chattering" not in line, line
        assert "peak|e|(t>=0.2s)" in line and "settle(1mm)" in line
    code, out, _ = _run(["simulate", "--controller", "smc-eso", "--t-end", "2"], capsys)
    assert code == 0 and "RMS e(1-2s)" in out and "ESO est. RMS err(1-2s)" in out, out


def test_a_reader_that_stops_early_ends_the_command_quietly() -> None:
    """``hha sweep run ... --dry-run | head -1``: no error line, no traceback."""
    import subprocess
    import sys

    argv = [sys.executable, "-m", "hha_cli", "sweep", "run", "--random",
            "payload_mass=uniform:0:1", "--samples", "3000", "--dry-run"]  # fmt: skip
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        assert proc.stdout is not None and proc.stderr is not None
        first = proc.stdout.readline()
        proc.stdout.close()
        err = proc.stderr.read().decode()
        code = proc.wait(timeout=120)
    assert first.startswith(b"9000 cases"), first
    assert code == 141 and err == "", (code, err)
