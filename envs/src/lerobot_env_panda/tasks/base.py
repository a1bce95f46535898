"""What a task plugs into :class:`~lerobot_env_panda.panda_env.PandaEnv`.

A task owns its objects (an MJCF fragment), their randomization on reset, the success
predicates (named subtasks, judged from the simulator state only) and the layout of the
``environment_state`` observation: the object poses and, with ``object_offsets``, the offsets of
the object it moves from the grip site and from its goal (with ``fine_offsets`` also those offsets
magnified near zero), and with ``sort_distractors`` the objects it never moves listed by position
instead of by colour. It never touches the robot.
"""

from __future__ import annotations

import abc

import mujoco
import numpy as np

from lerobot_env_panda.scene import FINGER_BODIES, GRIP_SITE

# ``fine_offsets`` = tanh(offset / FINE_OFFSET_SCALE): linear within a few millimetres, saturated beyond a
# few centimetres. A policy normalizes each input by its spread over the whole workspace (tens of cm),
# where the 4.5 mm of RingInsertion's clearance is a few hundredths of a unit; this scale makes it a
# few tenths.
FINE_OFFSET_SCALE = 0.01  # m


class Task(abc.ABC):
    """One manipulation task.

    Subclasses set the class attributes and implement the abstract methods. ``bind`` is
    called once with the compiled model; ``randomize`` on every reset (before
    ``mj_forward``); ``evaluate`` after every control step.
    """

    name: str
    instruction: str
    subtasks: tuple[str, ...]
    env_state_names: tuple[str, ...]
    offset_names: tuple[str, ...]  # layout of ``offsets``: 3 entries (x, y, z, m) per offset
    # Groups of interchangeable distractors: slices of ``env_state_names``, one per object, each starting
    # with its x, all of one length. Empty: the task has no distractors.
    distractor_groups: tuple[tuple[slice, ...], ...] = ()
    sorted_env_state_names: tuple[str, ...] = ()  # ``env_state_names`` with every group sorted by x

    @classmethod
    def state_names(
        cls, object_offsets: bool, sort_distractors: bool = False, fine_offsets: bool = False
    ) -> tuple[str, ...]:
        """The ``environment_state`` layout, with or without the offsets (fine ones after them) and the
        sorted distractors."""
        if fine_offsets and not object_offsets:
            raise ValueError("`fine_offsets` magnifies the object offsets: it needs `object_offsets`")
        names = cls.sorted_env_state_names if sort_distractors and cls.distractor_groups else cls.env_state_names
        fine = tuple(f"fine_{name}" for name in cls.offset_names) if fine_offsets else ()
        return names + (cls.offset_names if object_offsets else ()) + fine

    def distractors_by_position(self, state: np.ndarray) -> np.ndarray:
        """``state`` (laid out as ``env_state_names``) with each distractor group's objects in x order.

        A policy then cannot tell two layouts apart by which distractor lies where, only by where
        distractors lie (measured on RingInsertion in benchmarks/README.md: the pick gained a little,
        success did not).
        """
        out = state.copy()
        for group in self.distractor_groups:
            blocks = sorted((state[s] for s in group), key=lambda block: block[0])
            for s, block in zip(group, blocks, strict=True):
                out[s] = block
        return out

    @abc.abstractmethod
    def objects_xml(self) -> str:
        """MJCF bodies of the task's objects, inserted in the scene's ``<worldbody>``."""

    def bind(self, model: mujoco.MjModel) -> None:
        """Cache ids from the compiled model (the default caches the finger bodies)."""
        self.model = model
        self._left_finger, self._right_finger = (model.body(name).id for name in FINGER_BODIES)
        self._grip = model.site(GRIP_SITE).id

    @abc.abstractmethod
    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Place the objects for a new episode; may edit ``model.body_pos``/``body_quat`` of static bodies."""

    @abc.abstractmethod
    def evaluate(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, bool]:
        """Return the current value of each subtask predicate (keys: ``subtasks``)."""

    @abc.abstractmethod
    def environment_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """Return the object state vector, laid out as ``env_state_names``."""

    @abc.abstractmethod
    def offsets(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """The moved object's offsets (m) from the grip site and from its goal, laid out as ``offset_names``.

        They repeat what the poses and the joints hold, as the differences a grasp or a placement
        needs: policies trained on 30 layouts aimed 1-3 cm off on new ones (benchmarks/README.md).
        """

    def from_grip(self, data: mujoco.MjData, pos: np.ndarray) -> np.ndarray:
        """``pos`` (world frame) minus the grip site's position."""
        return pos - data.site_xpos[self._grip]

    @abc.abstractmethod
    def privileged_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """Return the named object poses a scripted expert plans from."""

    def fingers_touching(self, data: mujoco.MjData, body_ids: set[int]) -> tuple[bool, bool]:
        """Whether the left and the right finger each touch one of ``body_ids``."""
        pairs = self.model.geom_bodyid[data.contact.geom[: data.ncon]]  # (ncon, 2) body ids
        touches = np.isin(pairs, list(body_ids)).any(axis=1)
        left = bool((touches & (pairs == self._left_finger).any(axis=1)).any())
        right = bool((touches & (pairs == self._right_finger).any(axis=1)).any())
        return left, right


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` about +z."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def quat_yaw(quat: np.ndarray) -> float:
    """Yaw (rotation about +z) of the x axis of the frame ``quat`` (w, x, y, z)."""
    w, x, y, z = quat
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def symmetric_yaw(quat: np.ndarray, period: float) -> float:
    """Yaw of an object that looks the same every ``period`` radians, wrapped to [-period/2, period/2)."""
    return float((quat_yaw(quat) + period / 2) % period - period / 2)
