"""Monte Carlo sweeps on Dask: a LocalCluster and a scheduler/worker pair started here agree
row for row; sweeps resume, survive an interrupt and a dying worker; runs replay exactly."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mobman_pin import Sensing, cli
from mobman_pin import sweep as sweep_module
from mobman_pin.errors import ParameterError
from mobman_pin.sweep import (
    SweepSettings,
    draw_run,
    read_rows,
    replay,
    run_seeds,
    sweep,
)
from mobman_pin.sweep import cluster as sweep_cluster
from mobman_pin.sweep import settings as sweep_settings
from mobman_pin.sweep.fingerprint import file_sha256
from mobman_pin.sweep.storage import _locked

# Tiny runs: scenario 2 for 0.3 s (the reference starts moving at 1 s, the plant's mismatch
# acts from t = 0), three runs with the three controllers.
SMALL = {"controllers": ("pd", "gpi", "bspline"), "runs": 3, "uncertainty": 0.3,
         "seed": 11, "duration": 0.3}


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The reference: SMALL on the default LocalCluster (2 worker processes)."""
    out = tmp_path_factory.mktemp("local")
    result = sweep("scenario2", out_dir=out, workers=2, **SMALL)
    return result


def _stop(proc: subprocess.Popen) -> None:
    """Stop a process group this test started: SIGTERM, then SIGKILL after 10 s."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def _write_tls_files(folder) -> dict[str, str]:
    """A throw-away CA, certificate and key for every role of a cluster, as files (0600), and
    a Dask configuration YAML that points the client at them; returns the paths."""
    from distributed.security import Security

    temporary = Security.temporary()
    files = {"ca": temporary.tls_ca_file, "cert": temporary.tls_client_cert,
             "key": temporary.tls_client_key}
    paths = {}
    for name, text in files.items():
        path = folder / f"{name}.pem"
        path.write_text(text)
        path.chmod(0o600)
        paths[name] = str(path)
    config = folder / "security.yaml"
    config.write_text("distributed:\n  comm:\n    require-encryption: true\n    tls:\n"
                      f"      ca-file: {paths['ca']}\n      client:\n"
                      f"        cert: {paths['cert']}\n        key: {paths['key']}\n")
    paths["config"] = str(config)
    return paths


def _client(pair: dict[str, str]):
    """A Client of the test's scheduler, with the TLS settings of its YAML file."""
    from distributed import Client

    return Client(pair["scheduler"], timeout="30s", set_as_default=False,
                  security=sweep_cluster._security_from_file(pair["security"]))


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A ``dask scheduler`` and a ``dask worker`` (2 processes behind nannies) on 127.0.0.1
    with TLS (certificates in files), random free ports (port 0, the address read from the
    scheduler file); yields {"scheduler": address, "security": the client's YAML file}."""
    folder = tmp_path_factory.mktemp("dask")
    tls = _write_tls_files(folder)
    tls_options = ["--tls-ca-file", tls["ca"], "--tls-cert", tls["cert"], "--tls-key",
                   tls["key"]]
    scheduler_file = folder / "scheduler.json"
    logs = [open(folder / "scheduler.log", "w"), open(folder / "worker.log", "w")]  # noqa: SIM115
    procs: list[subprocess.Popen] = []
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--protocol", "tls", "--port", "0", "--no-dashboard", "--dashboard-address",
             "127.0.0.1:0", "--scheduler-file", str(scheduler_file), *tls_options],
            stdout=logs[0], stderr=subprocess.STDOUT, start_new_session=True))
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() or not scheduler_file.read_text().strip():
            if time.monotonic() > deadline or procs[0].poll() is not None:
                pytest.fail("the dask scheduler did not start: "
                            + (folder / "scheduler.log").read_text())
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--host",
             "127.0.0.1", "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
             *tls_options],
            stdout=logs[1], stderr=subprocess.STDOUT, start_new_session=True))
        pair = {"scheduler": address, "security": tls["config"]}
        with _client(pair) as client:
            client.wait_for_workers(2, timeout=60)
        yield pair
    finally:
        for proc in reversed(procs):
            _stop(proc)
        for log in logs:
            log.close()


@pytest.fixture()
def dask_pair(dask_cluster):
    """sweep()'s keyword arguments for the scheduler/worker pair, whose workers run the code
    as it is now (restarted if a file changed since they imported it: the sweep refuses rows
    computed by other code)."""
    with _client(dask_cluster) as client:
        now = sweep_module.source_fingerprint()
        if set(client.run(sweep_module.code_fingerprint).values()) - {now}:
            client.restart()
    return {"scheduler": dask_cluster["scheduler"], "security": dask_cluster["security"]}


def _worker_pids(pair: dict[str, str]) -> dict[str, int]:
    with _client(pair) as client:
        return client.run(os.getpid)


