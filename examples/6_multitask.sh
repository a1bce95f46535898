#!/usr/bin/env bash
# One QIL policy for all three tasks: the task string rides along as a learned style embedding
# (--policy.style=task). The three datasets share features (joint state + two cameras), so LeRobot's
# own lerobot-edit-dataset merges them into one.
set -euo pipefail
export MUJOCO_GL=egl HF_HUB_OFFLINE=1
OUT=${OUT:-outputs/multitask}
roots=()
for task in BoxLid-v0 StackCubes-v0 RingInsertion-v0; do
    name=panda_$(echo "$task" | tr '[:upper:]' '[:lower:]' | tr -d '-')
    lerobot-panda-record --task "$task" --episodes 30 --repo-id "local/$name" --root "$OUT/$name" \
        --obs-type pixels_agent_pos --width 64 --height 64
    roots+=("\"$OUT/$name\"")
done
ids='["local/panda_boxlidv0", "local/panda_stackcubesv0", "local/panda_ringinsertionv0"]'
if [ ! -d "$OUT/panda_all" ]; then
    lerobot-edit-dataset --new_repo_id local/panda_all --new_root "$OUT/panda_all" \
        --operation.type merge --operation.repo_ids "$ids" --operation.roots "[$(IFS=,; echo "${roots[*]}")]"
fi
lerobot-train --policy.type=qil --policy.style=task --policy.device=cpu --policy.push_to_hub=false \
    --policy.dim_model=256 --policy.dim_feedforward=1024 --policy.chunk_size=20 --policy.n_action_steps=10 \
    --policy.optimizer_lr=1e-4 \
    --dataset.repo_id=local/panda_all --dataset.root="$OUT/panda_all" \
    --steps=20000 --batch_size=16 --num_workers=0 --save_freq=5000 --env_eval_freq=0 \
    --output_dir="$OUT/train" --wandb.enable=false
# Each task is evaluated with the same checkpoint; lerobot-eval passes the env's task description,
# which is the dataset's task string, to the policy.
for task in BoxLid-v0 StackCubes-v0 RingInsertion-v0; do
    lerobot-eval --policy.path="$OUT/train/checkpoints/last/pretrained_model" --policy.device=cpu \
        --env.type=panda --env.task="$task" --env.observation_width=64 --env.observation_height=64 \
        --eval.n_episodes=20 --eval.batch_size=2 --seed=100000 --output_dir="$OUT/eval_$task"
done
