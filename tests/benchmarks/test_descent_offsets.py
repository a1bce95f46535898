"""descent_offsets.py reads the expert's descent off the recorded offsets."""

import numpy as np
import pytest


def test_the_expert_descends_recentred_at_align_low(ring_expert_frames):
    from descent_offsets import HEIGHTS_MM, descent_offsets
    from lerobot_env_panda.tasks import TASKS

    names = list(TASKS["RingInsertion-v0"].state_names(object_offsets=True))
    state = np.stack([f["observation.environment_state"] for f in ring_expert_frames])
    offsets = descent_offsets(state, names)
    assert set(offsets) == set(HEIGHTS_MM), "the inserted ring comes down past the peg's top"
    assert offsets[20] < 2.0, "align_low re-centres the ring 20 mm above the peg before inserting"
    assert offsets[20] < offsets[40], "it is further off before the re-centring"
    above = descent_offsets(state[: len(state) // 4], names)  # the approach only: never near the peg
    assert above == {}


def test_demos_without_the_offsets_are_refused():
    from descent_offsets import descent_offsets
    from lerobot_env_panda.tasks import TASKS

    names = list(TASKS["RingInsertion-v0"].state_names(object_offsets=False))
    with pytest.raises(SystemExit, match="record them with --object-offsets"):
        descent_offsets(np.zeros((5, len(names))), names)