# --------------------------------------------------------------------------- draws


def test_run_seeds_are_the_spawned_children_of_the_sweep_seed():
    children = np.random.SeedSequence(11).spawn(3)
    for run, child in enumerate(children):
        expected = tuple(int(c.generate_state(1, np.uint64)[0]) for c in child.spawn(3))
        assert run_seeds(11, run) == expected
    assert run_seeds(11, 0) != run_seeds(12, 0)


def test_draws_are_within_the_uncertainty_and_differ_between_runs():
    from mobman_pin.robot.params import TABLE2
    from mobman_pin.scenarios.disturbances import paper_disturbance

    settings = SweepSettings.for_scenario("scenario2", seed=3, uncertainty=0.3, duration=1.0)
    a, b = draw_run(settings, 0), draw_run(settings, 1)
    assert a.plant != b.plant and a.disturbance != b.disturbance
    assert draw_run(settings, 0) == a  # deterministic
    for name in ("m_p", "m1", "l2", "I_zp", "I_y3"):
        ratio = getattr(a.plant, name) / getattr(TABLE2, name)
        assert 0.7 <= ratio <= 1.3, name
    for drawn, nominal in zip(a.disturbance.terms, paper_disturbance().terms, strict=True):
        assert (drawn.axis, drawn.onset, drawn.omega) == (nominal.axis, nominal.onset,
                                                          nominal.omega)
        assert abs(drawn.amplitude) <= 1.3 * abs(nominal.amplitude) + 1e-12
        assert 0.0 <= drawn.phase < 2 * np.pi


def test_a_row_equals_the_run_built_by_hand_from_its_seeds():
    """What a row says ran is what ran: run_scenario with the drawn plant, the drawn
    disturbance (acting: 10.5 s passes the first onsets at 10 s) and the noise seed."""
    from mobman_pin.robot.params import load_params
    from mobman_pin.scenarios.paper import perturb_params
    from mobman_pin.sim.run import run_scenario
    from mobman_pin.sweep import draw_disturbance, run_one

    settings = SweepSettings.for_scenario("scenario2", seed=3, uncertainty=0.3,
                                          noise_std=1e-4, duration=10.5)
    row, _, _ = run_one(settings, 2, "gpi")
    plant = perturb_params(load_params("table2"), 0.3, row["plant_seed"])
    result = run_scenario("scenario2", controller="gpi", seed=row["noise_seed"], duration=10.5,
                          disturbance=draw_disturbance(row["disturbance_seed"], 0.3), plant=plant,
                          sensing=Sensing(noise_std=1e-4))
    assert np.abs(result.tau_d[-1]).max() > 0
    for axis in sweep_settings.AXES:
        assert result.metrics()["axes"][axis]["rms"] == pytest.approx(row[f"rms_{axis}"],
                                                                        rel=1e-12)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(("changes", "field"), [
    ({"uncertainty": 1.5}, "Draws.uncertainty"),
    ({"uncertainty": float("nan")}, "Draws.uncertainty"),
    ({"controllers": "pd,foo"}, "controllers"), ({"controllers": "pd,pd"}, "controllers"),
    ({"runs": 0}, "runs"), ({"seed": -1}, "Draws.seed"),
    ({"noise_std": -1.0}, "Sensing.noise_std"), ({"duration": 0.0}, "duration"),
    ({"workers": 0}, "Placement.workers"),
    ({"workers": 2, "scheduler": "tcp://127.0.0.1:1"}, "Placement.workers"),
    ({"runs": sweep_module.MAX_RUNS + 1}, "runs"), ({"runs": 10**9}, "runs"),
    ({"workers": 10**6}, "Placement.workers"), ({"retries": 11}, "Placement.retries"),
    ({"group": 0}, "Placement.group"), ({"group": sweep_module.MAX_GROUP + 1}, "Placement.group"),
    ({"engine": "fast"}, "Integration.engine"),
    ({"connect_timeout": 0}, "Placement.connect_timeout"), ({"weights": "no-such.npz"}, "weights"),
    ({"scheduler": "tcp://127.0.0.1:1", "security": "no-such.yaml"}, "security"),
], ids=lambda x: x if isinstance(x, str) else None)
def test_bad_settings_name_their_field_before_anything_starts(tmp_path, changes, field):
    with pytest.raises(ParameterError) as info:
        sweep("scenario2", out_dir=tmp_path, **{**SMALL, **changes})
    assert info.value.field == field
    assert list(tmp_path.iterdir()) == []


