#!/usr/bin/env bash
# Quick start, part 2: set up .venv with the test extra (and chromium), lint, run the test suite.
# Extra arguments are passed to pytest (e.g. -m "not browser").
set -euo pipefail
cd "$(dirname "$0")"
bash scripts/setup.sh --test
.venv/bin/ruff check .
exec .venv/bin/python -m pytest "$@"
