import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("GAITSTOP_FAST_BUILD", "1")  # -O0 builds: same numbers, built 10x faster

import gaitstop  # noqa: E402
from helpers import ROBOT_NAMES  # noqa: E402


@pytest.fixture(scope="session")
def models():
    """Every built-in robot's standing model, loaded once."""
    return {name: gaitstop.load_biped(name) for name in ROBOT_NAMES}


@pytest.fixture(scope="session")
def walker():
    """The built-in 5-link RABBIT walker in single support."""
    from gaitstop.walking import load_walker

    return load_walker("rabbit5")


@pytest.fixture(scope="session")
def gait():
    """RABBIT's built-in 0.6 m/s gait."""
    from gaitstop.walking import load_gait

    return load_gait(0.6)


@pytest.fixture(params=ROBOT_NAMES)
def model(request, models):
    return models[request.param]
