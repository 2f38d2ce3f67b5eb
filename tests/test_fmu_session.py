"""``hha_experiments.fmu_session``: the one host-side FMU session, held to its life cycle."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hha_experiments.fmu_session import (
    FREED,
    INITIALIZED,
    INSTANTIATED,
    TERMINATED,
    FmuCallError,
    FmuSession,
    LogRecord,
)
from hha_experiments.results import COLUMNS, RESULT_DTYPE, pack_row


def test_life_cycle_and_files(native_fmu_path: Path) -> None:
    with FmuSession(native_fmu_path) as session:
        directory = session.unzip_dir
        assert session.state == INSTANTIATED and (directory / "modelDescription.xml").is_file()
        # an OK-status message (logging is on) is kept, but is no problem
        assert (0, "plant core: c (native FMU HHA_native)") in session.records
        assert session.problems() == ""
        assert session.problems(at_least=0) == "plant core: c (native FMU HHA_native)"
        session.initialize(0.0, {"q1_0": 0.22, "q2_0": 0.17, "q3_0": 0.10})
        assert session.state == INITIALIZED
        assert session.get_real(["q1", "q2", "q3"]) == [0.22, 0.17, 0.10]
        session.do_step(0.0, 1e-3)
        session.terminate()
        assert session.state == TERMINATED
        session.reset()
        assert session.state == INSTANTIATED
    assert session.state == FREED and not session.usable and not directory.exists()
    session.close()  # idempotent


def test_an_extracted_directory_is_used_and_kept(native_fmu_dir: Path) -> None:
    with FmuSession(native_fmu_dir, instance_name="mine") as session:
        assert session.unzip_dir == native_fmu_dir and session.model_identifier == "HHA_native"
    assert (native_fmu_dir / "modelDescription.xml").is_file()


def test_refusals_carry_the_fmus_message(native_fmu_path: Path) -> None:
    with FmuSession(native_fmu_path) as session:
        session.initialize(0.0, {"mass_scale": -1.0})  # refused at the first step
        with pytest.raises(FmuCallError, match=r"refused to step at t = 0\.000000 s: .*mass_scale"
                           ) as err:  # fmt: skip
            session.do_step(0.0, 1e-3)
        assert err.value.status == 2  # fmi2Discard
        with pytest.raises(ValueError, match="has no variable 'nope'"):
            session.set({"nope": 1.0})
        assert session.missing(["q1", "nope"]) == ["nope"]
    assert all(isinstance(r, LogRecord) for r in session.records)
    status, message = session.records[-1]  # a record unpacks as (status, message)
    assert isinstance(status, int) and isinstance(message, str)


def test_two_sessions_keep_their_own_messages(native_fmu_path: Path) -> None:
    with FmuSession(native_fmu_path, instance_name="a") as a, \
            FmuSession(native_fmu_path, instance_name="b") as b:  # fmt: skip
        for session, gain in ((a, -1.0), (b, -2.0)):
            session.initialize(0.0, {"mass_scale": gain})
            with pytest.raises(FmuCallError):
                session.do_step(0.0, 1e-3)
        assert "-1.0" in a.problems() and "-2.0" not in a.problems()
        assert "-2.0" in b.problems() and "-1.0" not in b.problems()


def test_pack_row_writes_the_columns_in_their_order() -> None:
    rows = np.zeros(2, dtype=RESULT_DTYPE)
    values = np.arange(1.0, len(COLUMNS) + 1.0)
    groups = [values[1 + 3 * k: 4 + 3 * k] for k in range(9)]
    pack_row(memoryview(rows).cast("B"), 1, values[0], *groups)
    assert [rows[1][name] for name in COLUMNS] == list(values)
    assert all(rows[0][name] == 0.0 for name in COLUMNS)


def test_the_logger_keeps_the_latest_messages_as_the_fmu_passes_them() -> None:
    from hha_experiments.fmu_session import MAX_RECORDS, logging_callbacks

    records: list[LogRecord] = []
    callbacks = logging_callbacks(records)
    callbacks.logger(None, b"inst", 2, b"cat", b"first %s")
    callbacks.logger(None, b"inst", 0, b"cat", None)
    callbacks.logger(None, b"inst", 3, b"cat", b"\xffbad")
    assert records == [(2, "first %s"), (0, ""), (3, "\ufffdbad")]
    assert type(records[0].status) is int
    for k in range(MAX_RECORDS + 5):
        callbacks.logger(None, b"inst", 1, b"cat", f"m{k}".encode())
    assert len(records) == MAX_RECORDS
    assert records[0] == (1, "m5") and records[-1] == (1, f"m{MAX_RECORDS + 4}")
    assert MAX_RECORDS == 10_000


def test_problems_are_the_last_messages_at_or_above_a_status(native_fmu_path: Path) -> None:
    with FmuSession(native_fmu_path) as session:
        session.records[:] = [LogRecord(1, "w1"), LogRecord(0, "ok"), LogRecord(2, "d"),
                              LogRecord(3, ""), LogRecord(3, "e1"), LogRecord(4, "f")]  # fmt: skip
        assert session.problems() == "d e1 f"
        assert session.problems(last=4) == "w1 d e1 f"
        assert session.problems(last=1, at_least=2) == "f"
        assert session.problems(last=9, at_least=3) == "e1 f"
        assert session.problems(last=9, at_least=0) == "w1 ok d e1 f"


def test_values_by_type_and_the_start_values_of_a_run(native_controller_fmu_path: Path) -> None:
    with FmuSession(native_controller_fmu_path) as session:
        session.set({"kind": "2", "use_trajectory_inputs": "true", "surface_gain1": "12.5"})
        assert session.slave.getInteger([session.vr["kind"]]) == [2]
        assert session.slave.getBoolean([session.vr["use_trajectory_inputs"]]) == [True]
        assert session.get_real(["surface_gain1"]) == [12.5]
        session.set({"use_trajectory_inputs": 0})
        assert session.slave.getBoolean([session.vr["use_trajectory_inputs"]]) == [False]
        session.initialize(0.5, {"surface_gain2": 7.0}, stop_time=2.0)
        assert session.get_real(["surface_gain1", "surface_gain2"]) == [12.5, 7.0]
        assert session.state == INITIALIZED


class _Var:
    def __init__(self, name: str, type_: str) -> None:
        self.name, self.type = name, type_


@pytest.mark.parametrize(
    ("type_", "value", "typed"),
    [("Real", "1.5", 1.5), ("Real", 2, 2.0), ("Integer", "3", 3), ("Enumeration", 4.0, 4),
     ("Boolean", "true", True), ("Boolean", "1", True), ("Boolean", "false", False),
     ("Boolean", "0", False), ("Boolean", 1, True), ("Boolean", 0.0, False)],
)  # fmt: skip
def test_a_value_takes_its_variables_python_type(type_: str, value: object, typed: object) -> None:
    from hha_experiments.fmu_session import typed_values

    out = typed_values(_Var("v", type_), value)
    assert out == typed and type(out) is type(typed)


def test_values_a_variable_cannot_take_are_refused_by_name() -> None:
    from hha_experiments.fmu_session import typed_values

    with pytest.raises(ValueError, match=r"^b: not a Boolean value: 'yes'$"):
        typed_values(_Var("b", "Boolean"), "yes")
    with pytest.raises(ValueError, match=r"^s: unsupported variable type String$"):
        typed_values(_Var("s", "String"), "x")


def test_close_initializes_and_terminates_before_it_frees(native_fmu_path: Path) -> None:
    """The pythonfmu workaround (module docstring), in call order."""
    calls: list[str] = []
    session = FmuSession(native_fmu_path)
    for name in ("setupExperiment", "enterInitializationMode", "exitInitializationMode",
                 "terminate", "freeInstance"):  # fmt: skip
        original = getattr(session.slave, name)

        def spy(*args, _original=original, _name=name, **kwargs):
            calls.append(_name)
            return _original(*args, **kwargs)

        setattr(session.slave, name, spy)
    session.close()
    assert calls == ["setupExperiment", "enterInitializationMode", "exitInitializationMode",
                     "terminate", "freeInstance"]  # fmt: skip
    assert session.state == FREED
    calls.clear()
    session.close()
    assert calls == []


def test_a_terminated_session_is_freed_without_another_terminate(native_fmu_path: Path) -> None:
    calls: list[str] = []
    session = FmuSession(native_fmu_path)
    session.initialize()
    session.terminate()
    session.terminate()  # only an initialized instance is terminated
    original = session.slave.terminate
    session.slave.terminate = lambda: calls.append("terminate") or original()
    free = session.slave.freeInstance
    session.slave.freeInstance = lambda: calls.append("free") or free()
    session.close()
    assert calls == ["free"]


def test_a_failed_reset_closes_the_session(native_fmu_path: Path) -> None:
    session = FmuSession(native_fmu_path)
    directory = session.unzip_dir

    def refuse() -> None:
        raise RuntimeError("reset refused")

    session.slave.reset = refuse
    session.reset()
    assert session.state == FREED and not session.usable and not directory.exists()


def test_a_refusal_without_a_message_names_fmpys_error(native_fmu_path: Path) -> None:
    with FmuSession(native_fmu_path, logging_on=False) as session:
        session.initialize()
        session.records.clear()
        with pytest.raises(FmuCallError) as err:
            session.do_step(0.0, -1.0)
        assert str(err.value).startswith(f"{native_fmu_path.name} refused to step at "
                                         "t = 0.000000 s: ")  # fmt: skip
        assert str(err.value) != f"{native_fmu_path.name} refused to step at t = 0.000000 s: "
        assert err.value.status in (2, 3)


def test_a_failed_instantiation_removes_the_extracted_files(
    native_fmu_path: Path, tmp_path: Path, monkeypatch
) -> None:
    from fmpy.fmi2 import FMU2Slave

    made: list[Path] = []
    extract = __import__("fmpy").extract

    def recording_extract(*args, **kwargs):
        made.append(Path(extract(*args, **kwargs)))
        return str(made[-1])

    def refuse(self, *args, **kwargs) -> None:
        raise RuntimeError("cannot instantiate")

    monkeypatch.setattr("fmpy.extract", recording_extract)
    monkeypatch.setattr(FMU2Slave, "instantiate", refuse)
    with pytest.raises(RuntimeError, match="cannot instantiate"):
        FmuSession(native_fmu_path)
    assert len(made) == 1 and not made[0].exists()
    kept = tmp_path / "kept"
    with pytest.raises(RuntimeError, match="cannot instantiate"):
        FmuSession(native_fmu_path, kept)
    assert (kept / "modelDescription.xml").is_file()  # a directory the caller gave is kept


def test_a_given_unzip_directory_is_kept_after_close(native_fmu_path: Path, tmp_path: Path) -> None:
    with FmuSession(native_fmu_path, tmp_path / "x", instance_name="named") as session:
        assert session.unzip_dir == tmp_path / "x" and session.runs == 0
        assert session.slave.instanceName == "named"
    assert (tmp_path / "x" / "modelDescription.xml").is_file()


def test_the_experiment_setup_by_default_and_with_a_stop_time(native_fmu_path: Path) -> None:
    calls: list[dict] = []
    with FmuSession(native_fmu_path) as session:
        assert session.slave.instanceName == "hha"  # the default instance name
        original = session.slave.setupExperiment

        def spy(**kwargs):
            calls.append(kwargs)
            return original(**kwargs)

        session.slave.setupExperiment = spy
        session.initialize()
        session.do_step(0.0, 1e-3)
        assert session.problems() == ""  # the run starts at t = 0 s
        session.reset()
        session.initialize(0.5, stop_time=2.0)
    assert calls == [{"startTime": 0.0}, {"startTime": 0.5, "stopTime": 2.0}]


def test_refused_setup_and_set_calls_name_what_was_refused(native_fmu_path: Path) -> None:
    from fmpy.fmi1 import FMICallException

    with FmuSession(native_fmu_path) as session:
        def refuse(**_kwargs) -> None:
            raise FMICallException("fmi2SetupExperiment", 3)

        session.slave.setupExperiment = refuse
        with pytest.raises(FmuCallError, match=r"^HHA_native\.fmu refused to initialize: ") as err:
            session.initialize()
        assert err.value.status == 3

        def refuse_real(*_args) -> None:
            raise FMICallException("fmi2SetReal", 2)

        session.slave.setReal = refuse_real
        with pytest.raises(FmuCallError, match=r"^HHA_native\.fmu refused to set q1_0: "):
            session.set({"q1_0": 0.2})


def test_close_frees_the_instance_even_when_initialize_and_terminate_fail(
    native_fmu_path: Path,
) -> None:
    session = FmuSession(native_fmu_path)
    directory = session.unzip_dir
    freed: list[bool] = []
    free = session.slave.freeInstance

    def fail(*_args, **_kwargs) -> None:
        raise RuntimeError("refused")

    session.slave.enterInitializationMode = fail
    session.slave.freeInstance = lambda: freed.append(True) or free()
    session.close()  # nothing escapes
    assert freed == [True] and session.state == FREED and not directory.exists()
    other = FmuSession(native_fmu_path)
    other.initialize()
    other.slave.terminate = fail
    free_other = other.slave.freeInstance
    other.slave.freeInstance = lambda: freed.append(True) or free_other()
    other.close()
    assert freed == [True, True] and other.state == FREED


def test_a_free_that_fails_still_closes_the_session(native_fmu_path: Path) -> None:
    session = FmuSession(native_fmu_path)
    directory = session.unzip_dir
    free = session.slave.freeInstance

    def fail() -> None:
        free()
        raise RuntimeError("free refused")

    session.slave.freeInstance = fail
    session.close()  # nothing escapes
    assert session.state == FREED and not directory.exists()
