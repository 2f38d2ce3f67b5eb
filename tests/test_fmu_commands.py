"""``hha build-fmu``."""

from __future__ import annotations

from pathlib import Path

from hha_cli import main


def test_build_fmu_writes_a_valid_fmu(tmp_path: Path, hha_fmu_path: Path, capsys) -> None:
    from fmpy.validation import validate_fmu

    out = tmp_path / "sub" / "Plant.fmu"
    assert main(["build-fmu", "-o", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []
    assert out.read_bytes() == hha_fmu_path.read_bytes()  # same sources, same bytes


def test_build_fmu_rejects_a_non_fmu_path(tmp_path: Path, capsys) -> None:
    assert main(["build-fmu", "-o", str(tmp_path / "HHA.zip")]) == 2
    assert "must end in .fmu" in capsys.readouterr().out
    assert not (tmp_path / "HHA.zip").exists()
