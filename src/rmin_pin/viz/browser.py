"""Screenshots of viewer pages with headless Chromium (for tests and figures).

Uses Debian's ``chromium`` (``apt-get install chromium``), which renders the meshcat
viewer with its software WebGL (SwiftShader). Nothing here is needed to *use* the
viewer; it lets a test check what a browser draws.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["CHROMIUM_FLAGS", "find_chromium", "screenshot"]

#: Flags for a quiet, isolated, headless run (no network services, software WebGL).
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
)


def find_chromium() -> str | None:
    """Path of a Chromium executable, or None (``$RMIN_PIN_CHROMIUM`` first)."""
    env = os.environ.get("RMIN_PIN_CHROMIUM")
    if env:
        return env if os.access(env, os.X_OK) else None
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    target: str | os.PathLike,
    out: str | os.PathLike,
    size: tuple[int, int] = (1024, 768),
    virtual_time_budget_ms: int = 5000,
    timeout: float = 60.0,
    chromium: str | None = None,
) -> Path:
    """Render a page (a URL or an HTML file) in headless Chromium and save a PNG.

    Parameters
    ----------
    target : str or path
        ``http://...`` URL, or the path of an HTML file.
    out : str or path
        PNG file to write.
    size : (int, int)
        Window width and height [px].
    virtual_time_budget_ms : int
        Virtual time given to the page's scripts before the capture [ms].
    timeout : float
        Wall-clock limit [s].
    chromium : str, optional
        Executable; default :func:`find_chromium`.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    FileNotFoundError
        If no Chromium is found.
    RuntimeError
        If Chromium fails or writes no screenshot.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("no Chromium found (install Debian's chromium package)")
    target = str(target)
    if "://" not in target:
        target = Path(target).resolve().as_uri()
    out = Path(out).resolve()
    if out.exists():
        out.unlink()
    with tempfile.TemporaryDirectory(prefix="rmin-pin-chromium-") as profile:
        cmd = [
            exe,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--screenshot={out}",
            f"--window-size={int(size[0])},{int(size[1])}",
            f"--virtual-time-budget={int(virtual_time_budget_ms)}",
            target,
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    if proc.returncode != 0 or not out.exists():
        raise RuntimeError(
            f"chromium failed (exit {proc.returncode}) on {target}: {proc.stderr[-2000:]}"
        )
    return out
