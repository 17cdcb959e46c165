"""Time the tracking runs of an earlier checkout and of this one, alternately, in one run.

    .venv/bin/python tools/bench_tracking.py BASELINE_CHECKOUT [--rounds 2] [--duration 120]

Each round runs ``ptz3d track`` on the bundled street scenes (one walker on a
line, three on a circle; the experiment's tracking part), animation included,
first in the baseline checkout, then in this one, each in its own process.
It prints each run's wall time, the medians and the ratio this/baseline.
Make the baseline with, for example: ``git worktree add /tmp/ptz3d_base 49f1fa4``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("street_line.toml", "street_circle.toml")


def run_track(checkout: Path, scene: Path, duration: float, out: Path) -> float:
    """Seconds of one ``ptz3d track`` in ``checkout`` (its own package first on the path)."""
    code = "import sys; from ptz3d.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["track", str(scene), "--duration", f"{duration:g}", "-o", str(out)]
    env = dict(os.environ, PYTHONPATH=str(checkout))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code, *args], cwd=checkout, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("baseline", type=Path)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--duration", type=float, default=120.0)
    args = parser.parse_args()
    base = args.baseline.resolve()
    times: dict[tuple[str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for scene in SCENES:
                for label, checkout in (("baseline", base), ("this", ROOT)):
                    # The scene of this checkout for both: the same walkers and cameras.
                    s = run_track(checkout, ROOT / "assets" / scene, args.duration, Path(tmp) / f"{label}-{r}-{scene}")
                    times.setdefault((scene, label), []).append(s)
                    print(f"round {r + 1} {scene} {label}: {s:.2f} s", flush=True)
    print(f"\n| scene | baseline ({base.name}) median (s) | this median (s) | ratio |\n|---|---|---|---|")
    for scene in SCENES:
        b, t = statistics.median(times[(scene, "baseline")]), statistics.median(times[(scene, "this")])
        print(f"| {scene} | {b:.2f} | {t:.2f} | {t / b:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
