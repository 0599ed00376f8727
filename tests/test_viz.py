"""The meshcat viewer: a server bound to loopback, its lifecycle, runs read back, and the
picture a real browser draws (headless Chromium; skipped, with the reason, where it is missing).

Every socket here is on 127.0.0.1; the listening addresses are read from the operating system
(/proc), not by sending traffic anywhere.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from viewer_load import UPGRADE, flood, silent_client

from mobman_pin import Integration, cli, viz
from mobman_pin.errors import ParameterError
from mobman_pin.results.result import Result
from mobman_pin.robot.params import TABLE2
from mobman_pin.scenarios.paper import perturb_params
from mobman_pin.sim.run import run_scenario
from mobman_pin.viz import cli as viz_cli
from mobman_pin.viz import export as viz_export
from mobman_pin.viz import scene as viz_scene
from mobman_pin.viz import screenshots as viz_screenshots
from mobman_pin.viz import server_process as viz_server
from mobman_pin.viz import window as viz_window

LINUX_PROC = Path("/proc/net/tcp").exists()
needs_proc = pytest.mark.skipif(not LINUX_PROC, reason="reads sockets from Linux's /proc")


@pytest.fixture(scope="module")
def joint_run():
    return run_scenario("scenario1", controller="gpi", duration=1.0, progress=False)


@pytest.fixture(scope="module")
def cartesian_run():
    return run_scenario("scenario3", controller="gpi", duration=2.0, progress=False)


@pytest.fixture(scope="module")
def server():
    with viz.MeshcatServer.start(port=0) as started:
        yield started


# -- helpers: what the operating system says ---------------------------------------------------
def _hex_address(text: str) -> tuple[str, int]:
    """An address of /proc/net/tcp{,6} ("0100007F:1F40") as (ip, port)."""
    host, port = text.split(":")
    raw = bytes.fromhex(host)
    # the kernel prints each 32-bit word in host (little-endian) order
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    ip = socket.inet_ntop(socket.AF_INET if len(raw) == 4 else socket.AF_INET6, words)
    return ip, int(port, 16)


def listening_addresses(pid: int) -> set[tuple[str, int]]:
    """(ip, port) of every TCP socket that process ``pid`` has in the LISTEN state."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with contextlib.suppress(OSError):
            target = os.readlink(fd)
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(FileNotFoundError):
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                    found.add(_hex_address(fields[1]))
    return found


