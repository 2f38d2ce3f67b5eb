"""The one pythonfmu slave base (fmu/table_slave.py): its table check and its hold of the
messages a slave logs while it is made."""

from __future__ import annotations

import pytest

from fmu.table_slave import TableSlave, Variable, check_table


@pytest.mark.parametrize("module", ["fmu.hha_slave", "fmu.controller_slave",
                                    "fmu.demo_plant_slave"])  # fmt: skip
def test_the_three_slave_tables_pass_the_check(module: str) -> None:
    import importlib

    check_table(importlib.import_module(module).VARIABLES)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ((Variable("x", "input", "Real", "m", "x"), Variable("x", "output", "Real", "m", "y")),
         "duplicate"),
        ((Variable("n", "fixed", "Integer", "1", "n"),), "need a unit"),
        ((Variable("r", "input", "Real", None, "r"),), "need a unit"),
        ((Variable("c", "calculated", "Integer", None, "c"),), "calculated parameters"),
        ((Variable("s", "input", "Complex", None, "s"),), "unknown kind"),
    ],
)  # fmt: skip
def test_a_bad_table_is_refused_when_the_slave_class_is_made(table, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_table(table)
    with pytest.raises(ValueError, match=match):
        type("Bad", (TableSlave,), {"VARIABLES": table})


def test_messages_logged_while_the_slave_is_made_wait_for_the_next_call(monkeypatch) -> None:
    """Nothing is queued for pythonfmu when the constructor returns (a host may free the
    instance then; fmu/README.md), and the next FMI call queues what it logged, in order."""
    from fmu.hha_slave import HHA

    monkeypatch.setenv("HHA_FMU_CORE", "python")
    slave = HHA(instance_name="held", resources=None)
    assert slave.log_queue == []
    slave.get_real([0])
    assert [m.msg for m in slave.log_queue] == ["plant core: python (HHA_FMU_CORE=python)"]
    slave.get_real([999])
    assert slave.log_queue[-1].msg == "fmi2GetReal: valueReference 999 is not a Real variable"
