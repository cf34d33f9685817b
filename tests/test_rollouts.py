"""``fwcli train --rollouts workers``: each env process collects with its own copy of the policy.
One worker is the lockstep path exactly, given its random stream; several split the batch and
the episode budget between them; the same seed gives the same run."""

from __future__ import annotations

import functools

import numpy as np
import pandas as pd
import pytest
import torch

from fwcli.learning.rollouts import Lockstep, RolloutWorkers
from fwcli.methods.ipo import ActorCritic, IPOConfig
from tests.test_ipo import PooledDepth, easy_world


def easy_env(mission_toml: str, broken: bool = False):
    """The easy world's env, built from its file inside the worker (a scene does not pickle)."""
    from fwcli.env import MultiWorldEnv
    from fwcli.world.camera import CameraConfig
    from fwcli.world.mission import load_mission

    mission, scene = load_mission(mission_toml)
    env = MultiWorldEnv([(scene, mission)], camera=CameraConfig(16, 16, 90.0, 200.0), encoder=PooledDepth())
    if broken:
        def step(action):
            raise ValueError("this env breaks on its first step")
        env.step = step
    return env


@pytest.fixture
def world(tmp_path) -> str:
    easy_world(tmp_path)
    return str(next(tmp_path.glob("*mission*.toml")))


def test_one_worker_collects_what_the_lockstep_path_does_from_its_random_stream(world):
    import gymnasium as gym

    torch.manual_seed(0)
    model = ActorCritic(PooledDepth.latent_dim + 2, 8, 32)
    config = IPOConfig(batch_steps=120, seed=3, hidden=32)
    workers = RolloutWorkers([functools.partial(easy_env, world)])
    try:
        workers.start(seed=7, first_episode=40, labels=False)
        got = [workers.collect(model, config, episodes_left=50) for _ in range(2)]
    finally:
        workers.close()
    lockstep = Lockstep(gym.vector.SyncVectorEnv([functools.partial(easy_env, world)],
                                                 autoreset_mode=gym.vector.AutoresetMode.SAME_STEP))
    lockstep.start(seed=7, first_episode=40, labels=False)
    torch.manual_seed(int(np.random.SeedSequence([7, 0]).generate_state(1)[0]))  # worker 0's stream
    want = [lockstep.collect(model, config, episodes_left=50) for _ in range(2)]
    for (batch, succeeded), (ref, ref_succeeded) in zip(got, want, strict=True):
        assert len(batch.actions) == 120 and batch.episodes == ref.episodes > 0
        for field in ("states", "actions", "logp_old", "advantages", "returns", "episode"):
            assert torch.equal(getattr(batch, field), getattr(ref, field)), field
        assert batch.mean_return == ref.mean_return and torch.equal(succeeded, ref_succeeded)
    assert got[0][0].episode[0] == 40  # the episodes numbered on from where the run is


def test_workers_split_the_batch_and_the_budget_and_a_seed_gives_one_run(world, tmp_path):
    """Two workers: half the batch's steps each, each its own episode ids; the budget of 9
    episodes split 5 / 4, so the run ends on 9 exactly (in lockstep two envs may end an episode on
    the same step and overshoot); the same seed twice, the same log."""
    from fwcli.learning import trainer

    config = IPOConfig(batch_steps=200, minibatch=50, epochs=2, episodes=9, seed=0, hidden=32)
    env_fns = [functools.partial(easy_env, world)] * 2
    for out in ("a", "b"):
        trainer.train(config, tmp_path / out, env_fns=env_fns, rollouts="workers")
    a, b = (pd.read_csv(tmp_path / out / "log.csv").drop(columns="wall_s") for out in ("a", "b"))
    pd.testing.assert_frame_equal(a, b)
    assert a["episodes"].iloc[-1] == 9 and (a["steps"].diff().dropna() <= 200).all()

    # Resumed with a larger budget: the same log goes on, to the new budget exactly.
    trainer.train(IPOConfig(**{**config.to_dict(), "episodes": 15}), tmp_path / "a", env_fns=env_fns,
                  rollouts="workers")
    resumed = pd.read_csv(tmp_path / "a" / "log.csv")
    assert resumed["update"].tolist() == list(range(1, len(resumed) + 1)) and len(resumed) > len(a)
    assert resumed["episodes"].iloc[-1] == 15 and resumed["steps"].is_monotonic_increasing

    workers = RolloutWorkers(env_fns)
    try:
        workers.set_attr("worlds_drawn", [5, 9])  # what a resumed run's envs are told
        assert workers.get_attr("worlds_drawn") == [5, 9]
        workers.start(seed=1, first_episode=0, labels=False)
        batch, _ = workers.collect(ActorCritic(PooledDepth.latent_dim + 2, 8, 32), config, episodes_left=100)
    finally:
        workers.close()
    assert len(batch.actions) == 200
    first, second = batch.episode[:100], batch.episode[100:]  # worker 0's steps, then worker 1's
    assert first.max() < 10**7 <= second.min()


def test_a_worker_whose_env_fails_says_so_and_the_others_close(world):
    workers = RolloutWorkers([functools.partial(easy_env, world), functools.partial(easy_env, world, broken=True)])
    try:
        workers.start(seed=0, first_episode=0, labels=False)
        with pytest.raises(ValueError, match="breaks on its first step"):
            workers.collect(ActorCritic(PooledDepth.latent_dim + 2, 8, 32), IPOConfig(batch_steps=20), 10)
        with pytest.raises(AttributeError):
            workers.get_attr("no_such_attribute")
        assert workers.get_attr("memory") == [False, False]  # still serving
    finally:
        workers.close()
    assert not any(p.is_alive() for p in workers._procs)


def test_the_cli_refuses_workers_where_they_do_not_collect(cli, tmp_path):
    for args, says in ((("--method", "dagger", "--rollouts", "workers"), "ipo's and ppo's"),
                       (("--method", "ipo", "--rollouts", "workers", "--backend", "ray"), "not --backend ray"),
                       (("--method", "ipo", "--rollouts", "each"), "--rollouts must be one of lockstep, workers")):
        r = cli("train", *args, "--episodes", "1", "--out", str(tmp_path / "run"))
        assert r.code == 2 and says in r.err and len(r.err.strip().splitlines()) == 1, r.err


def test_workers_carry_each_states_own_expert_label():
    """Imitation 'expert' in workers: every state of the joined batch with the expert's action for it."""
    from tests.test_finetune import Corridor

    workers = RolloutWorkers([Corridor, Corridor])
    try:
        workers.start(seed=0, first_episode=0, labels=True)
        batch, succeeded = workers.collect(ActorCritic(1, 8, 8), IPOConfig(batch_steps=200, hidden=8), 1000)
    finally:
        workers.close()
    assert len(batch.actions) == 200 and len(succeeded) == 200
    assert np.array_equal(batch.imitate_actions.numpy(), Corridor.expert(batch.states.numpy()))
    assert batch.successes > 0 and len(set(batch.episode[succeeded].tolist())) == batch.successes
