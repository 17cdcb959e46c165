#!/usr/bin/env bash
# `ptz3d bench` of an earlier checkout and of this one, alternately, ROUNDS times, in one run:
# the before/after medians that docs/results/scale/README.md quotes.
#   tools/bench_before_after.sh BASELINE_CHECKOUT [ROUNDS]
# Make the checkout with, for example: git worktree add /tmp/ptz3d_base 5e1b99d
set -euo pipefail
cd "$(dirname "$0")/.."
baseline=$(cd "$1" && pwd)
rounds=${2:-2}
python=$(pwd)/.venv/bin/python
for round in $(seq "$rounds"); do
    echo "## round $round: before ($baseline, $(git -C "$baseline" log -1 --format=%h))"
    (cd "$baseline" && PYTHONPATH="$baseline" "$python" -c "import sys; from ptz3d.cli import main; sys.exit(main(['bench']))")
    echo "## round $round: after ($(git log -1 --format=%h))"
    "$python" -c "import sys; from ptz3d.cli import main; sys.exit(main(['bench']))"
done
