#!/usr/bin/env bash
# Quick start, part 2: set up .venv with the test extra (and chromium), lint, check the
# layers (import-linter), run the test suite.
# Extra arguments are passed to pytest (e.g. -m "not browser").
set -euo pipefail
cd "$(dirname "$0")"
bash scripts/setup.sh --test
.venv/bin/ruff check .
.venv/bin/lint-imports --no-cache
exec .venv/bin/python -m pytest "$@"
