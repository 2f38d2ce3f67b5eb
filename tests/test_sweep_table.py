"""The sweep's results table (``hha_experiments.sweep.table``): its columns and rows, the
CSV round trip, the last row of a case winning, and the one rule of which cases still run
(resume, ``--retry-errors``). No FMU: the rows are made here."""

from __future__ import annotations

import math
import os
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from helpers import run_in_c_locale

from hha_experiments.metrics import JointMetrics
from hha_experiments.sweep.spec import PARAMETERS, SweepCase, case_id
from hha_experiments.sweep.table import (
    FIXED_COLUMNS,
    METRIC_COLUMNS,
    METRIC_FIELDS,
    CaseResult,
    ResultTable,
    done_case_ids,
    pending_cases,
    read_results,
    result_row,
    table_columns,
    write_results,
)


def _case(controller: str = "smc", k1: float = 20.0) -> SweepCase:
    parameters = {"K1": k1}
    return SweepCase(case_id(controller, parameters, 4.0, 1e-3), controller,
                     tuple(parameters.items()), 4.0, 1e-3)  # fmt: skip


def _metrics(joint: int, base: float) -> JointMetrics:
    values = {f.name: base + i for i, f in enumerate(fields(JointMetrics)) if f.type != "str"}
    values.update(controller="smc", joint=joint)
    return JointMetrics(**values)  # type: ignore[arg-type]


def test_columns_are_fixed_then_parameters_in_registry_order_then_metrics() -> None:
    names = list(PARAMETERS)
    columns = table_columns([names[3], "not-a-parameter", names[1]])
    assert columns == (*FIXED_COLUMNS, names[1], names[3], *METRIC_COLUMNS)
    assert METRIC_COLUMNS[:4] == ("peak_error_1", "peak_error_2", "peak_error_3", "rms_error_1")
    assert len(METRIC_COLUMNS) == 3 * len(METRIC_FIELDS)


def test_a_completed_row_carries_each_joints_metrics_and_an_error_row_nan() -> None:
    case = _case()
    metrics = tuple(_metrics(j, 10.0 * j) for j in (1, 2, 3))
    row = result_row(CaseResult(case, "completed", "ok", 4.0, metrics, 0.5), "abc")
    assert row["case_id"] == case.case_id and row["controller"] == "smc"
    assert (row["reading"], row["status"], row["message"]) == ("", "completed", "ok")
    assert (row["t_end"], row["step"], row["t_reached"]) == (4.0, 1e-3, 4.0)
    assert (row["elapsed_s"], row["fmu_sha256"], row["K1"]) == (0.5, "abc", 20.0)
    for m in METRIC_FIELDS:
        for j in (1, 2, 3):
            assert row[f"{m}_{j}"] == getattr(metrics[j - 1], m)
    error = result_row(CaseResult(case, "error", "boom", math.nan, None, 0.1), "abc")
    assert all(math.isnan(error[c]) for c in METRIC_COLUMNS)  # type: ignore[arg-type]
    assert set(row) == set(error) == {*FIXED_COLUMNS, "K1", *METRIC_COLUMNS}


def test_the_csv_round_trips_exactly_and_the_last_row_of_a_case_wins(tmp_path: Path) -> None:
    a, b = _case(k1=20.0), _case(k1=0.1 + 0.2)
    columns = table_columns(["K1"])
    first = result_row(CaseResult(a, "error", "x, \"quoted\"", math.nan, None, 0.25), "h")
    metrics = tuple(_metrics(j, 1 / 3) for j in (1, 2, 3))
    second = result_row(CaseResult(b, "completed", "", 4.0, metrics, 1.5), "h")
    again = {k: v for k, v in first.items() if k != "K1"} | {"status": "diverged",
                                                              "t_reached": 1.25}  # fmt: skip
    path = tmp_path / "sweep.csv"
    write_results(path, columns, [first, second, again])
    assert os.listdir(tmp_path) == ["sweep.csv"]  # the temporary file is gone
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header == ",".join(columns)
    table = read_results(path)
    assert table.columns == columns and table.parameter_names == ("K1",)
    # one row per case id, in the order of their last rows
    assert [r["case_id"] for r in table.rows] == [b.case_id, a.case_id]
    assert table.rows[1]["status"] == "diverged" and table.rows[1]["t_reached"] == 1.25
    assert table.rows[1]["message"] == "x, \"quoted\""
    assert table.rows[0]["K1"] == 0.1 + 0.2
    assert table.rows[0]["rms_error_2"] == _metrics(2, 1 / 3).rms_error
    assert "K1" not in table.rows[1]  # an empty numeric cell is no value
    assert math.isnan(table.rows[1]["peak_error_1"])  # type: ignore[arg-type]
    assert table.rows[0]["reading"] == "" and table.rows[0]["message"] == ""


