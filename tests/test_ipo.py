"""IPO: GAE and sigma by hand, the entropy weight, the direction of an update, and learning."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch

from fwcli.methods.ipo import (
    ActorCritic,
    Batch,
    IPOConfig,
    entropy_weight,
    episode_sigma,
    gae,
    loss_terms,
    surrogate,
    update,
)


def test_gae_matches_a_hand_computation():
    r = np.array([1.0, 0.0, 2.0])
    v = np.array([0.5, 0.4, 0.3])
    v_next = np.array([0.4, 0.3, 0.9])
    g, lam = 0.9, 0.8
    # terminal at the end: no bootstrap there
    adv, ret = gae(r, v, v_next, np.array([False, False, True]), np.array([False, False, True]), g, lam)
    a2 = 2.0 - 0.3
    a1 = (0.0 + g * 0.3 - 0.4) + g * lam * a2
    a0 = (1.0 + g * 0.4 - 0.5) + g * lam * a1
    assert adv == pytest.approx([a0, a1, a2])
    assert ret == pytest.approx(adv + v)
    # a timeout instead: the last step bootstraps from V(s_T) = 0.9
    adv_t, _ = gae(r, v, v_next, np.array([False, False, False]), np.array([False, False, True]), g, lam)
    assert adv_t[2] == pytest.approx(2.0 + g * 0.9 - 0.3)
    # an episode boundary after step 0: step 0 does not see step 1's advantage
    adv_b, _ = gae(r, v, v_next, np.array([True, False, True]), np.array([True, False, True]), g, lam)
    assert adv_b[0] == pytest.approx(1.0 - 0.5)


def test_sigma_is_one_for_an_unchanged_policy_and_clipped_for_a_changed_one():
    episode = torch.tensor([7, 7, 7, 7, 9, 9])
    assert torch.allclose(episode_sigma(torch.zeros(6), episode, 2.0), torch.ones(6))
    log_rho = torch.full((6,), math.log(1.5))
    sigma = episode_sigma(log_rho, episode, 2.0)
    # products over the earlier steps: 1, 1.5, 2.25 -> clipped 2, ...; a new episode starts at 1
    assert sigma.tolist() == pytest.approx([1.0, 1.5, 2.0, 2.0, 1.0, 1.5])
    assert torch.all(episode_sigma(-log_rho, episode, 2.0) >= 0.5 - 1e-6)
    assert not episode_sigma(log_rho.requires_grad_(), episode, 2.0).requires_grad


def test_entropy_weight_follows_the_batch():
    c = IPOConfig(entropy_coef=0.1)
    assert entropy_weight(c, 3, 4, 0.0) == pytest.approx(0.075)
    assert entropy_weight(c, 0, 4, 50.0) == 0.0
    assert entropy_weight(IPOConfig(entropy_mode="return", return_scale=100.0), 0, 4, 50.0) == pytest.approx(0.05)
    assert entropy_weight(IPOConfig(entropy_mode="fixed", entropy_coef=0.01), 0, 4, 0.0) == 0.01


def test_train_options_pick_the_configuration(cli, tmp_path):
    from fwcli.learning.trainer import method_config

    assert method_config("ipo", 100, 1, None) == IPOConfig(episodes=100, seed=1)  # Table I
    scaled = method_config("ipo", 100, 1, 0.03)  # w2 scales the adaptive weight; IPO stays IPO
    assert (scaled.entropy_coef, scaled.entropy_mode, scaled.use_sigma) == (0.03, "success", True)
    for entropy, weight in ((None, 0.01), (0.001, 0.001)):
        ppo = method_config("ppo", 100, 1, entropy)
        assert (ppo.entropy_coef, ppo.entropy_mode, ppo.use_sigma) == (weight, "fixed", False)
    r = cli("train", "--method", "trpo", "--entropy", "0.1", "--out", str(tmp_path / "run"))
    assert r.code == 2 and "--entropy applies to --method ipo or ppo only" in r.err
    assert not (tmp_path / "run").exists()


def test_surrogate_reduces_to_ppo_with_sigma_one_and_clips():
    rho = torch.tensor([0.5, 1.0, 1.6])
    adv = torch.tensor([1.0, 1.0, 1.0])
    assert surrogate(rho, torch.ones(3), adv, 0.3).tolist() == pytest.approx([0.5, 1.0, 1.3])
    # sigma scales only the unclipped branch
    assert surrogate(rho, torch.full((3,), 2.0), adv, 0.3).tolist() == pytest.approx([0.7, 1.0, 1.3])


def fixed_batch(n: int = 512, seed: int = 0) -> tuple[ActorCritic, Batch]:
    torch.manual_seed(seed)
    model = ActorCritic(10, 8, 32)
    states = torch.randn(n, 10)
    with torch.no_grad():
        dist = model.dist(states)
        actions = dist.sample()
        logp = dist.log_prob(actions)
    adv = torch.where(actions == 0, 1.0, -0.2)
    return model, Batch(states, actions, logp, adv, torch.zeros(n), torch.arange(n) // 16, 2, 4, 10.0)


def test_one_update_moves_the_loss_and_the_policy_the_right_way():
    model, batch = fixed_batch()
    config = IPOConfig(lr=3e-3, epochs=2, minibatch=128)
    everything = torch.arange(len(batch.actions))
    ones = torch.ones(len(batch.actions))
    before, _ = loss_terms(model, batch, everything, ones, config, 0.05)
    p0_before = model.dist(batch.states).probs[:, 0].mean().item()
    update(model, torch.optim.Adam(model.parameters(), lr=config.lr), batch, config, torch.Generator().manual_seed(0))
    after, _ = loss_terms(model, batch, everything, ones, config, 0.05)
    assert float(after) < float(before)
    assert model.dist(batch.states).probs[:, 0].mean().item() > p0_before + 0.02


class PooledDepth:
    """A tiny fixed encoder for tests: the depth image average-pooled to 4 x 4, scaled."""

    latent_dim = 16

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        h, w = depth.shape
        d = np.nan_to_num(depth, nan=0.0)[: h // 4 * 4, : w // 4 * 4]
        return (d.reshape(4, h // 4, 4, w // 4).mean(axis=(1, 3)).ravel() / 200.0).astype(np.float32)


def easy_world(tmp_path):
    from fwcli.world.mission import load_mission
    from tests.worlds import write_world

    scene_toml, mission_toml = write_world(tmp_path, boxes=[], start=(400.0, 0.0), target=(700.0, 0.0),
                                           bounds=((-200, -600, -5), (1400, 600, 300)))
    text = mission_toml.read_text().replace("heading_jitter_deg = 3", "heading_jitter_deg = 70")
    text = text.replace("start_offset_m = 5", "start_offset_m = 20")
    text = text.replace("episodes = 4", "episodes = 4\nmax_decisions = 30")
    mission_toml.write_text(text)
    mission, scene = load_mission(mission_toml)
    return scene, mission


@pytest.mark.slow  # 70 s; the IPO terms are unit-tested above, training end to end in test_baselines
def test_a_short_training_run_learns_to_reach_the_target(tmp_path, monkeypatch):
    """On an empty world with the target up to 70 deg off the initial heading, a policy that
    turns towards it succeeds; a uniform random one rarely does."""

    from fwcli.env import MultiWorldEnv
    from fwcli.evaluate.episode import run_episode
    from fwcli.learning import trainer
    from fwcli.methods.policy import PolicyMethod
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.camera import CameraConfig

    torch.set_num_threads(1)
    scene, mission = easy_world(tmp_path)
    camera = CameraConfig(16, 16, 90.0, 200.0)

    def make():
        return MultiWorldEnv([(scene, mission)], camera=camera, encoder=PooledDepth())

    # The trainer with IPO's extras off (PPO, fixed entropy): on this tiny world with one seed
    # the adaptive weight starts at zero (no successes yet) and collapses the policy; the IPO
    # terms are checked by the unit tests above.
    config = IPOConfig(lr=1e-3, batch_steps=256, minibatch=64, epochs=4, episodes=200, seed=0, hidden=64,
                       use_sigma=False, entropy_mode="fixed", entropy_coef=0.01)
    monkeypatch.setattr("fwcli.learning.runs.SNAPSHOT_EVERY_EPISODES", 100)
    trainer.train(config, tmp_path / "run", env_fns=[make])
    log = pd.read_csv(tmp_path / "run" / "log.csv")
    assert sorted(p.stem for p in (tmp_path / "run" / "snapshots").glob("*.pt")) == ["policy-ep100", "policy-ep200"]
    assert log["episodes"].iloc[-1] >= 200 and log["update"].is_monotonic_increasing

    from fwcli.perception.weights import load_weights, read_manifest

    trained = ActorCritic(PooledDepth.latent_dim + 2, 8, 64)
    manifest = load_weights(trained, tmp_path / "run" / "policy")
    assert manifest["config"] == {"state_dim": 18, "n_actions": 8, "hidden": 64, "memory": False,
                                  "geometry": False, "normalize": False}
    assert len(read_manifest(tmp_path / "run" / "policy")["curve"]["episodes"]) == len(log)
    untrained = ActorCritic(PooledDepth.latent_dim + 2, 8, 64)

    class Uniform(PolicyMethod):
        def act(self, obs):
            from fwcli.mdp import action_to_waypoint
            self._waypoint = action_to_waypoint(int(self._rng.integers(8)), obs, self._waypoint, self._distance)
            return self._waypoint

    sim = Simulation(scene, mission, camera)
    rand = Uniform("uniform", untrained, PooledDepth())
    rand._rng = np.random.default_rng(0)
    results = {}
    for name, method in (("trained", PolicyMethod("ipo", trained, PooledDepth())), ("random", rand)):
        outcomes = [run_episode(sim, method, episode_spec(mission, 1000 + i, 5), 5).row["outcome"] for i in range(20)]
        results[name] = sum(o == "success" for o in outcomes) / 20
    assert results["trained"] >= results["random"] + 0.3, results

    # Resuming: a larger budget continues the same log and step count, without the row a kill
    # between a row and its checkpoint would leave.
    pd.concat([log, log.tail(1).assign(update=log["update"].iloc[-1] + 1)]).to_csv(
        tmp_path / "run" / "log.csv", index=False)
    trainer.train(IPOConfig(**{**config.to_dict(), "episodes": 230}), tmp_path / "run", env_fns=[make])
    log2 = pd.read_csv(tmp_path / "run" / "log.csv")
    assert len(log2) > len(log) and log2["update"].tolist() == list(range(1, len(log2) + 1))
    assert log2["steps"].is_monotonic_increasing and log2["steps"].iloc[len(log)] > log["steps"].iloc[-1]


def test_every_shipped_policy_loads_and_flies_an_episode():
    from fwcli.evaluate.episode import run_episode
    from fwcli.methods.policy import load_policy, shipped_policies
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.mission import load_mission

    mission, scene = load_mission("city")
    sim = Simulation(scene, mission)
    for name in shipped_policies():
        rec = run_episode(sim, load_policy(name), episode_spec(mission, 0, 0), 0)
        assert rec.row["outcome"] in ("success", "collision", "out_of_bounds", "timeout")
        assert rec.row["decisions"] >= 1


def test_training_stops_at_the_asked_episode_count_with_a_short_last_batch(tmp_path):
    """--episodes 10 trains 10 episodes, not a whole 2048-step batch of them (with one env, no
    two episodes end on the same step, so the count is exact)."""
    from fwcli.env import MultiWorldEnv
    from fwcli.learning import trainer
    from fwcli.perception.weights import read_manifest
    from fwcli.world.camera import CameraConfig

    scene, mission = easy_world(tmp_path)
    camera = CameraConfig(16, 16, 90.0, 200.0)
    config = IPOConfig(batch_steps=2048, minibatch=64, episodes=10, seed=0, hidden=32)
    trainer.train(config, tmp_path / "run",
                  env_fns=[lambda: MultiWorldEnv([(scene, mission)], camera=camera, encoder=PooledDepth())])
    log = pd.read_csv(tmp_path / "run" / "log.csv")
    manifest = read_manifest(tmp_path / "run" / "policy")
    assert log["episodes"].tolist() == [10] and manifest["episodes"] == 10
    assert manifest["steps"] == log["steps"].iloc[-1] < 2048
