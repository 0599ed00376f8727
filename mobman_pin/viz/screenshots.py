"""A browser's picture of a page: :func:`screenshot` of an exported page or of a server's URL,
as headless Chromium (:func:`find_chromium`) draws it."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import tempfile
from pathlib import Path

from mobman_pin.errors import ViewerError

__all__ = ["screenshot", "find_chromium", "CHROMIUM_FLAGS"]

#: Headless Chromium's flags: software WebGL, and none of its own network traffic.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars")


def find_chromium() -> str | None:
    """Path of a Chromium executable (``chromium``, ``chromium-browser``), or None."""
    import shutil

    for name in ("chromium", "chromium-browser", "/usr/bin/chromium"):
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(page: str | Path, png: str | Path, *, size: tuple[int, int] = (800, 600),
               budget_ms: int = 3000, timeout: float = 120.0, attempts: int = 3) -> Path:
    """A PNG of a page (an HTML file, or the URL of a server) as headless Chromium draws it
    after ``budget_ms`` of virtual time (a fresh profile each time; meshcat's ``get_image``
    is not used: it hangs headless). What is drawn depends on the virtual-time budget, not on
    the machine's load. Headless Chromium now and then never ends a virtual-time budget (seen
    on an idle machine as on a loaded one): a try that takes more than ``timeout`` [s] of
    wall time is stopped, its whole process group killed, and the page drawn again with a
    new profile, up to ``attempts`` tries. Raises ViewerError when Chromium is missing or
    fails."""

    chromium = find_chromium()
    if chromium is None:
        raise ViewerError("Chromium is not installed: apt-get install -y chromium")
    url = str(page) if re.match(r"^[a-z]+://", str(page)) else Path(page).resolve().as_uri()
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(max(1, int(attempts))):
        with contextlib.suppress(FileNotFoundError):
            png.unlink()
        with tempfile.TemporaryDirectory(prefix="mobman-chromium-") as profile:
            done = _draw([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                          f"--virtual-time-budget={int(budget_ms)}",
                          f"--window-size={int(size[0])},{int(size[1])}",
                          f"--screenshot={png}", url], timeout)
        if done is not None:
            break
    else:
        raise ViewerError(f"Chromium took more than {timeout:g} s to draw {url}, "
                          f"{max(1, int(attempts))} times")
    returncode, stderr = done
    if returncode != 0 or not png.is_file():
        raise ViewerError(f"Chromium failed to draw {url} (exit status {returncode}): "
                          f"{stderr.strip()[-500:]}")
    return png


def _draw(command: list[str], timeout: float) -> tuple[int, str] | None:
    """Run Chromium in a process group of its own: (exit status, standard error), or None
    when it did not end within ``timeout`` [s] (the group is killed)."""
    process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(timeout=10)
        process.stderr.close()  # a helper that left the group must not keep us waiting
        return None
    return process.returncode, stderr
