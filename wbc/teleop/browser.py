"""Headless Chromium on the simulation's own machine, for the browser test and the README's screenshot.

Playwright's own browser download is not used: Debian's ``chromium`` is driven through ``executable_path``
(:func:`find_chromium`). Its software WebGL takes about a core, and on a 2-core host it starved the simulation's
process for up to 0.5 s at a time (measured: the process got no CPU at all during those gaps). In use the browser runs
on the user's machine; here :func:`launch` puts the browser's scheduling group (Linux autogroup) at the lowest
priority, which measured removed every gap over 30 ms. Where that is not allowed the browser runs at normal priority
and :func:`launch` says so.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import sys

#: flags for headless Chromium in a container (no sandbox, software WebGL allowed, no background traffic)
CHROMIUM_ARGS = ("--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking")


def find_chromium() -> str | None:
    """``$WBC_CHROMIUM``, else ``chromium`` or ``chromium-browser`` on the PATH, else None."""
    return os.environ.get("WBC_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


def _browser_pids(executable: str) -> list[int]:
    name = pathlib.Path(executable).name.encode()
    pids = []
    for d in pathlib.Path("/proc").glob("[0-9]*"):
        try:
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        if name in cmd.split(b"\0", 1)[0]:
            pids.append(int(d.name))
    return pids


def background_priority(executable: str, nice: int = 19) -> int:
    """Set the autogroup nice value of every running ``executable`` process's scheduling group to ``nice``;
    returns how many processes were reached (0 where /proc/PID/autogroup is missing or not writable)."""
    done = 0
    for pid in _browser_pids(executable):
        try:
            pathlib.Path(f"/proc/{pid}/autogroup").write_text(str(int(nice)))
            done += 1
        except OSError:
            continue
    return done


def launch(playwright, executable: str | None = None):
    """A headless Chromium browser (Playwright's ``Browser``) at background priority (module docstring)."""
    executable = executable or find_chromium()
    if executable is None:
        raise FileNotFoundError("no Chromium: apt-get install chromium, or set WBC_CHROMIUM to a Chromium binary")
    browser = playwright.chromium.launch(executable_path=executable, args=list(CHROMIUM_ARGS))
    resolved = os.path.realpath(executable)
    if background_priority(resolved) == 0 and background_priority(executable) == 0:
        print("note: could not lower the browser's priority; it competes with the simulation for the cores",
              file=sys.stderr)
    return browser


__all__ = ["CHROMIUM_ARGS", "background_priority", "find_chromium", "launch"]
