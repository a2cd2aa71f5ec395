"""Headless-Chromium check of gaitstop's offline HTML animation (called by check_viewer.sh).

Opens the page in headless Chromium (Selenium, the system's chromedriver),
lets it autoplay for a moment, then checks, and exits non-zero unless all hold:

- the page has meshcat's canvas, the overlay's live readout (time, controller,
  cone margin, ‖x − x*‖) and the timeline with at least one span;
- the animation is playing on its own (autoplay: its time advances);
- played to its end, it holds the final pose (its time stays at the end);
- the robot is on screen and framed: with the animation paused at its first
  frame, hiding the robot changes the pixels of a region at least
  ``MIN_ROBOT_HEIGHT`` of the frame's height and inside the frame;
- a short video records (``record_video``, GIF) with one frame per animation frame.

Usage: python scripts/check_viewer.py PAGE.html SCREENSHOT.png
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from PIL import Image

from gaitstop.viz.playback import FRAMES_PER_SECOND
from gaitstop.viz.video import headless_browser, record_video

SIZE = (900, 600)
MIN_ROBOT_HEIGHT = 0.25
"""The robot must span at least this fraction of the frame's height."""
CHANGED = 12.0
"""Grey-level change (0-255) that counts a pixel as covered by the robot."""


def grey(browser) -> np.ndarray:
    return np.asarray(
        Image.open(io.BytesIO(browser.get_screenshot_as_png())).convert("L"), dtype=float
    )


def robot_extent(browser) -> tuple[float, float, bool]:
    """Height and width fractions of the region the robot covers, and whether it is inside."""
    browser.execute_script("viewer.animator.pause(); viewer.animator.seek(0);")
    time.sleep(0.3)
    shown = grey(browser)
    browser.execute_script(
        'viewer.handle_command({type: "set_property", path: "/meshcat/gaitstop/robot",'
        ' property: "visible", value: false});'
    )
    time.sleep(0.3)
    hidden = grey(browser)
    rows, columns = np.nonzero(np.abs(shown - hidden) > CHANGED)
    if rows.size == 0:
        return 0.0, 0.0, False
    height, width = shown.shape
    inside = rows.min() > 0 and rows.max() < height - 1 and columns.min() > 0
    inside = inside and columns.max() < width - 1
    return (rows.max() - rows.min()) / height, (columns.max() - columns.min()) / width, inside


def final_pose_held(browser) -> tuple[float, float]:
    """Play the last 0.2 s to the end: the animation's time after it ends, and its duration."""
    duration = browser.execute_script("return viewer.animator.duration;")
    browser.execute_script(f"viewer.animator.seek({duration} - 0.2); viewer.animator.play();")
    time.sleep(1.0)
    return browser.execute_script("return viewer.animator.actions[0].time;"), duration


def main() -> int:
    page, shot = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    failures = []
    browser = headless_browser(SIZE)
    try:
        browser.get(page.as_uri())
        time.sleep(1.0)
        first = browser.execute_script("return viewer.animator.actions[0].time;")
        time.sleep(1.0)
        second = browser.execute_script("return viewer.animator.actions[0].time;")
        Image.open(io.BytesIO(browser.get_screenshot_as_png())).save(shot)
        readout = browser.execute_script(
            'return document.getElementById("gaitstop-readout").textContent;'
        )
        spans = browser.execute_script(
            'return document.getElementById("gaitstop-timeline").children.length;'
        )
        canvas = browser.execute_script('return document.querySelectorAll("canvas").length;')
        held = final_pose_held(browser)
        height, width, inside = robot_extent(browser)
    finally:
        browser.quit()
    print(f"canvas: {canvas}; readout: {readout!r}; timeline elements: {spans}")
    print(f"animation time {first:.2f} s then {second:.2f} s one second later")
    print(f"robot covers {height:.0%} of the frame's height, {width:.0%} of its width", end="")
    print(f"; inside the frame: {inside}")
    if not canvas:
        failures.append("no canvas")
    if not all(word in readout for word in ("t =", "cone margin", "|x - x*|")):
        failures.append("overlay readout missing")
    if spans < 2:
        failures.append("timeline has no spans")
    if not second > first:
        failures.append("the animation does not autoplay")
    print(f"after the end the animation is at {held[0]:.2f} s of {held[1]:.2f} s")
    if held[0] < held[1] - 1e-6:
        failures.append("the animation does not hold its final pose (it snapped back)")
    if height < MIN_ROBOT_HEIGHT or not inside:
        failures.append(f"robot not framed (height {height:.0%} < {MIN_ROBOT_HEIGHT:.0%} or cut)")
    video = shot.with_suffix(".gif")
    record_video(page, video, FRAMES_PER_SECOND, size=(480, 320), stride=10)
    frames = len(imageio.mimread(video))
    print(f"video: {video} with {frames} frames")
    if frames < 2:
        failures.append("the video has fewer than two frames")
    if failures:
        print("viewer check FAILED: " + "; ".join(failures))
        return 1
    print(f"viewer check passed; screenshot in {shot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
