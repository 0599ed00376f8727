"""How long a newcomer's install takes on this machine, and at what peak memory (issue 18,
item 4: <= 2.5 min, <= 2 GB), phase by phase, from a clean clone into a clean venv.

    python benchmarks/bench_install.py [--extras dev] [--repeats 1] [--no-upgrade-pip]

Each repeat clones the repository's committed HEAD (uncommitted edits are not measured) and
creates a fresh venv in a temporary folder, upgrades the venv's pip as ``.ci/run`` does (timed
apart), then times ``pip install -v -e "<clone>[extras]"``, the README's install command. The
phases come from the times pip's own lines arrive:

- build requirements: pip installs ``[build-system] requires`` into an isolated environment;
- resolving: the package's metadata and its dependencies resolved (downloads, if the cache is
  cold);
- compiling: scikit-build-core configures and builds ``mobman_pin._core``;
- installing: the dependencies and the editable wheel unpacked into the venv.

Memory is sampled every 0.1 s over pip's process tree: the largest single process, the
compilers summed (``cc1plus``, what the 2 GB of the target bounds) and the whole tree summed.
pip's wheel cache is what it is on this machine (warm after one install): the first repeat of
a new machine also downloads. The load average before and after says whether the machine was
shared (the CPU times do not depend on it much).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: The target of issue 18, item 4.
TARGET_SECONDS, TARGET_GB = 150.0, 2.0
#: pip's lines that end each phase of ``pip install -v``, in order.
PHASES = (("build requirements", "Installing build dependencies: finished"),
          ("resolving", "Building editable for mobman_pin"),
          ("compiling", "Created wheel for mobman_pin"),
          ("installing", "Successfully installed"))


def _children() -> dict[int, list[int]]:
    """parent pid -> child pids, from /proc."""
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat[stat.rindex(")") + 2:].split()[1])
            tree.setdefault(ppid, []).append(int(entry))
    return tree


def _rss_bytes(pid: int) -> tuple[int, str]:
    """(resident set size [bytes], command name) of one process, (0, "") once it is gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0, ""
    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
    return int(fields.get("VmRSS", "0 kB").split()[0]) * 1024, fields.get("Name", "").strip()


class MemorySampler(threading.Thread):
    """Peak RSS of a process tree: one process, the compilers summed, the tree summed."""

    def __init__(self, root: int, period: float = 0.1) -> None:
        super().__init__(daemon=True)
        self.root, self.period = root, period
        self.single = self.compilers = self.tree = 0
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.wait(self.period):
            tree, pending, pids = _children(), [self.root], []
            while pending:
                pid = pending.pop()
                pids.append(pid)
                pending.extend(tree.get(pid, ()))
            sizes = [_rss_bytes(pid) for pid in pids]
            self.single = max(self.single, max(size for size, _ in sizes))
            self.compilers = max(self.compilers,
                                 sum(size for size, name in sizes if name == "cc1plus"))
            self.tree = max(self.tree, sum(size for size, _ in sizes))


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def install_once(extras: str, upgrade_pip: bool) -> dict[str, float]:
    """Times [s] and peaks [bytes] of one install from a clean clone into a clean venv."""
    with tempfile.TemporaryDirectory(prefix="bench-install-") as tmp:
        source, venv = Path(tmp) / "src", Path(tmp) / "venv"
        subprocess.run(["git", "clone", "--quiet", str(REPO), str(source)], check=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        pip = [str(venv / "bin" / "python"), "-m", "pip"]
        started = time.perf_counter()
        if upgrade_pip:
            subprocess.run([*pip, "install", "--quiet", "--upgrade", "pip"], check=True)
        upgrade = time.perf_counter() - started
        target = f"{source}[{extras}]" if extras else str(source)
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        process = subprocess.Popen([*pip, "install", "-v", "-e", target], text=True,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        sampler = MemorySampler(process.pid)
        sampler.start()
        ends, log = {}, []
        for line in process.stdout:  # each phase's marker counts after the one before
            log.append(line)
            phase, marker = PHASES[min(len(ends), len(PHASES) - 1)]
            if phase not in ends and marker in line:
                ends[phase] = time.perf_counter() - started
        status = process.wait()
        total = time.perf_counter() - started
        sampler.stop.set()
        sampler.join()
        if status != 0:
            sys.stdout.writelines(log[-40:])
            raise SystemExit(f"pip install failed with status {status}")
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    times, previous = {"pip upgrade (apart)": upgrade}, 0.0
    for phase, _ in PHASES:
        end = ends.get(phase, previous)
        times[phase], previous = end - previous, end
    times["total"] = total
    times["cpu"] = (after.ru_utime - cpu.ru_utime) + (after.ru_stime - cpu.ru_stime)
    times.update(single=sampler.single, compilers=sampler.compilers, tree=sampler.tree)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--extras", default="dev", help="the extras installed ('' for none)")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--no-upgrade-pip", dest="upgrade_pip", action="store_false",
                        help="keep the venv's own pip (CI upgrades it first)")
    args = parser.parse_args()
    print(f"pip install -v -e \".[{args.extras}]\" from a clean clone of {REPO.name}'s HEAD "
          f"into a clean venv, {os.cpu_count()} CPUs; load average before: {_load()}")
    runs = []
    for repeat in range(args.repeats):
        runs.append(install_once(args.extras, args.upgrade_pip))
        print(f"repeat {repeat}: {runs[-1]['total']:.1f} s, load {_load()}")
    print("\nphase                        wall [s]   (median over repeats)")
    for phase in ("pip upgrade (apart)", *(name for name, _ in PHASES), "total", "cpu"):
        label = "CPU, user + sys, all children" if phase == "cpu" else phase
        print(f"{label:28s} {statistics.median(run[phase] for run in runs):8.1f}")
    gb = {key: statistics.median(run[key] for run in runs) / 1e9
          for key in ("single", "compilers", "tree")}
    print(f"peak memory: one process {gb['single']:.2f} GB, the compilers summed "
          f"{gb['compilers']:.2f} GB, pip's whole tree {gb['tree']:.2f} GB")
    total = statistics.median(run["total"] for run in runs)
    print(f"target (<= {TARGET_SECONDS:.0f} s, <= {TARGET_GB:g} GB for the compilers): time "
          f"{'met' if total <= TARGET_SECONDS else 'missed'} ({total:.0f} s), memory "
          f"{'met' if gb['compilers'] <= TARGET_GB else 'missed'}; load average after: "
          f"{_load()}")


if __name__ == "__main__":
    main()
