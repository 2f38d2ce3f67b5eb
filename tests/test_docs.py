"""The READMEs say what the commands do: usage lines from the parsers, the shipped example
spec, and the numbers of the cheap runs, re-run and compared (issue #22).

The paper scenario and the demo plant's loop take well under a second each on the native
FMU; the dear numbers (the benchmark, the claims study) are checked elsewhere against
their committed JSON.
"""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import pytest

from hha_cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
USAGE_FILES = ("README.md", "dashboard/README.md", "hha_experiments/README.md")


def _run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code  # type: ignore[assignment]
    out = capsys.readouterr()
    return int(code or 0), out.out + out.err


@pytest.mark.parametrize("name", USAGE_FILES)
def test_the_usage_blocks_are_what_the_parsers_say(name: str) -> None:
    from hha_cli.usage import BEGIN, update

    text = (ROOT / name).read_text(encoding="utf-8")
    assert BEGIN.search(text), f"{name} has no usage block"
    assert update(text) == text, f"stale usage block in {name}: python -m hha_cli.usage {name}"


def test_the_readme_usage_block_names_every_command() -> None:
    from hha_cli.usage import usage_lines

    lines = usage_lines()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert all(line in text for line in lines)
    assert {line.split(" [")[0].split(" TABLE")[0] for line in lines} >= {
        "hha simulate", "hha claims", "hha sweep run", "hha dashboard", "hha geometry",
    }  # fmt: skip


def test_the_example_sweep_spec_ships_and_runs_dry(tmp_path: Path, capsys) -> None:
    spec = ROOT / "docs" / "examples" / "sweep.toml"
    body = spec.read_text(encoding="utf-8")
    assert f"```toml\n{body}```" in (ROOT / "docs" / "sweeps.md").read_text(encoding="utf-8")
    tomllib.loads(body)
    code, out = _run(["sweep", "run", "--spec", str(spec), "--dry-run",
                      "--out", str(tmp_path / "s.csv")], capsys)  # fmt: skip
    assert code == 0, out
    assert out.splitlines()[0] == "72 cases, 0 already in " + str(tmp_path / "s.csv"), out


def test_the_fastest_fmu_is_the_default_where_the_readme_says_so() -> None:
    from hha_cli.usage import usage_leaves

    own_default = {"bench", "build-ssp"}  # the README names these two as exceptions
    seen = set()
    for name, parser in usage_leaves(build_parser()):
        for action in parser._actions:
            if "--fmu" in action.option_strings and name not in own_default:
                seen.add(name)
                assert action.default is None, f"hha {name} --fmu defaults to {action.default!r}"
    assert seen == {"simulate", "figures", "claims", "sweep run", "tune", "dashboard"}
    text = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    assert ("The default of `simulate`, `figures`, `claims`, `sweep run`, `tune` and "
            "`dashboard` is the fastest available") in text  # fmt: skip


