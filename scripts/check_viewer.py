"""Headless-Chromium check of a self-contained HTML animation (called by check_viewer.sh).

Takes a screenshot of the page and of an empty page, dumps the page's DOM
after its scripts ran, and exits non-zero unless the DOM has a canvas and the
overlay's live readout (time, controller, cone margin), and the screenshot
differs from the empty page (pixel statistics).

Usage: python scripts/check_viewer.py PAGE.html SCREENSHOT.png
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--window-size=900,600",
    "--virtual-time-budget=8000",
]
MIN_STANDARD_DEVIATION = 5.0
MIN_DIFFERENCE = 5.0


def chromium(*arguments: str) -> str:
    with tempfile.TemporaryDirectory() as profile:
        completed = subprocess.run(
            ["chromium", *FLAGS, f"--user-data-dir={profile}", *arguments],
            capture_output=True,
            text=True,
            timeout=120,
        )
    return completed.stdout


def screenshot(url: str, path: Path) -> np.ndarray:
    chromium(f"--screenshot={path}", url)
    return np.asarray(Image.open(path).convert("L"), dtype=float)


def main() -> int:
    page, shot = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    with tempfile.TemporaryDirectory() as scratch:
        empty_page = Path(scratch) / "empty.html"
        empty_page.write_text("<!DOCTYPE html><html><body></body></html>")
        empty = screenshot(empty_page.as_uri(), Path(scratch) / "empty.png")
    image = screenshot(page.as_uri(), shot)
    dom = chromium("--dump-dom", page.as_uri())
    has_canvas = "<canvas" in dom
    has_overlay = "cone margin" in dom and "gaitstop-overlay" in dom
    spread = float(image.std())
    difference = float(np.abs(image - empty).mean()) if image.shape == empty.shape else np.inf
    print(
        f"canvas in DOM: {has_canvas}; overlay readout: {has_overlay}; screenshot std"
        f" {spread:.1f} (empty page "
        f"{empty.std():.1f}); mean difference from the empty page {difference:.1f}"
    )
    if (
        not has_canvas
        or not has_overlay
        or spread < MIN_STANDARD_DEVIATION
        or difference < MIN_DIFFERENCE
    ):
        print("viewer check FAILED: the page did not render")
        return 1
    print(f"viewer check passed; screenshot in {shot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