def process_gone(pid: int) -> bool:
    """No such process, or only a zombie left for its (new) parent to reap."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


def wait_until(condition, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def port_is_free(port: int) -> bool:
    with socket.socket() as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


# -- binding -----------------------------------------------------------------------------------
@needs_proc
def test_server_listens_on_loopback_only(server):
    addresses = listening_addresses(server.pid)
    assert server.port in {port for _, port in addresses}
    assert {ip for ip, _ in addresses} == {"127.0.0.1"}, addresses  # the web server only
    assert server.host == "127.0.0.1" and server.web_url.startswith("http://127.0.0.1:")
    # commands: a Unix socket in a folder that only this user can enter
    assert server.zmq_url.startswith("ipc://")
    folder = Path(server.zmq_url[len("ipc://"):]).parent
    assert folder.stat().st_mode & 0o777 == 0o700 and folder.stat().st_uid == os.getuid()
    with urllib.request.urlopen(server.web_url, timeout=10) as page:
        assert b"MeshCat" in page.read()


@needs_proc
def test_explicit_host_is_used_and_a_non_loopback_one_warns(monkeypatch, capsys):
    monkeypatch.setattr(viz_server, "_is_loopback", lambda host: False)  # bind stays on 127.0.0.2
    with viz.MeshcatServer.start(host="127.0.0.2", port=0) as started:
        assert {ip for ip, _ in listening_addresses(started.pid)} == {"127.0.0.2"}
    warning = capsys.readouterr().err
    assert "127.0.0.2" in warning and "visible to the network" in warning


@pytest.mark.parametrize("host, loopback", [
    ("127.0.0.1", True), ("127.0.0.2", True), ("::1", True), ("localhost", True),
    ("0.0.0.0", False), ("::", False), ("192.168.1.5", False), ("example.org", False),
])
def test_which_hosts_count_as_this_machine_only(host, loopback):
    assert viz_server._is_loopback(host) is loopback


def test_importing_viz_loads_no_viewer_library():
    code = ("import sys, mobman_pin.viz.cli; print(sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('meshcat', 'zmq', 'tornado') or m == 'pinocchio.visualize'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.strip() == "[]"


def _status(port: int, host_header: str, path: str = "/static/", headers: dict | None = None,
            address: str = "127.0.0.1") -> int:
    import http.client

    connection = http.client.HTTPConnection(address, port, timeout=10)
    try:
        connection.putrequest("GET", path, skip_host=True)
        connection.putheader("Host", host_header)
        for name, value in (headers or {}).items():
            connection.putheader(name, value)
        connection.endheaders()
        return connection.getresponse().status
    finally:
        connection.close()




@pytest.mark.parametrize("host_header, status", [
    ("127.0.0.1:{port}", 200), ("localhost:{port}", 200), ("127.0.0.1", 200),
    ("LOCALHOST:{port}", 200), ("[::1]:{port}", 200),
    ("evil.example", 403), ("evil.example:{port}", 403), ("127.0.0.1.evil.example", 403),
    ("localhost.evil.example:{port}", 403), ("10.0.0.7:{port}", 403), ("", 403),
])
def test_only_requests_for_this_servers_address_are_served(server, host_header, status):
    """DNS rebinding: a page of evil.example whose name now resolves to 127.0.0.1 sends
    Host: evil.example (with a matching Origin): it gets 403, for the page and the scene."""
    header = host_header.format(port=server.port)
    assert _status(server.port, header, f"/static/?token={server.token}") == status
    origin = {"Origin": f"http://{header}"} if header else {}
    upgrade = {**UPGRADE, **origin}
    assert _status(server.port, header, f"/?token={server.token}", upgrade) == (
        101 if status == 200 else 403)


@needs_proc
def test_a_client_that_never_reads_is_dropped_and_the_servers_memory_stays_bounded():
    from mobman_pin.viz.server import MAX_PENDING_BYTES

    with viz.MeshcatServer.start(port=0) as started, \
            silent_client(started.port, started.token) as client:
        baseline, peak = flood(started, 300)  # 300 MB of scene updates
        assert peak - baseline < MAX_PENDING_BYTES + 80_000_000, (baseline, peak)
        client.settimeout(20)
        with contextlib.suppress(ConnectionResetError):
            while client.recv(1 << 20):  # the server closed the connection: end of stream
                pass


@pytest.mark.skipif(not socket.has_ipv6, reason="no IPv6")
def test_listening_on_every_ipv6_address_prints_a_url_that_reaches_the_server(capsys):
    with viz.MeshcatServer.start(host="::", port=0) as started:
        assert started.web_url == f"http://[::1]:{started.port}/static/?token={started.token}"
        with urllib.request.urlopen(started.web_url, timeout=10) as page:
            assert b"MeshCat" in page.read()
    assert "visible to the network" in capsys.readouterr().err


# -- lifecycle ---------------------------------------------------------------------------------
@needs_proc
def test_stop_ends_the_server_and_frees_its_port():
    started = viz.MeshcatServer.start(port=0)
    pid, port = started.pid, started.port
    assert started.running and not process_gone(pid)
    private = Path(started.zmq_url[len("ipc://"):]).parent
    assert private.is_dir()
    started.stop()
    started.stop()  # idempotent
    assert not started.running and process_gone(pid) and port_is_free(port)
    assert not private.exists()  # the command socket's folder is removed


_CHILD = textwrap.dedent("""
    import json, os, sys, time
    from mobman_pin.viz import MeshcatServer
    server = MeshcatServer.start(port=0)
    worker = os.fork() if "fork" in sys.argv else None  # a forked worker, still alive later
    if worker == 0:
        time.sleep(30)
        os._exit(0)
    print(json.dumps({"pid": server.pid, "port": server.port, "worker": worker}), flush=True)
    time.sleep(60)