def test_a_folder_holds_one_sweep(local_sweep):
    with pytest.raises(ParameterError) as info:
        sweep("scenario2", out_dir=local_sweep.out_dir, **{**SMALL, "uncertainty": 0.2})
    assert info.value.field == "out_dir" and "uncertainty" in str(info.value)


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    with pytest.raises(ParameterError) as info:
        sweep("scenario1", out_dir=tmp_path, controllers="pd", runs=1, duration=0.1,
              scheduler="tcp://127.0.0.1:9", connect_timeout=1)
    assert info.value.field == "scheduler"


# --------------------------------------------------------------------------- the sweep


def test_local_cluster_sweep_writes_every_row_and_the_summary(local_sweep):
    r = local_sweep
    out = r.out_dir
    assert r.ran == 9 and r.skipped == 0 and r.failed == ()
    assert len(r.rows) == 9 and not any(row["diverged"] for row in r.rows)
    assert [(row["run"], row["controller"]) for row in r.rows] == [
        (run, c) for run in range(3) for c in ("pd", "gpi", "bspline")]
    for name in ("sweep.json", "rows.csv", "timings.csv", "summary.csv", "summary.md",
                 "errors.png"):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.rglob("*.tmp"))
    assert len((out / "rows.csv").read_text().splitlines()) == 10
    # every controller of a run sees the same draws
    for run in range(3):
        mine = [row for row in r.rows if row["run"] == run]
        for key in mine[0]:
            if key.startswith(("plant_", "dist", "noise_seed")):
                assert len({row[key] for row in mine}) == 1, key
    assert r.rows[0]["plant_m_p"] != r.rows[3]["plant_m_p"]
    assert {s["controller"] for s in r.summary} == {"pd", "gpi", "bspline"}
    assert len(r.summary) == 15 and all(s["rms_median"] <= s["rms_p95"] <= s["rms_worst"]
                                        for s in r.summary)
    assert "| pd | q2 [rad] | 3 | 0 |" in (out / "summary.md").read_text()


def test_scheduler_and_worker_pair_gives_identical_rows(local_sweep, dask_pair, tmp_path):
    r = sweep("scenario2", out_dir=tmp_path, **dask_pair, **SMALL)
    assert r.failed == () and r.ran == 9
    assert r.rows == local_sweep.rows
    assert (tmp_path / "rows.csv").read_bytes() == \
        (local_sweep.out_dir / "rows.csv").read_bytes()


def _as_current_code(out) -> None:
    """Mark the rows in ``out`` as computed by the code as it is now: other sessions edit
    the package while these tests run, and a sweep recomputes rows of other code."""
    code = sweep_module.source_fingerprint()
    for path in (out / "rows").glob("r*.json"):
        _edit_row(path, lambda data: data["timing"].__setitem__("code", code))


def test_second_call_runs_nothing_new(local_sweep):
    _as_current_code(local_sweep.out_dir)
    before = (local_sweep.out_dir / "rows.csv").read_bytes()
    # nothing is left to run, so no cluster is started: an address with nothing behind it
    # would fail if the sweep tried to connect
    r = sweep("scenario2", out_dir=local_sweep.out_dir, scheduler="tcp://127.0.0.1:9", **SMALL)
    assert r.ran == 0 and r.skipped == 9 and r.rows == local_sweep.rows
    assert (local_sweep.out_dir / "rows.csv").read_bytes() == before


