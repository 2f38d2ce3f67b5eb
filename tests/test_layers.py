"""The house rules, read from the source with ``ast``: imports point down, functions are short.

Layer order, lowest first (README "What is in here"):
``hha_plant`` < ``hha_ctrl`` (the control law: its root modules) < ``fmu`` <
``hha_ctrl.experiments`` < ``dashboard`` < ``hha_cli``. A module may import its own
layer and the layers below; the control law never imports fmpy, ``fmu``, ``dashboard``
or the experiments. Every import counts, also one inside a function. No function (or
method) outside generated code is longer than :data:`MAX_FUNCTION_LINES` lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Layer of each project package (a longer prefix wins: hha_ctrl.experiments over hha_ctrl).
LAYERS: dict[str, int] = {
    "hha_plant": 0,
    "hha_ctrl": 1,
    "fmu": 2,
    "hha_ctrl.experiments": 3,
    "dashboard": 4,
    "hha_cli": 5,
}
#: What the control law must not import (besides the layers above it).
CONTROL_LAW_FORBIDDEN = ("fmpy", "fmu", "dashboard", "hha_ctrl.experiments")
MAX_FUNCTION_LINES = 60
GENERATED = {Path("hha_plant/_generated_dynamics.py")}


def layer_of(module: str) -> tuple[str, int] | None:
    """(package, layer) of a dotted module name, or None outside the project."""
    best = None
    for package, layer in LAYERS.items():
        if (module == package or module.startswith(package + ".")) and (
            best is None or len(package) > len(best[0])
        ):
            best = (package, layer)
    return best


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules() -> list[Path]:
    return sorted(p for package in LAYERS for p in (ROOT / package.replace(".", "/")).glob("*.py"))


def imported_modules(tree: ast.AST, this: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``tree`` (relative ones resolved)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = this.split(".")[: -node.level] if not this.endswith("__init__") else []
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names if base]
    return out


def test_layer_table_covers_every_package() -> None:
    packages = {p.parent.relative_to(ROOT).as_posix().replace("/", ".")
                for p in ROOT.glob("*/__init__.py")}  # fmt: skip
    assert packages - {"tests"} <= set(LAYERS), packages


@pytest.mark.parametrize("path", project_modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_imports_point_down(path: Path) -> None:
    this = module_name(path)
    own = layer_of(this)
    assert own is not None
    tree = ast.parse(path.read_text(encoding="utf-8"))
    control_law = own[0] == "hha_ctrl"
    for line, name in imported_modules(tree, this):
        if control_law:
            bad = [f for f in CONTROL_LAW_FORBIDDEN if name == f or name.startswith(f + ".")]
            assert not bad, f"{this}:{line}: the control law imports {name}"
        target = layer_of(name)
        if target is not None:
            assert target[1] <= own[1], (
                f"{this}:{line} (layer {own[0]}) imports {name} from the higher layer {target[0]}"
            )


def python_files() -> list[Path]:
    files = [*project_modules(), *ROOT.glob("scripts/*.py"), *ROOT.glob("tests/**/*.py")]
    return sorted(p for p in files if p.relative_to(ROOT) not in GENERATED)


def long_functions(path: Path) -> list[str]:
    """``file:line name (lines)`` of each function of ``path`` over the limit."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            length = node.end_lineno - first + 1  # type: ignore[operator]
            if length > MAX_FUNCTION_LINES:
                out.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({length})")
    return out


def test_no_function_is_longer_than_60_lines() -> None:
    long = [f for p in python_files() for f in long_functions(p)]
    assert not long, "functions over 60 lines: " + ", ".join(long)


def test_the_checks_catch_a_violation() -> None:
    """The import walk sees an upward import inside a function, and a relative one."""
    tree = ast.parse("def f():\n    import dashboard.app\nfrom . import cosim\n")
    names = [n for _, n in imported_modules(tree, "hha_ctrl.experiments.figures")]
    assert "dashboard.app" in names and "hha_ctrl.experiments.cosim" in names
    assert layer_of("dashboard.app") == ("dashboard", 4)
    assert layer_of("hha_ctrl.experiments.cosim") == ("hha_ctrl.experiments", 3)
    assert layer_of("hha_ctrl.eso") == ("hha_ctrl", 1) and layer_of("numpy") is None
