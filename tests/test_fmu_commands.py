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


def test_build_fmu_native_twins(tmp_path: Path, native_controller_fmu_path: Path,
                                native_demo_plant_fmu_path: Path, capsys) -> None:  # fmt: skip
    """``--native`` with ``--controller`` or ``--demo-plant``: the native twins, the same
    bytes as the builders' (reproducible builds)."""
    for flag, built in (("--controller", native_controller_fmu_path),
                        ("--demo-plant", native_demo_plant_fmu_path)):  # fmt: skip
        out = tmp_path / f"{built.stem}.fmu"
        assert main(["build-fmu", "--native", flag, "-o", str(out)]) == 0
        assert f"wrote {out}" in capsys.readouterr().out
        assert out.read_bytes() == built.read_bytes()
