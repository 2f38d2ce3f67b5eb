"""Metrics of short runs and the chattering amplitude's window, against answers by hand.

A run that ends before the 1 s start of the RMS / chattering window (or exactly at it)
has no such window: its metrics are nan, quietly (no numpy warning on the user's
console).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from hha_experiments.metrics import chattering_amplitude, joint_metrics
from hha_experiments.results import RESULT_DTYPE

H = 1e-3  # s


def _run(t_end: float, h: float = 0.1) -> np.ndarray:
    n = round(t_end / h) + 1
    data = np.zeros(n, dtype=RESULT_DTYPE)
    data["time"] = np.arange(n) * h
    for i in (1, 2, 3):
        data[f"q{i}"] = (0.25, 0.15, 0.09)[i - 1]
        data[f"e{i}"] = 1e-3 * i
        data[f"tau{i}"] = np.where(np.arange(n) % 2 == 0, 2.0, -2.0)
        data[f"z3{i}"] = np.nan  # no observer
    return data


@pytest.mark.parametrize("t_end", [0.5, 1.0])
def test_no_window_gives_nan_without_warnings(t_end: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        metrics = joint_metrics(_run(t_end), "smc")
    for m in metrics:
        assert math.isnan(m.chattering) and math.isnan(m.estimate_rms_error)
        assert math.isnan(m.rms_error) == (t_end < 1.0)
    if t_end == 1.0:  # the window is the one sample at 1 s
        assert [m.rms_error for m in metrics] == pytest.approx([1e-3, 2e-3, 3e-3], rel=1e-15)


def _square(n: int, a: float, h: float = H) -> np.ndarray:
    data = np.zeros(n, dtype=[("time", float), ("tau1", float), ("tau2", float),
                              ("tau3", float)])  # fmt: skip
    data["time"] = 1.0 + np.arange(n) * h  # inside the window from the first sample
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    data["tau1"], data["tau2"], data["tau3"] = a * sign, 0.0 * sign, -a * sign
    return data


def test_chattering_amplitude_narrowest_window_and_short_series() -> None:
    # window shorter than a step: the average is over 3 points (half-width 1), which
    # averages +-a to -+a/3, so the rest is 4a/3 (by hand)
    amp = chattering_amplitude(_square(50, 6.0), window=1e-4)
    assert amp == pytest.approx([8.0, 0.0, 8.0], rel=1e-12)
    # 11 points (10 ms at 1 ms): a series of 10 samples is too short, 11 is enough
    assert np.isnan(chattering_amplitude(_square(10, 6.0))).all()
    assert chattering_amplitude(_square(11, 6.0))[0] == pytest.approx(6.0 * (1 + 1 / 11))
    # nothing at or after 1 s: nan
    early = _square(50, 6.0)
    early["time"] -= 0.5
    assert np.isnan(chattering_amplitude(early)).all()


def test_chattering_amplitude_window_starts_at_1_s_inclusive() -> None:
    """A spike of height a at t = 1 s (on the 1 ms grid, 0 .. 1.01 s): the 11-point
    average spreads a/11 over the samples 1.000 .. 1.005 s that are kept, so the
    residuals are 10a/11 once and -a/11 five times (by hand)."""
    n = 1011
    data = np.zeros(n, dtype=[("time", float), ("tau1", float), ("tau2", float),
                              ("tau3", float)])  # fmt: skip
    data["time"] = np.arange(n) * H
    assert data["time"][1000] == 1.0
    a = 11.0
    data["tau1"][1000] = a
    amp = chattering_amplitude(data)
    assert amp[0] == pytest.approx(math.sqrt((10.0**2 + 5 * 1.0**2) / 6), rel=1e-12)
    assert amp[1] == 0.0 and amp[2] == 0.0
