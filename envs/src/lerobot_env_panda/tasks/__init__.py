"""The suite's tasks, by gym id suffix (``lerobot_env_panda/<name>``)."""

from __future__ import annotations

from lerobot_env_panda.tasks.base import Task
from lerobot_env_panda.tasks.box_lid import BoxLid
from lerobot_env_panda.tasks.ring_insertion import RingInsertion
from lerobot_env_panda.tasks.stack_cubes import StackCubes

TASKS: dict[str, type[Task]] = {cls.name: cls for cls in (BoxLid, StackCubes, RingInsertion)}


def make_task(name: str) -> Task:
    """Instantiate the task called ``name`` (e.g. ``"StackCubes-v0"``)."""
    if name not in TASKS:
        raise ValueError(f"`task` {name!r} is unknown; choose one of {sorted(TASKS)}")
    return TASKS[name]()


__all__ = ["TASKS", "Task", "make_task"]
