"""The metrics row by row: the ESO force estimate of every row is its own, and windows
that a run does not reach are skipped (nan), not averaged over nothing."""

from __future__ import annotations

import math
import warnings

import numpy as np

from hha_experiments.metrics import estimated_disturbance, joint_metrics
from hha_experiments.results import RESULT_DTYPE
from hha_plant import ArmParams, mass_matrix


def _rows(n: int) -> np.ndarray:
    """n rows at 0.1 s with a different pose and z3 on every row."""
    data = np.zeros(n, dtype=RESULT_DTYPE)
    k = np.arange(n)
    data["time"] = 0.1 * k
    for i, (q0, z0) in enumerate(((0.22, 3.0), (0.17, -2.0), (0.10, 1.5)), start=1):
        data[f"q{i}"] = q0 + 0.002 * np.sin(k + i)
        data[f"z3{i}"] = z0 + 0.5 * np.cos(2 * k + i)
        data[f"e{i}"] = 1e-3 * np.cos(k)
        data[f"tau{i}"] = 10.0 * i + np.sin(k)
        data[f"D{i}"] = 5.0 * np.sin(k / 3 + i)
    return data


def test_every_row_gets_the_estimate_of_its_own_pose() -> None:
    data = _rows(12)
    data["z32"][4] = np.nan  # no estimate on that row: nan there, the others unmoved
    p = ArmParams()
    est = estimated_disturbance(data, p)
    for n in range(12):
        q = tuple(float(data[f"q{i}"][n]) for i in (1, 2, 3))
        z = np.array([data[f"z3{i}"][n] for i in (1, 2, 3)])
        if n == 4:
            assert np.isnan(est[n]).all()
        else:
            np.testing.assert_allclose(est[n], -np.array(mass_matrix(q, p)) @ z, rtol=1e-13)


def test_windows_the_run_does_not_reach_are_skipped_without_warnings() -> None:
    data = _rows(8)  # 0 .. 0.7 s: peak window yes, the 1-4 s window no
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mean of an empty slice anywhere
        joints = joint_metrics(data, "short")
    for m in joints:
        assert math.isnan(m.rms_error) and math.isnan(m.estimate_rms_error)
        assert math.isfinite(m.peak_error)