def _readme_runs() -> list[tuple[str, str, int]]:
    """(command, printed outcome, exit status) of the README's ``# ->`` comments."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    runs = []
    for command, said in re.findall(r"^(hha simulate [^\n]*)\n# -> ([^\n]*)$", text, re.M):
        status = re.search(r" \(exit (\d+)\)$", said)
        runs.append((command, said[: status.start()] if status else said,
                     int(status.group(1)) if status else 0))  # fmt: skip
    return runs


def test_the_readme_settings_examples_print_what_it_says(
    tmp_path: Path, monkeypatch, capsys, native_fmu_path: Path
) -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    toml = re.search(r"cat > case.toml <<'TOML'\n(.*?)\nTOML\n", text, re.S)
    assert toml, "the README's case.toml example"
    (tmp_path / "case.toml").write_text(toml.group(1) + "\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    runs = _readme_runs()
    assert len(runs) >= 4
    for command, said, status in runs:
        argv = [*shlex.split(command)[1:], "--fmu", str(native_fmu_path)]
        code, out = _run(argv, capsys)
        assert code == status and said in out, (command, code, out)


def _cells(row: str) -> list[str]:
    return [c.strip() for c in row.strip().strip("|").split("|")]


def test_the_paper_numbers_in_the_readme_and_metrics_md_are_a_rerun(native_fmu_path: Path) -> None:
    """``hha figures --out hha_ctrl/results`` wrote metrics.md; the README's table rounds it."""
    from hha_experiments.figures import run_paper_scenario
    from hha_experiments.metrics import joint_metrics, metrics_markdown

    runs = run_paper_scenario(native_fmu_path)
    metrics = {name: joint_metrics(r.data, name) for name, r in runs.items()}
    rows = tuple(m for ms in metrics.values() for m in ms)
    committed = (ROOT / "hha_ctrl" / "results" / "metrics.md").read_text(encoding="utf-8")
    assert committed.strip() == metrics_markdown(rows).strip()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    for name, ms in metrics.items():
        row = re.search(rf"^\| {name} \|.*$", text, re.M)
        assert row, name
        expected = [
            name,
            " / ".join(f"{m.rms_error * 1e3:.2f}" for m in ms),
            " / ".join(f"{m.settling_time:.2f}" for m in ms),
            " / ".join(f"{m.peak_thrust:.0f}" for m in ms),
            " / ".join(f"{m.chattering:.1e}".replace("e+0", "e") for m in ms),
        ]
        assert _cells(row.group(0)) == expected, name
    settle = [m.settling_time for ms in metrics.values() for m in ms]
    est = [m.estimate_rms_error for n in ("smc-eso", "fsmc-eso") for m in metrics[n]]
    ratio = sum(m.chattering for m in metrics["smc"]) / sum(
        m.chattering for m in metrics["smc-eso"])  # fmt: skip
    words = " ".join(text.split())
    assert f"converge (1 mm in {min(settle):.2f}-{max(settle):.2f} s)" in words
    assert f"(RMS error {min(est):.1f}-{max(est):.1f} N" in words
    assert f"SMC-ESO chatters about {ratio:.1f}x less than SMC" in words


def test_the_demo_plant_numbers_in_the_fmu_readme_are_what_the_command_prints(
    tmp_path: Path, controller_fmu_path: Path, demo_plant_fmu_path: Path, capsys
) -> None:
    from fmu.ssp import build_ssp

    path = build_ssp(tmp_path / "demo.ssp", "demo", fmus=(controller_fmu_path, demo_plant_fmu_path))
    code, out = _run(["simulate", "--ssp", str(path)], capsys)
    assert code == 0, out
    peaks = re.findall(r"joint \d: peak\|e\|\(t>=0\.2s\) (\S+) mm", out)
    text = " ".join((ROOT / "fmu" / "README.md").read_text(encoding="utf-8").split())
    said = re.search(r"peak \|e\| after 0\.2 s (\S+), (\S+), (\S+) mm \(printed by", text)
    assert said and list(said.groups()) == peaks, (said and said.groups(), peaks)


def test_the_bench_numbers_in_docs_are_the_committed_run() -> None:
    """docs/bench.md's tables quote ``hha bench --json docs/bench.json`` (not re-run:
    timings are the machine's; the JSON is the record)."""
    import json

    d = json.loads((ROOT / "docs" / "bench.json").read_text(encoding="utf-8"))
    t = {k: v["value"] for k, v in d["targets"].items()}
    names = ("smc", "smc-eso", "fsmc-eso")

    def three(key: str, fmt: str) -> str:
        return " / ".join(format(t[f"{key}.{n}"], fmt) for n in names)

    expected = {
        "| `HHA.fmu` / pythonfmu floor (pairs) |": f"{t['pythonfmu_over_floor']:.2f}",
        "| `HHA_native` / native floor (pairs) |": f"{t['native_over_floor']:.2f}",
        "| one `HHA_native` `fmi2DoStep` |": f"{t['native_dostep_us']:.2f} us",
        "| loop through `HHA.fmu` / floor: SMC / SMC-ESO / FSMC-ESO |":
            three("loop_over_floor", ".2f"),
        "| loop through `HHA.fmu`, x real time |": three("real_time_factor", ".1f"),
        "| loop through `HHA_native`, us per step |": three("native_loop_us", ".1f"),
        "| loop of the two native FMUs (SSP master) / native floor |":
            three("closed_loop_over_floor", ".2f"),
        "| sweep on 2 workers, cases/s |": f"{t['sweep_cases_per_s']:.2f}",
        "| compiled loop per step / one `HHA_native` `fmi2DoStep` |":
            three("engine_over_dostep", ".2f"),
        "| sweep on the compiled engine, 2 workers, cases/s |":
            f"{t['compiled_sweep_cases_per_s']:.2f}",
        "| fuzzy, 3 joints (`fuzzy_us`) |": f"{d['fuzzy_us']:.2f} us",
    }  # fmt: skip
    text = (ROOT / "docs" / "bench.md").read_text(encoding="utf-8")
    for head, value in expected.items():
        row = next((line for line in text.splitlines() if line.startswith(head)), None)
        assert row is not None, head
        assert _cells(row)[1] == value, (row, value)


