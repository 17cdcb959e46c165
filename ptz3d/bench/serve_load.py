"""``ptz3d bench --serve-load``: the web tool with many clients at once, measured in one run.

The server is ``ptz3d serve``'s page (:class:`~ptz3d.serve.app.ServeApp`) on
the sample intersection, in a process of its own (its memory is its own);
the clients are :class:`~ptz3d.bench.viser_client.ViserClient` s speaking
viser's protocol, as browser tabs do, in this one. In order:

1. **Load.** ``clients`` clients each move a slider (pan, tilt or zoom of the
   selected camera, a seeded value in its range) ``rate`` times a second for
   ``duration`` seconds; halfway, one presses Save.
2. **Flood.** The same, with one more client sending ``flood_rate`` moves a
   second for ``flood_s`` seconds.
3. **Solve and leave.** A client presses Solve and drops its connection at
   once, as a tab that closes; the others must see the solve's result.

Measured: the server-side move (each slider event from its arrival to the
move that included it drawn and sent, :class:`~ptz3d.serve.moves.MoveQueue`)
at the median, 95th percentile and worst, per phase; how long after the last
move every client shows the same sliders; the server's resident memory
before and after; that Save wrote one complete set under load; that the
solve finished and reached the others. The server reports its own numbers on
its stdout when asked (``stats``), one JSON line each.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

INTERSECTION = Path(__file__).resolve().parents[2] / "assets" / "intersection.toml"
MOVE_GOAL_MS = 100.0              # server-side move, 95th percentile
CONVERGE_GOAL_S = 1.0             # every client the same, after the last move
MEMORY_GOAL_MB = 50.0             # the server's growth over the run
SLIDERS = ("Pan (deg)", "Tilt (deg)", "Zoom")
WARM_UP_S = 3.0                   # of moves before the memory baseline


# --------------------------------------------------------------------------
# the server process
# --------------------------------------------------------------------------

def serve_process(scene: str, out: str, views: bool) -> None:
    """The server: the page on a free port, then one JSON line per command read from stdin.

    ``stats`` : the move latencies since the last ``stats`` (seconds), requests and moves so far, whether a
    solve runs, the status line; ``stop`` : close and end.
    """
    from ptz3d.files.scene_file import read_scene
    from ptz3d.serve.app import ServeApp, free_port
    from ptz3d.serve.state import ServeState
    from ptz3d.site import Site

    app = ServeApp(ServeState(Site.from_scene(read_scene(scene))), Path(out), port=free_port(), views=views)
    print(json.dumps({"url": app.url}), flush=True)
    taken = 0
    for line in sys.stdin:
        if line.strip() == "stats":
            latencies = list(app.moves.latencies)
            solving = getattr(app, "_solving", None)
            print(json.dumps({"latencies": latencies[taken:], "requests": app.moves.requests, "moves": app.moves.moves,
                              "solving": bool(solving is not None and solving.is_alive()),
                              "status": app._status.content}), flush=True)
            taken = len(latencies)
        elif line.strip() == "stop":
            break
    app.close()


def split_cores(server_pid: int) -> dict[str, list[int]]:
    """Give the server all cores but one and this process (the clients) the last, where there are two or more.

    The clients stand for browsers on other machines: here they decode every frame the server sends, twenty
    times over, and on a shared core that work would be counted against the server's moves.
    """
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        return {"server": cores, "clients": cores}
    os.sched_setaffinity(server_pid, cores[:-1])
    os.sched_setaffinity(0, cores[-1:])
    return {"server": cores[:-1], "clients": cores[-1:]}


class Server:
    """The server process: its URL, its memory, and its ``stats``."""

    def __init__(self, scene: Path, out: Path, views: bool):
        code = f"from ptz3d.bench.serve_load import serve_process; serve_process({str(scene)!r}, {str(out)!r}, {views!r})"
        self.proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, bufsize=1)
        self.cores = split_cores(self.proc.pid)
        self.url = json.loads(self.proc.stdout.readline())["url"]

    def rss_mb(self) -> float:
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        return float("nan")

    def stats(self) -> dict[str, Any]:
        self.proc.stdin.write("stats\n")
        return json.loads(self.proc.stdout.readline())

    def stop(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdin.write("stop\n")
            self.proc.stdin.close()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()


# --------------------------------------------------------------------------
# the clients
# --------------------------------------------------------------------------

def _mover(client, rate: float, until: float, rng: np.random.Generator, sent: list[float],
           actions: dict[float, str] | None = None) -> None:
    """Move a random slider to a random value in its range ``rate`` times a second until ``until``."""
    limits = {label: (client.gui()[label]["props"]["min"], client.gui()[label]["props"]["max"]) for label in SLIDERS}
    step = 1.0 / rate
    at = time.perf_counter()
    pending = sorted((actions or {}).items())
    while at < until:
        label = SLIDERS[int(rng.integers(len(SLIDERS)))]
        lo, hi = limits[label]
        sent.append(client.set_value(label, round(float(rng.uniform(lo, hi)), 1)))
        while pending and time.perf_counter() >= pending[0][0]:
            client.click(pending.pop(0)[1])
        at += step
        time.sleep(max(0.0, at - time.perf_counter()))


def _phase(clients, rate: float, duration: float, seed: int, flood=None, flood_rate: float = 0.0,
           actions: dict[int, dict[float, str]] | None = None) -> dict[str, Any]:
    """Every client moving at ``rate`` (and ``flood`` at ``flood_rate``) for ``duration`` s; sends and convergence."""
    until = time.perf_counter() + duration
    sent: list[list[float]] = [[] for _ in clients]
    threads = [threading.Thread(target=_mover, args=(c, rate, until, np.random.default_rng([seed, i]), sent[i],
                                                     (actions or {}).get(i)))
               for i, c in enumerate(clients)]
    flood_sent: list[float] = []
    if flood is not None:
        threads.append(threading.Thread(target=_mover, args=(flood, flood_rate, until, np.random.default_rng([seed, 10 ** 6]),
                                                             flood_sent)))
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    last = max(max(s) for s in sent + [flood_sent] if s)
    everyone = list(clients) + ([flood] if flood is not None else [])
    converged = None
    while time.perf_counter() - last < 10.0:          # the same sliders everywhere, or give up after 10 s
        values = {tuple(c.value(label) for label in SLIDERS) for c in everyone}
        if len(values) == 1:
            converged = time.perf_counter() - last
            break
        time.sleep(0.01)
    return {"sent": sum(len(s) for s in sent), "flood_sent": len(flood_sent), "converged_s": converged,
            "rate_per_client": sum(len(s) for s in sent) / len(clients) / duration}


def _summary(stats: dict[str, Any]) -> dict[str, float]:
    """The server's move latencies of a phase (its ``stats``), in milliseconds."""
    latencies = stats["latencies"]
    ms = 1000.0 * np.asarray(latencies) if latencies else np.zeros(1)
    return {"requests": len(latencies), "p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)),
            "max_ms": float(ms.max())}


