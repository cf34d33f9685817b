"""The RL baselines on the same env, state and budget, from Stable-Baselines3 and sb3-contrib.

- TRPO (sb3-contrib), DQN (SB3): the discrete 8-action MDP as it is.
- A3C: SB3's A2C over parallel envs, i.e. the synchronous variant of A3C.
- DDPG (SB3): a continuous yaw change in [-pi/3, pi/3], mapped to the nearest of the seven yaw
  actions (DDPG needs continuous actions; the policy still flies the same MDP).
All see the paper's state: the 256-d encoder latent and the two target features. Training stops
after the same number of episodes as IPO's; a checkpoint is saved every few thousand steps and
training resumes from it.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fwcli.env import YAW_CHANGES_RAD

class FlatState(gym.ObservationWrapper):
    """Dict(latent, target) -> one float32 vector, the state every method sees."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        k = env.observation_space["latent"].shape[0]
        self.observation_space = spaces.Box(-np.inf, np.inf, (k + 2,), np.float32)

    def observation(self, obs):
        return np.concatenate([obs["latent"], obs["target"]]).astype(np.float32)


class ContinuousYaw(gym.ActionWrapper):
    """A yaw change in [-pi/3, pi/3] (as a value in [-1, 1]) -> the nearest discrete yaw action."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._yaws = np.array(YAW_CHANGES_RAD)

    def action(self, action):
        yaw = float(np.clip(action[0], -1.0, 1.0)) * math.pi / 3
        return int(np.argmin(np.abs(self._yaws - yaw)))


def make_baseline(name: str, env, seed: int, lr: float = 3e-4, gamma: float = 0.95):
    from stable_baselines3 import A2C, DDPG, DQN
    from sb3_contrib import TRPO

    common = dict(seed=seed, gamma=gamma, verbose=0, device="cpu")
    if name == "trpo":
        return TRPO("MlpPolicy", env, learning_rate=lr, n_steps=1024, batch_size=256, **common)
    if name == "a3c":
        return A2C("MlpPolicy", env, learning_rate=lr, n_steps=16, **common)
    if name == "dqn":
        return DQN("MlpPolicy", env, learning_rate=lr, buffer_size=50_000, learning_starts=1000,
                   exploration_fraction=0.3, **common)
    if name == "ddpg":
        return DDPG("MlpPolicy", env, learning_rate=lr, buffer_size=50_000, learning_starts=1000, **common)
    raise ValueError(name)


def train_baseline(name: str, env_fns, episodes: int, seed: int, out: Path, on_update=None) -> Path:
    """Train a baseline until ``episodes`` episodes have ended; returns the saved model path."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    out.mkdir(parents=True, exist_ok=True)
    wrap = (lambda f: (lambda: ContinuousYaw(FlatState(f())))) if name == "ddpg" else (lambda f: (lambda: FlatState(f())))
    fns = [wrap(f) for f in env_fns]
    if name in ("dqn", "ddpg"):  # off-policy with a replay buffer: one env
        fns = fns[:1]
    venv = SubprocVecEnv(fns) if len(fns) > 1 else DummyVecEnv(fns)
    ckpt = out / "checkpoint.zip"
    model = make_baseline(name, venv, seed)
    state = {"episodes": 0}
    log_path = out / "log.csv"
    if ckpt.is_file():
        model = type(model).load(ckpt, env=venv, device="cpu")
        if log_path.is_file():
            rows = list(csv.DictReader(log_path.open()))
            if rows:
                state["episodes"] = int(rows[-1]["episodes"])

    class Logger(BaseCallback):
        def __init__(self):
            super().__init__()
            self.returns = np.zeros(venv.num_envs)
            self.window: list[tuple[bool, float]] = []

        def _on_step(self) -> bool:
            self.returns += self.locals["rewards"]
            for i, done in enumerate(self.locals["dones"]):
                if done:
                    info = self.locals["infos"][i]
                    self.window.append((info.get("outcome") == "success", float(self.returns[i])))
                    self.returns[i] = 0.0
                    state["episodes"] += 1
            if len(self.window) >= 20:
                ok = sum(s for s, _ in self.window)
                row = {"episodes": state["episodes"], "steps": self.num_timesteps, "successes": ok,
                       "batch_episodes": len(self.window), "success_rate": ok / len(self.window),
                       "mean_return": float(np.mean([r for _, r in self.window]))}
                new = not log_path.is_file()
                with log_path.open("a", newline="") as fh:
                    w = csv.DictWriter(fh, fieldnames=list(row))
                    if new:
                        w.writeheader()
                    w.writerow(row)
                self.window = []
                model.save(ckpt)
                if on_update is not None:
                    on_update(row)
            return state["episodes"] < episodes

    model.learn(total_timesteps=10**9, callback=Logger(), reset_num_timesteps=not ckpt.is_file())
    final = out / "model.zip"
    model.save(final)
    venv.close()
    return final
