"""moved_layouts.plays_out (replay_check, `--verify`): joint targets played open loop on their layout or a moved one."""

import numpy as np
import pytest
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from tests.benchmarks.conftest import RING_SEED, write_ring_demos

TASK = "RingInsertion-v0"


@pytest.fixture(scope="module")
def demo(ring_expert_frames) -> dict[str, np.ndarray]:
    keys = (OBS_STATE, ACTION, OBS_ENV_STATE)
    return {k: np.array([f[k] for f in ring_expert_frames], dtype=np.float32) for k in keys}


def test_a_demo_played_on_its_own_layout_inserts_and_on_another_seed_is_refused(demo):
    from lerobot_env_panda.moved_layouts import plays_out

    start = demo[OBS_ENV_STATE][0]
    assert plays_out(TASK, RING_SEED, None, demo[ACTION], start)
    with pytest.raises(ValueError, match=f"layout seed {RING_SEED + 1} is not where the episode starts"):
        plays_out(TASK, RING_SEED + 1, None, demo[ACTION], start)


def test_the_moved_copy_inserts_where_the_unmoved_demo_misses_the_moved_stand(demo):
    from lerobot_env_panda.moved_demos import Move, Warp
    from lerobot_env_panda.moved_layouts import plays_out
    from lerobot_env_panda.tasks.ring_insertion import RingInsertion

    move = Move(pick=np.array([0.01, -0.008]), yaw=float(np.deg2rad(6)), goal=np.array([-0.012, 0.01]))
    copy, _ = Warp(list(RingInsertion.state_names(object_offsets=True)))(demo, move)
    start = copy[OBS_ENV_STATE][0]  # the moved layout's, which the copy starts on
    assert plays_out(TASK, RING_SEED, move, copy[ACTION], start)
    assert not plays_out(TASK, RING_SEED, move, demo[ACTION], start)


def test_demos_not_written_by_the_recorder_are_refused_by_name(ring_expert_frames, tmp_path):
    from lerobot_env_panda.moved_demos import write_moved_copies

    demos = write_ring_demos(tmp_path / "demos", [ring_expert_frames])  # no meta/panda_recorder.json
    with pytest.raises(ValueError, match="no meta/panda_recorder.json: only lerobot-panda-record's demos"):
        write_moved_copies(demos, tmp_path / "out", copies=1, verify=True)
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()