""")


def _read_line(process: subprocess.Popen, timeout: float) -> str:
    with selectors.DefaultSelector() as selector:
        selector.register(process.stdout, selectors.EVENT_READ)
        assert selector.select(timeout), "the child printed nothing in time"
    return process.stdout.readline()


@needs_proc
@pytest.mark.parametrize("signum, fork", [
    (signal.SIGTERM, False), (signal.SIGINT, False), (signal.SIGKILL, False),
    (signal.SIGKILL, True),
], ids=["SIGTERM", "SIGINT", "SIGKILL", "SIGKILL-with-a-forked-worker"])
def test_no_orphan_when_the_owner_is_signalled(signum, fork):
    child = subprocess.Popen([sys.executable, "-c", _CHILD] + (["fork"] if fork else []),
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    info: dict = {}
    try:
        info = json.loads(_read_line(child, 30))
        child.send_signal(signum)
        child.wait(timeout=10)
        assert wait_until(lambda: process_gone(info["pid"]), 10), "the server outlived its owner"
        assert wait_until(lambda: port_is_free(info["port"]), 5)
        if fork:
            assert not process_gone(info["worker"])  # the worker lives on; the server did not
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(timeout=5)
        for pid in (info.get("pid"), info.get("worker")):
            with contextlib.suppress(TypeError, ProcessLookupError):
                if not process_gone(pid):
                    os.kill(pid, signal.SIGKILL)


def test_busy_port_moves_on_to_the_next_free_one():
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        busy = holder.getsockname()[1]
        started = time.monotonic()
        with viz.MeshcatServer.start(port=busy, tries=5) as moved:
            assert busy < moved.port < busy + 5
        with pytest.raises(ParameterError, match="in use") as error:
            viz.MeshcatServer.start(port=busy, tries=1)
        assert error.value.field == "port"
        assert time.monotonic() - started < 20  # never a hang


@pytest.mark.parametrize("port", [-1, 65536, True, "7000", 7000.0])
def test_port_out_of_range_is_refused(port):
    with pytest.raises(ParameterError) as error:
        viz.MeshcatServer.start(port=port)
    assert error.value.field == "port"


def test_a_server_that_does_not_answer_times_out():
    with socket.socket() as probe:  # a port with nothing behind it
        probe.bind(("127.0.0.1", 0))
        silent = probe.getsockname()[1]
    started = time.monotonic()
    with pytest.raises(viz.ViewerError, match="did not answer"):
        viz.open_viewer(zmq_url=f"tcp://127.0.0.1:{silent}", timeout=0.3)
    assert time.monotonic() - started < 5


def test_a_running_server_is_reused(server, joint_run):
    again = viz.open_viewer(zmq_url=server.zmq_url)
    assert again.url() == server.web_url
    viz.animate(joint_run, viewer=again)
    assert "MeshCat.Viewer" in again.static_html()
    try:  # this process's own server: started once, then reused
        first, second = viz.open_viewer(port=0), viz.open_viewer(port=0)
        assert first.url() == second.url() == viz_window._DEFAULT_SERVER.web_url
    finally:
        if viz_window._DEFAULT_SERVER is not None:
            viz_window._DEFAULT_SERVER.stop()


# -- runs read back, robots rebuilt, wheels -----------------------------------------------------
def test_load_result_reads_back_what_save_wrote(cartesian_run, tmp_path):
    cartesian_run.save(tmp_path, plots=False)
    back = Result.load(tmp_path)
    for field in ("t", "q", "v", "p", "p_ref", "e", "tau", "tau_d", "h", "h_ref"):
        np.testing.assert_allclose(getattr(back, field), getattr(cartesian_run, field),
                                   rtol=1e-8, atol=1e-12, err_msg=field)
    assert back.diagnostics.keys() == cartesian_run.diagnostics.keys()
    assert back.metrics() == json.loads((tmp_path / "metrics.json").read_text())
    assert (back.scenario, back.controller, back.plant_params) == (
        "scenario3", "gpi", "table2")


def test_load_result_of_a_joint_space_run_has_no_paths(joint_run, tmp_path):
    joint_run.save(tmp_path, plots=False)
    back = Result.load(tmp_path)
    assert back.h is None and back.h_ref is None and len(back.t) == len(joint_run.t)


@pytest.mark.parametrize("make, hint", [
    (lambda d: d / "missing", "no such folder"),
    (lambda d: d, "timeseries.csv and metrics.json missing"),
    (lambda d: (d / "metrics.json").write_text("{}") and d, "timeseries.csv missing"),
    (lambda d: (d / "metrics.json").write_text("{}") and (d / "timeseries.csv").write_text(
        "t,x\n") and d, "no samples"),
], ids=["missing", "empty", "no-csv", "no-samples"])
def test_load_result_refuses_what_is_not_a_run(tmp_path, make, hint):
    with pytest.raises(ParameterError, match=hint) as error:
        Result.load(make(tmp_path))
    assert error.value.field == "result_dir"


@pytest.mark.parametrize("label, scenario, expected", [
    ("table2", "scenario1", TABLE2),
    ("table2~0.2@3", "scenario1", perturb_params(TABLE2, 0.2, 3)),
    ("unknown-set", "scenario4", "table3"),
], ids=["nominal", "perturbed", "scenario-fallback"])
def test_robot_is_rebuilt_from_the_plant_label(joint_run, label, scenario, expected):
    robot = viz.robot_for(dataclasses.replace(joint_run, plant_params=label, scenario=scenario,
                                              robot=None))
    if isinstance(expected, str):
        assert robot.params.name == expected
    else:
        assert robot.params == expected


def test_a_robot_label_is_never_read_as_a_file(joint_run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("evil.toml").write_text('base = "table3"\n')
    for label in ("evil.toml", "./evil.toml", str(tmp_path / "evil.toml") + "~0.1@1"):
        robot = viz.robot_for(dataclasses.replace(joint_run, plant_params=label, robot=None))
        assert robot.params.name == "table2"  # the scenario's set, not the file's table3


def test_unknown_robot_label_is_a_clear_error(joint_run):
    with pytest.raises(ParameterError, match="robot=") as error:
        viz.robot_for(dataclasses.replace(joint_run, plant_params="nope", scenario="custom",
                                          robot=None))
    assert error.value.field == "plant_params"


def test_wheel_angles_are_the_integral_of_the_wheel_rates():
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.scenarios.paper import SCENARIOS
    from mobman_pin.scenarios.references import eq45_path
    from mobman_pin.sim.kinematic_loop import KinematicLoop
    from mobman_pin.sim.loop import simulate
    from mobman_pin.sim.run import make_controller

    robot = MobileManipulator.from_params("table2")  # scenario 3, every 1 ms tick recorded
    run = simulate(robot, make_controller("gpi", robot), KinematicLoop(robot, eq45_path()),
                   duration=1.0, q0=SCENARIOS["scenario3"].q0,
                   integration=Integration(record_period=1e-3))
    angles = viz.wheel_angles(robot, run.p)
    rates = np.array([robot.wheel_rates(v) for v in run.v])
    steps = np.diff(run.t)[:, None]
    trapezoid = np.vstack([np.zeros((1, rates.shape[1])),
                           np.cumsum(0.5 * steps * (rates[1:] + rates[:-1]), axis=0)])
    assert np.abs(angles).max() > 0.1  # the wheels do turn
    np.testing.assert_allclose(angles, trapezoid, atol=2e-4)


def test_animation_covers_the_run_at_the_asked_speed(cartesian_run):
    import umsgpack
    from meshcat.servers.tree import walk

    for speed, fps in ((1.0, 30), (2.0, 30), (1.0, 10)):
        viewer = viz_window._offline_viewer()
        scene = viz.RobotScene(viz.robot_for(cartesian_run), viewer)
        scene.show(cartesian_run, speed=speed, fps=fps)
        tree = viewer.window._bridge.tree
        (packed,) = [node.animation for node in walk(tree) if node.animation is not None]
        animations = umsgpack.unpackb(packed)["animations"]
        # one clip per visual, and the clock's (the page's time readout)
        assert len(animations) == len(scene.geometry.geometryObjects) + 1
        clock = [a for a in animations if a["path"].endswith("/mobman/clock")]
        times = [k["value"][0] for k in clock[0]["clip"]["tracks"][0]["keys"]]
        assert times[0] == pytest.approx(cartesian_run.t[0])
        assert times[-1] == pytest.approx(cartesian_run.t[-1])
        for animation in animations:
            keys = animation["clip"]["tracks"][0]["keys"]
            assert animation["clip"]["fps"] == fps
            # the last frame shows the last sample, at duration / speed [s] of playback
            assert keys[-1]["time"] / fps == pytest.approx(cartesian_run.t[-1] / speed)
            assert len(keys) == int(np.ceil(cartesian_run.t[-1] * fps / speed)) + 1


def test_animation_tracks_match_meshcats_own_recording():
    """The tracks built in one pass equal what meshcat's at_frame(...).set_transform records."""
    from meshcat.animation import Animation

    from mobman_pin.robot.model import MobileManipulator

    rng = np.random.default_rng(7)
    scene = viz.RobotScene(MobileManipulator.from_params("table3"), viz_window._offline_viewer())
    qs, wheels, keys = rng.normal(size=(20, 6)), rng.normal(size=(20, 4)), np.arange(20.0)
    reference = Animation(default_framerate=30)
    for key, q, w in zip(keys.tolist(), qs, wheels):
        at_frame = reference.at_frame(scene.viewer, key)
        for node, pose in scene.placements(q, w):
            at_frame[node].set_transform(pose)
    ours, theirs = scene.animation(keys, qs, wheels, 30).lower(), reference.lower()
    assert [a["path"] for a in ours] == [b["path"] for b in theirs]
    for a, b in zip(ours, theirs):
        for track, expected in zip(a["clip"]["tracks"], b["clip"]["tracks"]):
            assert (track["name"], track["type"]) == (expected["name"], expected["type"])
            assert [k["time"] for k in track["keys"]] == [k["time"] for k in expected["keys"]]
            got = np.array([k["value"] for k in track["keys"]])
            want = np.array([k["value"] for k in expected["keys"]])
            if track["name"] == ".quaternion":  # q and -q are one rotation
                got *= np.sign(np.sum(got * want, axis=1, keepdims=True))
            np.testing.assert_allclose(got, want, atol=1e-12)


