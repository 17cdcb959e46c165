"""Measure the goals of ``ptz3d plan`` (issue 23) and write docs/results/placement/ (placement.md, placement.json).

    .venv/bin/python tools/placement_goals.py --out docs/results/placement \
        --city-mesh ../shared/realdata/sionna_etoile_merged.ply

The city scene is the Etoile mesh of ../shared/realdata as ``ptz3d scene init`` drafts it
(interval 2 m, its cameras removed); see docs/results/placement/README.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ptz3d.experiments import placement


def table(rows: list[dict], keys: list[str]) -> str:
    def cell(v):
        return f"{v:.4f}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--city", type=Path, help="a real-mesh scene file for the real-size goal")
    parser.add_argument("--city-mesh", type=Path, help="or a real mesh: its scene as `ptz3d scene init` drafts it, "
                        "without the suggested cameras")
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {}
    small = placement.small_scenes(range(args.seeds))
    doc["small_scenes"] = small
    prune = placement.pruning(seeds=range(args.seeds))
    doc["pruning"] = prune
    if args.city_mesh is not None:
        import tempfile

        folder = Path(tempfile.mkdtemp(prefix="ptz3d-city-"))
        args.city = placement.city_scene(args.city_mesh, folder)
    if args.city is not None:
        doc["real_city"] = placement.real_city(args.city)
    (args.out / "placement.json").write_text(json.dumps(doc, indent=2) + "\n")
    md = ["# Placement goals (issue 23)", "", "Made by `.venv/bin/python tools/placement_goals.py "
          f"--out {args.out}" + (f" --city-mesh {args.city_mesh}" if args.city_mesh else
                                  f" --city {args.city}" if args.city else "") + "`.", "",
          "## Exact where it can be checked, and the plain baseline", "",
          table(small, ["scene", "samples", "mounts", "rows", "score_goal", "plan", "plan_at_grid_poses", "exact",
                        "exact_proven", "set_cover", "plan_score", "plan_s", "exact_s"]), "",
          "`plan` is the command's answer (its pointing refined off the grid); `plan_at_grid_poses` the same plan "
          "without that refinement, on exactly the rows the MILP has; `exact` the MILP's fewest (`exact_proven`: "
          "HiGHS proved it within 60 s per step); `set_cover` the greedy set cover over the same rows.", ""]
    grid_equal = sum(r["plan_at_grid_poses"] == r["exact"] for r in small)
    grid_within = sum(r["plan_at_grid_poses"] <= r["exact"] + 1 for r in small)
    within = sum(r["plan"] <= r["exact"] + 1 for r in small)
    equal = sum(r["plan"] <= r["exact"] for r in small)
    never_more = all(r["plan"] <= r["set_cover"] for r in small)
    mean_plan = sum(r["plan"] for r in small) / max(len(small), 1)
    mean_cover = sum(r["set_cover"] for r in small) / max(len(small), 1)
    md += [f"- plan within the exact optimum + 1: {within} of {len(small)}; at most the optimum: {equal} of {len(small)}",
           f"- at the grid's poses: within the optimum + 1 on {grid_within} of {len(small)}, equal to it on "
           f"{grid_equal} of {len(small)}",
           f"- plan never needs more than the set cover: {never_more}; mean cameras {mean_plan:.2f} (plan) against "
           f"{mean_cover:.2f} (set cover)", "",
           "## Pruning: a score one point below today's design", "",
           table(prune, ["kind", "seed", "cameras", "today", "score_goal", "plan", "plan_score", "lowest_g", "lowest_g_score",
                         "plan_s"]), "",
           f"- plan keeps fewer than lowest-g first on {sum(r['plan'] < r['lowest_g'] for r in prune)} of {len(prune)} scenes; "
           f"mean {sum(r['plan'] for r in prune) / max(len(prune), 1):.2f} against "
           f"{sum(r['lowest_g'] for r in prune) / max(len(prune), 1):.2f}", ""]
    if "real_city" in doc:
        c = doc["real_city"]
        p = c["plan"]
        md += ["## Real size", "", f"`ptz3d plan {c['scene']} --mounts auto --cameras {c['cameras']}`: "
               f"{p['wall_s']:.1f} s wall, peak RSS {p['peak_rss_bytes'] / 2**30:.2f} GiB, score {p['score']:.4f} "
               f"(chose on a {p['stages']['interval']:g} m grid; mounts of kinds {', '.join(p['kinds'])}).", "",
               "local-search on the same number of seeded random open-ground poles: " +
               ", ".join(f"seed {b['seed']} {b['score']:.4f}" for b in c["random_poles"]) +
               f"; mean {c['random_mean_score']:.4f}. Ratio {c['ratio']:.2f}.", ""]
    (args.out / "placement.md").write_text("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
