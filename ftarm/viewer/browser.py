"""Rendering a page in headless Chromium, for screenshots and the browser tests."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ftarm.io.files import atomic_write
from ftarm.viewer.errors import ViewerError

#: Flags of the headless Chromium screenshot (WebGL through SwiftShader, no network at all).
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)


def chromium_binary() -> str | None:
    """Path of a Chromium (or Chrome) binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(
    page: str | os.PathLike[str],
    png: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (1024, 768),
    budget_ms: int = 8000,
    fragment: str = "",
    timeout: float = 120.0,
) -> Path:
    """Render a page in headless Chromium and save a PNG, atomically.

    Args:
        page: The HTML file.
        png: Destination PNG.
        size: Window size [px].
        budget_ms: Virtual time the page gets before the shot [ms].
        fragment: Address fragment, e.g. ``"t=3.0"`` to pause an animation at 3 s.
        timeout: Wall-clock limit [s].

    Returns:
        The PNG path.

    Raises:
        ViewerError: if Chromium is missing or writes no image.
    """
    binary = chromium_binary()
    if binary is None:
        raise ViewerError("Chromium is not installed (Debian: apt-get install chromium)")
    url = Path(page).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    dest = Path(png)
    with tempfile.TemporaryDirectory(prefix="ftarm-chromium-") as tmp:
        shot = Path(tmp, "shot.png")
        cmd = [
            binary,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={tmp}/profile",
            f"--screenshot={shot}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={budget_ms}",
            url,
        ]
        try:
            run = subprocess.run(cmd, capture_output=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ViewerError(f"Chromium did not finish within {timeout:g} s") from None
        if not shot.is_file():
            tail = run.stderr.decode("utf-8", "replace").strip().splitlines()[-3:]
            raise ViewerError(f"Chromium wrote no screenshot: {' / '.join(tail)}")
        atomic_write(dest, shot.read_bytes())
    return dest