#: The headings every package README opens with, in this order (after its title and a
#: paragraph of purpose and layer): one layout, so a reader finds the same room in each.
PACKAGE_README_LAYOUT = ("Where to start reading", "Files", "How it is tested")
#: Folders below a package that hold build output, not sources.
_NOT_SOURCES = {"_build", "__pycache__"}


def _layer_packages() -> list[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return list(config["tool"]["importlinter"]["root_packages"])


def _source_files(package: Path) -> set[str]:
    """Every .py, .c and .h file below ``package`` (its build output left out), relative."""
    return {
        p.relative_to(package).as_posix()
        for p in package.rglob("*")
        if p.suffix in {".py", ".c", ".h"} and not _NOT_SOURCES & set(p.parts)
    }


def _files_table(text: str) -> set[str]:
    """The .py/.c/.h names in the first column of the ``## Files`` section's table rows."""
    section = re.search(r"^## Files\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert section, "no ## Files section"
    named: set[str] = set()
    for row in re.findall(r"^\|([^|\n]*)\|", section.group(1), re.M):
        named |= set(re.findall(r"`([\w./-]+\.(?:py|c|h))`", row))
    return named


@pytest.mark.parametrize("package", _layer_packages())
def test_every_package_readme_has_the_layout_and_lists_its_files(package: str) -> None:
    """Each package README opens with the same three sections, and its files table lists
    every source file of the package (also in subfolders) and names none that is gone."""
    readme = ROOT / package / "README.md"
    assert readme.is_file(), f"{package}/README.md is missing"
    text = readme.read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, re.M)
    assert tuple(headings[: len(PACKAGE_README_LAYOUT)]) == PACKAGE_README_LAYOUT, (
        f"{package}/README.md opens with {headings[:3]}, not {PACKAGE_README_LAYOUT}"
    )
    named, present = _files_table(text), _source_files(ROOT / package)
    assert not present - named, f"{package}/README.md does not list {sorted(present - named)}"
    assert not named - present, f"{package}/README.md names missing {sorted(named - present)}"


def test_the_readme_file_check_sees_an_unlisted_and_a_missing_file(tmp_path: Path) -> None:
    """The check above fails both ways: a file the table leaves out, a name with no file."""
    (tmp_path / "c").mkdir()
    for name in ("__init__.py", "a.py", "c/b.h"):
        (tmp_path / name).write_text("", encoding="utf-8")
    (tmp_path / "_build").mkdir()
    (tmp_path / "_build" / "x.c").write_text("", encoding="utf-8")
    text = (
        "## Files\n\n| file | what |\n|---|---|\n| `__init__.py`, `a.py` | `c/b.h` named here "
        "does not count |\n| `gone.py` | y |\n## Next\n| `c/b.h` | another section |\n"
    )
    named, present = _files_table(text), _source_files(tmp_path)
    assert present == {"__init__.py", "a.py", "c/b.h"}
    assert present - named == {"c/b.h"} and named - present == {"gone.py"}
