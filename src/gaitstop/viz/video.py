"""A video (MP4 or GIF) of the offline meshcat page, recorded headless frame by frame.

The page :func:`gaitstop.viz.scene.write_animation_html` writes is opened in
headless Chromium (driven by Selenium through the system's chromedriver); the
animation is paused, moved to each frame in turn (meshcat's
``animator.seek``) and the whole page — scene, overlay and timeline — is
captured. The frames are written with imageio (GIF through Pillow, MP4
through imageio-ffmpeg's own ffmpeg). Needs the ``video`` extra
(``pip install "gaitstop[video]"``) and Chromium with its driver (Debian:
``apt install chromium chromium-driver``).
"""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import numpy as np

from gaitstop.errors import OptionalDependencyError, SettingError, VideoError

VIDEO_SUFFIXES = (".mp4", ".gif")
BROWSER_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--hide-scrollbars",
)


def check_video_path(path: Path) -> Path:
    """``path`` if it names an MP4 or GIF file, else :class:`SettingError`."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise SettingError("--video", str(path), "must end in .mp4 or .gif")
    return path


def headless_browser(size: tuple[int, int]):
    """Headless Chromium through Selenium, or :class:`VideoError` saying what to install."""
    try:
        from selenium import webdriver
        from selenium.common.exceptions import WebDriverException
        from selenium.webdriver.chrome.service import Service
    except ImportError as error:
        raise OptionalDependencyError("selenium", "video", "video export") from error
    driver_path, browser_path = shutil.which("chromedriver"), shutil.which("chromium")
    if driver_path is None or browser_path is None:
        raise VideoError(
            "video export needs Chromium and chromedriver on the PATH"
            " (Debian/Ubuntu: apt install chromium chromium-driver)"
        )
    options = webdriver.ChromeOptions()
    options.binary_location = browser_path
    for flag in BROWSER_FLAGS:
        options.add_argument(flag)
    try:
        browser = webdriver.Chrome(service=Service(driver_path), options=options)
    except WebDriverException as error:
        raise VideoError(f"Chromium did not start: {error.msg}") from error
    browser.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride",
        {"width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False},
    )
    return browser


def _writer(path: Path, fps: int):
    try:
        import imageio.v2 as imageio
    except ImportError as error:
        raise OptionalDependencyError("imageio", "video", "video export") from error
    if path.suffix.lower() == ".gif":
        return imageio.get_writer(path, mode="I", duration=1.0 / fps, loop=0)
    try:
        import imageio_ffmpeg  # noqa: F401  (imageio's MP4 writer finds its ffmpeg)
    except ImportError as error:
        raise OptionalDependencyError("imageio-ffmpeg", "video", "MP4 export") from error
    return imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8)


def record_video(
    page: Path, path: Path, fps: int, size: tuple[int, int] = (960, 640), stride: int = 1
) -> Path:
    """Record the animation of an offline meshcat page into an MP4 or GIF.

    Parameters
    ----------
    page : pathlib.Path
        An HTML page written by :func:`~gaitstop.viz.scene.write_animation_html`.
    path : pathlib.Path
        The video, ``.mp4`` or ``.gif``.
    fps : int
        The page's animation frame rate (frames per second of playback).
    size : tuple of int
        Width and height of the browser window, pixels (multiples of 8 for MP4).
    stride : int
        Keep every ``stride``-th animation frame (the video plays at ``fps / stride``).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    SettingError
        ``path`` is not an MP4 or GIF, or ``stride`` < 1.
    OptionalDependencyError
        Selenium or imageio (the ``video`` extra) is not installed.
    VideoError
        Chromium or chromedriver is missing, or the page has no animation.
    """
    from PIL import Image

    path = check_video_path(path)
    if stride < 1:
        raise SettingError("stride", stride, "must be at least 1")
    browser = headless_browser(size)
    try:
        browser.get(Path(page).resolve().as_uri())
        duration = browser.execute_script(
            "viewer.animator.pause(); return viewer.animator.duration;"
        )
        if not duration:
            raise VideoError(f"{page} holds no animation")
        frames = int(round(duration * fps)) + 1
        with _writer(path, max(1, round(fps / stride))) as writer:
            for frame in range(0, frames, stride):
                browser.execute_script("viewer.animator.seek(arguments[0]);", frame / fps)
                image = Image.open(io.BytesIO(browser.get_screenshot_as_png())).convert("RGB")
                writer.append_data(np.asarray(image))
    finally:
        browser.quit()
    return path
