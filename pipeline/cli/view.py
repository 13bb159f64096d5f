"""``wheelchair-twin view`` and the view options of ``wheelchair-twin run``.

``view SCENARIO|FILE`` shows a scene (room, people, chair at its start pose) without
running it: served live through meshcat, or written as one HTML file with ``--record``.
``run … --meshcat`` serves the run live (paced to real time unless ``--no-realtime``);
``run … --record RUN.html`` writes the whole run as an animation that plays offline.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from wheelchair_twin.twin.errors import InputError

DEFAULT_HOST = "127.0.0.1"


def add_server_arguments(p: argparse.ArgumentParser) -> None:
    """--host and --port of the meshcat server."""
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="address the meshcat server binds to (default 127.0.0.1)")
    p.add_argument("--port", type=int,
                   help="HTTP port of the viewer (default: the first free from 7000)")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The view options of ``run``."""
    g = p.add_argument_group("view")
    g.add_argument("--meshcat", action="store_true",
                   help="serve the run live in the browser (prints the URL)")
    g.add_argument("--no-realtime", action="store_true",
                   help="with --meshcat: run as fast as possible, not paced to real time")
    g.add_argument("--record", metavar="RUN.html",
                   help="write the run as one self-contained HTML animation")
    add_server_arguments(g)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view", help="show a scenario's scene in the browser (meshcat), without running it",
        description="Serve the scene of a scenario preset or file (room, people, chair at "
        "its start pose) through meshcat on 127.0.0.1, or write it as one HTML file.")
    p.add_argument("scenario", metavar="SCENARIO|FILE",
                   help="preset name (see `wheelchair-twin scenarios`) or scenario file")
    add_server_arguments(p)
    p.add_argument("--record", metavar="OUT.html", help="write the scene as HTML and exit")
    p.add_argument("--seconds", type=float,
                   help="serve this long, then stop (default: until Ctrl-C)")
    p.set_defaults(func=cmd_view)


def _check_html(path: str, flag: str) -> Path:
    out = Path(path)
    if out.suffix.lower() not in (".html", ".htm"):
        raise InputError(path, flag, "use an .html file name")
    if not out.parent.exists():
        raise InputError(path, flag, f"directory {out.parent} does not exist")
    return out


def _serve(host: str, port: int | None):
    from wheelchair_twin.pipeline.view.server import MeshcatServer

    server = MeshcatServer(host=host, port=port)
    print(f"meshcat: {server.web_url}", flush=True)
    return server


def _linger(seconds: float | None) -> None:
    """Keep the server up: ``seconds`` long, or until Ctrl-C."""
    try:
        if seconds is not None:
            time.sleep(max(0.0, seconds))
        else:
            print("serving; Ctrl-C to stop", file=sys.stderr, flush=True)
            while True:
                time.sleep(3600)
    except KeyboardInterrupt:
        pass


def cmd_view(args: argparse.Namespace) -> int:
    from wheelchair_twin.pipeline.view.live import setup_camera
    from wheelchair_twin.pipeline.view.recorder import RecordingWindow
    from wheelchair_twin.twin.meshcat_scene import MeshcatScene
    from wheelchair_twin.twin.scenario import load
    from wheelchair_twin.twin.sim import Twin

    if args.seconds is not None and not args.seconds >= 0:
        raise InputError("<argument>", "--seconds", "must be ≥ 0")
    out = _check_html(args.record, "--record") if args.record else None
    tw = Twin(load(args.scenario), laser=False)
    scene = MeshcatScene(tw.model)
    if out is not None:
        import meshcat
        from wheelchair_twin.twin.atomic import atomic_write_text

        win = RecordingWindow()
        vis = meshcat.Visualizer(window=win)
        scene.draw(vis, tw.data)
        setup_camera(vis, scene)
        atomic_write_text(out, vis.static_html())
        print(f"wrote {out}")
        return 0
    with _serve(args.host, args.port) as server:
        scene.draw(server.vis, tw.data)
        setup_camera(server.vis, scene)
        _linger(args.seconds)
    return 0


@contextmanager
def run_view(args: argparse.Namespace) -> Iterator[Callable | None]:
    """The ``on_step`` hook that ``run``'s view options ask for (None without them).

    The server (``--meshcat``) is stopped on the way out, whatever happens; the
    recording (``--record``) is written when the run ends normally.
    """
    from wheelchair_twin.pipeline.view.live import LiveView
    from wheelchair_twin.pipeline.view.recorder import Recorder

    out = _check_html(args.record, "--record") if getattr(args, "record", None) else None
    live = getattr(args, "meshcat", False)
    if not live and out is None:
        yield None
        return
    rec = Recorder() if out is not None else None
    server = _serve(args.host, args.port) if live else None
    try:
        view = LiveView(server.vis, realtime=not args.no_realtime) if server else None
        hooks = [h for h in (view, rec) if h is not None]

        def on_step(twin, pipe, sample) -> None:
            for h in hooks:
                h(twin, pipe, sample)

        yield on_step
        if rec is not None and rec.steps:
            rec.write(out)
            print(f"wrote {out}")
        if server is not None and sys.stdin.isatty():
            _linger(None)
    finally:
        if server is not None:
            server.close()