def test_columns_and_selection_of_a_table() -> None:
    rows = ({"case_id": "a", "controller": "smc", "K1": 1.0},
            {"case_id": "b", "controller": "fsmc-eso", "status": "error"})  # fmt: skip
    table = ResultTable(("case_id", "controller", "status", "K1"), rows)
    k1 = table.column("K1")
    assert k1.dtype == float and k1[0] == 1.0 and math.isnan(k1[1])
    status = table.column("status")
    assert status.dtype == object and list(status) == ["", "error"]
    assert list(table.column("K1", rows[1:])) == [pytest.approx(math.nan, nan_ok=True)]
    assert table.select(controller="smc") == rows[:1]
    assert table.select(controller="fsmc-eso", status="error") == rows[1:]
    assert table.select(controller="smc", status="error") == ()
    assert table.select() == rows


@pytest.mark.parametrize(
    ("text", "message"),
    [("case_id,message\na,b\n", r"no column\(s\) \['status'\]"),
     ("status\nok\n", r"no column\(s\) \['case_id'\]"),
     ("", r"no column\(s\) \['case_id', 'status'\]"),
     ("case_id,status\na,completed,extra\n", "a row has more cells than the header")],
)  # fmt: skip
def test_a_file_that_is_not_a_results_table_is_refused_by_name(
    tmp_path: Path, text: str, message: str
) -> None:
    path = tmp_path / "other.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=message) as err:
        read_results(path)
    assert str(err.value).startswith(str(path))


def test_a_failed_write_keeps_the_old_table_and_leaves_no_temporary_file(
    tmp_path: Path,
) -> None:
    path = tmp_path / "sweep.csv"
    write_results(path, ["case_id", "status"], [{"case_id": "a", "status": "completed"}])
    old = path.read_text(encoding="utf-8")

    class Broken(dict):
        def get(self, *_args):  # a row that cannot be written
            raise RuntimeError("broken row")

    with pytest.raises(RuntimeError, match="broken row"):
        write_results(path, ["case_id", "status"], [Broken()])
    assert path.read_text(encoding="utf-8") == old
    assert os.listdir(tmp_path) == ["sweep.csv"]
    assert np.array_equal(read_results(path).column("status"), np.array(["completed"], object))


def test_pending_cases_skip_finished_ones_and_errors_only_without_retry() -> None:
    cases = [_case(k1=k) for k in (1.0, 2.0, 3.0, 4.0)]
    rows = [{"case_id": cases[0].case_id, "status": "completed"},
            {"case_id": cases[1].case_id, "status": "error"},
            {"case_id": cases[3].case_id, "status": "diverged"}]  # fmt: skip
    assert done_case_ids(rows) == {cases[0].case_id, cases[1].case_id, cases[3].case_id}
    assert done_case_ids(rows, retry_errors=True) == {cases[0].case_id, cases[3].case_id}
    assert pending_cases(cases, rows) == [cases[2]]
    assert pending_cases(cases, rows, retry_errors=True) == [cases[1], cases[2]]
    assert pending_cases(cases[::-1], [], retry_errors=True) == cases[::-1]  # spec order


def test_a_message_with_line_breaks_round_trips(tmp_path: Path) -> None:
    """csv's own quoting, not the platform's newline translation, decides the bytes."""
    case = _case()
    message = "RuntimeError: first line\r\nsecond line\rthird\n"
    row = result_row(CaseResult(case, "error", message, math.nan, None, 0.1), "h")
    path = tmp_path / "sweep.csv"
    write_results(path, table_columns(["K1"]), [row])
    assert read_results(path).rows[0]["message"] == message


def test_tables_are_utf8_whatever_the_locale(tmp_path: Path) -> None:
    """A table is written and read as UTF-8, also where the locale's encoding is not (here
    ASCII: the C locale without coercion, in a child interpreter that reads this process's
    table and writes its own). Both functions also run here, so that a mutation run maps
    this test to them (it sees calls in the test's own process only)."""
    columns, text = ["case_id", "status", "message"], "\u00b5 \u03bb"
    ours, theirs = tmp_path / "ours.csv", tmp_path / "theirs.csv"
    write_results(ours, columns, [{"case_id": "a", "status": "error", "message": text}])
    code = (
        "import sys\nfrom pathlib import Path\n"
        "from hha_experiments.sweep.table import read_results, write_results\n"
        "table = read_results(sys.argv[1])\n"
        "write_results(Path(sys.argv[2]), table.columns, table.rows)\n"
        "print(ascii(table.rows[0]['message']))\n"
    )
    assert run_in_c_locale(code, str(ours), str(theirs)) == ["'\\xb5 \\u03bb'"]
    expected = f"case_id,status,message\r\na,error,{text}\r\n".encode()
    assert ours.read_bytes() == theirs.read_bytes() == expected
    assert read_results(theirs).rows[0]["message"] == text
