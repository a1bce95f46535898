"""ring_failures' split of the descent: what moved the ring off the peg's axis, the hand or the ring in it."""

import numpy as np
import pytest
from ring_failures import descent_profile, descent_split, summary


def test_a_hand_moving_outwards_is_the_hand_and_adds_to_the_offset():
    start = (np.array([0.002, 0.0]), np.array([0.001, 0.0]))  # ring 3 mm off the axis as the descent starts
    split = descent_split(start, in_hand=np.array([0.002, 0.0]), hand=np.array([0.006, 0.0]))
    assert split["descent_hand_mm"] == pytest.approx(5.0)
    assert split["descent_hand_out_mm"] == pytest.approx(5.0)
    assert split["descent_in_hand_mm"] == pytest.approx(0.0)


def test_the_outward_parts_add_up_to_the_rings_outward_move():
    rng = np.random.default_rng(0)
    for _ in range(20):
        start_in_hand, start_hand, in_hand, hand = rng.normal(scale=0.005, size=(4, 2))
        split = descent_split((start_in_hand, start_hand), in_hand, hand)
        entry, before = in_hand + hand, start_in_hand + start_hand
        out = entry / np.linalg.norm(entry)
        assert split["descent_hand_out_mm"] + split["descent_in_hand_out_mm"] == pytest.approx(
            1000 * (entry - before) @ out, abs=0.02
        )


def test_a_ring_swinging_back_in_the_hand_counts_inwards():
    start = (np.array([0.004, 0.0]), np.array([0.0, 0.0]))
    split = descent_split(start, in_hand=np.array([0.001, 0.0]), hand=np.array([0.006, 0.0]))
    assert split["descent_in_hand_out_mm"] == pytest.approx(-3.0)
    assert split["descent_hand_out_mm"] == pytest.approx(6.0)


def _episode(outcome: str, entry: float | None, ring_z: float = 8.0, **split) -> dict:
    return {
        "seed": 0,
        "outcome": outcome,
        "entry_offset_mm": entry,
        "best_offset_mm": 3.0,
        "final_offset_mm": 300.0,
        "final_ring_z_mm": ring_z,
        "held_path": [(3.0, 10.0), (entry or 300.0, -80.0)],
        "pinch_mm": 12.0,
        **split,
    }


def test_a_ring_that_slips_out_of_the_fingers_is_held_on_the_table_and_not_lowered_onto_the_peg():
    split = {"in_hand_mm": 6.0, "hand_mm": 4.0, "hand_adds": True}
    episodes = [
        _episode("held at time-out", entry=320.0, **split),  # fell beside its start: an old file's far entry
        _episode("inserted", entry=5.0, ring_z=70.0, **split),
        _episode("stuck on the peg", entry=12.0, ring_z=96.0, **split),
    ]
    s = summary(episodes)
    assert s["held_on_table"] == 1
    assert s["lowered_onto_peg"] == 2
    assert s["entry_offset_mm_median"] == pytest.approx(8.5)
    assert s["hand_adds_failed"] == 1  # the stuck ring only


def test_the_descent_profile_reads_the_last_step_at_each_height_and_the_entry_over_the_peg():
    path = [(30.0, 100.0), (4.0, 85.0), (6.0, 41.0), (7.0, 15.0), (9.0, 5.0), (10.0, -1.0), (10.0, -30.0)]
    episode = {**_episode("stuck on the peg", entry=10.0), "held_path": path}
    assert descent_profile(episode) == {90.0: 30.0, 80.0: 4.0, 60.0: 4.0, 40.0: 6.0, 20.0: 6.0, 10.0: 7.0, 0.0: 10.0}
    carried_low = {**episode, "held_path": [(150.0, 95.0), (60.0, 85.0), *path[2:]]}  # still on its way at 85 mm
    assert descent_profile(carried_low)[90.0] is None and descent_profile(carried_low)[80.0] is None
    assert descent_profile(_episode("held at time-out", entry=320.0)) is None  # slipped, never over the peg
