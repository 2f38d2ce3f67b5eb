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
