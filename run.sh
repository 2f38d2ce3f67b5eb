#!/usr/bin/env bash
# Quick start, part 1: set up .venv and run the main job with the built-in defaults.
# Extra arguments are passed to `hha dashboard` (e.g. --port 8081).
set -euo pipefail
cd "$(dirname "$0")"
bash scripts/setup.sh
exec .venv/bin/hha dashboard "$@"
