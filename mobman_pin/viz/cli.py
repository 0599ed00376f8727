"""``mobman viz`` (:func:`configure_parser`, :func:`command`), a plugin of :mod:`mobman_pin.cli`:
replay a folder written by :meth:`Result.save <mobman_pin.results.result.Result.save>` (read by
:meth:`Result.load`) in meshcat, write it as a page (``--html``), or show a scenario while it
runs (``--live``).

meshcat and ``pinocchio.visualize`` are imported inside functions, so that ``mobman --help``
(which imports this module to build its parser) stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import time
from typing import TYPE_CHECKING, Any

from mobman_pin.errors import ParameterError, ViewerError
from mobman_pin.sim.user_controllers import add_controller_args_option, guarded
from mobman_pin.viz._checks import _check_fps, _check_port, _check_positive
from mobman_pin.viz.animation import animate, live
from mobman_pin.viz.export import export_html
from mobman_pin.viz.scene import DEFAULT_FPS
from mobman_pin.viz.server_process import DEFAULT_PORT, DEFAULT_TRIES, MeshcatServer
from mobman_pin.viz.window import open_viewer

if TYPE_CHECKING:
    from mobman_pin.results.result import Result

__all__ = ["configure_parser", "command"]


def configure_parser(parser: argparse.ArgumentParser) -> None:
    """Options of ``mobman viz`` (a plugin of :mod:`mobman_pin.cli`)."""
    parser.description = (
        "Show a run in meshcat: replay RESULT_DIR (a folder written by 'mobman run'), or "
        "simulate a scenario and show it live (--live). The web server listens on 127.0.0.1 "
        "only unless --host is given; it stops when this command ends (Ctrl-C).")
    parser.add_argument("result_dir", nargs="?", metavar="RESULT_DIR", default=None,
                        help="folder with timeseries.csv and metrics.json, or a ROS 2 bag (an "
                             ".mcap file, a rosbag2 folder: docs/logs.md); with --live, where "
                             "the run is saved (optional)")
    parser.add_argument("--html", metavar="FILE", default=None,
                        help="write a self-contained HTML file of the animation (opens in any "
                             "browser, no server); without --live, start no server")
    parser.add_argument("--host", default=None,
                        help="address the web server listens on (default 127.0.0.1: this "
                             "machine only; any other address shows the scene to the network)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"first web port to try (default {DEFAULT_PORT}; the next free one "
                             f"of {DEFAULT_TRIES} is taken; 0: any free port)")
    parser.add_argument("--zmq-url", default=None,
                        help="reuse a running meshcat server (its ZMQ address, as printed) "
                             "instead of starting one")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="playback speed [x real time] (default 1)")
    parser.add_argument("--fps", type=int, default=DEFAULT_FPS,
                        help=f"animation frames per second (default {DEFAULT_FPS})")
    parser.add_argument("--live", metavar="SCENARIO", default=None,
                        help="simulate SCENARIO (scenario1 .. scenario4) and show it as it runs")
    parser.add_argument("--controller", default="bspline",
                        help="with --live: pd, gpi, bspline, slip-gpi, slip-bspline, or your own: "
                             "module:Class or "
                             "path/to/file.py:Class (a mobman_pin.Controller subclass, as mobman "
                             "run takes it; default bspline)")
    add_controller_args_option(parser)
    parser.add_argument("--robot", default=None, metavar="NAME|FILE",
                        help="a robot of `mobman robots` or a robot's .toml/.urdf description: "
                             "with --live, the robot that runs the scenario; replaying, the "
                             "robot drawn (default: the paper's with --live, else the run's "
                             "own)")
    parser.add_argument("--duration", type=float, default=None,
                        help="with --live: simulated time [s] (default: the scenario's)")
    parser.add_argument("--serve-for", type=float, default=None, metavar="SECONDS",
                        help="stop the server after SECONDS (default: at Ctrl-C)")


def _load(folder: str, robot: Any = None) -> Result:
    """A run folder, or a ROS 2 bag (an .mcap file, a folder with metadata.yaml) of ``robot``
    (None: the one the bag names)."""
    from pathlib import Path

    from mobman_pin.results.result import Result

    path = Path(folder)
    if path.is_file() or (path / "metadata.yaml").is_file():
        return Result.from_bag(path, robot=robot)
    return Result.load(folder)


def command(args: argparse.Namespace) -> int:
    """Run ``mobman viz``; returns the exit status."""
    speed = _check_positive("speed", args.speed, "(x real time)")
    fps = _check_fps(args.fps)
    port = _check_port(args.port)
    serve_for = None if args.serve_for is None else _check_positive(
        "serve_for", args.serve_for, "[s]")
    if args.zmq_url is not None and args.host is not None:
        raise ParameterError("host", args.host, "no --host with --zmq-url (the running server "
                             "listens where it was started)")
    robot = None
    if args.robot is not None:  # before a server starts
        from mobman_pin.robot.registry import load_robot

        robot = load_robot(args.robot)
    if args.live is None:
        if args.result_dir is None:
            raise ParameterError("result_dir", None, "a folder written by 'mobman run' "
                                 "(timeseries.csv, metrics.json), or --live SCENARIO")
        result = _load(args.result_dir, robot)
        if robot is not None and robot.nq != result.q.shape[1]:
            raise ParameterError("robot", args.robot, f"a robot with the run's {result.q.shape[1]}"
                                 f" coordinates (it has {robot.nq})")
        if args.html is not None:
            path = export_html(result, args.html, robot=robot, speed=speed, fps=fps)
            print(f"wrote {path}")
            return 0
    else:
        from mobman_pin._io import check_result_folder

        user = _live_controller(args, robot)  # fail fast, before a server starts
        if args.result_dir is not None:
            check_result_folder(args.result_dir)
    server = None
    try:
        if args.zmq_url is None:
            server = MeshcatServer.start(host=args.host, port=port)
        viewer = open_viewer(server=server, zmq_url=args.zmq_url)
        if args.live is None:
            animate(result, robot=robot, viewer=viewer, speed=speed, fps=fps)
        else:
            with guarded(user) if user is not None else contextlib.nullcontext():
                result = live(args.live, duration=args.duration, speed=speed, fps=fps,
                              viewer=viewer, robot=robot, controller=args.controller
                              if user is None else user.build(_nominal(args, robot)))
            if args.result_dir is not None:
                paths = result.save(args.result_dir, plots=False)
                print(f"wrote {len(paths)} files to {args.result_dir}")
            if args.html is not None:
                path = export_html(result, args.html, robot=robot, speed=speed, fps=fps)
                print(f"wrote {path}")
        if server is not None:
            _serve(server, serve_for)
    finally:
        if server is not None:
            server.stop()
    return 0


def _nominal(args: argparse.Namespace, robot):
    """The robot ``--live`` runs: ``--robot``'s, else the scenario's own."""
    from mobman_pin.robot.registry import load_robot
    from mobman_pin.scenarios.paper import get_scenario

    return robot if robot is not None else load_robot(get_scenario(args.live).params)


def _live_controller(args: argparse.Namespace, robot):
    """``--live``'s scenario and controller checked: a built-in's name (None returned), or a
    user controller's spec with ``--controller-args``, built once on the nominal model (its
    :class:`~mobman_pin.sim.user_controllers.UserController` returned)."""
    from mobman_pin.scenarios.paper import get_scenario
    from mobman_pin.sim import user_controllers as uc

    get_scenario(args.live)
    tables = uc.load_controller_args(args.controller_args)
    if not uc.is_spec(args.controller):
        uc.check_tables_used(tables, [])
        uc.check_built_in(args.controller)
        return None
    user = uc.user_controller(args.controller, uc.args_for(args.controller, tables),
                              robot=_nominal(args, robot))
    uc.check_tables_used(tables, [args.controller])
    return user


def _serve(server: MeshcatServer, seconds: float | None) -> None:
    """Keep the server up until Ctrl-C (or ``seconds``); it stops when this returns."""
    print(f"serving {server.web_url} " + ("until Ctrl-C" if seconds is None
                                          else f"for {seconds:g} s"), flush=True)
    deadline = math.inf if seconds is None else time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not server.running:
            raise ViewerError("the meshcat server stopped unexpectedly")
        time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
