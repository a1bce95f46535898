#!/usr/bin/env bash
# Train QIL with LeRobot's own trainer. `--env.type=panda` makes lerobot-train evaluate in the simulator
# every `--env_eval_freq` steps. Full-size QIL is ACT's default sizes: drop the --policy.dim_model ...
# overrides (and use a GPU: --policy.device=cuda).
set -euo pipefail
ROOT=${ROOT:-outputs/datasets/panda_stack_cubes}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1
lerobot-train \
    --policy.type=qil --policy.quantizer=vq --policy.codebook_size=32 --policy.latent_source=recent_actions \
    --policy.dim_model=256 --policy.dim_feedforward=1024 --policy.chunk_size=20 --policy.n_action_steps=10 \
    --policy.optimizer_lr=1e-4 --policy.device=cpu --policy.push_to_hub=false \
    --dataset.repo_id=local/panda_stack_cubes --dataset.root="$ROOT" \
    --env.type=panda --env.task=StackCubes-v0 --env_eval_freq=2000 --eval.n_episodes=10 --eval.batch_size=1 \
    --steps=10000 --batch_size=16 --num_workers=0 --save_freq=2000 \
    --output_dir=outputs/train/qil_stack_cubes --wandb.enable=false
# Interrupted? Resume from the last checkpoint:
#   lerobot-train --resume=true --config_path=outputs/train/qil_stack_cubes/checkpoints/last/pretrained_model/train_config.json
# Several GPUs (or CPU processes) with LeRobot's Accelerate path:
#   accelerate launch --num_processes 2 $(which lerobot-train) --policy.type=qil ...
