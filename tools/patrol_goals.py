"""Measure the goals of ``ptz3d patrol`` (issue 24) and write docs/results/patrol/ (patrol.md, patrol.json).

    .venv/bin/python tools/patrol_goals.py --out docs/results/patrol

* Acquisition: the campus camera sets of Table III with two or more cameras, seeds 0-19
  (``--seeds``), 100 targets, 1,000 steps, pan step 10: the mean steps to acquire of the
  patrol tours against hill-climb and S-ALUL 5/10/15 (``experiments.acquisition.run_camera_set``),
  over all the seeds and over seeds 0-4 alone; and the model's expectation of each run
  (``sim.pan_tours.expected_time_to_acquire``), which no seed sways. The mean is decided by
  its tail (a few targets that wait hundreds of steps), so five seeds of 100 targets are
  noisy: over seeds 0-19 it is four times the targets.
* The intersection: tours for a 60 s cycle on the sample intersection with one
  requirement written for it (recognise over the whole ROI), against the static design.
* Time: a tour design for the 20 cameras of a protocol scene.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ptz3d.control import Problem, solve
from ptz3d.experiments.acquisition import CAMPUS, expected_camera_set, run_camera_set
from ptz3d.experiments.protocol import protocol_scene
from ptz3d.files.scene_file import read_scene
from ptz3d.patrol import Tour, cycle_score, design_tours
from ptz3d.scene import Requirement
from ptz3d.site import Site

SETS = ("AD", "ACD", "ABCD", "ABCDE")
RUNS = ("hill-climb", "s-alul 5", "s-alul 10", "s-alul 15", "patrol")
STEPS = 1000
INTERSECTION = Path(__file__).resolve().parents[1] / "assets" / "intersection.toml"


def _one_run(job: tuple[str, int]) -> dict:
    cams, seed = job
    out = run_camera_set(str(CAMPUS), cams, STEPS, 100, 10.0, seed, True, 200_000)
    return {k: out["dynamic"][k]["mean_steps_to_acquire"] for k in RUNS}


def _ratio(means: dict[str, float]) -> tuple[float, float]:
    best = min(means[k] for k in RUNS if k != "patrol")
    return best, means["patrol"] / best


def acquisition(seeds: range, workers: int) -> list[dict]:
    jobs = [(cams, seed) for cams in SETS for seed in seeds]
    with ProcessPoolExecutor(workers) as pool:
        done = dict(zip(jobs, pool.map(_one_run, jobs)))
    rows = []
    for cams in SETS:
        per = {k: [done[cams, seed][k] for seed in seeds] for k in RUNS}
        means = {k: float(np.mean(v)) for k, v in per.items()}
        first5 = {k: float(np.mean(v[:5])) for k, v in per.items()}
        model = expected_camera_set(str(CAMPUS), cams, STEPS, 10.0, 200_000)
        best, ratio = _ratio(means)
        rows.append({"cameras": ",".join(cams), **means, "best_panning": best, "ratio": ratio,
                     "ratio_seeds_0_4": _ratio(first5)[1], "expected": model, "expected_ratio": _ratio(model)[1],
                     "per_seed": per})
    return rows


def intersection(cycle: float = 60.0) -> dict:
    scene = read_scene(INTERSECTION)
    req = Requirement("whole-roi-recognise", px_per_m=125.0, level="recognise")
    site = Site.from_scene(dataclasses.replace(scene, requirements=(req,)))
    static = solve(Problem(site), "local-search", seed=0)
    problem = Problem(site, static.cameras)
    t = time.perf_counter()
    tours = design_tours(problem, cycle)
    design_s = time.perf_counter() - t
    score = cycle_score(problem, tours, cycle)
    home = cycle_score(problem, [Tour.still(c, cycle) for c in static.cameras], cycle)
    (r,), (h,) = score.requirements, home.requirements
    return {"cycle_s": cycle, "stops": [len(x.stops) for x in tours], "design_s": design_s,
            "seen_per_cycle": r.seen_per_cycle, "static_seen": h.seen_per_cycle,
            "ratio": r.seen_per_cycle / h.seen_per_cycle, "time_share": r.time_share, "static_time_share": h.time_share,
            "gap_s": r.gap_s, "score": score.score, "static_score": home.score}


def twenty_cameras(cycle: float = 60.0) -> dict:
    site = Site.from_scene(protocol_scene("buildings", 0))
    static = solve(Problem(site), "local-search", seed=0)
    problem = Problem(site, static.cameras)
    t = time.perf_counter()
    tours = design_tours(problem, cycle)
    return {"cameras": len(tours), "design_s": time.perf_counter() - t, "stops": sum(len(x.stops) for x in tours),
            "worst_gap_s": cycle_score(problem, tours, cycle).worst_gap_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0 to N-1 (at least 5; default 20)")
    parser.add_argument("--workers", type=int, default=2, help="processes for the simulation runs (default 2)")
    args = parser.parse_args()
    if args.seeds < 5:
        parser.error("--seeds must be at least 5 (the issue's seeds 0-4)")
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {"acquisition": acquisition(range(args.seeds), args.workers), "intersection": intersection(),
           "twenty": twenty_cameras()}
    (args.out / "patrol.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    acq = doc["acquisition"]
    md = ["# Patrol goals (issue 24)", "", f"Made by `.venv/bin/python tools/patrol_goals.py --out {args.out} "
          f"--seeds {args.seeds}`.", "",
          f"## Acquisition (campus, seeds 0-{args.seeds - 1}, 100 targets, 1,000 steps, pan step 10)", "",
          "Mean steps to acquire, averaged over the seeds.", "",
          "| cameras | " + " | ".join(RUNS) + " | patrol / best panning |", "|" + "---|" * (len(RUNS) + 2)]
    md += [f"| {r['cameras']} | " + " | ".join(f"{r[k]:.2f}" for k in RUNS) + f" | {r['ratio']:.3f} |" for r in acq]
    for label, key in ((f"seeds 0-{args.seeds - 1}", "ratio"), ("seeds 0-4 alone", "ratio_seeds_0_4"),
                       ("the model's expectation", "expected_ratio")):
        ratios = [r[key] for r in acq]
        md += ["", f"- {label}: mean ratio {np.mean(ratios):.3f} (goal <= 0.8); largest {max(ratios):.3f} (goal <= 1.0); "
               "per set " + ", ".join(f"{x:.3f}" for x in ratios)]
    md += ["", "The model's expected steps to acquire (`expected_time_to_acquire`):", "",
           "| cameras | " + " | ".join(RUNS) + " |", "|" + "---|" * (len(RUNS) + 1)]
    md += [f"| {r['cameras']} | " + " | ".join(f"{r['expected'][k]:.2f}" for k in RUNS) + " |" for r in acq]
    md += [""]
    x = doc["intersection"]
    md += ["## The sample intersection, recognise over the whole ROI, 60 s cycle", "",
           f"- seen per cycle {100 * x['seen_per_cycle']:.1f} % against the static design's {100 * x['static_seen']:.1f} %: "
           f"{x['ratio']:.2f}x (goal >= 1.3x)",
           f"- time share {100 * x['time_share']:.1f} % against {100 * x['static_time_share']:.1f} %; revisit gaps {x['gap_s']}",
           f"- stops per camera {x['stops']}; design {x['design_s']:.1f} s", ""]
    t = doc["twenty"]
    md += ["## A 20-camera design", "", f"- protocol scene (buildings, seed 0), {t['cameras']} cameras, {t['stops']} stops: "
           f"{t['design_s']:.1f} s (goal <= 60 s); worst revisit gap {t['worst_gap_s']:.1f} s", ""]
    (args.out / "patrol.md").write_text("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