def run_serve_load(scene: Path = INTERSECTION, out: Path | None = None, clients: int = 20, rate: float = 10.0,
                   duration: float = 60.0, flood_rate: float = 1000.0, flood_s: float = 20.0, seed: int = 0,
                   views: bool = True, progress=print) -> dict[str, Any]:
    """The run of the module header; its numbers, and whether each goal was met."""
    import tempfile

    from ptz3d.bench.viser_client import ViserClient
    from ptz3d.files.output_set import COMMIT_PREFIX, STAGING_PREFIX, manifest_path

    folder = Path(tempfile.mkdtemp(prefix="ptz3d-serve-load-")) if out is None else Path(out)
    saved = folder / "saved"
    server = Server(scene, saved, views)
    page: list = []
    try:
        page = [ViserClient(server.url) for _ in range(clients)]
        for c in page:
            c.wait_ready(timeout=120.0, labels=SLIDERS)
        # Warm up: the first camera views start the renderer (its OpenGL context and buffers, about 120 MB once).
        _phase(page, rate, WARM_UP_S, seed + 1000)
        before = server.stats()
        rss0 = server.rss_mb()
        progress(f"{clients} clients connected and warmed up; server {rss0:.0f} MB")
        load = _phase(page, rate, duration, seed, actions={0: {time.perf_counter() + duration / 2: "Save"}})
        load |= _summary(after := server.stats())
        load["moves"], before = after["moves"] - before["moves"], after
        progress(f"load: p95 {load['p95_ms']:.1f} ms over {load['requests']} moves, converged in {load['converged_s']}")
        flooder = ViserClient(server.url)
        flooder.wait_ready(timeout=120.0, labels=SLIDERS)
        flood = _phase(page, rate, flood_s, seed + 1, flood=flooder, flood_rate=flood_rate)
        flood |= _summary(after := server.stats())
        flood["moves"] = after["moves"] - before["moves"]
        progress(f"flood: p95 {flood['p95_ms']:.1f} ms over {flood['requests']} moves, converged in {flood['converged_s']}")
        flooder.close()
        # Solve, and leave at once: the solve must finish and its result reach the others.
        seen = threading.Event()
        page[1].on_message(lambda kind, m: seen.set() if kind == "GuiUpdateMessage" and "iterations)" in
                           str(m.get("updates", {})) else None)            # the status line's markdown
        leaver = page.pop(0)
        leaver.click("Solve")
        leaver.drop()
        started = time.perf_counter()
        while (st := server.stats())["solving"] or "iterations)" not in st["status"]:
            if time.perf_counter() - started > 300.0:
                break
            time.sleep(0.2)
        solve = {"finished": "iterations)" in st["status"], "status": st["status"],
                 "seconds": time.perf_counter() - started, "others_saw_it": seen.wait(10.0)}
        progress(f"solve after a client left: {st['status']}")
        rss1 = server.rss_mb()
        # One complete set: its manifest lists scene.toml, result.json and the files the scene names, each there,
        # and no staging or commit folder is left.
        files = sorted(p.name for p in saved.iterdir()) if saved.is_dir() else []
        manifest = manifest_path(saved, "serve")
        listed = manifest.read_text(encoding="utf-8").splitlines() if manifest.exists() else []
        save = {"files": files, "listed": len(listed),
                "complete": {"scene.toml", "result.json"} <= set(listed) and all((saved / f).is_file() for f in listed)
                and not any(f.startswith((STAGING_PREFIX, COMMIT_PREFIX)) for f in files)}
        if save["complete"]:
            from ptz3d.files.results import read_result
            from ptz3d.files.scene_file import read_scene

            save["cameras"] = len(read_result(saved / "result.json"))
            read_scene(saved / "scene.toml")
    finally:
        for c in page:
            c.close()
        server.stop()
        os.sched_setaffinity(0, sorted(set(server.cores["server"]) | set(server.cores["clients"])))
    res = {"scene": str(scene.name), "cores": server.cores, "clients": clients, "rate": rate, "duration_s": duration,
           "flood_rate": flood_rate, "flood_s": flood_s, "views": views, "load": load, "flood": flood, "solve": solve, "save": save,
           "server_mb_before": rss0, "server_mb_after": rss1, "server_growth_mb": rss1 - rss0}
    res["goals"] = {
        "load p95 <= 100 ms": load["p95_ms"] <= MOVE_GOAL_MS,
        "flood p95 <= 100 ms": flood["p95_ms"] <= MOVE_GOAL_MS,
        "converged within 1 s": all(p["converged_s"] is not None and p["converged_s"] <= CONVERGE_GOAL_S for p in (load, flood)),
        "memory growth <= 50 MB": res["server_growth_mb"] <= MEMORY_GOAL_MB,
        "solve finished and seen after its client left": solve["finished"] and solve["others_saw_it"],
        "Save under load wrote one complete set": save["complete"],
    }
    return res


