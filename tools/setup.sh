#!/usr/bin/env bash
# Idempotent set-up for a fresh machine: Chromium for the web tool's browser tests
# (optional), a virtual environment in .venv, and ptz3d with its test extras in it.
# No system library is needed: the libusb that open3d links comes from the
# libusb-package wheel (loaded by ptz3d.raycast), so pip alone installs everything.
set -euo pipefail
cd "$(dirname "$0")/.."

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
