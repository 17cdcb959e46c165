"""Re-run local-search on the protocol scenes of docs/results/scene_coverage and compare with its committed runs.

    .venv/bin/python tools/local_search_committed.py [--seeds 20]

Prints, per kind, how many runs give the committed coverage, overlap and target
successes (to 1e-12), and every run that does not. Exit code 1 when any differs.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from ptz3d.control import Problem, solve
from ptz3d.experiments.protocol import protocol_scene
from ptz3d.experiments.scene_coverage import run_options

RUNS = Path(__file__).resolve().parents[1] / "docs" / "results" / "scene_coverage" / "runs.csv"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    with open(RUNS, newline="") as fh:
        committed = {(r["kind"], int(r["seed"])): r for r in csv.DictReader(fh) if r["method"] == "local-search"}
    differ = 0
    for kind in ("empty", "buildings", "targets"):
        same = 0
        for seed in range(args.seeds):
            r = solve(Problem.from_scene(protocol_scene(kind, seed)), "local-search", **run_options("local-search", seed, 50))
            ref = committed[(kind, seed)]
            ev = r.evaluation
            if (abs(ev.coverage - float(ref["coverage"])) <= 1e-12 and abs(ev.overlap - float(ref["overlap"])) <= 1e-12
                    and ev.target_successes == int(ref["target_successes"])):
                same += 1
            else:
                differ += 1
                print(f"  {kind} seed {seed}: {ev.coverage:.6f} / {ev.overlap:.6f}, committed "
                      f"{float(ref['coverage']):.6f} / {float(ref['overlap']):.6f}")
        print(f"{kind}: {same} of {args.seeds} runs as committed")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