def load_markdown(res: dict[str, Any], command: str) -> str:
    """``docs/results/serve_load.md``: the phases' numbers and the goals, from one run."""
    rows = [f"| {name} | {p['sent'] + p['flood_sent']:,} | {p['requests']:,} | {p['moves']:,} | {p['p50_ms']:.1f} | {p['p95_ms']:.1f} | "
            f"{p['max_ms']:.1f} | {'—' if p['converged_s'] is None else format(p['converged_s'], '.2f')} |"
            for name, p in (("load", res["load"]), ("flood", res["flood"]))]
    goals = "\n".join(f"| {goal} | {'met' if ok else '**missed**'} |" for goal, ok in res["goals"].items())
    return (f"# The web tool under load\n\n```bash\n{command}\n```\n\n"
            f"{res['clients']} clients on {res['scene']}, each moving a slider {res['rate']:g} times a second for "
            f"{res['duration_s']:g} s (load), then {res['flood_s']:g} s more with one client sending "
            f"{res['flood_rate']:g} a second (flood); camera views {'on' if res['views'] else 'off'}. The server ran "
            f"on cores {res['cores']['server']}, the clients (which stand for browsers elsewhere) on "
            f"{res['cores']['clients']}. "
            "A server-side move: a slider event from its arrival to the move that included it drawn.\n\n"
            "| phase | events sent | events the server took | moves drawn (merged) | p50 ms | p95 ms | max ms | "
            "all clients the same after, s |\n|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n"
            f"Server memory: {res['server_mb_before']:.0f} MB with the clients connected, {res['server_mb_after']:.0f} MB "
            f"at the end ({res['server_growth_mb']:+.1f} MB). A client pressed Solve and left at once: "
            f"{res['solve']['status']!r} ({res['solve']['seconds']:.1f} s; the others saw it: {res['solve']['others_saw_it']}). "
            f"Save under load wrote {', '.join(res['save']['files'])}.\n\n| goal | |\n|---|---|\n{goals}\n")
