"""`weight_average_decay`: an EMA of the weights, deployed in eval mode, trained from the raw weights."""

import pytest
import torch

from lerobot_policy_qil import QILConfig, QILPolicy
from lerobot_policy_qil.weight_average import WeightAverage
from tests.conftest import random_batch, tiny_config


def trained_policy(decay: float, steps: int = 5) -> tuple[QILPolicy, torch.optim.Optimizer]:
    torch.manual_seed(0)
    policy = QILPolicy(tiny_config(with_image=False, weight_average_decay=decay))
    policy.train()
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-2)
    for step in range(steps):
        loss, _ = policy.forward(random_batch(policy.config, seed=step))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        policy.update()
    return policy, optimizer


def test_average_follows_the_ramped_decay():
    weight = torch.nn.Parameter(torch.zeros(3))
    average = WeightAverage({"w": weight}, decay=0.5)
    expected = torch.zeros(3)
    for t, value in enumerate([1.0, 2.0, 3.0, 4.0]):
        weight.data.fill_(value)
        average.update({"w": weight})
        decay = min(0.5, (1 + t) / (10 + t))  # 0.1, 0.18, 0.25, 0.31: the ramp, below 0.5 throughout
        expected = decay * expected + (1 - decay) * value
    torch.testing.assert_close(average.averages()[0], expected)
    assert average.steps.item() == 4


def test_eval_deploys_the_average_and_train_restores_the_trained_weights():
    policy, optimizer = trained_policy(decay=0.9)
    trained = {k: v.detach().clone() for k, v in policy.named_parameters()}
    average = policy.weight_average
    averaged = {k: v.clone() for k, v in zip(average.names, average.averages(), strict=True)}
    head = "model.action_head.weight"
    assert not torch.equal(trained[head], averaged[head])

    policy.eval()
    torch.testing.assert_close(dict(policy.named_parameters())[head].detach(), averaged[head], rtol=0, atol=0)
    policy.train()
    for name, p in policy.named_parameters():
        torch.testing.assert_close(p.detach(), trained[name], rtol=0, atol=0, msg=name)
    # the optimizer still holds the parameters it steps (swapped by value, not by object)
    assert {id(p) for g in optimizer.param_groups for p in g["params"]} == {id(p) for p in policy.parameters()}


def test_the_average_changes_what_the_policy_predicts():
    policy, _ = trained_policy(decay=0.9)
    batch = random_batch(policy.config, seed=99)
    policy.eval()
    with_average = policy.predict_action_chunk(batch)
    policy.weight_average.place(dict(policy.named_parameters()), averaged=False)  # raw weights, still in eval
    assert not torch.allclose(with_average, policy.predict_action_chunk(batch))


@pytest.mark.parametrize("saved_in", ["train", "eval"])
def test_a_checkpoint_saved_in_either_mode_deploys_the_average_and_trains_on_from_the_raw(tmp_path, saved_in):
    policy, _ = trained_policy(decay=0.9)
    trained = policy.model.action_head.weight.detach().clone()
    policy.eval()
    averaged = policy.model.action_head.weight.detach().clone()
    assert not torch.equal(trained, averaged)
    policy.train(saved_in == "train")
    policy.save_pretrained(tmp_path)

    loaded = QILPolicy.from_pretrained(tmp_path)
    assert not loaded.training
    torch.testing.assert_close(loaded.model.action_head.weight.detach(), averaged, rtol=0, atol=0)
    loaded.train()
    torch.testing.assert_close(loaded.model.action_head.weight.detach(), trained, rtol=0, atol=0)
    assert loaded.weight_average.steps.item() == 5


def test_updating_while_the_average_is_deployed_is_refused():
    policy, _ = trained_policy(decay=0.9, steps=1)
    policy.eval()
    with pytest.raises(RuntimeError, match="call train"):
        policy.update()


def test_off_by_default_and_then_absent_from_the_checkpoint():
    policy = QILPolicy(tiny_config(with_image=False))
    assert policy.weight_average is None
    assert not any(k.startswith("weight_average") for k in policy.state_dict())
    policy.update()  # a no-op lerobot-train may call


@pytest.mark.parametrize("decay", [1.0, -0.1])
def test_impossible_decay_is_refused(decay):
    with pytest.raises(ValueError, match="weight_average_decay"):
        QILConfig(weight_average_decay=decay)
