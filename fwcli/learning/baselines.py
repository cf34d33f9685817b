"""The RL baselines on the same env, state and budget, from Stable-Baselines3 and sb3-contrib.

- TRPO (sb3-contrib), DQN (SB3): the discrete 8-action MDP as it is.
- A3C: SB3's A2C over parallel envs, i.e. the synchronous variant of A3C.
- DDPG (SB3): a continuous yaw change in [-pi/3, pi/3], mapped to the nearest of the seven yaw
  actions (DDPG needs continuous actions; the policy still flies the same MDP).
All see the paper's state: the 256-d encoder latent and the two target features, and train on
the same parallel envs until the same number of episodes as IPO's. A checkpoint (SB3's zip, our
own file), with DQN's and DDPG's replay buffer and each env's place in its stream of worlds, is
saved at every log row and training resumes from it (on new worlds); the shipped policy is the
policy network's state dict alone, with a manifest, so loading it runs no pickled code
(``fwcli.methods.sb3``, where the algorithms are configured).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from fwcli.learning.runs import TrainingRun
from fwcli.learning.trainer import stream_positions
from fwcli.mdp import N_ACTIONS
from fwcli.methods.sb3 import make_baseline, yaw_to_action

LOG_EVERY_EPISODES = 20
LOG_FIELDS = ["episodes", "steps", "successes", "batch_episodes", "success_rate", "mean_return", "wall_s"]


class ContinuousYaw(gym.ActionWrapper):
    """A yaw change in [-pi/3, pi/3] (as a value in [-1, 1]) -> the nearest discrete yaw action."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def action(self, action):
        return yaw_to_action(action[0])


def train_baseline(name: str, env_fns, episodes: int, seed: int, out: Path, on_update=None,
                   manifest: dict | None = None) -> Path:
    """Train a baseline until ``episodes`` episodes have ended; returns the policy weights' path."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    run = TrainingRun(out, LOG_FIELDS, "checkpoint.zip", manifest)

    def wrap(f):
        return (lambda: ContinuousYaw(f())) if name == "ddpg" else f

    fns = [wrap(f) for f in env_fns]
    venv = SubprocVecEnv(fns) if len(fns) > 1 else DummyVecEnv(fns)
    ckpt, replay, streams = run.checkpoint_path, out / "replay.pkl", out / "streams.json"
    state = {"episodes": 0, "wall_s": 0.0}
    model = make_baseline(name, venv, seed)
    off_policy = hasattr(model, "replay_buffer")
    if ckpt.is_file():  # our own files, so unpickling them is safe
        model = type(model).load(ckpt, env=venv, device="cpu")
        if off_policy and replay.is_file():
            model.load_replay_buffer(replay)
        if streams.is_file():  # SB3 owns the env loop: put each env where the checkpoint left its stream
            for i, drawn in enumerate(json.loads(streams.read_text())):
                venv.env_method("set_wrapper_attr", "worlds_drawn", int(drawn), indices=[i])
    # The log continues from the checkpoint (or starts again without one).
    rows = run.resume("steps", model.num_timesteps)
    if rows:
        state.update(episodes=int(rows[-1]["episodes"]), wall_s=float(rows[-1]["wall_s"]))
    # An upper bound on the budget's steps (every episode at the 60-decision limit); training
    # stops at the episode budget long before. DQN's exploration schedule is a fraction of it.
    budget_steps = episodes * 60
    policy_config = {"sb3": name, "state_dim": int(venv.observation_space.shape[0]), "n_actions": N_ACTIONS}

    class Logger(BaseCallback):
        def _on_training_start(self) -> None:
            self.returns = np.zeros(venv.num_envs)
            self.window: list[tuple[bool, float]] = []
            self.t0 = time.perf_counter() - state["wall_s"]
            self.logged = state["episodes"]

        def _on_step(self) -> bool:
            self.returns += self.locals["rewards"]
            for i, done in enumerate(self.locals["dones"]):
                if done:
                    self.window.append((self.locals["infos"][i].get("outcome") == "success", float(self.returns[i])))
                    self.returns[i] = 0.0
                    state["episodes"] += 1
            # A row every LOG_EVERY_EPISODES episodes, and one for the rest at the end of the budget.
            if len(self.window) >= LOG_EVERY_EPISODES or (self.window and state["episodes"] >= episodes):
                ok = sum(s for s, _ in self.window)
                row = {"episodes": state["episodes"], "steps": self.num_timesteps, "successes": ok,
                       "batch_episodes": len(self.window), "success_rate": ok / len(self.window),
                       "mean_return": float(np.mean([r for _, r in self.window])),
                       "wall_s": round(time.perf_counter() - self.t0, 2)}
                run.log(row)
                self.window = []
                state["wall_s"] = row["wall_s"]
                run.checkpoint(self.model.save)
                if off_policy:  # 104 MB and 0.1 s when full; without it a resumed run relearns from nothing
                    run.checkpoint(self.model.save_replay_buffer, replay)
                positions = stream_positions(venv)
                if positions is not None:
                    run.checkpoint(lambda fh: fh.write(json.dumps(positions).encode()), streams)
                run.snapshot(self.model.policy, self.logged, state["episodes"], policy_config, self.num_timesteps)
                self.logged = state["episodes"]
                if on_update is not None:
                    on_update(row)
            return state["episodes"] < episodes

    resumed = ckpt.is_file()
    model.learn(total_timesteps=max(budget_steps - model.num_timesteps, 1), callback=Logger(),
                reset_num_timesteps=not resumed)
    venv.close()
    import stable_baselines3

    return run.finish(model.policy, {
        **(manifest or {}), "config": policy_config,
        "algorithm": {"class": type(model).__name__, "learning_rate": model.learning_rate, "gamma": model.gamma,
                      "policy": str(model.policy.__class__.__name__), "n_envs": venv.num_envs},
        "stable_baselines3": stable_baselines3.__version__, "episodes": state["episodes"],
        "steps": int(model.num_timesteps), "wall_s": state["wall_s"]})

