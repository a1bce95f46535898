"""Scripted expert for ``RingInsertion-v0``: pinch the red ring across two parallel outer faces,
carry it above the red peg, lower it around the peg and let go; it slides down the peg.

Placement targets use where the ring actually sits in the hand (measured when the phase
starts), so a ring that shifted in the grasp still goes on centred.

Perturbed (``make_expert(env, misses=rng)``), it misses the hover above the ring by up to 3 cm,
the carry point over the peg by up to 3 cm and the low point above the peg by up to 1.5 cm, and
corrects in the next phase (descend, align, align_low), about the errors a policy trained on 30
demos makes there; it still succeeds on the 30 demo layouts (seeds 0-29: none discarded when
benchmarks profile `cpu-4k-ring-perturbed` recorded them).

With grasp misses (``make_expert(env, grasp_misses=rng)``) its descent onto the ring ends up to 15 mm
off the ring's centre along the finger pads, uniformly; it pinches there (the closing fingers centre the
ring across them, not along them) and inserts all the same, the ring that far off the grip site. The
plain expert's ring sits at most 6 mm off; policies trained on its demos lower theirs onto the peg 5.6-8.8
mm off (median, 15-21 mm at most: benchmarks/README.md, "The ring's place in the hand").

Without pauses (``make_expert(env, pauses=False)``) it skips ``align`` and ``align_low``, the 8-step
re-aims in place over the peg: ``lower`` and ``insert`` re-aim at their start anyway (it still
succeeds on seeds 0-29 and 100000-100019, in 16 fewer steps).
"""

from __future__ import annotations

import numpy as np

from lerobot_env_panda.experts.base import Phase, Pose, Target, hold, nearest_yaw
from lerobot_env_panda.tasks.ring_insertion import PEG_TOP

GRASP_Z = 0.03  # grip-site height for the pinch: fingertips 7 mm above the table
CARRY_Z = 0.20  # ring bottom ~ 9 cm above the peg tops (the arm lags up to 3 cm in fast moves)
NEAR_RING_Z = PEG_TOP + 0.025  # ring centre just above the peg top, to re-centre before inserting
RELEASE_RING_Z = PEG_TOP - 0.03


def _above_ring(state: dict[str, np.ndarray], start: Pose) -> Pose:
    """Above the ring, fingers square to a pair of its parallel flat faces."""
    ring_yaw = float(np.arctan2(state["ring_rot"][1, 0], state["ring_rot"][0, 0]))
    yaw = nearest_yaw(ring_yaw - np.pi / 2, start.yaw, np.pi / 6)
    return Pose(np.array([*state["ring_pos"][:2], GRASP_Z + 0.08]), yaw)


def _at_ring(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return Pose(np.array([*state["ring_pos"][:2], GRASP_Z]), start.yaw)


def _lift(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return Pose(np.array([*start.pos[:2], CARRY_Z]), start.yaw)


def _over_peg(z: float | None) -> Target:
    """Target putting the ring centre over the peg axis, at grip height ``z`` or ring height."""

    def target(state: dict[str, np.ndarray], start: Pose) -> Pose:
        offset = state["ring_pos"] - state["grip_pos"]
        grip_z = CARRY_Z if z is None else z - offset[2]
        return Pose(np.array([*(state["peg_pos"][:2] - offset[:2]), grip_z]), start.yaw)

    return target


def _retreat(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return start.moved(dz=0.08)


def ring_insertion_phases() -> list[Phase]:
    """The waypoint table (about 175 control steps, 8.8 s at 20 Hz)."""
    return [
        Phase("approach", 25, _above_ring, gripper=1.0, miss=0.03),
        Phase("descend", 15, _at_ring, gripper=1.0, grasp_miss=0.015),
        Phase("settle", 5, hold, gripper=1.0),
        Phase("close", 8, hold, gripper=0.0),
        Phase("lift", 15, _lift, gripper=0.0),
        Phase("carry", 28, _over_peg(None), gripper=0.0, miss=0.03),
        Phase("align", 8, _over_peg(None), gripper=0.0, pause=True),
        Phase("lower", 14, _over_peg(NEAR_RING_Z), gripper=0.0, miss=0.015),
        Phase("align_low", 8, _over_peg(NEAR_RING_Z), gripper=0.0, pause=True),
        Phase("insert", 10, _over_peg(RELEASE_RING_Z), gripper=0.0),
        Phase("settle_low", 4, hold, gripper=0.0),
        Phase("release", 6, hold, gripper=1.0),
        Phase("retreat", 12, _retreat, gripper=1.0),
    ]
