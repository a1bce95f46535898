"""distractor_copies.py: its premise (the expert ignores the distractors) and what a copy keeps and redraws."""

import gymnasium as gym
import numpy as np
import pytest

from tests.benchmarks.conftest import RING_SEED, write_ring_demos


def swap_distractors(env: gym.Env) -> None:
    """Make the env's next resets swap the green and blue rings' places, and the two stands'."""
    task = env.unwrapped.task_spec
    randomize = type(task).randomize.__get__(task)

    def swapped(model, data, rng):
        randomize(model, data, rng)
        green, blue = (model.joint(f"ring_{c}").qposadr[0] for c in ("green", "blue"))
        data.qpos[[green, green + 1, blue, blue + 1]] = data.qpos[[blue, blue + 1, green, green + 1]]
        stands = [model.body(f"stand_{c}").id for c in ("green", "blue")]
        model.body_pos[stands] = model.body_pos[stands[::-1]].copy()

    task.randomize = swapped


def test_the_experts_actions_do_not_depend_on_where_the_distractors_lie():
    from lerobot_env_panda.record import rollout

    env = gym.make("lerobot_env_panda/RingInsertion-v0", obs_type="state")
    try:
        frames, success = rollout(env.unwrapped, RING_SEED, 400)
        swap_distractors(env)
        swapped_frames, swapped_success = rollout(env.unwrapped, RING_SEED, 400)
    finally:
        env.close()
    assert success and swapped_success
    states = np.array([f["observation.environment_state"] for f in frames])
    swapped_states = np.array([f["observation.environment_state"] for f in swapped_frames])
    assert np.abs(states[0, 6:] - swapped_states[0, 6:]).max() > 0.05  # the distractors did move
    np.testing.assert_array_equal(states[:, :6], swapped_states[:, :6])
    np.testing.assert_array_equal([f["action"] for f in frames], [f["action"] for f in swapped_frames])


def test_a_redrawn_layout_puts_the_distractors_in_the_free_slots_of_their_rows():
    from distractor_copies import redraw
    from lerobot_env_panda.tasks.ring_insertion import JITTER, RING_ROW_Y, RING_SLOTS_X, STAND_ROW_Y

    rng = np.random.default_rng(0)
    state = np.zeros((5, 14))
    state[:, [0, 1, 4, 5]] = [RING_SLOTS_X[2] - 0.01, RING_ROW_Y, RING_SLOTS_X[0] + 0.01, STAND_ROW_Y]
    state[3:, 6] += 0.002  # the green ring nudged late in the episode
    seen = set()
    for _ in range(50):
        out = redraw(state, rng)
        np.testing.assert_array_equal(out[:, :6], state[:, :6])
        for columns, row_y, red_slot in (((6, 8), RING_ROW_Y, 2), ((10, 12), STAND_ROW_Y, 0)):
            slots = [int(np.argmin(np.abs(np.asarray(RING_SLOTS_X) - out[0, c]))) for c in columns]
            assert sorted(slots) == sorted({0, 1, 2} - {red_slot})
            for c, slot in zip(columns, slots, strict=True):
                assert abs(out[0, c] - RING_SLOTS_X[slot]) <= JITTER and abs(out[0, c + 1] - row_y) <= JITTER
            seen.add((columns, tuple(slots)))
        np.testing.assert_allclose(out[3:, 6] - out[0, 6], 0.002)  # the nudge rides along
    assert len(seen) == 4  # both orders in both rows
    rings_only = redraw(state, rng, rows=("ring",))
    np.testing.assert_array_equal(rings_only[:, 10:], state[:, 10:])  # the stands as recorded
    assert not np.array_equal(rings_only[:, 6:10], state[:, 6:10])


def test_copies_keep_the_demos_labels_and_redraw_only_the_distractors(tmp_path, ring_expert_frames):
    from distractor_copies import write_copies
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    frames = ring_expert_frames[:40]
    write_ring_demos(tmp_path / "demos", [frames])
    assert write_copies(tmp_path / "demos", tmp_path / "copies", copies=2) == {"episodes": 3, "frames": 120}
    out = LeRobotDataset("local/copies", root=tmp_path / "copies").hf_dataset.with_format("numpy")
    episode = np.asarray(out["episode_index"])
    env_state = np.asarray(out["observation.environment_state"])
    original = np.array([f["observation.environment_state"] for f in frames])
    np.testing.assert_array_equal(env_state[episode == 0], original)
    for copy in (1, 2):
        np.testing.assert_array_equal(np.asarray(out["action"])[episode == copy], [f["action"] for f in frames])
        np.testing.assert_array_equal(env_state[episode == copy][:, :6], original[:, :6])
        np.testing.assert_array_equal(env_state[episode == copy][:, 14:], original[:, 14:])  # the offsets
        assert np.abs(env_state[episode == copy][:, 6:14] - original[:, 6:14]).max() > 1e-3
    assert not np.array_equal(env_state[episode == 1], env_state[episode == 2])
    with pytest.raises(SystemExit, match="must be at least"):
        write_copies(tmp_path / "demos", tmp_path / "none", copies=0)


def test_copies_refuse_demos_that_do_not_list_ringinsertions_objects_by_colour():
    from distractor_copies import check_layout
    from lerobot_env_panda.tasks.ring_insertion import RingInsertion
    from lerobot_env_panda.tasks.stack_cubes import StackCubes

    check_layout([*RingInsertion.env_state_names, *RingInsertion.offset_names])  # by colour, with the offsets
    for names in (RingInsertion.sorted_env_state_names, StackCubes.env_state_names):
        with pytest.raises(SystemExit, match="not RingInsertion's by-colour layout"):
            check_layout(list(names))
