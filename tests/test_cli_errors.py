"""Every option of every ``hha`` subcommand, fed bad input: one line, status 2, no traceback.

The options come from the real parsers (:func:`hha_cli.build_parser`), so a new option
is covered as soon as it exists; an option whose value is not checked by one of the
argument types of :mod:`hha_cli.args` (or ``--fmu``'s, or a choice list) fails
here. Runs in process (fast): every bad value must be refused before any work starts.
"""

from __future__ import annotations

import argparse
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest
from helpers import leaf_parsers

from hha_cli import args as cli_args
from hha_cli import build_parser, main
from hha_cli.args import fmu_argument

NUMBER_TYPES = (
    cli_args.positive_float, cli_args.stroke_position, cli_args.nonnegative_int, cli_args.port,
    cli_args.nonnegative_float, cli_args.positive_int, cli_args.pixel_ratio,
)  # fmt: skip
INPUT_TYPES = (cli_args.input_file, cli_args.input_dir, fmu_argument)
OUTPUT_TYPES = (cli_args.output_file, cli_args.output_dir)


def _bad_values(action: argparse.Action, tmp: Path) -> list[str]:
    unwritable = str(tmp / "a-file" / "x.out")  # under a regular file: refused even for root
    if action.choices is not None:
        return ["no-such-choice", ""]
    if action.type in NUMBER_TYPES:
        return ["abc", "nan", "inf", "-1", ""]
    if action.type in INPUT_TYPES:
        return ["", str(tmp / "missing.toml"), unwritable]
    if action.type in OUTPUT_TYPES:
        return ["", unwritable]
    if action.type is cli_args.nonempty:
        return ["", "   "]
    if action.type is cli_args.platform_list:
        return ["", "win32", "linux64,,win64"]
    raise AssertionError(f"option {action.option_strings or action.dest} has an unchecked type")


def _cases(tmp: Path) -> Iterator[tuple[list[str], str]]:
    for words, parser in leaf_parsers(build_parser()):
        positionals = [a for a in parser._actions if not a.option_strings]
        for action in parser._actions:
            if action.nargs == 0 or isinstance(action, argparse._HelpAction):
                continue
            if not action.option_strings and action.dest == "help":
                continue
            n = action.nargs if isinstance(action.nargs, int) else 1
            for bad in _bad_values(action, tmp):
                value = [bad] + ["0.2"] * (n - 1)
                argv = list(words)
                if action.option_strings:
                    argv += [action.option_strings[-1], *value]
                    argv += [str(tmp / "table.csv") for _ in positionals]
                else:
                    argv += value
                yield argv, f"{' '.join(words)} {action.option_strings or action.dest}={bad!r}"


class _RanTooLong(BaseException):
    """A bad value got through: the command started its work (not an Exception, so no
    handler of the command line turns it into an error message)."""


def _alarm(_signum: int, _frame: object) -> None:
    raise _RanTooLong


def _run(argv: list[str], capsys, limit: int = 20) -> tuple[int, str]:
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(limit)
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code  # type: ignore[assignment]
    except _RanTooLong:
        code = -1
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return int(code), capsys.readouterr().err


def test_every_option_refuses_bad_input_on_one_line(tmp_path: Path, capsys) -> None:
    (tmp_path / "a-file").write_text("x", encoding="utf-8")
    (tmp_path / "table.csv").write_text("case_id,status\n", encoding="utf-8")
    cases = list(_cases(tmp_path))
    assert len(cases) > 100  # every subcommand's options
    problems = []
    for argv, label in cases:
        code, err = _run(argv, capsys)
        lines = [line for line in err.splitlines() if line.strip()]
        if code != 2 or len(lines) != 1 or "Traceback" in err:
            problems.append(f"{label}: status {code}, stderr {err!r}")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["geometry", "--q", "0.5", "0.1", "0.1"], "stroke range"),
        (["simulate", "--reading", "tenths"], "tens, literal"),
        (["simulate", "--set", "Lambda=3"], "does not apply"),
        (["simulate", "--set", "K=abc"], "number"),
        (["sweep", "run", "--grid", "K=abc", "--dry-run"], "--grid"),
        (["sweep", "run", "--grid", "K=-1,2", "--dry-run"], "> 0"),
        (["sweep", "run", "--reading", "tenths", "--dry-run"], "reading"),
        (["sweep", "run", "--set", "K=3", "--dry-run"], "unrecognized arguments: --set"),
        (["simulate", "--settin", "x.toml"], "unrecognized arguments: --settin"),
        (["dashboard", "--pixel-ratio", "0.05"], "from 0.1 to 4"),
        (["dashboard", "--pixel-ratio", "5"], "from 0.1 to 4"),
    ],
)
def test_input_refused_by_the_command_is_one_line(argv: list[str], words: str, capsys) -> None:
    code, err = _run(argv, capsys)
    assert code == 2 and words in err and err.strip().count("\n") == 0, err
    assert "Traceback" not in err


def test_missing_output_folders_are_created(tmp_path: Path, capsys) -> None:
    out = tmp_path / "missing" / "dir" / "geometry.png"
    assert main(["geometry", "--out", str(out)]) == 0
    assert out.is_file()


def test_reading_help_names_the_presets_that_exist() -> None:
    """``--reading``'s help (typed in the command module so ``hha --help`` needs no numpy)
    lists exactly hha_ctrl.fuzzy's readings, shapes and defaults."""
    from hha_cli.commands.simulate import READINGS_HELP
    from hha_ctrl.fuzzy import DEFAULT_READING, DEFAULT_SHAPE, SHAPES, reading_names

    expected = (
        f"readings {', '.join(reading_names())}; shapes {', '.join(SHAPES)}; "
        f"default {DEFAULT_READING}/{DEFAULT_SHAPE}"
    )
    assert expected == READINGS_HELP
    helps = {
        words: action.help
        for words, parser in leaf_parsers(build_parser())
        for action in parser._actions
        if "--reading" in action.option_strings
    }
    assert {"simulate", "sweep run"} <= {" ".join(w) for w in helps}
    for words in (("simulate",), ("sweep", "run")):
        assert READINGS_HELP in helps[words], words
