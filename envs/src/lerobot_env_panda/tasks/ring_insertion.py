"""``RingInsertion-v0``: pick the red ring and insert it on the red stand's peg.

Three rings (red, green, blue) lie flat on the table and three stands of the same colours
stand on it; the green and blue ones are distractors. A ring is a 12-gon of flat 1.6 cm-high
box segments (outer diameter 6.3 cm, inner radius 18.5 mm, 30 g); a peg is a 2.8 cm-diameter
cylinder rising to 8 cm from a 1 cm base disc, so a centred ring has 4.5 mm of clearance and
really slides down. The rings lie in a row of three slots left of the robot and the stands in a
row of three slots on the right (``RING_SLOTS_X``, 12 cm apart), colours shuffled independently in
each row, every object jittered by up to ``JITTER`` (1.5 cm) in x and y; rings get a random yaw in
[-15, 15] deg, which covers every orientation of the 12-gon. So the red ring and the red stand can
be in any of 3 x 3 slot pairs, a spread of layouts 30 demonstrations cover (a uniform 30 x 54 cm
workspace, tried first, is far sparser than that).

Subtasks:

- ``ring_picked``: both fingers touch the red ring and it is 2 cm off the table.
- ``ring_inserted``: the red ring's centre is within 8 mm of the red peg's axis, it is at least
  2 cm below the peg's top (so the peg goes through it) and neither finger touches it.

``environment_state`` (14): red ring position (3, m) and yaw (1, rad, modulo the 12-gon's 30 deg
symmetry), red stand x, y (2), green ring, blue ring, green stand, blue stand x, y (2 each). With
``object_offsets`` (20): then the red ring's offset from the grip site (3, m: where it sits in, or
lies from, the hand) and from the top of the red peg's axis (3, m: the correction an insertion needs).
With ``sort_distractors`` the green and blue rings are listed by x (the one nearer the robot first)
instead of by colour, and so are the green and blue stands (``sorted_env_state_names``): the expert
ignores them, and a policy that reads their colours sees 36 arrangements where 9 matter.
Only quantities that vary are observed: a resting object's height or tilt is constant up to
contact jitter, so its std in the dataset stats is ~1e-8 and mean/std normalization would turn a
0.1 mm settle at evaluation into a value of thousands (an earlier layout had the green cube's
height in it: std 1.2e-8 over 30 demos, 0.1 mm lower after the first step at evaluation).
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_env_panda.tasks.base import Task, symmetric_yaw, yaw_quat

COLOURS = {"red": "0.85 0.15 0.15 1", "green": "0.2 0.65 0.25 1", "blue": "0.2 0.35 0.85 1"}
RING_SEGMENTS = 12
RING_MID_RADIUS = 0.0245  # centre line of the ring's wall
RING_WALL = 0.006  # half of the radial wall thickness
RING_HALF_HEIGHT = 0.008
RING_INNER = RING_MID_RADIUS - RING_WALL  # 18.5 mm at the middle of a flat face
RING_OUTER = (RING_MID_RADIUS + RING_WALL) / np.cos(np.pi / RING_SEGMENTS)  # 31.6 mm at a corner
PEG_RADIUS = 0.014
PEG_TOP = 0.08
BASE_HALF_HEIGHT = 0.005
RING_SLOTS_X = (0.38, 0.50, 0.62)  # slot centres (m) of both rows: neighbours are >= 9 cm apart after jitter
RING_ROW_Y, STAND_ROW_Y = 0.15, -0.15
JITTER = 0.015


def _ring_xml(colour: str) -> str:
    """A 12-gon of flat box segments; face ``i`` has its outward normal at ``i * 30`` deg (ring frame)."""
    half_length = (RING_MID_RADIUS + RING_WALL) * np.tan(np.pi / RING_SEGMENTS)
    mass = 0.03 / RING_SEGMENTS
    geoms = []
    for i in range(RING_SEGMENTS):
        angle = 2 * np.pi * i / RING_SEGMENTS
        x, y = RING_MID_RADIUS * np.cos(angle), RING_MID_RADIUS * np.sin(angle)
        geoms.append(
            f'    <geom class="object" type="box" size="{RING_WALL} {half_length:.5f} {RING_HALF_HEIGHT}" '
            f'pos="{x:.5f} {y:.5f} 0" euler="0 0 {angle:.5f}" mass="{mass:.5f}" rgba="{COLOURS[colour]}" '
            'condim="4" friction="1 0.01 0.0001"/>'
        )
    return (
        f'<body name="ring_{colour}" pos="0.5 0 {RING_HALF_HEIGHT}">\n'
        f'  <freejoint name="ring_{colour}"/>\n' + "\n".join(geoms) + "\n</body>"
    )


def _stand_xml(colour: str) -> str:
    peg_half = (PEG_TOP - 2 * BASE_HALF_HEIGHT) / 2
    return (
        f'<body name="stand_{colour}" pos="0.5 0 0">\n'
        f'  <geom class="object" type="cylinder" size="0.035 {BASE_HALF_HEIGHT}" pos="0 0 {BASE_HALF_HEIGHT}"'
        ' rgba="0.35 0.35 0.38 1"/>\n'
        f'  <geom class="object" type="cylinder" size="{PEG_RADIUS} {peg_half}"'
        f' pos="0 0 {2 * BASE_HALF_HEIGHT + peg_half}" rgba="{COLOURS[colour]}"/>\n</body>'
    )


class RingInsertion(Task):
    name = "RingInsertion-v0"
    instruction = "Pick up the red ring and insert it on the red stand."
    subtasks = ("ring_picked", "ring_inserted")
    env_state_names = (
        *(f"red_ring_pos_{a}" for a in "xyz"),
        "red_ring_yaw",
        *(
            f"{obj}_pos_{a}"
            for obj in ("red_stand", "green_ring", "blue_ring", "green_stand", "blue_stand")
            for a in "xy"
        ),
    )
    offset_names = (*(f"red_ring_from_grip_{a}" for a in "xyz"), *(f"red_ring_from_peg_top_{a}" for a in "xyz"))
    distractor_groups = ((slice(6, 8), slice(8, 10)), (slice(10, 12), slice(12, 14)))  # green/blue rings, stands
    sorted_env_state_names = (
        *env_state_names[:6],
        *(f"{obj}_pos_{a}" for obj in ("near_other_ring", "far_other_ring") for a in "xy"),
        *(f"{obj}_pos_{a}" for obj in ("near_other_stand", "far_other_stand") for a in "xy"),
    )

    def objects_xml(self) -> str:
        return "\n".join([*(_ring_xml(c) for c in COLOURS), *(_stand_xml(c) for c in COLOURS)])

    def bind(self, model: mujoco.MjModel) -> None:
        super().bind(model)
        self._rings = {c: model.body(f"ring_{c}").id for c in COLOURS}
        self._stands = {c: model.body(f"stand_{c}").id for c in COLOURS}
        self._ring_q = {c: model.joint(f"ring_{c}").qposadr[0] for c in COLOURS}

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        ring_slots, stand_slots = rng.permutation(len(COLOURS)), rng.permutation(len(COLOURS))
        jitter = rng.uniform(-JITTER, JITTER, size=(2 * len(COLOURS), 2))
        yaws = rng.uniform(-np.pi / RING_SEGMENTS, np.pi / RING_SEGMENTS, size=len(COLOURS))
        for i, colour in enumerate(COLOURS):
            ring_xy = np.array([RING_SLOTS_X[ring_slots[i]], RING_ROW_Y]) + jitter[i]
            stand_xy = np.array([RING_SLOTS_X[stand_slots[i]], STAND_ROW_Y]) + jitter[len(COLOURS) + i]
            adr = self._ring_q[colour]
            data.qpos[adr : adr + 7] = [*ring_xy, RING_HALF_HEIGHT, *yaw_quat(yaws[i])]
            model.body_pos[self._stands[colour]] = [*stand_xy, 0.0]

    def ring_on_peg(self, data: mujoco.MjData) -> bool:
        """The red ring is around the red peg: centred on its axis and well below its top."""
        ring, peg = data.xpos[self._rings["red"]], data.xpos[self._stands["red"]]
        centred = np.linalg.norm(ring[:2] - peg[:2]) < 0.008
        return bool(centred and ring[2] < PEG_TOP - 0.02)

    def evaluate(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, bool]:
        left, right = self.fingers_touching(data, {self._rings["red"]})
        lifted = data.xpos[self._rings["red"]][2] > RING_HALF_HEIGHT + 0.02
        return {
            "ring_picked": left and right and bool(lifted),
            "ring_inserted": self.ring_on_peg(data) and not (left or right),
        }

    def environment_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        ring = data.qpos[self._ring_q["red"] : self._ring_q["red"] + 7]
        others = [data.xpos[self._stands["red"]]]
        others += [data.xpos[self._rings[c]] for c in ("green", "blue")]
        others += [data.xpos[self._stands[c]] for c in ("green", "blue")]
        yaw = symmetric_yaw(ring[3:], 2 * np.pi / RING_SEGMENTS)
        return np.concatenate([ring[:3], [yaw], *(xyz[:2] for xyz in others)])

    def offsets(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        ring, peg = data.xpos[self._rings["red"]], data.xpos[self._stands["red"]]
        return np.concatenate([self.from_grip(data, ring), ring - (peg + [0.0, 0.0, PEG_TOP])])

    def privileged_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        return {
            "ring_pos": data.xpos[self._rings["red"]].copy(),
            "ring_rot": data.xmat[self._rings["red"]].reshape(3, 3).copy(),
            "peg_pos": data.xpos[self._stands["red"]].copy(),
        }
