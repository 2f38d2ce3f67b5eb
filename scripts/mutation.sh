#!/usr/bin/env bash
# Mutation testing of the core modules with mutmut ([tool.mutmut] in pyproject.toml says
# which modules and which tests). Not part of CI: it takes tens of minutes on two cores.
#   scripts/mutation.sh            fresh run (JOBS=2 parallel test processes), then the report
#   JOBS=1 scripts/mutation.sh     on one core
#   scripts/mutation.sh 'hha_ctrl.eso.*'   fresh run testing only the mutants matching the
#                                  pattern(s) (mutmut's mutant names: module.x_function__mutmut_N)
#   scripts/mutation.sh --report   only the report of the last run (add --survivors for names)
# Inspect one mutant with `.venv/bin/mutmut show NAME`; the scores are in docs/mutation.md.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/mutmut ]; then
    bash scripts/setup.sh --test
    echo "[mutation] installing the dev extra (mutmut) into .venv"
    .venv/bin/python -m pip install -q -e ".[dev]"
fi

if [ "${1:-}" = "--report" ]; then
    shift
    exec .venv/bin/python scripts/mutation_report.py "$@"
fi

# The mutated code is the Python reference of the control law: force it, so that the C core
# (chosen when it is built) does not stand in for the mutated functions.
export HHA_CTRL_CORE=python
jobs="${JOBS:-2}"
rm -rf mutants  # a fresh run: mutmut would otherwise reuse results cached in mutants/
# The masters' tests run the native FMUs (C: no mutant changes them). Build them once for
# the run; every mutant's test session takes them from here (tests/conftest.py).
export HHA_PREBUILT_FMUS="$PWD/build/mutation-fmus"
mkdir -p "$HHA_PREBUILT_FMUS"
.venv/bin/python -c 'import sys; from pathlib import Path
from fmu.native import build_native_fmu
from fmu.native_twins import CONTROLLER, DEMO_PLANT, build_twin_fmu
d = Path(sys.argv[1])
build_native_fmu(d / "HHA_native.fmu")
build_twin_fmu(DEMO_PLANT, d / "MassDamper3_native.fmu")
build_twin_fmu(CONTROLLER, d / "HHAController_native.fmu")' "$HHA_PREBUILT_FMUS"
start=$(date +%s)
.venv/bin/mutmut run --max-children "$jobs" "$@"
echo "[mutation] run took $(( $(date +%s) - start )) s with $jobs parallel test processes"
.venv/bin/python scripts/mutation_report.py
