"""Inverse kinematics of the Panda arm with MuJoCo's Jacobians (damped least squares).

The solver works on its own ``MjData`` so it never disturbs the simulation. Poses are those of
the ``grip`` site with the fingers pointing down (``site z = -world z``) and a yaw about the
vertical: at yaw 0 the fingers travel along world y.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_env_panda.scene import ARM_JOINTS, GRIP_SITE

_DOWN = np.diag([1.0, -1.0, -1.0])  # grip-site frame at yaw 0: x forward, fingers along y, z down


def down_rotation(yaw: float) -> np.ndarray:
    """Rotation matrix of a downward-pointing grip frame turned by ``yaw`` about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ _DOWN


class ArmIK:
    """Damped least-squares IK for the 7 arm joints, with a pull towards a rest posture."""

    def __init__(self, model: mujoco.MjModel, rest_qpos: np.ndarray, damping: float = 1e-3) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.site = model.site(GRIP_SITE).id
        self.qadr = np.array([model.joint(name).qposadr[0] for name in ARM_JOINTS])
        self.dadr = np.array([model.joint(name).dofadr[0] for name in ARM_JOINTS])
        self.limits = np.array([model.joint(name).range for name in ARM_JOINTS])
        self.rest = np.asarray(rest_qpos, dtype=float)
        self.damping = damping

    def site_pose(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation matrix of the grip site at arm joints ``qpos``."""
        self._set(qpos)
        return self.data.site_xpos[self.site].copy(), self.data.site_xmat[self.site].reshape(3, 3).copy()

    def solve(
        self, q_init: np.ndarray, pos: np.ndarray, rot: np.ndarray, iters: int = 8, tol: float = 2e-4
    ) -> np.ndarray:
        """Arm joints that put the grip site at ``pos`` with rotation ``rot``, starting at ``q_init``."""
        q = np.clip(np.asarray(q_init, dtype=float), self.limits[:, 0], self.limits[:, 1])
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        target_quat = np.empty(4)
        mujoco.mju_mat2Quat(target_quat, rot.reshape(-1))
        for _ in range(iters):
            self._set(q)
            error = self._pose_error(pos, target_quat)
            if np.linalg.norm(error) < tol:
                break
            mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self.site)
            jac = np.vstack([jacp, jacr])[:, self.dadr]
            inv = jac.T @ np.linalg.inv(jac @ jac.T + self.damping * np.eye(6))
            null = np.eye(7) - inv @ jac
            q = q + inv @ error + null @ (0.1 * (self.rest - q))
            q = np.clip(q, self.limits[:, 0], self.limits[:, 1])
        return q

    def _set(self, qpos: np.ndarray) -> None:
        self.data.qpos[self.qadr] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def _pose_error(self, pos: np.ndarray, target_quat: np.ndarray) -> np.ndarray:
        current_quat = np.empty(4)
        mujoco.mju_mat2Quat(current_quat, self.data.site_xmat[self.site])
        conj = np.empty(4)
        mujoco.mju_negQuat(conj, current_quat)
        delta = np.empty(4)
        mujoco.mju_mulQuat(delta, target_quat, conj)
        rot_error = np.empty(3)
        mujoco.mju_quat2Vel(rot_error, delta, 1.0)
        return np.concatenate([pos - self.data.site_xpos[self.site], rot_error])
