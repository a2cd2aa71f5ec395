"""A controller reset between runs starts afresh: reused, it runs as a new one does.

A sweep worker keeps one controller per robot and resets it per case; any state
left from an earlier run (a QP's warm start, a plan, a log) would make a case's
outcome depend on the cases before it.
"""

import numpy as np
import pytest

from gaitstop.recovery.factory import make_controller
from gaitstop.sim.simulate import simulate
from gaitstop.sweep.states import post_impact_state

DURATION = 0.5


@pytest.mark.parametrize("name", ["switching", "mpc"])
def test_a_reset_controller_runs_as_a_fresh_one(models, name):
    """The same state, run by a controller that has run another state, and by a new one:
    every sample of the state, the command and the GRF is equal bit for bit."""
    biped = models["rabbit"]
    earlier = post_impact_state(biped, 0.5, 1)
    state = post_impact_state(biped, 1.0, 0)
    reused = make_controller(biped, name)
    simulate(biped, reused, earlier, duration=DURATION)
    again = simulate(biped, reused, state, duration=DURATION)
    fresh = simulate(biped, make_controller(biped, name), state, duration=DURATION)
    assert again.x.shape == fresh.x.shape
    np.testing.assert_array_equal(again.x, fresh.x)
    np.testing.assert_array_equal(again.command, fresh.command)
    np.testing.assert_array_equal(again.grf, fresh.grf)
    np.testing.assert_array_equal(again.mode, fresh.mode)
    assert again.log.activations == fresh.log.activations
