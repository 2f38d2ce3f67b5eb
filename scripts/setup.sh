#!/usr/bin/env bash
# Create or refresh the project's virtual environment in .venv.
#   scripts/setup.sh           runtime dependencies (enough for the dashboard and the CLI)
#   scripts/setup.sh --test    plus the test extra, Debian's chromium for the browser tests,
#                              and the mingw-w64 cross compiler and Wine for the native FMUs'
#                              win64 binaries (built beside linux64, run under Wine), and
#                              valgrind (memcheck over the C closed-loop master)
# Both install Debian's gcc if no C compiler is there: it compiles the plant's C step (the
# native FMU, and the compiled core inside the pythonfmu FMU; without it that FMU runs
# the pure-Python plant and the native FMU cannot be built) and the controllers' C cores
# (`hha build-core`: the nominal model and the fuzzy hot path, into hha_plant/_build and
# hha_ctrl/_build; without them the controllers run the Python reference and say so) and
# the compiled closed loop of `--engine compiled` (into hha_experiments/_build).
# Idempotent: it reinstalls only when pyproject.toml changed since the last run.
set -euo pipefail
cd "$(dirname "$0")/.."

want_test=0
[ "${1:-}" = "--test" ] && want_test=1

python_bin="${PYTHON:-python3}"
if ! "$python_bin" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
    echo "error: hha-cosim needs Python >= 3.11 (found $("$python_bin" --version 2>&1))" >&2
    exit 1
fi

if [ ! -x .venv/bin/python ]; then
    echo "[setup] creating .venv"
    "$python_bin" -m venv .venv
fi

extra=""
[ "$want_test" = 1 ] && extra="[test]"
stamp=".venv/.hha-installed${extra:+-test}"
digest=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$digest" ]; then
    echo "[setup] installing hha-cosim${extra} into .venv"
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -e ".${extra}"
    echo "$digest" > "$stamp"
fi

debian_packages=()
if ! command -v gcc >/dev/null && ! command -v cc >/dev/null; then
    debian_packages+=(gcc libc6-dev)
fi
if [ "$want_test" = 1 ] && [ ! -x /usr/bin/chromium ]; then
    debian_packages+=(chromium)
fi
# valgrind's memcheck over the C closed-loop master (tests/test_native_hostile.py)
if [ "$want_test" = 1 ] && ! command -v valgrind >/dev/null; then
    debian_packages+=(valgrind)
fi
# The win64 toolchain, without recommends (Wine's fonts, 32-bit Wine, Mono, Gecko): the
# compiler's win32-threads variant and the 64-bit Wine loader are all the tests need.
windows_packages=()
if [ "$want_test" = 1 ]; then
    command -v x86_64-w64-mingw32-gcc >/dev/null || windows_packages+=(gcc-mingw-w64-x86-64-win32)
    command -v wine >/dev/null || windows_packages+=(wine64 wine)
fi
if [ "${#debian_packages[@]}" -gt 0 ] || [ "${#windows_packages[@]}" -gt 0 ]; then
    if command -v apt-get >/dev/null; then
        echo "[setup] installing Debian's ${debian_packages[*]} ${windows_packages[*]}"
        sudo_cmd=""
        [ "$(id -u)" != 0 ] && sudo_cmd="sudo"
        $sudo_cmd apt-get update -qq
        install=($sudo_cmd env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq)
        if [ "${#debian_packages[@]}" -gt 0 ]; then
            "${install[@]}" "${debian_packages[@]}" >/dev/null
        fi
        if [ "${#windows_packages[@]}" -gt 0 ]; then
            "${install[@]}" --no-install-recommends "${windows_packages[@]}" >/dev/null
        fi
    else
        echo "[setup] warning: not Debian; install ${debian_packages[*]} ${windows_packages[*]} yourself" >&2
    fi
fi

# The controllers' compiled cores: rebuilt only when missing or older than their sources.
if ! .venv/bin/hha build-core | sed 's/^/[setup] build-core: /'; then
    echo "[setup] warning: the controllers' C cores were not built; they run in Python" >&2
fi
