"""Each pythonfmu slave's variable table, made under the test, against the modelDescription
of its native twin (C, built by the project from the same table): names, value
references, types, units, causality, variability, initial, start values, bounds and
descriptions. The interface of the Python FMU and of the C twin is one."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from fmu.table_slave import FMI_ATTRIBUTES, Variable

#: (slave module, its table function, the fixture of its native twin).
SLAVES = (
    ("fmu.hha_slave", "_variables", "native_fmu_path"),
    ("fmu.controller_slave", "_variables", "native_controller_fmu_path"),
    ("fmu.demo_plant_slave", "_table", "native_demo_plant_fmu_path"),
)


def _number(text: str | None) -> float | None:
    return None if text is None else float(text)


def _start(var: Variable) -> object:
    if var.start is None:
        return None
    if var.type_name == "Boolean":
        return "true" if var.start else "false"
    return float(var.start)


def _described(m) -> object:
    if m.start is None:
        return None
    return m.start if m.type == "Boolean" else float(m.start)


@pytest.mark.parametrize(("module", "function", "fixture"), SLAVES)
def test_the_table_is_the_native_twins_interface(request, module: str, function: str,
                                                 fixture: str) -> None:  # fmt: skip
    from fmpy import read_model_description

    table: tuple[Variable, ...] = getattr(importlib.import_module(module), function)()
    path: Path = request.getfixturevalue(fixture)
    described = read_model_description(str(path)).modelVariables
    assert [v.name for v in table] == [m.name for m in described]
    for vr, (var, m) in enumerate(zip(table, described, strict=True)):
        causality, variability, initial = FMI_ATTRIBUTES[var.kind]
        if var.discrete and var.kind in ("input", "output"):
            variability = "discrete"
        assert (m.valueReference, m.type, m.unit) == (vr, var.type_name, var.unit), var.name
        assert (m.causality, m.variability) == (causality, variability), var.name
        if initial is not None:  # (none written: fmpy reports the FMI default)
            assert m.initial == initial, var.name
        assert m.description == var.description, var.name
        assert _described(m) == _start(var), var.name
        assert (_number(m.min), _number(m.max)) == (var.min, var.max), var.name
    by_name = {v.name: v for v in table}
    for var in table:
        for name in var.initial_dependencies:
            assert by_name[name].kind in ("fixed", "tunable", "calculated"), var.name


@pytest.mark.parametrize(("module", "function", "fixture"), SLAVES)
def test_outputs_depend_on_their_start_values(module: str, function: str, fixture: str) -> None:
    table: tuple[Variable, ...] = getattr(importlib.import_module(module), function)()
    deps = {v.name: v.initial_dependencies for v in table if v.kind == "output"}
    if module == "fmu.controller_slave":
        assert all(d == () for d in deps.values())  # sampled outputs: no initial value
        return
    for j in (1, 2, 3):
        assert deps[f"q{j}"] == (f"q{j}_0",) and deps[f"dq{j}"] == (f"dq{j}_0",)
    expected_d = (("q1_0", "dq1_0", "disturbance_gain") if module == "fmu.hha_slave"
                  else ("load1",))  # fmt: skip
    assert deps["D1"] == expected_d