def test_a_missing_pair_is_run_again_and_matches(local_sweep, dask_pair, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(local_sweep.out_dir, out)
    _as_current_code(out)
    (out / "rows" / "r000001-gpi.json").unlink()
    r = sweep("scenario2", out_dir=out, **dask_pair, **SMALL)
    assert r.ran == 1 and r.skipped == 8
    assert r.rows == local_sweep.rows


def test_an_interrupt_leaves_whole_rows_and_the_sweep_resumes(local_sweep, dask_pair, tmp_path):
    seen = []

    def interrupt(row, timing):
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep("scenario2", out_dir=tmp_path, **dask_pair, on_row=interrupt, **SMALL)
    assert len(list((tmp_path / "rows").glob("r*.json"))) == 2
    assert not list(tmp_path.rglob("*.tmp"))
    assert len(read_rows(tmp_path)) == 2
    assert len((tmp_path / "rows.csv").read_text().splitlines()) == 3  # header + 2 rows
    r = sweep("scenario2", out_dir=tmp_path, **dask_pair, **SMALL)
    assert r.ran == 7 and r.skipped == 2 and r.rows == local_sweep.rows


def test_a_worker_that_dies_is_replaced_and_its_task_rerun(local_sweep, dask_pair, tmp_path):
    before = _worker_pids(dask_pair)
    killed = []

    def kill_workers(row, timing):
        if not killed:  # after the first row both workers hold the next tasks
            for pid in before.values():
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

    r = sweep("scenario2", out_dir=tmp_path, **dask_pair, on_row=kill_workers, **SMALL)
    assert killed and r.failed == ()
    assert r.rows == local_sweep.rows
    with _client(dask_pair) as client:
        client.wait_for_workers(2, timeout=60)  # the nannies restarted them
        assert set(client.run(os.getpid).values()).isdisjoint(before.values())


def test_a_diverging_run_is_recorded_with_its_flag(dask_pair, tmp_path):
    """Noise of 10 rad on every measured position drives every controller past the velocity
    limit within a few ticks, deterministically (seeded noise)."""
    r = sweep("scenario2", out_dir=tmp_path, **dask_pair, controllers="pd,gpi",
              runs=2, noise_std=10.0, duration=0.3, seed=5)
    assert r.failed == () and len(r.rows) == 4
    for row in r.rows:
        assert row["diverged"] == 1 and "diverged at t =" in row["message"]
        assert row["divergence_time_s"] < 0.05 and row["divergence_axis"]
        assert row["rms_q1"] is None
    assert {s["diverged"] for s in r.summary} == {2}
    header, first = (tmp_path / "rows.csv").read_text().splitlines()[:2]
    assert "diverged" in header.split(",") and "simulation diverged" in first
    again = replay(tmp_path, 1)
    assert all(new == old for new, old in again)


# --------------------------------------------------------------------------- replay, CLI


def test_replay_reproduces_the_stored_rows_exactly(local_sweep, tmp_path):
    pairs = replay(local_sweep.out_dir, 2, save=tmp_path / "replayed")
    assert [new["controller"] for new, _ in pairs] == ["pd", "gpi", "bspline"]
    for new, old in pairs:
        assert new == old
    assert (tmp_path / "replayed" / "gpi" / "metrics.json").is_file()


def _replay_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mobman replay")
    sweep_module.configure_replay_parser(p)
    return p


def test_replay_command_says_identical(local_sweep, capsys):
    args = _replay_parser().parse_args([str(local_sweep.out_dir), "0", "--controller", "bspline"])
    assert sweep_module.replay_command(args) == 0
    out = capsys.readouterr().out
    assert "run 0 bspline" in out and "identical to the stored row" in out


def test_sweep_and_replay_commands_through_the_cli(dask_pair, tmp_path, capsys):
    argv = ["sweep", "scenario1", "--controllers", "pd,gpi", "--runs", "2", "--duration",
            "0.2", "--seed", "4", "--scheduler", dask_pair["scheduler"],
            "--security", dask_pair["security"], "--out", str(tmp_path / "cli"),
            "--no-plot"]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "| gpi | q3 [rad] | 2 | 0 |" in out and "4 pairs computed" in out
    assert not (tmp_path / "cli" / "errors.png").exists()
    assert cli.main([*argv[:-5], "--workers", "2", "--out", str(tmp_path / "x")]) == 2
    assert "workers = 2 is not allowed" in capsys.readouterr().err
    assert cli.main(["replay", str(tmp_path / "cli"), "1"]) == 0
    out = capsys.readouterr().out
    assert "run 1 pd" in out and "run 1 gpi" in out and "DIFFERS" not in out
    assert cli.main(["replay", str(tmp_path / "nothing-here"), "1"]) == 2


def test_importing_the_plugin_loads_neither_dask_nor_matplotlib():
    """``mobman --help`` builds every plugin's parser: the module must stay light."""
    from mobman_pin.controllers.base import AXES
    from mobman_pin.sim.loop import ENGINES

    assert sweep_settings.AXES == AXES and sweep_module.ENGINES == ENGINES
    code = ("import sys, mobman_pin.sweep.cli; "
            "print(sorted(m for m in ('distributed', 'dask', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_rows_record_the_code_that_computed_them_and_replay_notes_a_change(local_sweep,
                                                                            tmp_path, capsys):
    import shutil

    timings = (local_sweep.out_dir / "timings.csv").read_text().splitlines()
    column = timings[0].split(",").index("code")
    codes = {line.split(",")[column] for line in timings[1:]}
    assert len(codes) == 1 and len(codes.pop()) == 12
    out = tmp_path / "copy"
    shutil.copytree(local_sweep.out_dir, out)
    path = out / "rows" / "r000000-pd.json"
    data = json.loads(path.read_text())
    data["timing"]["code"] = "000000000000"
    path.write_text(json.dumps(data))
    args = _replay_parser().parse_args([str(out), "0", "--controller", "pd"])
    assert sweep_module.replay_command(args) == 0
    printed = capsys.readouterr().out
    assert "identical to the stored row (stored by code 000000000000, replayed by code" in printed


# --------------------------------------------------------------------------- hardening

_STRANGER = '''
import asyncio, json, os, ssl, sys
from distributed import Client
from distributed.security import Security

host_port, out = sys.argv[1], {}

def attempt(name, fn):
    try:
        out[name] = f"ran: {fn()!r}"
    except BaseException as exc:
        out[name] = f"refused: {type(exc).__name__}"

def submit(address, **kw):
    with Client(address, timeout=5, set_as_default=False, **kw) as client:
        return client.submit(os.getuid, pure=False).result(timeout=5)

def without_certificate():
    from distributed.comm import connect
    context = ssl.create_default_context()
    context.check_hostname = False
    context.verify_mode = ssl.CERT_NONE
    async def identity():
        comm = await connect("tls://" + host_port, timeout=5, ssl_context=context)
        await comm.write({"op": "identity"})
        return await comm.read()
    return asyncio.run(asyncio.wait_for(identity(), 10))

attempt("tcp", lambda: submit("tcp://" + host_port))
attempt("tls with its own certificate", lambda: submit("tls://" + host_port,
                                                       security=Security.temporary()))
attempt("tls without a certificate", without_certificate)
print(json.dumps(out))
'''


def test_a_stranger_cannot_run_code_on_the_local_cluster(tmp_path, monkeypatch):
    """While the sweep's own cluster runs, another process connects to its scheduler with
    plain tcp, with TLS and a certificate of its own, and with TLS and none: all fail; the
    sweep's own credentials work (so the stranger's failure is not a dead port)."""
    from distributed import Client

    clusters = []
    start = sweep_cluster._local_cluster
    monkeypatch.setattr(sweep_cluster, "_local_cluster",
                        lambda workers: clusters.append(start(workers)) or clusters[-1])
    script = tmp_path / "stranger.py"
    script.write_text(_STRANGER)
    seen = {}

    def attack(row, timing):
        if seen:
            return
        cluster = clusters[0]
        with Client(cluster, set_as_default=False) as own:
            seen["own"] = own.submit(os.getuid, pure=False).result(timeout=30)
        host_port = cluster.scheduler_address.split("://", 1)[1]
        seen.update(json.loads(subprocess.run(
            [sys.executable, str(script), host_port], capture_output=True, text=True,
            timeout=120, check=True).stdout))

    r = sweep("scenario1", out_dir=tmp_path / "out", controllers="pd", runs=1, duration=0.05,
              workers=1, on_row=attack)
    assert r.ran == 1 and clusters[0].scheduler_address.startswith("tls://")
    assert seen.pop("own") == os.getuid()
    assert seen and all(v.startswith("refused") for v in seen.values()), seen


_HOLD_LOCK = ("import sys, time; from pathlib import Path\n"
              "from mobman_pin.sweep.storage import _locked\n"
              "with _locked(Path(sys.argv[1])):\n    print('locked', flush=True)\n"
              "    time.sleep(120)\n")


def test_a_locked_folder_is_refused_and_a_killed_holder_does_not_block(tmp_path, capsys):
    out = tmp_path / "sweep"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", _HOLD_LOCK, str(out)],
                              stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        argv = ["sweep", "scenario1", "--controllers", "pd", "--runs", "1", "--duration",
                "0.05", "--out", str(out), "--no-plot"]
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "a folder no other sweep is writing" in err[0]
        assert list(out.iterdir()) == []
        os.killpg(holder.pid, signal.SIGKILL)  # a holder killed without cleaning up
        holder.wait(10)
        with _locked(out):  # the kernel dropped its lock
            pass
    finally:
        _stop(holder)


def test_two_sweeps_with_different_seeds_into_one_folder_leave_one_sweep(dask_pair, tmp_path):
    """The issue's race: both used to 'succeed', leaving sweep.json with one seed and rows with
    another. Now one is refused (the lock, or the other's settings) and every row agrees."""
    import threading

    out = tmp_path / "shared"
    outcomes: dict[int, object] = {}

    def run(seed: int) -> None:
        try:
            outcomes[seed] = sweep("scenario1", out_dir=out, controllers="pd,gpi", runs=2,
                                   duration=0.05, seed=seed, plots=False, **dask_pair)
        except ParameterError as exc:
            outcomes[seed] = exc

    threads = [threading.Thread(target=run, args=(seed,)) for seed in (1, 2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    errors = [v for v in outcomes.values() if isinstance(v, ParameterError)]
    assert len(outcomes) == 2 and len(errors) == 1 and errors[0].field == "out_dir"
    seed = json.loads((out / "sweep.json").read_text())["settings"]["seed"]
    rows = read_rows(out)
    assert len(rows) == 4 and {row["seed"] for row in rows} == {seed}


def _stored(path, key):
    return json.loads(path.read_text())["row"][key]


def _edit_row(path, edit) -> None:
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))


def test_stored_rows_that_do_not_belong_are_left_out_and_recomputed(local_sweep, dask_pair,
                                                                     tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(local_sweep.out_dir, out)
    _as_current_code(out)
    rows = out / "rows"
    # a valid row of another sweep (seed 12), copied in under the same name
    other = SweepSettings.for_scenario("scenario2", seed=12, uncertainty=0.3, duration=0.3)
    row, timing, _ = sweep_module.run_one(other, 0, "pd")
    (rows / "r000000-pd.json").write_text(json.dumps(
        {"format": 2, "settings": other.digest(), "row": row, "timing": timing}))

    def set_key(key, value):
        return lambda data: data["row"].__setitem__(key, value)

    edits = {"r000000-gpi.json": lambda data: data.__setitem__("settings", "0" * 16),
             "r000001-gpi.json": set_key("rms_q1", "0.01"),
             "r000002-bspline.json": lambda data: data["row"].pop("max_q2"),
             "r000001-pd.json": set_key("plant_m1",
                                        1.01 * _stored(rows / "r000001-pd.json", "plant_m1")),
             "r000002-pd.json": lambda data: data["timing"].__setitem__("code", "0" * 12),
             "r000001-bspline.json": set_key("diverged", True)}
    for name, edit in edits.items():
        _edit_row(rows / name, edit)
    (rows / "r000002-gpi.json").write_text(" " * (1 << 20) + "{}")  # too large to read
    # read_rows keeps rows of any code, the sweep only rows of this code
    assert len(read_rows(out)) == 9 - len(edits) - 1
    argv = ["sweep", "scenario2", "--runs", "3", "--seed", "11", "--duration", "0.3",
            "--scheduler", dask_pair["scheduler"], "--security", dask_pair["security"],
            "--out", str(out), "--no-plot"]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert f"{len(edits) + 2} pairs computed, {9 - len(edits) - 2} already done" in captured.out
    for name, reason in [("r000000-pd.json", "another sweep"), ("r000000-gpi.json", "another"),
                         ("r000001-gpi.json", "bad schema"), ("r000002-bspline.json",
                                                              "missing max_q2"),
                         ("r000001-pd.json", "plant_m1 = "), ("r000002-pd.json", "other code"),
                         ("r000001-bspline.json", "diverged = True"),
                         ("r000002-gpi.json", "at most 1048576 bytes")]:
        line = next(line for line in captured.err.splitlines() if name in line)
        assert reason in line, line
    assert read_rows(out) == list(local_sweep.rows)
    for name in ("rows.csv", "summary.csv"):
        assert (out / name).read_bytes() == (local_sweep.out_dir / name).read_bytes(), name


def test_an_edited_or_older_sweep_json_is_refused(local_sweep, tmp_path):
    import shutil

    for edit, expected in [(lambda d: d["settings"].__setitem__("seed", 12), "digest"),
                           (lambda d: d.__setitem__("format", 1), "another version"),
                           (lambda d: d.__setitem__("runs", "3"), "wrong type")]:
        out = tmp_path / expected.replace(" ", "-")
        shutil.copytree(local_sweep.out_dir, out)
        data = json.loads((out / "sweep.json").read_text())
        edit(data)
        (out / "sweep.json").write_text(json.dumps(data))
        with pytest.raises(ParameterError) as info:
            sweep("scenario2", out_dir=out, **SMALL)
        assert info.value.field == "out_dir" and expected in str(info.value)


def test_another_engine_or_weights_is_another_sweep(local_sweep, tmp_path):
    import shutil

    from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS

    copy = tmp_path / "weights.npz"
    shutil.copy(TRAINED_WEIGHTS, copy)
    for changes, field in [({"engine": "python"}, "engine"), ({"weights": copy}, "weights")]:
        with pytest.raises(ParameterError) as info:
            sweep("scenario2", out_dir=local_sweep.out_dir, **{**SMALL, **changes})
        assert info.value.field == "out_dir" and f"{field}: " in str(info.value)


def test_group_size_batches_short_runs_and_keeps_every_thread_busy():
    assert sweep_module.group_size(9, 2) == 1
    assert sweep_module.group_size(40, 2) == 5
    assert sweep_module.group_size(3 * sweep_module.MAX_RUNS, 2) == sweep_module.MAX_GROUP
    assert sweep_module.group_size(5, 0) == 1


def test_rows_do_not_depend_on_the_group_size(local_sweep, dask_pair, tmp_path):
    r = sweep("scenario2", out_dir=tmp_path, group=4, **dask_pair, **SMALL)
    assert r.failed == () and r.ran == 9
    assert (tmp_path / "rows.csv").read_bytes() == \
        (local_sweep.out_dir / "rows.csv").read_bytes()


def test_rows_do_not_depend_on_the_layout(local_sweep, tmp_path):
    """Byte-identical rows in this process without Dask, on one worker process in tasks of two
    pairs, and on two threads of one worker in tasks of one pair (each thread building its own
    robots), as on the default cluster (two processes, tasks sized as the pairs run out)."""
    import socket

    from distributed import Client, LocalCluster

    settings = SweepSettings.for_scenario("scenario2", uncertainty=0.3, seed=11, duration=0.3)
    in_process = [sweep_module.run_one(settings, run, name)[0]
                  for run in range(3) for name in SMALL["controllers"]]
    assert json.dumps(in_process) == json.dumps(list(local_sweep.rows))
    one = sweep("scenario2", out_dir=tmp_path / "one", workers=1, group=2, **SMALL)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as threads, \
            Client(threads, set_as_default=False) as client:
        two = sweep("scenario2", out_dir=tmp_path / "threads", client=client, group=1, **SMALL)
    workers = {line.split(",")[3] for line in
               (two.out_dir / "timings.csv").read_text().splitlines()[1:]}
    assert workers == {f"{socket.gethostname()}:{os.getpid()}"}  # threads of this process
    for result in (one, two):
        assert result.failed == () and result.ran == 9
        assert (result.out_dir / "rows.csv").read_bytes() == \
            (local_sweep.out_dir / "rows.csv").read_bytes()


def test_tasks_shrink_as_the_pairs_run_out_so_the_workers_finish_together():
    from mobman_pin.sweep.runner import _groups

    sizes = [len(g) for g in _groups(iter(range(200)), 200, 2, None)]
    assert sum(sizes) == 200 and sizes == sorted(sizes, reverse=True)
    assert sizes[0] == sweep_module.MAX_GROUP and sizes[-8:] == [1] * 8
    assert [len(g) for g in _groups(iter(range(10)), 10, 2, 4)] == [4, 4, 2]


def test_the_local_cluster_has_one_worker_process_per_cpu(monkeypatch):
    asked = []

    def cluster(workers):
        asked.append(workers)
        raise RuntimeError("not started")

    monkeypatch.setattr(sweep_cluster, "_local_cluster", cluster)
    for workers in (None, 3):
        with pytest.raises(RuntimeError):
            sweep_cluster._open_client(workers, None, None, 20.0)
    assert asked == [len(os.sched_getaffinity(0)), 3]


def test_a_huge_sweep_keeps_few_tasks_in_flight_and_stops_on_interrupt(dask_pair, tmp_path):
    """--runs 300000 used to submit 900 000 tasks before the first ran, and ignore Ctrl-C."""
    with _client(dask_pair) as watcher:
        in_flight = []

        def interrupt(row, timing):
            in_flight.append(watcher.run_on_scheduler(
                lambda dask_scheduler: len(dask_scheduler.tasks)))
            if len(in_flight) == 20:
                raise KeyboardInterrupt

        started = time.monotonic()
        with pytest.raises(sweep_module.SweepInterrupted) as info:
            sweep("scenario1", out_dir=tmp_path, controllers="pd,gpi,bspline", runs=300_000,
                  duration=0.002, plots=False, on_row=interrupt, **dask_pair)
    assert time.monotonic() - started < 60
    assert info.value.stored == 20 == len(read_rows(tmp_path))
    assert "interrupted; 20 pairs stored" in str(info.value)
    assert max(in_flight) <= 2 * 2  # two tasks per worker thread
    assert json.loads((tmp_path / "sweep.json").read_text())["runs"] == 300_000


class _SilentPort:
    """A TCP port on 127.0.0.1 that accepts connections and never answers."""

    def __enter__(self):
        import socket
        import threading

        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.accepted = []

        def accept() -> None:
            with contextlib.suppress(OSError):
                while True:
                    self.accepted.append(self.server.accept()[0])

        threading.Thread(target=accept, daemon=True).start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.close()
        for conn in self.accepted:
            conn.close()


def test_a_scheduler_that_never_answers_times_out_and_leaves_no_files(tmp_path, capsys):
    with _SilentPort() as silent:
        started = time.monotonic()
        argv = ["sweep", "scenario1", "--controllers", "pd", "--runs", "1", "--duration",
                "0.05", "--scheduler", f"tcp://127.0.0.1:{silent.port}",
                "--connect-timeout", "1", "--out", str(tmp_path / "new" / "sweep")]
        assert cli.main(argv) == 2
        assert time.monotonic() - started < 15 and silent.accepted
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no answer within 1 s" in err[0]
    assert not (tmp_path / "new").exists()
    (tmp_path / "empty").mkdir()
    assert cli.main([*argv[:-1], str(tmp_path / "empty")]) == 2
    assert list((tmp_path / "empty").iterdir()) == []


def test_a_weights_file_that_is_not_a_network_is_refused_before_anything_runs(tmp_path):
    weights = tmp_path / "weights.npz"
    weights.write_bytes(b"not a network")
    with pytest.raises(ParameterError) as info:
        sweep("scenario1", out_dir=tmp_path / "out", controllers="bspline", runs=1,
              duration=0.05, weights=weights)
    assert "weights.npz" in str(info.value) and ".npz file" in str(info.value)
    assert not (tmp_path / "out").exists()


def test_settings_a_worker_refuses_stop_the_sweep_with_one_line_and_no_files(dask_pair,
                                                                             tmp_path, capsys):
    """A duration beyond the simulator's tick bound is refused in every task: the first
    refusal ends the sweep (exit 2), instead of every pair failing after its retries."""
    argv = ["sweep", "scenario1", "--controllers", "pd", "--runs", "3", "--duration", "1e9",
            "--scheduler", dask_pair["scheduler"], "--security", dask_pair["security"],
            "--out", str(tmp_path / "new")]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mobman: error: --duration = 1000000000.0")
    assert not (tmp_path / "new").exists()


def test_a_tls_scheduler_without_certificates_is_one_clear_error(tmp_path):
    with pytest.raises(ParameterError) as info:
        sweep("scenario1", out_dir=tmp_path, controllers="pd", runs=1, duration=0.05,
              scheduler="tls://127.0.0.1:9", connect_timeout=1)
    assert info.value.field == "scheduler" and "--security FILE" in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_replay_refuses_a_run_the_sweep_does_not_have(local_sweep, capsys):
    assert cli.main(["replay", str(local_sweep.out_dir), "99"]) == 2
    err = capsys.readouterr().err
    assert "run = 99 is not allowed: expected a run of this sweep, 0 .. 2" in err


def test_the_progress_bar_shows_the_total_and_an_eta(dask_pair, tmp_path, monkeypatch, capsys):
    import io

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert cli.main(["sweep", "scenario1", "--controllers", "pd,gpi", "--runs", "3",
                     "--duration", "0.05", "--scheduler", dask_pair["scheduler"], "--security",
                     dask_pair["security"], "--out", str(tmp_path), "--no-plot"]) == 0
    bar = terminal.getvalue()
    assert "/6 " in bar and "<" in bar and ("pair/s" in bar or "s/pair" in bar), bar


def test_a_sweep_with_its_own_weights(local_sweep, dask_pair, tmp_path):
    """--weights: the file's SHA-256 is a setting, the rows of bspline change with it, replay
    finds it, and a file changed afterwards is refused."""
    from mobman_pin.controllers.adaptive_gpi import TRAINED_WEIGHTS
    from mobman_pin.controllers.bspline_network import BSplineNetwork

    network = BSplineNetwork.load(TRAINED_WEIGHTS)
    weights = tmp_path / "mine.npz"
    trained = network.weights  # (channels, basis, outputs): each output's mean is in bounds
    network.set_weights(np.broadcast_to(trained.mean(axis=1, keepdims=True), trained.shape))
    network.save(weights)
    out = tmp_path / "sweep"
    r = sweep("scenario2", out_dir=out, weights=weights, **dask_pair, **SMALL)
    assert r.failed == () and r.settings.weights == file_sha256(weights)
    for new, old in zip(r.rows, local_sweep.rows):
        assert (new == old) is (new["controller"] != "bspline"), new["controller"]
    assert all(n == o for n, o in replay(out, 1, controllers=["bspline"]))
    weights.write_bytes(weights.read_bytes() + b"\0")
    with pytest.raises(ParameterError) as info:
        sweep("scenario2", out_dir=out, weights=weights, **dask_pair, **SMALL)
    assert "weights: " in str(info.value)


def test_ctrl_c_in_a_terminal_prints_one_line_and_stops_quickly(tmp_path):
    """SIGINT to the whole process group, as the terminal sends it: the workers stay quiet,
    the main process prints one line and exits 130; a rerun resumes."""
    out = tmp_path / "sweep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobman_pin.cli", "sweep", "scenario2", "--controllers", "pd",
         "--runs", "40", "--duration", "1", "--workers", "2", "--out", str(out),
         "--no-plot"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not ((out / "rows").is_dir() and any((out / "rows").glob("r*.json"))):
            assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGINT)
        interrupted = time.monotonic()
        _, err = proc.communicate(timeout=60)
        took = time.monotonic() - interrupted
    finally:
        _stop(proc)
    assert proc.returncode == 130
    assert err.strip().startswith("mobman: interrupted; ") and "rerun to resume" in err
    assert len(err.strip().splitlines()) == 1, err
    assert took < 10, took
    stored = len(read_rows(out))
    assert f"interrupted; {stored} pairs stored" in err and 0 < stored < 40
