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
from collections.abc import Iterator
from contextlib import contextmanager

from wheelchair_twin.pipeline.cli.options import console, number, output_file
from wheelchair_twin.twin.schema import Number

DEFAULT_HOST = "127.0.0.1"
HTML = (".html", ".htm")
#: a TCP port to listen on (0: any free one is not offered; leave --port out for that)
PORT = Number(lo=1, hi=65535, integer=True, doc="TCP port")
#: how long ``view`` serves
SECONDS = Number(lo=0.0, hi=86400.0, unit="s", doc="serving time")


def add_server_arguments(p: argparse.ArgumentParser) -> None:
    """--host and --port of the meshcat server."""
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="address the meshcat server binds to (default 127.0.0.1)")
    p.add_argument("--port", type=number("--port", PORT),
                   help="HTTP port of the viewer (default: the first free from 7000)")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The view options of ``run``."""
    g = p.add_argument_group("view")
    g.add_argument("--meshcat", action="store_true",
                   help="serve the run live in the browser (prints the URL)")
    g.add_argument("--no-realtime", action="store_true",
                   help="with --meshcat: run as fast as possible, not paced to real time")
    g.add_argument("--record", metavar="RUN.html", type=output_file("--record", HTML),
                   help="write the run as one self-contained HTML animation (- for stdout)")
    add_server_arguments(g)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view", help="show a scenario's scene in the browser (meshcat), without running it",
        description="Serve the scene of a scenario preset or file (room, people, chair at "
        "its start pose) through meshcat on 127.0.0.1, or write it as one HTML file.")
    p.add_argument("scenario", metavar="SCENARIO|FILE",
                   help="preset name (see `wheelchair-twin scenarios`) or scenario file")
    add_server_arguments(p)
    p.add_argument("--record", metavar="OUT.html", type=output_file("--record", HTML),
                   help="write the scene as HTML and exit (- for stdout)")
    p.add_argument("--seconds", type=number("--seconds", SECONDS),
                   help="serve this long, then stop (default: until Ctrl-C)")
    p.set_defaults(func=cmd_view)


def _serve(host: str, port: int | None, stream=None):
    from wheelchair_twin.pipeline.view.server import MeshcatServer

    server = MeshcatServer(host=host, port=port)
    print(f"meshcat: {server.web_url}", file=stream or sys.stdout, flush=True)
    return server


def _linger(seconds: float | None) -> None:
    """Keep the server up: ``seconds`` long, or until a signal (Ctrl-C: exit code 130,
    like every command; the outputs are written before)."""
    if seconds is not None:
        time.sleep(max(0.0, seconds))
        return
    from wheelchair_twin.twin.progress import quiet

    if not quiet():
        print("serving; Ctrl-C to stop", file=sys.stderr, flush=True)
    while True:
        time.sleep(3600)


def cmd_view(args: argparse.Namespace) -> int:
    from wheelchair_twin.pipeline.view.live import setup_camera
    from wheelchair_twin.pipeline.view.recorder import RecordingWindow
    from wheelchair_twin.twin.meshcat_scene import MeshcatScene
    from wheelchair_twin.twin.scenario import load
    from wheelchair_twin.twin.sim import Twin

    out = args.record
    tw = Twin(load(args.scenario), laser=False)
    scene = MeshcatScene(tw.model)
    if out is not None:
        import meshcat

        win = RecordingWindow()
        vis = meshcat.Visualizer(window=win)
        scene.draw(vis, tw.data)
        setup_camera(vis, scene)
        out.write_text(vis.static_html())
        print(f"wrote {out}", file=console(args))
        return 0
    with _serve(args.host, args.port, console(args)) as server:
        scene.draw(server.vis, tw.data)
        setup_camera(server.vis, scene)
        _linger(args.seconds)
    return 0


class RunView:
    """What ``run``'s view options ask for: :attr:`on_step` (None without them) for
    :func:`pipeline.evaluation.run.run_scenario`, :meth:`finish` to write ``--record``
    after the run, :meth:`linger` to keep ``--meshcat`` up at the end (in a terminal,
    until Ctrl-C), :meth:`close` to stop the server whatever happened."""

    def __init__(self, args: argparse.Namespace) -> None:
        from wheelchair_twin.pipeline.view.live import LiveView
        from wheelchair_twin.pipeline.view.recorder import Recorder

        self.args = args
        self.out = getattr(args, "record", None)
        live = getattr(args, "meshcat", False)
        self.rec = Recorder() if self.out is not None else None
        self.server = _serve(args.host, args.port, console(args)) if live else None
        view = LiveView(self.server.vis, realtime=not args.no_realtime) \
            if self.server else None
        self._hooks = [h for h in (view, self.rec) if h is not None]
        self.on_step = self._step if self._hooks else None

    def _step(self, twin, pipe, sample) -> None:
        for h in self._hooks:
            h(twin, pipe, sample)

    def finish(self) -> None:
        """Write the recording (``--record``) of the run that ended normally."""
        if self.rec is not None and self.rec.steps:
            self.rec.write(self.out)
            print(f"wrote {self.out}", file=console(self.args))

    def linger(self) -> None:
        """With ``--meshcat`` in a terminal: keep serving until Ctrl-C."""
        if self.server is not None and sys.stdin.isatty():
            _linger(None)

    def close(self) -> None:
        if self.server is not None:
            self.server.close()
            self.server = None


@contextmanager
def run_view(args: argparse.Namespace) -> Iterator[RunView]:
    """A :class:`RunView` whose server is stopped on the way out, whatever happens."""
    view = RunView(args)
    try:
        yield view
    finally:
        view.close()
