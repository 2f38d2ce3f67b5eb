"""The drawing budget (dashboard.budget): the rates are shared among the open tabs."""

from __future__ import annotations

import pytest

from dashboard.budget import DrawIntervals, draw_intervals


@pytest.mark.parametrize(("tabs", "pose", "traces"),
                         [(0, 1 / 15, 1 / 5), (1, 1 / 15, 1 / 5), (2, 2 / 15, 2 / 5),
                          (3, 3 / 15, 3 / 5)])  # fmt: skip
def test_each_of_n_tabs_gets_an_nth_of_the_rates(tabs: int, pose: float, traces: float) -> None:
    assert draw_intervals(15.0, 5.0, tabs) == DrawIntervals(pose=pose, traces=traces)


def test_all_tabs_together_get_the_configured_rates() -> None:
    for tabs in range(1, 6):
        every = draw_intervals(12.0, 4.0, tabs)
        assert tabs / every.pose == pytest.approx(12.0)
        assert tabs / every.traces == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("frame_rate", "plot_rate"), [(0.0, 5.0), (15.0, -1.0), (float("nan"), 5.0)]
)
def test_a_rate_that_is_not_positive_is_refused(frame_rate: float, plot_rate: float) -> None:
    with pytest.raises(ValueError, match="rates must be > 0"):
        draw_intervals(frame_rate, plot_rate, 1)
