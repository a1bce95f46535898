#!/usr/bin/env bash
# Record 30 expert demonstrations of StackCubes-v0 as a LeRobotDataset (videos of the `top` and `front`
# cameras + 8-d joint state). Interrupt it any time: rerunning the same command resumes.
set -euo pipefail
ROOT=${ROOT:-outputs/datasets/panda_stack_cubes}
export MUJOCO_GL=egl
lerobot-panda-record --task StackCubes-v0 --episodes 30 \
    --repo-id local/panda_stack_cubes --root "$ROOT" --seed 0 --obs-type pixels_agent_pos
# A state-only dataset (object poses instead of images) is much faster to train on a CPU; with
# --object-offsets it also holds the red cube's offsets from the gripper and from its goal, which lifted
# both QIL and ACT (train and evaluate it with --env.obs_type=state --env.object_offsets=true):
#   lerobot-panda-record --task StackCubes-v0 --episodes 30 --repo-id local/panda_stack_state \
#       --root outputs/datasets/panda_stack_state --obs-type state --object-offsets
# ...and 4 copies of each of those demos moved to new layouts of the two cubes (150 episodes, what `make demo`
# trains on; state datasets of StackCubes or RingInsertion only):
#   lerobot-panda-move-demos --demos outputs/datasets/panda_stack_state --out outputs/datasets/panda_stack_moved4
# See an expert episode as a contact sheet:  python -m lerobot_env_panda.visualize --help
