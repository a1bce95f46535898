"""ring_failures' split of the descent: what moved the ring off the peg's axis, the hand or the ring in it."""

import numpy as np
import pytest
from ring_failures import descent_split


def test_a_hand_moving_outwards_is_the_hand_and_adds_to_the_offset():
    best = (np.array([0.002, 0.0]), np.array([0.001, 0.0]), 12.0)  # ring 3 mm off the axis, 12 mm up
    split = descent_split(best, in_hand=np.array([0.002, 0.0]), hand=np.array([0.006, 0.0]))
    assert split["descent_hand_mm"] == pytest.approx(5.0)
    assert split["descent_hand_out_mm"] == pytest.approx(5.0)
    assert split["descent_in_hand_mm"] == pytest.approx(0.0)
    assert split["best_above_mm"] == 12.0


def test_the_outward_parts_add_up_to_the_rings_outward_move():
    rng = np.random.default_rng(0)
    for _ in range(20):
        best_in_hand, best_hand, in_hand, hand = rng.normal(scale=0.005, size=(4, 2))
        split = descent_split((best_in_hand, best_hand, 5.0), in_hand, hand)
        entry, before = in_hand + hand, best_in_hand + best_hand
        out = entry / np.linalg.norm(entry)
        assert split["descent_hand_out_mm"] + split["descent_in_hand_out_mm"] == pytest.approx(
            1000 * (entry - before) @ out, abs=0.02
        )


def test_a_ring_swinging_back_in_the_hand_counts_inwards():
    best = (np.array([0.004, 0.0]), np.array([0.0, 0.0]), 8.0)
    split = descent_split(best, in_hand=np.array([0.001, 0.0]), hand=np.array([0.006, 0.0]))
    assert split["descent_in_hand_out_mm"] == pytest.approx(-3.0)
    assert split["descent_hand_out_mm"] == pytest.approx(6.0)
