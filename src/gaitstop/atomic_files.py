"""Files other processes may read while they are written: written whole, or not at all."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def write_atomically(path: Path, write: Callable[[BinaryIO], None]) -> Path:
    """Write ``path`` through ``write(stream)`` into a private file, then rename it into place.

    A reader sees the old file or the new one, never a partial one; returns the path.
    """
    path = Path(path)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    with open(partial, "wb") as stream:
        write(stream)
    os.replace(partial, path)
    return path
