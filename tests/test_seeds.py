"""The named per-sample random streams: each is its fixed SeedSequence, and bad seeds are refused."""

from __future__ import annotations

import numpy as np
import pytest

from synthglass import seeds
from synthglass.errors import UserError


def test_each_stream_is_its_seed_sequence_of_run_seed_and_index():
    # These entropies decide every rendered sample's bytes: they must never change.
    expected_scene = np.random.default_rng(np.random.SeedSequence([3, 11])).random(4)
    expected_sensor = np.random.default_rng(np.random.SeedSequence([3, 11, 2])).random(4)
    assert np.array_equal(seeds.scene_rng(3, 11).random(4), expected_scene)
    assert seeds.render_seed(3, 11) == int(np.random.SeedSequence([3, 11, 1]).generate_state(1)[0])
    assert np.array_equal(seeds.sensor_rng(3, 11).random(4), expected_sensor)


@pytest.mark.parametrize("stream", [seeds.scene_rng, seeds.render_seed, seeds.sensor_rng])
def test_a_bad_run_seed_or_index_is_refused(stream):
    with pytest.raises(UserError, match="seed = -1"):
        stream(-1, 0)
    with pytest.raises(ValueError, match="sample index"):
        stream(0, -1)
