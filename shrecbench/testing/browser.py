"""A headless Chromium for tests that look at a rendered report page: find it, take a screenshot."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path


def find_chromium() -> str | None:
    """The Chromium (or Chrome) executable on ``PATH``, ``None`` when there is none."""
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def screenshot(page: Path, shot: Path, width: int = 1280, height: int = 1400, timeout: float = 120) -> None:
    """Render the local HTML file ``page`` headless into the PNG ``shot`` of ``width`` x ``height`` pixels.

    Chromium runs with a throw-away profile (its ``HOME`` too) and no network services; a failure or a run
    past ``timeout`` seconds raises ``subprocess.CalledProcessError`` / ``TimeoutExpired``.
    """
    profile = tempfile.mkdtemp(prefix="chromium-")
    try:
        subprocess.run(
            [find_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", f"--screenshot={shot}", f"--window-size={width},{height}", page.as_uri()],
            check=True, timeout=timeout, capture_output=True, env={**os.environ, "HOME": profile})
    finally:
        shutil.rmtree(profile, ignore_errors=True)
