"""``ptz3d serve``: the coverage-control tool as a web page (viser), over one site held in memory."""

from __future__ import annotations

import argparse
import ipaddress
import socket
import sys
import threading
from pathlib import Path

from ptz3d import defaults
from ptz3d.cli.common import load, load_site, output_folder, result_cameras, scene_tours, whole_number
from ptz3d.errors import UsageError

DEFAULT_OUT = "out/serve"


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (127.0.0.0/8, ::1 or "localhost")."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_port(host: str, port: int) -> None:
    """Refuse a port that cannot be listened on (in use, or not ours to take), before anything starts."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as err:
            raise UsageError(f"--port: cannot listen on {host}:{port} ({err.strerror or err}); "
                             "give a free --port, or stop what holds it") from None


def port_number(text: str) -> int:
    """An argparse type: a TCP port, 1 to 65535."""
    v = whole_number(text)
    if not 1 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port; give 1 to 65535")
    return v


def cmd_serve(args: argparse.Namespace) -> int:
    from ptz3d.cli.report import result_plan
    from ptz3d.serve.app import ServeApp
    from ptz3d.serve.state import ServeState

    scene = load(args.file)
    cameras = result_cameras(scene, args.result) if args.result else None
    plan = result_plan(args.result) if args.result else None   # a plan's unused candidates, drawn grey
    tours = scene_tours(scene, args.tours) if args.tours else None
    check_port(args.host, args.port)
    state = ServeState(load_site(scene, defaults.RHO_MIN), cameras, tours=tours)
    app = ServeApp(state, Path(args.out), host=args.host, port=args.port, plan=plan)
    if not is_loopback(args.host):
        print(f"ptz3d: warning: listening on {args.host}: anyone on that network can change the cameras", file=sys.stderr)
    touring = f"; Play runs {len(state.tours)} tours over a {state.cycle:g} s cycle" if state.tours else ""
    print(f"ptz3d serve: {scene.name} at {app.url} (Save writes {args.out}/scene.toml and result.json{touring}; "
          "Ctrl-C stops)", flush=True)
    try:
        threading.Event().wait()  # until Ctrl-C or SIGTERM (ptz3d.cli.interrupt ends the process)
    finally:
        app.close()
    return 0


def add_parser(sub) -> None:
    """Add ``serve`` to the ``ptz3d`` subcommands."""
    se = sub.add_parser("serve", help="the coverage-control tool as a web page: the 3D scene, cameras to turn, live coverage")
    se.add_argument("file")
    se.add_argument("--result", help="a result.json of ptz3d solve: start from its pan, tilt and zoom")
    se.add_argument("--tours", metavar="TOURS_JSON", help="a tours.json of ptz3d patrol on this scene: Play runs the "
                    "tours, each camera taking its tour's pose as the clock goes round the cycle")
    se.add_argument("--out", default=DEFAULT_OUT, type=output_folder, help=f"folder Save writes into (default {DEFAULT_OUT})")
    se.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine only)")
    se.add_argument("--port", type=port_number, default=8080, help="port to listen on (default 8080)")
    se.set_defaults(func=cmd_serve)
