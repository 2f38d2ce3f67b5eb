"""``hha bench``: how fast the closed loop runs, against the FMU floor and scikit-fuzzy,
and how accurate the fixed-step plant is.

Each measurement returns numbers (``BenchReport``); printing and JSON are separate.
Timings are wall-clock ``time.perf_counter`` over a batch of calls, repeated: the
reported figure is the median over repeats, with min and max as the spread. Items:

1. floor: a trivial pythonfmu FMU with the HHA FMU's 3 inputs and 9 outputs and no work
   per step, stepped through fmpy's ``FMU2Slave`` (setReal of 3, doStep, getReal of 9),
   us per step;
2. the HHA FMU alone under a constant thrust, us per step (default substeps), from a pose
   it holds (``G(q)`` with eq. (20) off, so no stick-slip events: a smooth RK4 step);
3. the same plant stepped in process (``hha_plant.rk4_step``), us per step, and the FMU's
   overhead as a ratio;
4. each controller's ``step`` alone, us;
5. the full loop through the FMU, the paper's 4 s scenario at 1 ms, per controller: us per
   step and real-time factor (simulated time / wall time);
6. the fuzzy scheduler for three joints (the default preset, ``DEFAULT_READING`` /
   ``DEFAULT_SHAPE``, named in the report, and the exact centroid), fed what the loop
   feeds it (tuples of Python floats, a new random point per call) against scikit-fuzzy's
   ControlSystemSimulation of the paper's sets and rules (three scalar evaluations on the
   preset's own sampled universe), us, the ratio, and the largest output
   difference from scikit-fuzzy on the fine universe (``fuzzy_reference.fine_points``,
   60,001 points) over random (e, e') points;
7. accuracy: the paper scenario's closed loop (controller held over each 1 ms) with the
   fixed-step plant against ``hha_plant.reference.reference_step`` (DOP853, rtol 1e-10,
   events located by solve_ivp): largest position difference, per controller;
8. the native FMUs (when a C compiler is found): the native floor (``HHA_native_floor``:
   the same FMI plumbing and 3 in / 9 out, an empty plant) and ``HHA_native`` as in
   items 1 and 2, one ``fmi2DoStep`` of each called straight through ctypes (no fmpy
   wrapper), and the full loops of item 5 through ``HHA_native``; one step of the native
   controller FMU ``HHAController_native`` through fmpy (set q, dq, doStep, get tau), and
   the closed loop of the two native FMUs in an SSP through this project's SSP master
   (the stepping loop, set-up excluded), each loop paired with a batch of the native
   floor;
9. the targets' two ratios in pairs: per repeat, a batch of the floor, then one of the FMU
   (the pythonfmu floor and the FMU of item 2; the native floor and ``HHA_native``), fresh
   instances holding the paper's q(0); the median of the per-repeat ratios;
10. a sweep of the paper scenario (:mod:`hha_experiments.sweep.throughput`) on a
   local 2-worker Dask cluster, through ``HHA_native`` when it was built (else the FMU of
   items 2 and 5): cases per second, the scheduling overhead per case, and the machine's
   1-minute load average beside them;
11. the compiled closed loop (:mod:`hha_experiments.bench_engine`): a whole paper-scenario
   run in one C call, us per step, against item 8's one ``fmi2DoStep``; the sweep of item
   10 on the compiled engine (``sweep.cases_per_s``, item 10's as ``sweep.fmu_cases_per_s``).

Targets (``TARGETS``), each a ratio or a time from this one run: the pythonfmu HHA FMU at
most 2x its floor, ``HHA_native`` at most 1.5x the native floor, one native ``fmi2DoStep``
at most 3 us. The two ratios are measured in pairs (item 9: a batch of the floor, then one
of the FMU, per repeat; the median of the per-repeat ratios), so that a machine whose load
changes between items 1, 2 and 8 does not skew them. Issue #12: each controller's full
loop through the FMU of item 5 at most 6x the floor and at least 20x real time, through
``HHA_native`` at most 35 us per step; the sweep of item 10 at least 10 cases/s. Issue
#20: the closed loop of the two native FMUs at most 3x the native floor (paired). For
every missed target of a loop or of the sweep the report carries a profile of that loop
or of one sweep case (:mod:`hha_experiments.profile`): where the time went.

The modules, one per concept:

* :mod:`.timing`: :class:`Timing` and the repeat of a batch;
* :mod:`.targets`: :data:`TARGETS` and the settings each depends on;
* :mod:`.settings`: :class:`BenchSettings` (the full run, the quick one);
* :mod:`.floor`: the pythonfmu floor FMU of item 1, built from ``fixtures/``;
* :mod:`.fmu_steps`: FMU steps through fmpy and ctypes (items 1, 2, 8, 9);
* :mod:`.in_process`: the plant and the controllers in process (items 3, 4);
* :mod:`.loop`: the full loops through an FMU (items 5, 8);
* :mod:`.fuzzy`: the fuzzy scheduler against scikit-fuzzy (item 6);
* :mod:`.accuracy`: the fixed-step plant against DOP853 (item 7);
* :mod:`.native`: the native FMUs and their closed loop (item 8);
* :mod:`.machine`: what the run ran on;
* :mod:`.report`: :class:`BenchReport`, its targets and JSON;
* :mod:`.text`: the printed table;
* :mod:`.run`: :func:`run_benchmark`, items 1-11 in the order they run (item 11 is
  :mod:`hha_experiments.bench_engine`).

Every name below is importable from ``hha_experiments.bench``.
"""

from hha_experiments.bench.accuracy import bench_accuracy
from hha_experiments.bench.floor import FLOOR_SLAVE, build_floor_fmu
from hha_experiments.bench.fmu_steps import (
    INPUTS,
    MAX_HOLD_STEPS,
    OUTPUTS,
    bench_dostep,
    bench_floor,
    bench_hha_fmu,
    bench_paired_ratio,
    bench_session,
    fmu_steps,
    holding_thrust,
    plant_core,
)
from hha_experiments.bench.fuzzy import bench_fuzzy, fuzzy_inputs
from hha_experiments.bench.in_process import bench_controllers, bench_inprocess
from hha_experiments.bench.loop import bench_loop
from hha_experiments.bench.machine import controller_core, machine_info
from hha_experiments.bench.native import bench_closed_loop, bench_controller_fmu, bench_native
from hha_experiments.bench.report import BenchReport, NativeBench, write_json
from hha_experiments.bench.run import missed_target_profiles, run_benchmark
from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.targets import NOT_JUDGED, TARGET_SETTINGS, TARGETS
from hha_experiments.bench.text import format_report
from hha_experiments.bench.timing import Timing, repeat, timing_of

__all__ = [
    "FLOOR_SLAVE",
    "INPUTS",
    "MAX_HOLD_STEPS",
    "NOT_JUDGED",
    "OUTPUTS",
    "TARGETS",
    "TARGET_SETTINGS",
    "BenchReport",
    "BenchSettings",
    "NativeBench",
    "Timing",
    "bench_accuracy",
    "bench_closed_loop",
    "bench_controller_fmu",
    "bench_controllers",
    "bench_dostep",
    "bench_floor",
    "bench_fuzzy",
    "bench_hha_fmu",
    "bench_inprocess",
    "bench_loop",
    "bench_native",
    "bench_paired_ratio",
    "bench_session",
    "build_floor_fmu",
    "controller_core",
    "fmu_steps",
    "format_report",
    "fuzzy_inputs",
    "holding_thrust",
    "machine_info",
    "missed_target_profiles",
    "plant_core",
    "repeat",
    "run_benchmark",
    "timing_of",
    "write_json",
]  # fmt: skip
