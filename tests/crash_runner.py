"""A fork server for tests/test_crash_consistency.py: ptz3d imported once, each job run in a forked child.

It reads one JSON job a line from stdin, forks, and prints ``{"pid": ...}`` at once (the test may kill that
child) and ``{"status": ...}`` when it has ended (``os.waitpid``'s). A job is ``{"argv": [...]}``, a ptz3d
command, or ``{"serve_save": [scene, out, pan]}``: the web tool's Save after a move. The child's output goes
to /dev/null. Forking saves each run the seconds of importing numpy, Open3D, matplotlib and the rest.
"""

from __future__ import annotations

import json
import os
import sys


def serve_save(scene: str, out: str, pan: float) -> int:
    from ptz3d.files.scene_file import read_scene
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    state = ServeState(Site.from_scene(read_scene(scene)))
    state.move(state.names[0], pan=pan)
    state.save(out)
    return 0


def main() -> None:
    import ptz3d.cli  # noqa: F401  (and what the commands import lazily)
    import ptz3d.control  # noqa: F401
    import ptz3d.placement  # noqa: F401
    import ptz3d.report  # noqa: F401
    import ptz3d.serve.state  # noqa: F401
    import ptz3d.viz  # noqa: F401

    for line in sys.stdin:
        job = json.loads(line)
        pid = os.fork()
        if pid == 0:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 1)
            os.dup2(null, 2)
            code = 1
            try:
                code = ptz3d.cli.main(job["argv"]) if "argv" in job else serve_save(*job["serve_save"])
            finally:
                os._exit(code)
        print(json.dumps({"pid": pid}), flush=True)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"status": status}), flush=True)


if __name__ == "__main__":
    main()
