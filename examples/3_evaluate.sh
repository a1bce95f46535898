#!/usr/bin/env bash
# Evaluate a QIL checkpoint with LeRobot's own lerobot-eval, in both latent modes of the same checkpoint.
set -euo pipefail
CKPT=${CKPT:-outputs/train/qil_stack_cubes/checkpoints/last/pretrained_model}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1
for source in recent_actions prior; do
    lerobot-eval --policy.path="$CKPT" --policy.latent_source=$source --policy.device=cpu \
        --env.type=panda --env.task=StackCubes-v0 \
        --eval.n_episodes=50 --eval.batch_size=4 --seed=100000 \
        --output_dir=outputs/eval/qil_stack_cubes_$source
    python -c "import json,sys; print('$source', json.load(open(sys.argv[1]))['overall'])" \
        outputs/eval/qil_stack_cubes_$source/eval_info.json
done
