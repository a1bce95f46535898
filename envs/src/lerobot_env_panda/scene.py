"""Scene composition: the gymnasium-robotics Franka Panda on a table, plus a task's objects.

The Panda model is the one that ships with ``gymnasium-robotics``
(``envs/assets/kitchen_franka/franka_assets``: joint position actuators, STL meshes). It is
located at run time from the installed package, never copied. On top of the stock model this
module applies the few changes that make friction grasps hold (see ``shared/PLATFORM.md``):

- gravity compensation on every robot body (otherwise the hand sags ~1 cm),
- elliptic friction cones with ``impratio=10`` (set in ``assets/scene.xml``),
- finger collision geoms with ``condim=3`` (the stock 6 adds torsional friction that stops a
  grasped handle from pivoting between the fingers).

It also adds a ``grip`` site between the finger pads (same frame as ``end_effector``: z along
the approach direction, y along the finger travel), the point the experts steer.
"""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path
from string import Template

import mujoco
import numpy as np

ASSETS_DIR = Path(__file__).parent / "assets"

ARM_JOINTS = tuple(f"robot:panda0_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("robot:panda0_finger_joint1", "robot:panda0_finger_joint2")
FINGER_BODIES = ("panda0_leftfinger", "panda0_rightfinger")
EE_SITE = "end_effector"
GRIP_SITE = "grip"  # between the finger pads, 2.7 cm past the stock end_effector site
FINGER_MAX = 0.04  # metres of travel per finger (actuator ctrlrange 0..0.04)
CAMERAS = ("top", "front")


@cache
def franka_assets_dir() -> Path:
    """Return the ``franka_assets`` folder of the installed gymnasium-robotics package.

    Uses ``importlib.util.find_spec`` so that gymnasium-robotics itself is not imported
    (importing it registers every one of its environments, which is slow).
    """
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(
            "gymnasium-robotics is required for the Panda model: pip install gymnasium-robotics==1.4.2"
        )
    root = Path(next(iter(spec.submodule_search_locations)))
    folder = root / "envs" / "assets" / "kitchen_franka" / "franka_assets"
    if not (folder / "chain.xml").is_file():
        raise FileNotFoundError(f"the Panda model was not found at {folder}; reinstall gymnasium-robotics==1.4.2")
    return folder


def scene_xml(objects_xml: str) -> str:
    """Return the full MJCF text of the scene with ``objects_xml`` inside ``<worldbody>``."""
    template = Template((ASSETS_DIR / "scene.xml").read_text())
    return template.substitute(franka=str(franka_assets_dir()), objects=objects_xml)


def build_model(objects_xml: str) -> mujoco.MjModel:
    """Compile the scene with a task's objects into an ``MjModel``."""
    spec = mujoco.MjSpec.from_string(scene_xml(objects_xml))
    for body in spec.bodies:
        if body.name.startswith("panda0_"):
            body.gravcomp = 1.0
    for name in FINGER_BODIES:
        for geom in spec.body(name).geoms:
            if geom.contype:
                geom.condim = 3
    half_turn = -np.pi / 8  # the hand is turned -45 deg about the flange axis
    spec.body("panda0_link7").add_site(
        name=GRIP_SITE, pos=[0, 0, 0.237], quat=[np.cos(half_turn), 0, 0, np.sin(half_turn)]
    )
    return spec.compile()
