"""The Monte Carlo figure of a sweep table (hha_experiments/sweep/montecarlo.py): the stroke
exits read from the plant's words, counted per controller; the figure written for a table
that varies payload and disturbance gain, and not for one that does not."""

from __future__ import annotations

from pathlib import Path

from helpers import skip_under_python_core

from hha_experiments.sweep import ClusterConfig, RandomAxis, SweepRunConfig, SweepSpec, run_sweep
from hha_experiments.sweep.montecarlo import (
    plot_monte_carlo,
    save_monte_carlo_plot,
    stroke_exit,
    stroke_exits,
)

pytestmark = skip_under_python_core("the compiled engine is not built in this run")


def test_a_stroke_exit_is_read_from_the_message() -> None:
    words = (
        "diverged: the plant refused the step at t = 0.3 s (fmi2DoStep(...): q3 = "
        "0.140012 m left the stroke range [0.04, 0.14] m of slip tube S3 at t = 0.3 s"
    )
    assert stroke_exit(words) == ("S3", "high")
    assert stroke_exit(words.replace("q3 = 0.140012", "q3 = 0.039998")) == ("S3", "low")
    assert stroke_exit("diverged: plant state is not finite at t = 0.1 s") is None


def test_the_figure_counts_every_diverged_case(tmp_path: Path) -> None:
    spec = SweepSpec(
        random=(RandomAxis("payload_mass", "uniform", (0.0, 4.0)),
                RandomAxis("disturbance_gain", "uniform", (0.0, 3.0))),
        samples=6, seed=7, t_end=0.5,
    )  # fmt: skip
    run = SweepRunConfig(tmp_path / "mc.csv", None, ClusterConfig(workers=0), engine="compiled")
    table = run_sweep(spec, run).table
    diverged = 0
    for controller in ("smc", "smc-eso", "fsmc-eso"):
        rows = table.select(controller=controller, status="diverged")
        exits = stroke_exits(table, controller)
        assert sum(exits.values()) == len(rows)
        diverged += len(rows)
        assert all(key == "other" or key.split()[0] in ("S1", "S2", "S3") for key in exits)
    assert diverged > 0  # up to 4 kg: some cases leave a stroke
    assert set().union(*(stroke_exits(table, c) for c in ("smc", "smc-eso"))) - {"other"}
    path = save_monte_carlo_plot(table, tmp_path / "plots")
    assert path is not None and path.stat().st_size > 10_000
    assert len(plot_monte_carlo(table).axes) == 4
    payload_only = SweepSpec(random=(RandomAxis("payload_mass", "uniform", (0.0, 1.0)),),
                             controllers=("smc",), samples=1, t_end=0.1)  # fmt: skip
    other = run_sweep(
        payload_only,
        SweepRunConfig(tmp_path / "p.csv", None, ClusterConfig(workers=0), engine="compiled"),
    )
    assert save_monte_carlo_plot(other.table, tmp_path / "none") is None