def _robot_with_mesh(filename: str, urdf_file: Path | None = None):
    """Table 2's robot with a mesh end effector; read from ``urdf_file`` if given."""
    from mobman_pin.robot.model import MobileManipulator
    from mobman_pin.robot.urdf import urdf_string

    paper = MobileManipulator.from_params("table2")
    sphere = '<geometry><sphere radius="0.03"/></geometry>'
    text = urdf_string(TABLE2)
    assert sphere in text
    text = text.replace(sphere, f'<geometry><mesh filename="{filename}"/></geometry>')
    if urdf_file is not None:
        urdf_file.write_text(text)
    return MobileManipulator.from_urdf(text if urdf_file is None else urdf_file,
                                       paper.description)


def test_exported_pages_embed_only_meshes_of_known_roots(joint_run, tmp_path):
    """A mesh named by a URDF becomes bytes of the page: only this package's and
    example-robot-data's folders are read; anything else (directly, through '..' or a
    symbolic link) is refused with one line and no page."""
    from mobman_pin.robot.catalog import example_robot_data_dir

    secret = tmp_path / "secret.obj"
    secret.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    link = tmp_path / "inside.obj"
    link.symlink_to(secret)
    share = example_robot_data_dir()
    mesh = share / "panda_description" / "meshes" / "collision" / "link4.stl"
    escape = share / ("../" * len(share.parts)) / str(secret).lstrip("/")
    for filename in (secret, link, escape):
        with pytest.raises(ParameterError, match="outside the folders the viewer reads"):
            viz.export_html(joint_run, tmp_path / "page.html", robot=_robot_with_mesh(filename))
        assert not (tmp_path / "page.html").exists()
    page = viz.export_html(joint_run, tmp_path / "page.html", robot=_robot_with_mesh(mesh))
    assert page.stat().st_size > 0


