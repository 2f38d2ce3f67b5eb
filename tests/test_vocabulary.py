"""``hha_vocabulary``: one spelling of each name, the standard library only."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import hha_vocabulary as vocab

ROOT = Path(__file__).resolve().parent.parent


def test_it_imports_only_the_standard_library() -> None:
    tree = ast.parse((ROOT / "hha_vocabulary" / "__init__.py").read_text(encoding="utf-8"))
    modules = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
               for a in n.names}  # fmt: skip
    modules |= {n.module.split(".")[0] for n in ast.walk(tree)
                if isinstance(n, ast.ImportFrom) and n.module}  # fmt: skip
    assert modules <= set(sys.stdlib_module_names) | {"__future__"}, modules


def test_kinds_number_the_controllers_from_one() -> None:
    assert vocab.CONTROLLER_KINDS == {"smc": 1, "smc-eso": 2, "fsmc-eso": 3}


@pytest.mark.parametrize(
    ("raw", "expected"),
    [(None, "auto"), ("", "auto"), ("  ", "auto"), ("C", "c"), (" python ", "python"),
     ("auto", "auto")],
)  # fmt: skip
def test_core_choice_reads_the_switch(raw: str | None, expected: str) -> None:
    environ = {} if raw is None else {"X_CORE": raw}
    assert vocab.core_choice("X_CORE", environ) == expected


def test_core_choice_refuses_anything_else_in_one_line() -> None:
    with pytest.raises(ValueError) as err:
        vocab.core_choice("HHA_FMU_CORE", {"HHA_FMU_CORE": "fast"})
    assert str(err.value) == (
        "HHA_FMU_CORE='fast' is not a core; allowed: auto, c, python (or unset)"
    )


def test_the_plant_fmu_names_an_unknown_core_switch(hha_fmu_dir: Path, monkeypatch) -> None:
    """HHA_FMU_CORE goes through the same parser as HHA_CTRL_CORE; an FMU cannot refuse to
    instantiate over it, so it logs the refusal as a warning and takes ``auto``."""
    from hha_experiments.fmu_session import FmuSession

    monkeypatch.setenv("HHA_FMU_CORE", "fast")
    with FmuSession(hha_fmu_dir) as session:
        session.initialize()  # the slave passes its constructor's messages on here
        core = session.slave.getString([session.vr["plant_core"]])[0].decode()
    said = [m for s, m in session.records if s == 1]
    assert "HHA_FMU_CORE='fast' is not a core; allowed: auto, c, python (or unset); " \
           "taking auto" in said, said  # fmt: skip
    assert core == "c"
