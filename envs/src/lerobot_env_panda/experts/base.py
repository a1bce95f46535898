"""Waypoint-table experts: one named phase per row, interpolated in between, solved by IK.

A phase says how many control steps it lasts, where the grip site should be at its end (a
function of the privileged sim state and of the pose the phase starts from, evaluated when the
phase begins, so later phases correct for how the object actually sits in the hand) and the
gripper command to reach. Positions follow a smoothstep (zero velocity at both ends), the yaw
the same profile, the gripper a linear ramp. Each step's pose goes through :class:`ArmIK`,
warm-started at the previous solution, which keeps the joint trajectory smooth.

A perturbed expert (built with a random generator) misses the end pose of each phase that has a
``miss`` radius by a random horizontal offset, uniform in that disc; the next phase's target is
computed afresh, so the demos show the correction from off the nominal path that a policy needs
when it arrives there itself (the idea of noise-injected demos, DART, kept out of the contacts).

A grasp-miss expert (built with a second generator, ``grasp_misses``) misses the end pose of each phase
that has a ``grasp_miss`` half-width along the finger pads (the grip's x axis, across the fingers'
travel): the fingers then pinch the object that far off its centre, and the phases after it aim from
where it really sits in the hand. A policy's own pinch lands several mm off where the expert's does;
these demos show what to do then.

A phase marked ``pause`` only re-aims in place before the next move; an expert built with
``pauses=False`` leaves those phases out. The next move re-aims at its own start, so that expert
still corrects, without the near-still frames after which the demos' next move starts at a time
the observation does not tell.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lerobot_env_panda.kinematics import ArmIK, down_rotation
from lerobot_env_panda.panda_env import HOME_QPOS, PandaEnv

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Pose:
    """Grip-site target: position (m, world) and yaw about the vertical (rad)."""

    pos: np.ndarray
    yaw: float

    def moved(self, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> Pose:
        return Pose(self.pos + np.array([dx, dy, dz]), self.yaw)


# A path maps progress s in [0, 1] (already smoothed) to a pose, for moves that are not straight.
Path = Callable[[float], Pose]
# target(state, start) -> end pose or path; `state` is PandaEnv.privileged_state().
Target = Callable[[dict[str, np.ndarray], Pose], "Pose | Path"]


@dataclass(frozen=True)
class Phase:
    name: str
    steps: int
    target: Target
    gripper: float  # command at the end of the phase: 1 open, 0 closed
    miss: float = 0.0  # radius (m) of a perturbed expert's random horizontal miss of this phase's end pose
    grasp_miss: float = 0.0  # half-width (m) of a grasp-miss expert's random miss along the finger pads
    pause: bool = False  # only re-aims in place before the next move: an expert without pauses skips it


def hold(state: dict[str, np.ndarray], start: Pose) -> Pose:
    """Target that stays where the phase starts."""
    return start


def phases_from(phases: list[Phase], name: str) -> list[Phase]:
    """The phases from the one called ``name`` on: what an expert taking over part way plays."""
    names = [phase.name for phase in phases]
    if name not in names:
        raise ValueError(f"no phase {name!r}; the phases are {names}")
    return phases[names.index(name) :]


def nearest_yaw(yaw: float, reference: float, period: float) -> float:
    """The angle equal to ``yaw`` modulo ``period`` that is closest to ``reference``."""
    return float(reference + (yaw - reference + period / 2) % period - period / 2)


def disc_offset(rng: np.random.Generator, radius: float) -> np.ndarray:
    """A horizontal offset (dx, dy, 0) drawn uniformly from the disc of ``radius``."""
    r, angle = radius * np.sqrt(rng.uniform()), rng.uniform(0.0, 2 * np.pi)
    return np.array([r * np.cos(angle), r * np.sin(angle), 0.0])


def smoothstep(t: float) -> float:
    return t * t * (3.0 - 2.0 * t)


class WaypointExpert:
    """Callable ``expert(obs) -> action`` that plays a list of phases on one env, in its ``action_type``.

    Build it right after ``env.reset``; it reads the env's privileged state, not ``obs``.
    After the last phase it keeps sending the final action. To take over an episode part way (from
    a policy, say), pass the gripper command in force: the opening it would otherwise be read from
    says "open" while the fingers pinch a wide object. With ``misses`` (a generator) it is the
    perturbed expert of the module docstring, with ``grasp_misses`` (another) the grasp-miss one; with
    ``pauses=False`` it skips the ``pause`` phases.
    """

    def __init__(
        self,
        env: PandaEnv,
        phases: list[Phase],
        gripper: float | None = None,
        misses: np.random.Generator | None = None,
        pauses: bool = True,
        grasp_misses: np.random.Generator | None = None,
    ) -> None:
        self.env = env
        self.phases = phases if pauses else [phase for phase in phases if not phase.pause]
        self.misses = misses
        self.grasp_misses = grasp_misses
        self.ik = ArmIK(env.model, rest_qpos=HOME_QPOS)
        self.q = env.agent_pos()[:7].astype(float)
        pos, rot = self.ik.site_pose(self.q)
        self.pose = Pose(pos, float(np.arctan2(rot[1, 0], rot[0, 0])))
        self.gripper = float(env.agent_pos()[7] > 0.5) if gripper is None else gripper
        self._index = -1
        self._step = 0
        self._start = self.pose
        self._end: Pose | Path = self.pose
        self._grip_start = self.gripper

    @property
    def phase(self) -> str:
        """Name of the phase being played ("done" after the last one)."""
        return self.phases[self._index].name if 0 <= self._index < len(self.phases) else "done"

    def __call__(self, obs: object = None) -> np.ndarray:
        while self._index < len(self.phases) and (self._index < 0 or self._step >= self.phases[self._index].steps):
            self._begin_next_phase()
        if self._index < len(self.phases):
            phase = self.phases[self._index]
            self._step += 1
            t = self._step / phase.steps
            s = smoothstep(t)
            if isinstance(self._end, Pose):
                pos = self._start.pos + s * (self._end.pos - self._start.pos)
                yaw = self._start.yaw + s * (self._end.yaw - self._start.yaw)
                self.pose = Pose(pos, yaw)
            else:
                self.pose = self._end(s)
            self.gripper = self._grip_start + t * (phase.gripper - self._grip_start)
            if self.env.action_type == "joint_pos":
                self.q = self.ik.solve(self.q, self.pose.pos, down_rotation(self.pose.yaw))
        if self.env.action_type == "grip_pose":  # the env solves the same IK from the pose
            return np.array([*self.pose.pos, self.pose.yaw, self.gripper], dtype=np.float32)
        return np.append(self.q, self.gripper).astype(np.float32)

    def _begin_next_phase(self) -> None:
        self._index += 1
        self._step = 0
        if self._index >= len(self.phases):
            return
        phase = self.phases[self._index]
        state = self.env.privileged_state()
        self._start = self.pose
        end = phase.target(state, self.pose)
        if isinstance(end, Pose):
            pos = end.pos + disc_offset(self.misses, phase.miss) if self.misses is not None and phase.miss else end.pos
            if self.grasp_misses is not None and phase.grasp_miss:
                across = down_rotation(end.yaw)[:, 0]  # the grip's x axis: along the pads, across the fingers' travel
                pos = pos + self.grasp_misses.uniform(-phase.grasp_miss, phase.grasp_miss) * across
            end = Pose(pos, nearest_yaw(end.yaw, self._start.yaw, 2 * np.pi))
        self._end = end
        self._grip_start = self.gripper
        logger.debug("phase %s starts at %s", phase.name, np.round(self._start.pos, 3))
