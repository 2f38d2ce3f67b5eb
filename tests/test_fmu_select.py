"""``fmu.select``: the one place that picks the plant FMU of a command (issue #11)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from fmu import select
from hha_plant.validators import ParameterError


def test_named_choices_and_paths(monkeypatch, tmp_path: Path, hha_fmu_path: Path,
                                 native_fmu_path: Path) -> None:  # fmt: skip
    import fmu.build
    import fmu.native

    monkeypatch.setattr(fmu.build, "ensure_fmu", lambda: hha_fmu_path)
    monkeypatch.setattr(fmu.native, "ensure_native_fmu", lambda: native_fmu_path)
    assert select.resolve_fmu("python") == hha_fmu_path
    assert select.resolve_fmu("native") == native_fmu_path
    assert select.resolve_fmu(str(native_fmu_path)) == native_fmu_path
    with pytest.raises(ParameterError, match="no FMU file at") as err:
        select.resolve_fmu(tmp_path / "missing.fmu")
    assert err.value.field == "fmu"


def test_default_is_the_fastest_available(monkeypatch, tmp_path: Path) -> None:
    """Native when it is built or a compiler can build it; pythonfmu otherwise."""
    import fmu.native

    built = tmp_path / "HHA_native.fmu"
    monkeypatch.setattr(fmu.native, "default_native_fmu_path", lambda: built)
    assert select.default_choice() == "native"  # gcc is on PATH here
    monkeypatch.setenv("PATH", str(tmp_path))  # no compiler
    monkeypatch.delenv("CC", raising=False)
    assert select.default_choice() == "python"
    built.write_bytes(b"")  # an existing native build is used without a compiler
    assert select.default_choice() == "native"


def test_native_without_a_compiler_is_a_one_line_error(monkeypatch, tmp_path: Path) -> None:
    import fmu.native

    monkeypatch.setattr(fmu.native, "default_native_fmu_path", lambda: tmp_path / "N.fmu")
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(ParameterError, match=r"--fmu native: no C compiler found.*install gcc"):
        select.resolve_fmu("native")


def test_describe_names_the_fmu_and_its_core(hha_fmu_path: Path, native_fmu_path: Path,
                                             tmp_path: Path) -> None:  # fmt: skip
    from fmu.build import build_fmu

    expected = f"HHA_native (native C plant) at {native_fmu_path}"
    assert select.describe_fmu(native_fmu_path) == expected
    assert select.describe_fmu(hha_fmu_path) == f"HHA (pythonfmu, plant core c) at {hha_fmu_path}"
    python_only = build_fmu(tmp_path / "HHA.fmu", with_core=False)
    assert "(pythonfmu, plant core python)" in select.describe_fmu(python_only)
    shutil.copy(native_fmu_path, tmp_path / "renamed.fmu")
    assert select.describe_fmu(tmp_path / "renamed.fmu").startswith("HHA_native (native C")


def test_simulate_says_which_fmu_it_used(native_fmu_path: Path, capsys) -> None:
    from hha_cli import main

    assert main(["simulate", "--controller", "smc", "--t-end", "0.05", "--fmu",
                 str(native_fmu_path)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert f"plant FMU: HHA_native (native C plant) at {native_fmu_path}" in out
    assert "smc: completed" in out


def test_the_command_lines_fmu_choices_are_those_of_select() -> None:
    """``hha_cli.args`` types the choices (``hha --help`` imports no FMU code): the same."""
    from hha_cli.args import FMU_CHOICES

    assert FMU_CHOICES == select.FMU_CHOICES
