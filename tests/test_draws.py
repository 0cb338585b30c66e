"""The builders' weighted draw: the index numpy's own weighted choice gives, from the same one draw."""

import numpy as np
import pytest

from synthglass.family_config import weighted_index


@pytest.mark.parametrize("seed", range(200))
def test_weighted_index_is_numpys_choice_and_draws_one_number(seed):
    meta = np.random.default_rng(seed)
    weights = meta.random(int(meta.integers(1, 9))) * 10.0 ** meta.uniform(-3, 2) + 1e-3
    ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
    assert weighted_index(ours, weights) == int(numpys.choice(len(weights), p=weights / weights.sum()))
    assert ours.random() == numpys.random()  # the same numbers follow


def test_zero_weights_are_never_drawn():
    rng = np.random.default_rng(0)
    drawn = {weighted_index(rng, [0.0, 2.0, 0.0, 1.0, 0.0]) for _ in range(500)}
    assert drawn == {1, 3}


def test_one_weight_is_always_drawn():
    assert weighted_index(np.random.default_rng(0), [0.3]) == 0
