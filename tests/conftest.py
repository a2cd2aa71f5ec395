import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import gaitstop  # noqa: E402
from helpers import ROBOT_NAMES  # noqa: E402


@pytest.fixture(scope="session")
def models():
    """Every built-in robot's standing model, loaded once."""
    return {name: gaitstop.load_biped(name) for name in ROBOT_NAMES}


@pytest.fixture(params=ROBOT_NAMES)
def model(request, models):
    return models[request.param]
