"""The house rules: imports point down the layers, and functions are short.

The layers, highest first, are the import-linter contract in ``pyproject.toml``
(``hha_cli`` > ``dashboard`` > ``hha_experiments`` > ``fmu`` > ``hha_ctrl`` >
``hha_plant``): ``lint-imports`` checks every import, also one inside a function, and a
second contract keeps FMI, Dask and web libraries out of the plant and the control law.
``./test.sh`` runs it before pytest; the tests here run it too, show that it catches a
planted upward import, and hold the contract to the folders. No function (or method) in
any Python file of the project, outside generated code, is longer than
:data:`MAX_FUNCTION_LINES` lines, and no module takes a ``_private`` name from another
project module.
"""

from __future__ import annotations

import ast
import functools
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MAX_FUNCTION_LINES = 60
GENERATED = {Path("hha_plant/generated_dynamics.py")}
#: Folders that hold no project source (virtual environments, builds, mutation copies).
NOT_SOURCE = {".git", ".venv", "build", "dist", "mutants", "__pycache__", "node_modules",
              ".hypothesis", ".pytest_cache", "test-artifacts"}  # fmt: skip
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def top_level_packages() -> set[str]:
    return {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"tests"}


def lint_imports(root: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(LINT_IMPORTS), "--config", str(root / "pyproject.toml"), "--no-cache"],
        cwd=root, capture_output=True, text=True, timeout=300,
        env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(root)},
    )  # fmt: skip


def test_the_layers_contract_names_every_top_level_package() -> None:
    config = pyproject()["tool"]["importlinter"]
    layers = next(c for c in config["contracts"] if c["type"] == "layers")["layers"]
    assert set(layers) == set(config["root_packages"]) == top_level_packages()
    packaged = {name.split(".")[0] for name in pyproject()["tool"]["setuptools"]["packages"]}
    assert packaged == top_level_packages()


def test_imports_point_down() -> None:
    result = lint_imports(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_the_contract_catches_an_upward_import(tmp_path: Path) -> None:
    """A planted import of the dashboard, inside a function of the plant, breaks it."""
    for package in top_level_packages():
        shutil.copytree(ROOT / package, tmp_path / package,
                        ignore=shutil.ignore_patterns("_build", "__pycache__"))  # fmt: skip
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    (tmp_path / "hha_plant" / "planted.py").write_text("def f():\n    import dashboard.app\n")
    result = lint_imports(tmp_path)
    assert result.returncode == 1, result.stdout
    assert "hha_plant.planted -> dashboard.app" in result.stdout


@functools.cache
def python_files() -> tuple[Path, ...]:
    """Every Python file of the project, in every folder (generated code left out)."""
    found = []
    for folder, subfolders, files in os.walk(ROOT):
        subfolders[:] = [d for d in subfolders if d not in NOT_SOURCE]
        found += [Path(folder, f) for f in files if f.endswith(".py")]
    return tuple(sorted(p for p in found if p.relative_to(ROOT) not in GENERATED))


def long_functions(path: Path, root: Path = ROOT) -> list[str]:
    """``file:line name (lines)`` of each function of ``path`` over the limit."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            length = node.end_lineno - first + 1  # type: ignore[operator]
            if length > MAX_FUNCTION_LINES:
                out.append(f"{path.relative_to(root)}:{node.lineno} {node.name} ({length})")
    return out


def test_no_function_is_longer_than_60_lines() -> None:
    long = [f for p in python_files() for f in long_functions(p)]
    assert not long, "functions over 60 lines: " + ", ".join(long)


@pytest.mark.parametrize("folder", ["hha_experiments/sweep", "hha_cli/commands", "tests/fmu_hosts"])
def test_the_length_check_reaches_nested_folders(folder: str) -> None:
    assert any(p.parent == ROOT / folder for p in python_files())


def test_the_length_check_sees_a_long_function(tmp_path: Path) -> None:
    lines = [f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES)]
    source = "def f():\n" + "".join(lines) + "\n\ndef g():\n" + "".join(lines[1:])
    (tmp_path / "long.py").write_text(source)  # f: 61 lines, g: 60
    assert long_functions(tmp_path / "long.py", tmp_path) == ["long.py:1 f (61)"]


def _is_project_module(dotted: str, root: Path) -> bool:
    """``dotted`` names a module of the project (a package folder, a file, or a test helper
    module such as ``fmi_state_machine``), not a name inside one."""
    for base in (root, root / "tests"):
        path = base.joinpath(*dotted.split("."))
        if (path / "__init__.py").is_file() or path.with_suffix(".py").is_file():
            return True
    return False


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _imported_privates(tree: ast.AST, where: Path, root: Path) -> tuple[list[str], set[str]]:
    """The ``_private`` names imported from project modules, and the names bound to
    imported project modules."""
    found, modules = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module != "__future__":
            if not _is_project_module(node.module, root):
                continue
            found += [f"{where}:{node.lineno} from {node.module} import {a.name}"
                      for a in node.names if _private(a.name)]  # fmt: skip
            modules |= {a.asname or a.name for a in node.names
                        if _is_project_module(f"{node.module}.{a.name}", root)}  # fmt: skip
        elif isinstance(node, ast.Import):
            for a in node.names:
                if not _is_project_module(a.name, root):
                    continue
                if any(_private(part) for part in a.name.split(".")):
                    found.append(f"{where}:{node.lineno} import {a.name}")
                modules.add(a.asname or a.name.split(".")[0])
    return found, modules


def private_imports(path: Path, root: Path = ROOT) -> list[str]:
    """Where ``path`` takes a ``_private`` name from another project module: ``from m import
    _x``, a ``_private`` module in an import, or ``m._x`` on an imported project module."""
    tree = ast.parse(path.read_text())
    found, modules = _imported_privates(tree, path.relative_to(root), root)
    return found + [
        f"{path.relative_to(root)}:{node.lineno} {node.value.id}.{node.attr}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute) and _private(node.attr)
        and isinstance(node.value, ast.Name) and node.value.id in modules
    ]  # fmt: skip


def test_no_module_takes_a_private_name_from_another() -> None:
    found = [f for p in python_files() for f in private_imports(p)]
    assert not found, "private names taken from other modules: " + ", ".join(found)


def test_the_private_name_check_sees_each_form(tmp_path: Path) -> None:
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (tmp_path / "pkg" / "mod.py").write_text("_hidden = 1\nshown = 2\n")
    (tmp_path / "use.py").write_text(
        "import argparse\nfrom pkg.mod import _hidden, shown\nfrom pkg import mod\n"
        "import pkg.mod as m\nx = mod._hidden + m._hidden + mod.shown\n"
        "y = argparse._SubParsersAction\n"
    )
    assert private_imports(tmp_path / "use.py", tmp_path) == [
        "use.py:2 from pkg.mod import _hidden", "use.py:5 mod._hidden", "use.py:5 m._hidden",
    ]
