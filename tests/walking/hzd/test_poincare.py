"""The return map: its image lies on the section, and a perturbed walker returns to the orbit."""

import numpy as np
import pytest

from gaitstop.walking import ReturnMap, load_gait


def test_perturbations_decay_at_the_dominant_eigenvalue(walker):
    gait = load_gait(0.6)
    return_map = ReturnMap(gait.controller(walker))
    rng = np.random.default_rng(17)
    x = gait.fixed_point + 1e-3 * rng.standard_normal(10)
    distances = []
    for _ in range(5):
        x = return_map(x)
        assert walker.swing_foot_position(x[:5])[1] == pytest.approx(0.0, abs=1e-12)
        distances.append(np.abs(x - gait.fixed_point).max())
    ratios = np.array(distances[2:]) / np.array(distances[1:-1])
    dominant = gait.properties["eigenvalues"][0][0]
    np.testing.assert_allclose(ratios, dominant, rtol=0.05)
    assert distances[-1] < 1.1 * dominant**4 * distances[0]
