"""Contact sheet of a scripted expert episode: a PNG grid of frames from every camera.

    lerobot-panda-visualize --task BoxLid-v0 --seed 0 --out box_lid.png

Each row is one moment of the episode (evenly spaced, last row = final frame), each column a
camera; the row label gives the control step and the expert's phase.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from lerobot_env_panda.experts import make_expert
from lerobot_env_panda.panda_env import PandaEnv
from lerobot_env_panda.tasks import TASKS

logger = logging.getLogger(__name__)


def expert_frames(
    task: str, seed: int, size: int, max_steps: int = 300
) -> tuple[list[tuple[int, str, np.ndarray]], bool]:
    """Roll the expert out; return (step, phase, cameras side by side) per step and success."""
    env = PandaEnv(task, obs_type="pixels_agent_pos", observation_width=size, observation_height=size)
    try:
        obs, info = env.reset(seed=seed)
        expert = make_expert(env)
        frames = [(0, "start", env.render())]
        for step in range(1, max_steps + 1):
            obs, _, terminated, _, info = env.step(expert(obs))
            frames.append((step, expert.phase, env.render()))
            if terminated:
                break
        return frames, bool(info["is_success"])
    finally:
        env.close()


def contact_sheet(frames: list[tuple[int, str, np.ndarray]], rows: int, title: str) -> Image.Image:
    """Tile ``rows`` evenly spaced frames (always including the first and last) in a column."""
    picks = np.unique(np.linspace(0, len(frames) - 1, rows).round().astype(int))
    height, width, _ = frames[0][2].shape
    label_h = 16
    sheet = Image.new("RGB", (width, label_h + len(picks) * (height + label_h)), "white")
    draw = ImageDraw.Draw(sheet)
    draw.text((4, 2), title, fill="black")
    for row, index in enumerate(picks):
        step, phase, image = frames[index]
        top = label_h + row * (height + label_h)
        draw.text((4, top + 2), f"step {step}: {phase}", fill="black")
        sheet.paste(Image.fromarray(image), (0, top + label_h))
    return sheet


def write_contact_sheet(task: str, out: Path, seed: int = 0, size: int = 192, rows: int = 5) -> bool:
    """Write the contact sheet of one expert episode to ``out``; return whether it succeeded."""
    frames, success = expert_frames(task, seed, size)
    title = f"{task} seed {seed}: {'success' if success else 'FAILED'} in {frames[-1][0]} steps"
    out.parent.mkdir(parents=True, exist_ok=True)
    contact_sheet(frames, rows, title).save(out)
    logger.info("wrote %s (%s)", out, title)
    return success


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", required=True, choices=sorted(TASKS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True, help="PNG file to write")
    parser.add_argument("--size", type=int, default=192, help="camera image size (pixels)")
    parser.add_argument("--rows", type=int, default=5, help="number of moments shown")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    write_contact_sheet(args.task, args.out, args.seed, args.size, args.rows)


if __name__ == "__main__":
    main()
