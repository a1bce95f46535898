#!/usr/bin/env bash
# Push a trained checkpoint to the Hugging Face Hub through LeRobot's own upload code. Needs a token
# (`huggingface-cli login` or HF_TOKEN); without one it stops here with a message.
set -euo pipefail
REPO_ID=${REPO_ID:?set REPO_ID=your-user/qil_stack_cubes}
python - "$REPO_ID" <<'PY'
import sys
from huggingface_hub import get_token
if not get_token():
    sys.exit("No Hugging Face token: run `huggingface-cli login` or set HF_TOKEN first.")
PY
# Either push at the end of training ...
#   lerobot-train --policy.type=qil ... --policy.push_to_hub=true --policy.repo_id="$REPO_ID"
# ... or push an existing checkpoint (weights, config, processors, model card):
python - "$REPO_ID" outputs/train/qil_stack_cubes/checkpoints/last/pretrained_model <<'PY'
import sys
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.processor import PolicyProcessorPipeline
from lerobot_policy_qil import QILPolicy

repo_id, ckpt = sys.argv[1], sys.argv[2]
policy = QILPolicy.from_pretrained(ckpt)
policy.config.repo_id = repo_id
cfg = TrainPipelineConfig.from_pretrained(ckpt)
meta = LeRobotDatasetMetadata(cfg.dataset.repo_id, root=cfg.dataset.root)
policy.push_model_to_hub(cfg, dataset_meta=meta)
for name in ("policy_preprocessor.json", "policy_postprocessor.json"):
    PolicyProcessorPipeline.from_pretrained(ckpt, name).push_to_hub(repo_id)
print(f"pushed to https://huggingface.co/{repo_id}")
PY
