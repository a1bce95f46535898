"""Checks on a checkpoint directory before LeRobot loads it, so a bad file gives an error that names it
instead of a stack trace from deep inside torch or safetensors."""

import json
from pathlib import Path

from safetensors import SafetensorError, safe_open

CONFIG_FILE = "config.json"
MODEL_FILE = "model.safetensors"


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"`{path}` is not readable JSON ({e}); the checkpoint is corrupted.") from e


def _check_safetensors(path: Path) -> None:
    try:
        with safe_open(str(path), framework="pt") as f:
            for key in f.keys():
                f.get_slice(key)
    except (OSError, SafetensorError, ValueError) as e:
        raise ValueError(f"`{path}` is corrupted or truncated ({e}); re-save or re-download the checkpoint.") from e


def check_checkpoint(directory: Path) -> None:
    """Raise FileNotFoundError / ValueError naming the first missing or unreadable file of a QIL checkpoint."""
    if not (directory / CONFIG_FILE).is_file():
        raise FileNotFoundError(f"`{directory / CONFIG_FILE}` is missing: `{directory}` is not a policy checkpoint.")
    policy_type = _read_json(directory / CONFIG_FILE).get("type")
    if policy_type != "qil":
        raise ValueError(
            f"`{directory / CONFIG_FILE}` holds a {policy_type!r} policy, not 'qil'; load it with "
            f"`--policy.type={policy_type}` / `make_policy`, not `QILPolicy`."
        )
    if not (directory / MODEL_FILE).is_file():
        raise FileNotFoundError(f"`{directory / MODEL_FILE}` is missing: the checkpoint has a config but no weights.")
    _check_safetensors(directory / MODEL_FILE)
    for processor in sorted(directory.glob("policy_*processor.json")):
        for step in _read_json(processor).get("steps", []):
            state_file = step.get("state_file")
            if state_file and not (directory / state_file).is_file():
                raise FileNotFoundError(f"`{directory / state_file}` (named by `{processor.name}`) is missing.")
            if state_file:
                _check_safetensors(directory / state_file)


def check_features_match(directory: Path, config) -> None:
    """The features `config` was built with (from a dataset or env) must have the checkpoint's shapes."""
    saved = _read_json(directory / CONFIG_FILE)
    wanted = {**config.input_features, **config.output_features}
    for key, feature in {**saved.get("input_features", {}), **saved.get("output_features", {})}.items():
        if key in wanted and tuple(wanted[key].shape) != tuple(feature["shape"]):
            raise ValueError(
                f"`{key}` has shape {tuple(wanted[key].shape)} here but {tuple(feature['shape'])} in the checkpoint "
                f"`{directory}`: the dataset or env does not match the one the policy was trained on."
            )


def check_state_dict_keys(missing: list[str], unexpected: list[str], model_file: str) -> None:
    """A QIL checkpoint must fill every weight: a silently missing key would leave random weights."""
    if missing or unexpected:
        raise ValueError(
            f"`{model_file}` does not match this QIL architecture: missing {missing[:5]}"
            f"{'...' if len(missing) > 5 else ''}, unexpected {unexpected[:5]}{'...' if len(unexpected) > 5 else ''}. "
            "Was it saved with other sizes or another policy type?"
        )
