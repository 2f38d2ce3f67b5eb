"""The reconstructed plant against the paper's Fig. 9: the plain SMC's thrust peaks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from helpers import load_script

ROOT = Path(__file__).resolve().parent.parent


def _script():
    module = load_script("calibration_report")
    return module


def test_smc_thrust_peaks_within_3x_of_fig9() -> None:
    cal = _script()
    peaks = cal.smc_peak_thrust()
    ratios = peaks / np.array(cal.PAPER_PEAK_THRUST)
    assert np.all(ratios > 1 / 3) and np.all(ratios < 3), ratios
    # measured (hha_plant/README.md's calibration table): 683, 741, 215 N, i.e. 0.68, 0.93
    # and 1.08 of Fig. 9; a deterministic run, so 3 % is room for numerics only
    np.testing.assert_allclose(peaks, (682.6, 741.1, 215.4), rtol=0.03)


def test_inverse_dynamics_along_the_paper_motion_is_small_next_to_the_peaks() -> None:
    """Fig. 9's peaks are the transient and the switching term: the steady motion itself
    needs tens of newtons (gravity, eq. 20 and the small accelerations)."""
    lo, hi = _script().inverse_dynamics_range()
    assert np.all(np.abs(lo) < 100) and np.all(np.abs(hi) < 100)
    assert np.all(hi - lo > 1.0)  # it does vary along the motion
    # measured (README): -34.1 .. -9.1, -17.1 .. -6.2, 5.2 .. 18.6 N; smooth motion, no
    # integration: 1 %
    np.testing.assert_allclose(lo, (-34.07, -17.14, 5.198), rtol=0.01)
    np.testing.assert_allclose(hi, (-9.090, -6.167, 18.62), rtol=0.01)
