#!/usr/bin/env bash
# Idempotent set-up for a fresh machine: the system library open3d needs, Chromium for
# the web tool's browser tests, a virtual environment in .venv, and ptz3d with its test
# extras in it.
set -euo pipefail
cd "$(dirname "$0")/.."

have_libusb() {
    python3 -c "import ctypes.util, sys; sys.exit(0 if ctypes.util.find_library('usb-1.0') else 1)"
}
if ! have_libusb; then
    if [ "$(id -u)" = 0 ]; then
        echo "ptz3d setup: installing libusb-1.0-0 (needed by 'import open3d')" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null
    else
        echo "ptz3d setup: open3d needs the system library libusb-1.0-0; run: sudo apt-get install -y libusb-1.0-0" >&2
        exit 1
    fi
fi

# Chromium (Debian's) for the end-to-end tests of `ptz3d serve` (Playwright drives it);
# without it those tests skip and say why, so a failed install is not fatal.
if ! command -v chromium >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ]; then
        echo "ptz3d setup: installing chromium (for the web tool's browser tests)" >&2
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } \
            || echo "ptz3d setup: could not install chromium; the browser tests will skip" >&2
    else
        echo "ptz3d setup: the browser tests need chromium and will skip; run: sudo apt-get install -y chromium" >&2
    fi
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
stamp=.venv/.ptz3d-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    echo "ptz3d setup: installing ptz3d and its dependencies into .venv" >&2
    log=.venv/pip-install.log
    if ! { .venv/bin/python -m pip install --upgrade pip && .venv/bin/python -m pip install -e '.[test]'; } >"$log" 2>&1; then
        tail -n 40 "$log" >&2
        echo "ptz3d setup: pip install failed; the full log is $log" >&2
        exit 1
    fi
    touch "$stamp"
fi
