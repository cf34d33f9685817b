"""The RL baselines' policies as Methods: Stable-Baselines3 and sb3-contrib, our settings.

``make_baseline`` is the one place the algorithms are configured, for training
(``fwcli.learning.baselines``) and for loading alike. A shipped baseline is its policy network's
state dict alone, with a manifest: it is rebuilt from the training spaces and loaded safely, so
loading runs no pickled code.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fwcli.mdp import N_ACTIONS, YAW_CHANGES_RAD, state_bounds
from fwcli.methods.base import LearnedMethod
from fwcli.perception.weights import load_weights

HIDDEN = 256
_YAWS = np.array(YAW_CHANGES_RAD)


def yaw_to_action(value: float) -> int:
    """DDPG's output in [-1, 1] (a yaw change of value * pi/3) -> the nearest yaw action."""
    yaw = float(np.clip(value, -1.0, 1.0)) * math.pi / 3
    return int(np.argmin(np.abs(_YAWS - yaw)))


def make_baseline(name: str, env, seed: int, lr: float = 3e-4, gamma: float = 0.95, buffer_size: int = 50_000):
    """The SB3 algorithm with our settings (the paper's lr and gamma)."""
    from sb3_contrib import TRPO
    from stable_baselines3 import A2C, DDPG, DQN
    from stable_baselines3.common.noise import NormalActionNoise

    # Two hidden layers of 256, as IPO's actor and critic, so every method has the same capacity
    # (SB3's defaults differ by algorithm: 64-64 on-policy, 400-300 for DDPG).
    common = dict(seed=seed, gamma=gamma, verbose=0, device="cpu", learning_rate=lr,
                  policy_kwargs={"net_arch": [HIDDEN, HIDDEN]})
    n_envs = getattr(env, "num_envs", 1)
    if name == "trpo":  # 1024 steps per env: the paper's batch of 2048 on two envs
        return TRPO("MlpPolicy", env, n_steps=max(2048 // n_envs, 64), batch_size=256, **common)
    if name == "a3c":
        return A2C("MlpPolicy", env, n_steps=16, **common)
    if name == "dqn":
        # epsilon from 1 to 0.05 over 15% of the steps passed to learn() (an upper bound on the
        # budget's steps, so ~30% of training); the target net follows every 1000 steps.
        return DQN("MlpPolicy", env, buffer_size=buffer_size, learning_starts=1000, target_update_interval=1000,
                   exploration_fraction=0.15, **common)
    if name == "ddpg":
        # SB3's DDPG explores with no noise by default; a Gaussian of 0.3 (a third of the range)
        # explores the yaw changes.
        noise = NormalActionNoise(np.zeros(1), np.full(1, 0.3))
        return DDPG("MlpPolicy", env, buffer_size=buffer_size, learning_starts=1000, action_noise=noise,
                    gradient_steps=-1, **common)
    raise ValueError(f"unknown baseline '{name}'")


class SpacesOnly(gym.Env):
    """An env with the training spaces and nothing else: SB3 builds its policy from it when a
    shipped policy is loaded (no scene, no simulator)."""

    def __init__(self, name: str, state_dim: int):
        self.observation_space = spaces.Box(*state_bounds(state_dim - 2), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32) if name == "ddpg" else spaces.Discrete(N_ACTIONS)

    def reset(self, *, seed=None, options=None):
        raise RuntimeError("SpacesOnly is never stepped")

    def step(self, action):
        raise RuntimeError("SpacesOnly is never stepped")


class BaselinePolicy(LearnedMethod):
    """An SB3 baseline's policy network, deterministic; DDPG's continuous yaw change is mapped
    to the nearest yaw action, as in training."""

    def __init__(self, name: str, algorithm: str, policy, encoder):
        super().__init__(name, encoder)
        self.model = policy
        self._to_action = (lambda a: yaw_to_action(float(a[0]))) if algorithm == "ddpg" else int

    def action(self, state: np.ndarray) -> int:
        action, _ = self.model.predict(state, deterministic=True)
        return self._to_action(action)


def load_sb3_policy(name: str, stem: Path, manifest: dict, encoder) -> BaselinePolicy:
    """A shipped baseline: its SB3 policy built from the spaces, the weights loaded safely."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    cfg = manifest["config"]
    algorithm = cfg["sb3"]
    model = make_baseline(algorithm, DummyVecEnv([lambda: SpacesOnly(algorithm, cfg["state_dim"])]), seed=0,
                          buffer_size=1)
    load_weights(model.policy, stem, manifest)
    model.policy.set_training_mode(False)
    return BaselinePolicy(name, algorithm, model.policy, encoder)