def test_a_urdf_files_own_folder_is_a_mesh_root(joint_run, tmp_path):
    import shutil

    from mobman_pin.robot.catalog import example_robot_data_dir

    robot_dir = tmp_path / "my_robot"
    (robot_dir / "meshes").mkdir(parents=True)
    shutil.copy(example_robot_data_dir() / "panda_description" / "meshes" / "collision"
                / "link4.stl", robot_dir / "meshes" / "tool.stl")
    (tmp_path / "secret.stl").write_bytes((robot_dir / "meshes" / "tool.stl").read_bytes())
    robot = _robot_with_mesh("meshes/tool.stl", robot_dir / "robot.urdf")  # relative path
    assert viz.export_html(joint_run, tmp_path / "page.html", robot=robot).is_file()
    with pytest.raises(ParameterError, match="outside the folders the viewer reads"):
        viz.export_html(joint_run, tmp_path / "no.html",
                        robot=_robot_with_mesh("../secret.stl", robot_dir / "robot.urdf"))


def test_the_frame_count_is_bounded(joint_run, tmp_path, capsys):
    joint_run.save(tmp_path / "run", plots=False)
    started = time.monotonic()
    status = cli.main(["viz", str(tmp_path / "run"), "--html", str(tmp_path / "x.html"),
                       "--speed", "1e-5"])
    error = capsys.readouterr().err
    assert status == 2 and error.count("\n") == 1 and "--speed" in error and "speed" in error
    assert not (tmp_path / "x.html").exists() and time.monotonic() - started < 10
    with pytest.raises(ParameterError, match=f"at most {viz.MAX_FRAMES}") as info:
        viz.live("scenario4", speed=1e-3)
    assert info.value.field == "speed"


