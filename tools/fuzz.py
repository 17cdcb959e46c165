"""A long fuzzing session of what ptz3d reads from strangers (ptz3d.fuzzing), by hand; the tests run a few hundred.

    .venv/bin/python tools/fuzz.py --examples 10000 --seed 1 --out docs/results/fuzz.md

Half the examples are scene files (scene check, evaluate, solve), a quarter
result files (export --result), a quarter poses files (pano extract). It
writes what every run did: exit codes by command, the refusals by the rule
that refused them, the slowest run, the largest rise of peak memory, and any
failure Hypothesis found, shrunk to its smallest example.
"""

from __future__ import annotations

import argparse
import platform
import re
import sys
import tempfile
import time
import traceback
from pathlib import Path

from hypothesis import HealthCheck, given, seed, settings

from ptz3d import fuzzing


def session(examples: int, at_seed: int) -> tuple[list[tuple[str, int, float, str | None]], fuzzing.Tally]:
    """Run each target; (target, examples, seconds, failure or None) per target, and the tally of every run."""
    common = dict(deadline=None, database=None, print_blob=True, suppress_health_check=list(HealthCheck))
    pano = fuzzing.small_panorama(Path(tempfile.mkdtemp(prefix="ptz3d-fuzz-pano-")))
    targets = [
        ("scene files: scene check, evaluate, solve", examples // 2, fuzzing.scene_files, lambda case: fuzzing.fuzz_scene(*case)),
        ("result files: export --result", examples // 4, fuzzing.result_documents(), fuzzing.fuzz_result),
        ("poses files: pano extract --poses", examples - examples // 2 - examples // 4, fuzzing.poses_documents(),
         lambda doc: fuzzing.fuzz_poses(doc, pano)),
    ]
    rows = []
    for name, n, strategy, body in targets:
        test = seed(at_seed)(settings(max_examples=n, **common)(given(strategy)(body)))
        started = time.perf_counter()
        failure = None
        try:
            test()
        except Exception:                             # Hypothesis re-raises the shrunk failure: record it
            failure = traceback.format_exc(limit=3)
        rows.append((name, n, time.perf_counter() - started, failure))
        print(f"{name}: {n} examples in {time.perf_counter() - started:.0f} s, "
              f"{'a failure' if failure else 'no failure'}", flush=True)
    return rows, fuzzing.TALLY


def write_markdown(path: Path, command: str, rows, tally: fuzzing.Tally) -> None:
    lines = ["# Fuzzing: scene, result and poses files", "", "```bash", command, "```", "",
             f"Hypothesis, seed as above, on {platform.machine()} with Python {platform.python_version()}. Every run "
             f"carries `--max-memory {fuzzing.MEMORY_BUDGET}`; each must exit 0 or 2, print no traceback, say a refusal "
             f"in one `ptz3d: error:` line (scene check: one a problem), end within {fuzzing.TIME_LIMIT_S:g} s and raise "
             "the peak memory by at most the budget (`ptz3d.fuzzing.check_run`).", "",
             "| target | examples | minutes | failures |", "|---|---|---|---|"]
    lines += [f"| {name} | {n:,} | {s / 60:.1f} | {'**1** (below)' if f else 0} |" for name, n, s, f in rows]
    lines += ["", f"{tally.runs:,} CLI runs in all.", "", "| command | exit | runs |", "|---|---|---|"]
    for key, count in sorted(tally.by_code.items()):
        command, code = key.rsplit(": exit ", 1)
        lines.append(f"| {command} | {code} | {count:,} |")
    lines += ["", "Refusals by the field or rule their line names (digits as #), with one line each:", "",
              "| refused at | runs | an example line |", "|---|---|---|"]
    for what, count in sorted(tally.errors.items(), key=lambda kv: -kv[1]):
        example = tally.examples[what].replace("|", "\\|")
        example = re.sub(r"\S*ptz3d-fuzz-[^/\s]+/", "", example.removeprefix("ptz3d: error: "))   # the example's folder
        lines.append(f"| `{what.replace('|', '/')}` | {count:,} | {example[:160]} |")
    if tally.slowest is not None:
        lines += ["", f"Slowest run: `{' '.join(tally.slowest.argv[:2])}` in {tally.slowest.seconds:.2f} s. "
                      f"Largest rise of the peak memory in one run: {tally.largest_rise / 2 ** 20:.0f} MiB."]
    for name, _, _, failure in rows:
        if failure:
            lines += ["", f"## Failure: {name}", "", "```", failure.strip(), "```"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=1000, help="examples in all (default 1000)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("docs/results/fuzz.md"))
    args = parser.parse_args()
    command = f".venv/bin/python tools/fuzz.py --examples {args.examples} --seed {args.seed} --out {args.out}"
    rows, tally = session(args.examples, args.seed)
    write_markdown(args.out, command, rows, tally)
    print(f"wrote {args.out}")
    return 1 if any(f for *_, f in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
