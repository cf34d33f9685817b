"""IPO from a student: the imitation term (its gradient by hand), the success buffer, the labels
the trainer carries, and the init path with the critic's warm-up."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from fwcli.learning.rollouts import collect
from fwcli.learning.trainer import SuccessBuffer, train
from fwcli.methods.ipo import ActorCritic, Batch, IPOConfig, imitation_loss, imitation_weight, loss_terms
from fwcli.perception.weights import load_weights, save_weights
from tests.test_dagger import Corridor


def test_the_imitation_gradient_is_softmax_minus_one_hot_over_n():
    # Logits [ln 2, 0, ..., 0]: softmax [2/9, 1/9 x 7]. Two rows, actions 0 and 3.
    logits = torch.zeros(2, 8)
    logits[:, 0] = math.log(2.0)
    logits.requires_grad_(True)
    loss = imitation_loss(logits, torch.tensor([0, 3]))
    loss.backward()
    expected = torch.full((2, 8), 1 / 9)
    expected[:, 0] = 2 / 9
    expected[0, 0] -= 1.0
    expected[1, 3] -= 1.0
    assert torch.allclose(logits.grad, expected / 2, atol=1e-6)
    # The loss itself: the mean of -ln(2/9) and -ln(1/9).
    assert loss.item() == pytest.approx(0.5 * (math.log(9 / 2) + math.log(9)), rel=1e-6)


def _batch(n: int = 16, seed: int = 0) -> Batch:
    g = torch.Generator().manual_seed(seed)
    return Batch(states=torch.randn(n, 3, generator=g), actions=torch.randint(8, (n,), generator=g),
                 logp_old=torch.full((n,), -math.log(8)), advantages=torch.randn(n, generator=g),
                 returns=torch.randn(n, generator=g), episode=torch.zeros(n, dtype=torch.long), successes=1,
                 episodes=1, mean_return=0.0, imitate_states=torch.randn(n, 3, generator=g),
                 imitate_actions=torch.randint(8, (n,), generator=g))


def test_the_loss_adds_lambda_times_the_imitation_cross_entropy():
    torch.manual_seed(0)
    model, batch = ActorCritic(3, 8, 16), _batch()
    idx, ones = torch.arange(16), torch.ones(16)
    config = IPOConfig(imitation="expert", imitation_weight=0.5)
    plain, _ = loss_terms(model, batch, idx, ones, config, 0.01)
    with_term, stats = loss_terms(model, batch, idx, ones, config, 0.01, 0.5, idx)
    ce = imitation_loss(model.pi(batch.imitate_states), batch.imitate_actions).item()
    assert with_term.item() - plain.item() == pytest.approx(0.5 * ce, rel=1e-5)
    assert stats["imitation"] == pytest.approx(ce, rel=1e-6)
    assert imitation_weight(config, 0) == 0.5 and imitation_weight(config, 2) == pytest.approx(0.5 * 0.97**2)
    assert imitation_weight(IPOConfig(), 0) == 0.0


def test_the_success_buffer_keeps_the_newest():
    buf = SuccessBuffer(5)
    buf.add(torch.arange(4.0)[:, None], torch.arange(4))
    buf.add(torch.arange(4.0, 7.0)[:, None], torch.arange(4, 7))
    buf.add(torch.zeros(0, 1), torch.zeros(0, dtype=torch.long))
    assert buf.actions.tolist() == [2, 3, 4, 5, 6] and buf.states[:, 0].tolist() == [2, 3, 4, 5, 6]


def test_collect_carries_each_states_own_expert_label_and_marks_successful_episodes():
    import gymnasium as gym

    envs = gym.vector.SyncVectorEnv([Corridor, Corridor], autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    obs, info = envs.reset(seed=0)
    config = IPOConfig(batch_steps=200, hidden=8)
    model = ActorCritic(1, 8, 8)
    batch, *_, labels, succeeded = collect(envs, model, obs, config, np.array([0, 10**7]), 1, np.zeros(2), None,
                                           np.asarray(info["expert_action"]))
    assert np.array_equal(batch.imitate_actions.numpy(), Corridor.expert(batch.states.numpy()))
    assert labels.shape == (2,) and succeeded.dtype == torch.bool and len(succeeded) == len(batch.actions)
    # The steps marked successful are those of exactly the episodes that reached their goal (every
    # episode here starts inside the batch).
    assert batch.successes > 0
    assert len(set(batch.episode[succeeded].tolist())) == batch.successes


def test_init_starts_from_the_student_and_the_warm_up_moves_only_the_critic(tmp_path):
    torch.manual_seed(3)
    student = ActorCritic(1, 8, 16)
    save_weights(student, tmp_path / "student", {"config": {"state_dim": 1, "n_actions": 8, "hidden": 16}})
    config = IPOConfig(batch_steps=128, minibatch=32, epochs=2, episodes=30, seed=0, hidden=64,
                       critic_warmup_updates=100)
    final = train(config, tmp_path / "run", [Corridor], init=tmp_path / "student")
    tuned = ActorCritic(1, 8, 16)  # the student's width, not the config's
    manifest = load_weights(tuned, final.with_suffix(""))
    for a, b in zip(student.pi.parameters(), tuned.pi.parameters(), strict=True):
        assert torch.equal(a, b)
    assert any(not torch.equal(a, b) for a, b in zip(student.v.parameters(), tuned.v.parameters(), strict=True))
    assert manifest["init"]["weights"] == str(tmp_path / "student")


def test_bad_fine_tuning_options_are_one_line_errors(cli, tmp_path):
    from fwcli.perception.encoder import DepthEncoder, EncoderConfig
    from fwcli.perception.weights import save_weights

    other = tmp_path / "encoder-other"
    save_weights(DepthEncoder(), other, {"config": EncoderConfig().to_dict()})
    for args, says in ((("--method", "dagger", "--init", "dagger"), "--init and --imitation apply"),
                       (("--method", "dagger", "--encoder", "nonesuch"), "no encoder 'nonesuch'"),
                       (("--method", "ipo", "--init", "dagger", "--encoder", str(other)), "reads another encoder"),
                       (("--method", "ipo", "--imitation", "teacher"), "--imitation must be one of"),
                       (("--method", "ipo", "--init", str(tmp_path / "nothing")), "neither a shipped policy"),
                       (("--method", "ipo", "--memory"), "--label-temperature and --label-aim apply to"),
                       (("--method", "ppo", "--geometry"), "--label-temperature and --label-aim apply to"),
                       (("--method", "ppo", "--label-temperature", "2"), "apply to --method dagger only"),
                       (("--method", "ppo", "--label-aim", "10"), "apply to --method dagger only"),
                       (("--method", "dagger", "--label-aim-cap", "3"), "give --label-aim too"),
                       (("--method", "dagger", "--label-aim-ties", "1"), "give --label-aim too"),
                       (("--method", "dagger", "--teacher", "dagger", "--label-aim", "10"),
                        "a --teacher's choice is the label itself"),
                       (("--method", "ipo", "--teacher", "dagger"), "--teacher applies to --method dagger only"),
                       (("--method", "ppo", "--int8-consistency", "100"),
                        "--int8-consistency applies to --method dagger only"),
                       (("--method", "dagger", "--teacher", "dagger", "--label-temperature", "2"),
                        "a --teacher's choice is the label itself"),
                       (("--method", "dagger", "--teacher", "ipo", "--memory"), "reads a state without it"),
                       (("--method", "dagger", "--teacher", "ddpg"), "only our actor-critic students"),
                       (("--method", "dagger", "--teacher", str(tmp_path / "nothing")), "--teacher "),
                       (("--method", "dagger", "--teacher", "dagger", "--encoder", str(other)),
                        "--teacher dagger reads another encoder")):
        r = cli("train", *args, "--episodes", "1", "--out", str(tmp_path / "run"))
        assert r.code == 2, (args, r.err)
        assert says in r.err and len(r.err.strip().splitlines()) == 1, r.err
    assert not (tmp_path / "run").exists()