def test_bad_display_options_are_refused(joint_run, tmp_path):
    for kwargs, field in (({"speed": 0.0}, "speed"), ({"fps": 0}, "fps"), ({"at": 5.0}, "at")):
        with pytest.raises(ParameterError) as error:
            viz.export_html(joint_run, tmp_path / "x.html", **kwargs)
        assert error.value.field == field


# -- the command line --------------------------------------------------------------------------
def _args(*argv: str):
    import argparse

    parser = argparse.ArgumentParser(prog="mobman viz")
    viz_cli.configure_parser(parser)
    return parser.parse_args(list(argv))


def test_cli_writes_html_without_a_server(joint_run, tmp_path):
    joint_run.save(tmp_path / "run", plots=False)
    assert viz_cli.command(_args(str(tmp_path / "run"), "--html", str(tmp_path / "a.html"))) == 0
    html = (tmp_path / "a.html").read_text()
    # meshcat's viewer and every command of the scene inline: nothing to fetch from a server
    assert "MeshCat.Viewer" in html and html.count("data:application/octet-binary;base64") > 10
    assert '<script src=' not in html


@pytest.mark.parametrize("argv, field", [
    ((), "result_dir"), (("nowhere",), "result_dir"), (("x", "--port", "70000"), "port"),
    (("x", "--speed", "-1"), "speed"), (("--live", "scenario9"), "scenario"),
    (("--live", "scenario1", "--controller", "nope"), "controller"),
])
def test_cli_refuses_bad_input(argv, field):
    with pytest.raises(ParameterError) as error:
        viz_cli.command(_args(*argv))
    assert error.value.field == field


