"""Training rollouts on Ray: a gymnasium vector env whose envs live in Ray actors, one each, so
a learner on the driver steps envs on any node of a cluster. It is the local ``SyncVectorEnv``'s
twin (same-step autoreset, the same batched observations and infos, in the same order), so the
trainers cannot tell them apart and a run's log and checkpoints are the same on either."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array, iterate

from fwcli.cluster import Backend, check_cpus, connect


class EnvWorker:
    """One env in one actor (Ray wraps the class in ``RayVectorEnv``). An episode that ends is
    reset here, on the same step, as ``SyncVectorEnv`` does with ``AutoresetMode.SAME_STEP``."""

    def __init__(self, env_fn) -> None:
        self.env = env_fn()

    def spaces(self) -> tuple[gym.Space, gym.Space, dict]:
        return self.env.observation_space, self.env.action_space, dict(self.env.metadata)

    def reset(self, seed: int | None, options: dict | None) -> tuple[Any, dict]:
        return self.env.reset(seed=seed, options=options)

    def step(self, action) -> tuple[Any, float, bool, bool, dict, dict | None]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        final = None
        if terminated or truncated:
            final = {"final_obs": obs, "final_info": info}
            obs, info = self.env.reset()
        return obs, reward, terminated, truncated, info, final

    def get_attr(self, name: str) -> Any:
        return getattr(self.env, name)

    def set_attr(self, name: str, value: Any) -> None:
        setattr(self.env, name, value)

    def close(self) -> None:
        self.env.close()


class RayVectorEnv(gym.vector.VectorEnv):
    def __init__(self, env_fns, backend: Backend) -> None:
        self._ray = connect(backend)
        check_cpus(self._ray, len(env_fns), "--envs")
        actor_class = self._ray.remote(num_cpus=1, max_restarts=0)(EnvWorker)
        self.workers = [actor_class.remote(fn) for fn in env_fns]
        self.num_envs = len(env_fns)
        obs_space, action_space, metadata = self._ray.get(self.workers[0].spaces.remote())
        self.single_observation_space, self.single_action_space = obs_space, action_space
        self.observation_space = batch_space(obs_space, self.num_envs)
        self.action_space = batch_space(action_space, self.num_envs)
        self.metadata = {**metadata, "autoreset_mode": gym.vector.AutoresetMode.SAME_STEP}
        self._obs = create_empty_array(obs_space, n=self.num_envs)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is None or isinstance(seed, int):
            seed = [None if seed is None else seed + i for i in range(self.num_envs)]
        if len(seed) != self.num_envs:
            raise ValueError(f"{len(seed)} seeds for {self.num_envs} envs")
        results = self._ray.get([w.reset.remote(s, options) for w, s in zip(self.workers, seed, strict=True)])
        infos: dict = {}
        for i, (_, info) in enumerate(results):
            infos = self._add_info(infos, info, i)
        return self._batch([obs for obs, _ in results]), infos

    def step(self, actions):
        calls = [w.step.remote(a) for w, a in zip(self.workers, iterate(self.action_space, actions), strict=True)]
        results = self._ray.get(calls)
        infos: dict = {}
        for i, (*_, info, final) in enumerate(results):
            if final is not None:
                infos = self._add_info(infos, final, i)
            infos = self._add_info(infos, info, i)
        rewards = np.array([r[1] for r in results], dtype=np.float64)
        terminated = np.array([r[2] for r in results], dtype=np.bool_)
        truncated = np.array([r[3] for r in results], dtype=np.bool_)
        return self._batch([r[0] for r in results]), rewards, terminated, truncated, infos

    def get_attr(self, name: str) -> tuple:
        return tuple(self._ray.get([w.get_attr.remote(name) for w in self.workers]))

    def set_attr(self, name: str, values: list | Any) -> None:
        """One value per env (as gymnasium's vector envs take it), or one for all."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"{len(values)} values for {self.num_envs} envs")
        self._ray.get([w.set_attr.remote(name, v) for w, v in zip(self.workers, values, strict=True)])

    def close_extras(self, **kwargs) -> None:
        self._ray.get([w.close.remote() for w in self.workers])
        for w in self.workers:
            self._ray.kill(w)

    def _batch(self, items: list) -> Any:
        return concatenate(self.single_observation_space, items, self._obs).copy()
