"""docs/sweeps.md's "Several machines" recipe, followed: its certificate lines (openssl), the
scheduler and worker commands, the security file. On three hosts made of network namespaces
(a scheduler host, two worker hosts, veth links, addresses inside the namespaces only) a sweep
gives the rows of a local sweep though one worker host is cut off mid-sweep (``worker-ttl``);
on this host, a sweep whose scheduler dies stops within a bounded time with one line, its
finished rows kept, and a resume on a new scheduler completes it."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mobman_pin.sweep import SweepLostScheduler, read_rows, sweep

ROOT = Path(__file__).resolve().parents[1]
SMALL = dict(controllers=["pd"], duration=0.4, seed=4)
TTL = "3s"  # the scheduler's worker-ttl here (Dask's default 5 minutes)


def _certificates(folder: Path) -> dict[str, str]:
    """Run the recipe's certificate block in ``folder``; the files and a security YAML."""
    text = (ROOT / "docs" / "sweeps.md").read_text()
    block = re.search(r"<!-- certificates -->\n```bash\n(.*?)```", text, re.S).group(1)
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed (the recipe's certificate lines need it)")
    subprocess.run(["bash", "-euc", block], cwd=folder, check=True, capture_output=True)
    certs = folder / "certs"
    paths = {name: str(certs / f"{name}.pem") for name in ("ca", "cert", "key")}
    config = folder / "security.yaml"
    config.write_text("distributed:\n  comm:\n    require-encryption: true\n    tls:\n"
                      f"      ca-file: {paths['ca']}\n      client:\n"
                      f"        cert: {paths['cert']}\n        key: {paths['key']}\n")
    return {**paths, "config": str(config)}


def _tls(certs: dict[str, str]) -> list[str]:
    return ["--tls-ca-file", certs["ca"], "--tls-cert", certs["cert"], "--tls-key", certs["key"]]


def _start(args: list[str], log: Path, netns: str | None = None, **env: str
           ) -> subprocess.Popen:
    prefix = ["ip", "netns", "exec", netns] if netns else []
    return subprocess.Popen([*prefix, *args], stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True, env={**os.environ, **env})


def _stop(proc: subprocess.Popen) -> None:
    """Stop a process group this test started."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def _scheduler(certs, folder: Path, host: str, netns: str | None = None, port: int = 0):
    """(process, address) of ``dask scheduler`` as the recipe starts it."""
    file = folder / f"scheduler-{time.monotonic_ns()}.json"
    proc = _start([sys.executable, "-m", "distributed.cli.dask_scheduler", "--protocol", "tls",
                   "--host", host, "--port", str(port), "--no-dashboard",
                   "--scheduler-file", str(file), *_tls(certs)], folder / f"{file.stem}.log",
                  netns, DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL=TTL)
    deadline = time.monotonic() + 60
    while not (file.is_file() and file.read_text().strip()):
        if time.monotonic() > deadline or proc.poll() is not None:
            _stop(proc)
            pytest.fail("the scheduler did not start: "
                        + (folder / f"{file.stem}.log").read_text())
        time.sleep(0.1)
    address = json.loads(file.read_text())["address"]
    return proc, address.replace("0.0.0.0", host)


def _worker(certs, folder: Path, scheduler: str, host: str, name: str,
            netns: str | None = None) -> subprocess.Popen:
    return _start([sys.executable, "-m", "distributed.cli.dask_worker", scheduler, "--host",
                   host, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                   *_tls(certs)], folder / f"{name}.log", netns)


def _wait_workers(address: str, certs, count: int) -> None:
    from distributed import Client

    from mobman_pin.sweep.cluster import _security_from_file

    with Client(address, timeout="30s", set_as_default=False,
                security=_security_from_file(certs["config"])) as client:
        client.wait_for_workers(count, timeout=60)


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "sweep"
    return sweep("scenario2", runs=12, workers=1, out_dir=out, plots=False, **SMALL).rows


def test_a_dead_scheduler_stops_the_sweep_and_a_resume_completes_it(tmp_path, local_rows):
    certs = _certificates(tmp_path)
    procs = []
    try:
        scheduler, address = _scheduler(certs, tmp_path, "127.0.0.1")
        procs += [scheduler, _worker(certs, tmp_path, address, "127.0.0.1", "w1")]
        _wait_workers(address, certs, 1)

        def kill_after_first(row, timing) -> None:
            if scheduler.poll() is None:
                os.killpg(scheduler.pid, signal.SIGKILL)

        out, started = tmp_path / "sweep", time.monotonic()
        with pytest.raises(SweepLostScheduler, match="rerun the same command") as info:
            sweep("scenario2", runs=12, scheduler=address, security=certs["config"],
                  connect_timeout=5.0, out_dir=out, plots=False, on_row=kill_after_first,
                  **SMALL)
        assert time.monotonic() - started < 45  # it waited forever before
        kept = info.value.stored
        assert 1 <= kept < 12 and len(list((out / "rows").glob("r*.json"))) == kept
        assert "\n" not in str(info.value) and address in str(info.value)
        for proc in procs[1:]:
            _stop(proc)
        again, address = _scheduler(certs, tmp_path, "127.0.0.1")
        procs += [again, _worker(certs, tmp_path, address, "127.0.0.1", "w2")]
        _wait_workers(address, certs, 1)
        resumed = sweep("scenario2", runs=12, scheduler=address, security=certs["config"],
                        out_dir=out, plots=False, **SMALL)
        assert resumed.skipped == kept and resumed.ran == 12 - kept
        assert resumed.rows == local_rows
    finally:
        for proc in procs:
            _stop(proc)


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


@pytest.fixture()
def three_hosts():
    """Namespaces S (the scheduler host), W1 and W2 (worker hosts), each worker host linked to
    S by a veth pair of its own subnet, S forwarding between them; yields their names and
    addresses. Skipped when namespaces cannot be made here (not root, no iproute2)."""
    tag = f"mm{os.getpid() % 100000}"
    hosts = {"S": f"{tag}s", "W1": f"{tag}w1", "W2": f"{tag}w2"}
    try:
        _ip("netns", "add", hosts["S"])
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"cannot create network namespaces here ({exc})")
    made = [hosts["S"]]
    try:
        _ip("-n", hosts["S"], "link", "set", "lo", "up")
        addresses = {"S": "10.231.1.1"}
        for k, worker in ((1, "W1"), (2, "W2")):
            ns = hosts[worker]
            _ip("netns", "add", ns)
            made.append(ns)
            _ip("link", "add", f"{tag}a{k}", "netns", hosts["S"], "type", "veth", "peer",
                "name", f"{tag}b{k}", "netns", ns)
            _ip("-n", hosts["S"], "addr", "add", f"10.231.{k}.1/24", "dev", f"{tag}a{k}")
            _ip("-n", ns, "addr", "add", f"10.231.{k}.2/24", "dev", f"{tag}b{k}")
            for name, link in ((hosts["S"], f"{tag}a{k}"), (ns, f"{tag}b{k}"), (ns, "lo")):
                _ip("-n", name, "link", "set", link, "up")
            _ip("-n", ns, "route", "add", "default", "via", f"10.231.{k}.1")
            addresses[worker] = f"10.231.{k}.2"
        subprocess.run(["ip", "netns", "exec", hosts["S"], "sysctl", "-qw",
                        "net.ipv4.ip_forward=1"], check=True, capture_output=True)
        yield hosts, addresses, tag
    finally:
        for ns in made:
            with contextlib.suppress(subprocess.CalledProcessError):
                _ip("netns", "del", ns)


def test_three_hosts_give_a_local_sweeps_rows_with_a_worker_host_cut_off(
        three_hosts, tmp_path, local_rows):
    hosts, addresses, tag = three_hosts
    certs = _certificates(tmp_path)
    procs = []
    try:
        scheduler, address = _scheduler(certs, tmp_path, "0.0.0.0", hosts["S"], port=8786)
        address = f"tls://{addresses['S']}:8786"
        procs.append(scheduler)
        for worker in ("W1", "W2"):
            reach = address.replace("10.231.1.1", f"10.231.{worker[-1]}.1")
            procs.append(_worker(certs, tmp_path, reach, addresses[worker], worker,
                                 hosts[worker]))
        out = tmp_path / "sweep"
        client = _start([sys.executable, "-c", _SWEEP_IN_S.format(
            address=address, security=certs["config"], out=str(out), small=SMALL,
            signals=str(tmp_path))],
            tmp_path / "client.log", hosts["S"])
        procs.append(client)
        deadline, cut = time.monotonic() + 90, False
        while client.poll() is None and time.monotonic() < deadline:
            if not cut and (tmp_path / "cut-now").is_file():  # the first row is in
                _ip("-n", hosts["S"], "link", "set", f"{tag}a2", "down")  # W2 cut off
                (tmp_path / "cut-done").touch()
                cut = True
            time.sleep(0.1)
        log = (tmp_path / "client.log").read_text()
        assert client.poll() == 0, log
        assert cut, "the sweep ended before the cut: " + log
        assert read_rows(out) == list(local_rows)
        scheduler_log = "".join(path.read_text() for path in tmp_path.glob("scheduler-*.log"))
        removed = [line for line in scheduler_log.splitlines() if "Remove worker" in line]
        assert any(addresses["W2"] in line for line in removed), scheduler_log[-3000:]
        assert not any(addresses["W1"] in line for line in removed)
    finally:
        for proc in procs:
            _stop(proc)


# The client, on the scheduler host: waits for both worker hosts, then sweeps; at its first
# row it asks for the cut and waits for it (the tasks in flight meanwhile finish, W2's results
# stay on W2: the cut loses them, and they run again on W1).
_SWEEP_IN_S = """
import pathlib, time
from distributed import Client
from mobman_pin.sweep import sweep
from mobman_pin.sweep.cluster import _security_from_file
with Client("{address}", timeout="30s", security=_security_from_file("{security}")) as c:
    c.wait_for_workers(2, timeout=60)
signals = pathlib.Path("{signals}")
def first_row(row, timing):
    if not (signals / "cut-now").exists():
        (signals / "cut-now").touch()
        deadline = time.monotonic() + 30
        while not (signals / "cut-done").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # the tasks in flight finish
sweep("scenario2", runs=12, scheduler="{address}", security="{security}", out_dir="{out}",
      plots=False, on_row=first_row, **{small})
"""