def test_cli_reuses_a_running_server_and_leaves_it_running(server, joint_run, tmp_path):
    joint_run.save(tmp_path, plots=False)
    assert viz_cli.command(_args(str(tmp_path), "--zmq-url", server.zmq_url)) == 0
    assert server.running  # not ours to stop


def test_cli_live_shows_saves_and_stops(tmp_path, capsys):
    out = tmp_path / "live"
    status = viz_cli.command(_args(str(out), "--live", "scenario3", "--controller", "gpi",
                               "--duration", "0.6", "--speed", "4", "--port", "0",
                               "--serve-for", "0.2"))
    assert status == 0
    assert len(Result.load(out).t) == 61
    printed = capsys.readouterr().out
    assert "meshcat: open http://127.0.0.1:" in printed and "serving" in printed


# -- a real browser ----------------------------------------------------------------------------
def _need_chromium() -> None:
    if viz.find_chromium() is None:
        pytest.skip("Chromium is not installed (apt-get install -y chromium): the browser "
                    "tests cannot run")


def _picture(page, png: Path) -> np.ndarray:
    from PIL import Image

    viz.screenshot(page, png)
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def _robot_pixels(image: np.ndarray) -> tuple[int, int]:
    """(coloured pixels in the central half of the picture, coloured pixels elsewhere): the
    background, the ground grid and the wheels are grey; the chassis and the arm are not."""
    coloured = image.max(axis=2) - image.min(axis=2) > 40
    h, w = coloured.shape
    centre = coloured[h // 4:3 * h // 4, w // 4:3 * w // 4].sum()
    return int(centre), int(coloured.sum() - centre)


def test_browser_draws_the_exported_run(joint_run, tmp_path):
    _need_chromium()
    page = viz.export_html(joint_run, tmp_path / "run.html")
    centre, elsewhere = _robot_pixels(_picture(page, tmp_path / "run.png"))
    assert centre > 2000, "the robot is not drawn"  # of 120 000 pixels
    assert elsewhere < centre / 5


def test_browser_draws_two_poses_differently(tmp_path):
    _need_chromium()
    poses = {"folded": [0, 0, 0, 0, 0.5, -1.0], "raised": [0.3, 0.2, 0.8, 1.2, 1.0, -0.2]}
    images = {name: _picture(viz.export_pose_html(q, tmp_path / f"{name}.html"),
                             tmp_path / f"{name}.png") for name, q in poses.items()}
    for image in images.values():
        assert _robot_pixels(image)[0] > 2000
    changed = (np.abs(images["folded"] - images["raised"]).max(axis=2) > 30).mean()
    assert changed > 0.01, f"only {changed:.2%} of the pixels differ"


def test_browser_draws_the_served_scene(server, joint_run, tmp_path):
    _need_chromium()
    viz.animate(joint_run, viewer=viz.open_viewer(server=server))
    centre, _ = _robot_pixels(_picture(server.web_url, tmp_path / "served.png"))
    assert centre > 2000


def _overlay(page) -> tuple[float | None, bool]:
    """(the time the page's readout shows [s], whether its path legend shows) after 2 s of
    Chromium's virtual time."""
    import re
    import tempfile

    url = page if isinstance(page, str) else Path(page).resolve().as_uri()
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run([viz.find_chromium(), *viz_screenshots.CHROMIUM_FLAGS,
                              f"--user-data-dir={profile}", "--virtual-time-budget=2000",
                              "--dump-dom", url], capture_output=True, text=True,
                             timeout=120).stdout
    time_shown = re.search(r'<div id="mobman-time">t = ([0-9.]+) s</div>', dom)
    legend = re.search(r'<div id="mobman-legend" style="([^"]*)"', dom)
    assert legend, "the page has no overlay"
    return (float(time_shown.group(1)) if time_shown else None,
            "display: none" not in legend.group(1))


def test_pages_show_the_time_and_a_legend_of_the_paths(joint_run, cartesian_run, server,
                                                       tmp_path):
    _need_chromium()
    shown, legend = _overlay(viz.export_html(cartesian_run, tmp_path / "c.html"))
    assert legend and 0.0 < shown <= cartesian_run.t[-1]  # the animation plays
    shown, legend = _overlay(viz.export_html(joint_run, tmp_path / "j.html", at=0.5))
    assert shown == pytest.approx(0.5) and not legend  # no paths in a joint-space run
    viz.animate(cartesian_run, viewer=viz.open_viewer(server=server), play=False)
    shown, legend = _overlay(server.web_url)
    assert legend and shown == pytest.approx(cartesian_run.t[0])


def test_the_overlay_legend_uses_the_path_colours():
    script = viz_export.OVERLAY_SCRIPT.read_text()
    assert f"#{viz_scene._REFERENCE_COLOR:06x}" in script
    assert f"#{viz_scene._ACTUAL_COLOR:06x}" in script


@pytest.mark.parametrize("label, columns, expected", [
    ("tiago", 11, "tiago"), ("tiago", 6, "tiago-3dof"),
    ("mobman_table2+ur5", 9, "mobman_table2+ur5"),
])
def test_registered_robots_are_rebuilt_from_their_label(joint_run, label, columns, expected):
    run = dataclasses.replace(joint_run, plant_params=label, robot=None,
                              q=np.zeros((len(joint_run.t), columns)))
    robot = viz.robot_for(run)
    assert robot.nq == columns and robot.model.name == expected.removesuffix("-3dof")


def test_browser_draws_tiago_with_its_meshes(tmp_path):
    """TIAGo's meshes (package://example-robot-data/...) are found and drawn: its black arm
    and orange base ring fill the centre of the picture."""
    _need_chromium()
    from mobman_pin.robot.registry import load_robot

    tiago = load_robot("tiago")
    image = _picture(viz.export_pose_html(tiago.home(), tmp_path / "tiago.html", robot=tiago),
                     tmp_path / "tiago.png")
    h, w, _ = image.shape
    centre = image[h // 8:7 * h // 8, w // 4:3 * w // 4]
    dark = (centre.max(axis=2) < 60).sum()
    orange = ((centre[..., 0] > 200) & (centre[..., 1] > 80) & (centre[..., 1] < 170)
              & (centre[..., 2] < 60)).sum()
    assert dark > 3000 and orange > 300, (dark, orange)  # measured: 4840, 739



def test_a_chromium_that_hangs_is_stopped_and_the_page_drawn_again(tmp_path, monkeypatch):
    """Headless Chromium sometimes never ends its virtual-time budget (it once hung for 8 min
    on an idle machine): the try is killed after its timeout and the page drawn again."""
    from mobman_pin.viz import screenshots

    marker = tmp_path / "tried"
    fake = tmp_path / "chromium"
    fake.write_text(f"""#!{sys.executable}
import pathlib, sys, time
marker = pathlib.Path({str(marker)!r})
if not marker.exists():
    marker.write_text("1")
    time.sleep(600)  # the hang
out = next(a.split("=", 1)[1] for a in sys.argv if a.startswith("--screenshot="))
pathlib.Path(out).write_bytes(b"png")
""")
    fake.chmod(0o755)
    monkeypatch.setattr(screenshots, "find_chromium", lambda: str(fake))
    page = tmp_path / "page.html"
    page.write_text("<html></html>")
    started = time.monotonic()
    png = screenshots.screenshot(page, tmp_path / "shot.png", timeout=2.0, attempts=2)
    assert png.read_bytes() == b"png" and time.monotonic() - started < 30
    fake.write_text(fake.read_text().replace("if not marker.exists():", "if True:"))
    with pytest.raises(viz.ViewerError, match="2 times"):  # a browser that always hangs
        screenshots.screenshot(page, tmp_path / "again.png", timeout=1.0, attempts=2)
