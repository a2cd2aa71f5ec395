"""Where the scripted experiments write their results: one rule for every script.

A script writes beside itself, in ``scripts/results/`` (the committed
results), unless ``$GAITSTOP_RESULTS`` names another directory;
``gaitstop reproduce`` sets it, so a rerun never overwrites what is committed.
"""

from __future__ import annotations

import os
from pathlib import Path

RESULTS_VARIABLE = "GAITSTOP_RESULTS"
"""The environment variable that moves every script's results elsewhere."""


def results_directory(script: str | Path) -> Path:
    """The directory ``script``'s results go to (created if missing).

    Parameters
    ----------
    script : str or pathlib.Path
        The script's own path (its ``__file__``).

    Returns
    -------
    pathlib.Path
        ``$GAITSTOP_RESULTS`` if set, else ``results/`` beside the script.
    """
    directory = Path(os.environ.get(RESULTS_VARIABLE, Path(script).resolve().parent / "results"))
    directory.mkdir(parents=True, exist_ok=True)
    return directory
