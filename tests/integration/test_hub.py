"""`--policy.push_to_hub=true` goes through LeRobot's own push code. There is no network here, so HfApi is
replaced by a recorder of what would be uploaded, and the uploaded layout is loaded back."""

import shutil
from pathlib import Path

import pytest
import torch
from huggingface_hub import ModelCard
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.processor import PolicyProcessorPipeline

from lerobot_policy_qil import QILPolicy


class RecordingHfApi:
    """Stands in for huggingface_hub.HfApi: keeps a copy of every folder 'uploaded' to each repo."""

    uploads: dict[str, Path] = {}
    store: Path

    def __init__(self, *args, **kwargs):
        pass

    def create_repo(self, repo_id, **kwargs):
        return type("RepoUrl", (), {"repo_id": repo_id})()

    def upload_folder(self, repo_id, folder_path, allow_patterns=None, **kwargs):
        target = self.store / repo_id
        for path in Path(folder_path).rglob("*"):
            if path.is_file() and (allow_patterns is None or any(path.match(p) for p in allow_patterns)):
                (target / path.relative_to(folder_path)).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(path, target / path.relative_to(folder_path))
        self.uploads[repo_id] = target
        return type("CommitInfo", (), {"repo_url": type("U", (), {"url": f"https://hub/{repo_id}"})()})()


@pytest.mark.slow
def test_push_to_hub_uploads_what_from_pretrained_reads(trained_checkpoint, tiny_dataset, tmp_path, monkeypatch):
    import lerobot.policies.pretrained as pretrained_module
    import lerobot.utils.hub as hub_module

    RecordingHfApi.store = tmp_path / "hub"
    monkeypatch.setattr(pretrained_module, "HfApi", RecordingHfApi)
    monkeypatch.setattr(hub_module, "HfApi", RecordingHfApi)
    monkeypatch.setattr(ModelCard, "validate", lambda self, **kwargs: None)  # an HTTP call to the Hub

    policy = QILPolicy.from_pretrained(trained_checkpoint)
    policy.config.repo_id = "user/qil_tiny"
    cfg = TrainPipelineConfig.from_pretrained(trained_checkpoint)
    meta = LeRobotDatasetMetadata("local/qil_tiny", root=tiny_dataset)
    # The same three calls lerobot-train makes at the end of a run with --policy.push_to_hub=true.
    policy.push_model_to_hub(cfg, dataset_meta=meta)
    PolicyProcessorPipeline.from_pretrained(trained_checkpoint, "policy_preprocessor.json").push_to_hub("user/qil_tiny")
    PolicyProcessorPipeline.from_pretrained(trained_checkpoint, "policy_postprocessor.json").push_to_hub(
        "user/qil_tiny"
    )

    uploaded = RecordingHfApi.uploads["user/qil_tiny"]
    names = {p.name for p in uploaded.iterdir()}
    assert {"model.safetensors", "config.json", "train_config.json", "README.md"} <= names
    assert {"policy_preprocessor.json", "policy_postprocessor.json"} <= names
    card = (uploaded / "README.md").read_text()
    assert "qil" in card and "local/qil_tiny" in card

    reloaded = QILPolicy.from_pretrained(uploaded)
    for key, value in policy.state_dict().items():
        torch.testing.assert_close(reloaded.state_dict()[key], value, msg=key)
    pre = PolicyProcessorPipeline.from_pretrained(uploaded, "policy_preprocessor.json")
    assert any("normalizer" in type(step).__name__.lower() for step in pre.steps)
