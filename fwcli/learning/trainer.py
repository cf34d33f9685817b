"""Training IPO and PPO (our code) on the training worlds, with checkpoints and a log.

Experience comes from parallel envs (one process each, so depth rendering and the encoder run on
every core), stepped together or each collecting on its own (``fwcli.learning.rollouts``). Every
update appends a row to ``log.csv`` and overwrites ``checkpoint.pt``; a killed run resumes from
the checkpoint and carries on with the same log and step count.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import gymnasium as gym
import torch

from fwcli.cluster import LOCAL, Backend
from fwcli.learning.rollouts import Lockstep, RolloutWorkers
from fwcli.learning.runs import PPO_DEFAULT_ENTROPY, TrainingRun
from fwcli.methods.ipo import ActorCritic, IPOConfig, update
from fwcli.processes import tie_to_parent

LOG_FIELDS = ["update", "episodes", "steps", "successes", "batch_episodes", "success_rate", "mean_return",
              "entropy_weight", "entropy", "value", "clip", "sigma_mean", "imitation_weight", "imitation", "wall_s"]


def method_config(method: str, episodes: int, seed: int, entropy: float | None) -> IPOConfig:
    """IPO's configuration (Table I), or PPO's: IPO with sigma and the adaptive weight off.
    ``entropy`` is PPO's fixed weight, or the scale w2 of IPO's adaptive one."""
    if method == "ppo":
        return IPOConfig(episodes=episodes, seed=seed, use_sigma=False, entropy_mode="fixed",
                         entropy_coef=PPO_DEFAULT_ENTROPY if entropy is None else entropy)
    config = IPOConfig(episodes=episodes, seed=seed)
    return config if entropy is None else replace(config, entropy_coef=entropy)


def make_env(worlds: str, index: int, seed: int, reward=None, episodes_per_world: int = 4, memory: bool = False,
             labels: bool = False, encoder: Path | None = None, air=None,
             encoder_graph: Path | None = None, geometry: bool = False,
             altitudes: str = "uniform", near_starts: float = 0.0,
             near_kinds: tuple[str, ...] | None = None,
             without_kinds: tuple[str, ...] = (), int8_graph: Path | None = None,
             wind: bool = False, course_view: bool = False, depth_noise=None,
             geofence: bool = False, kind_weights: dict[str, int] | None = None,
             depth_source: str = "oracle", looks: str = "shipped",
             clean_twin: bool = False) -> Callable[[], gym.Env]:
    """A thunk for training env process ``index``, the encoder at ``encoder`` (None: the shipped
    one) in it: a stream (its own stream of fresh worlds, from the run's seed; ``stream-hard``
    adds the hard tier's kinds; each world in air drawn within ``air``, a ``DrawnAir``, its height
    by ``altitudes``, a share ``near_starts`` of its episodes started late on their path, in the
    worlds of ``near_kinds`` only if given; none of ``without_kinds``; a kind of ``kind_weights``
    w drawn w times a turn; each episode's depth error
    drawn within ``depth_noise``, a ``DrawnNoise``, if given; its RGB frames in the ``looks``
    ``StreamEnv`` takes) or the fixed nine worlds, or the three shipped scenes (``shipped``);
    ``depth_source`` (``fwcli.perception.sources``) is what the policy's frames are;
    ``memory``, ``geometry``, ``wind``, ``course_view``, ``geofence``, ``clean_twin`` and ``labels`` as
    ``FixedWingAvoidEnv`` takes them;
    ``encoder_graph``: that encoder exported to ONNX, run on onnxruntime instead of torch (the same
    latent, cheaper); ``int8_graph``: the encoder on its int8 path, run beside it for each frame
    (``fwcli.deploy.runtime.Int8TwinEncoder``: ``info["int8_latent"]``)."""
    def thunk() -> gym.Env:
        tie_to_parent()  # in a worker process: it ends with the learner
        torch.set_num_threads(1)  # one env per core; the encoder must not fight over threads
        from fwcli.env import MultiWorldEnv, RewardConfig
        from fwcli.learning.stream_env import StreamEnv
        from fwcli.learning.worlds import TRAIN_SEEDS, shipped_worlds, stream_kinds, training_worlds
        from fwcli.perception.models import load_encoder

        reward_config = reward or RewardConfig()
        latent = load_encoder() if encoder is None else load_encoder(encoder)
        if encoder_graph is not None:
            from fwcli.deploy.runtime import OnnxLatentEncoder

            latent = OnnxLatentEncoder(encoder_graph, latent)
        if int8_graph is not None:
            from fwcli.deploy.runtime import Int8TwinEncoder

            latent = Int8TwinEncoder(latent, int8_graph)
        state = {"encoder": latent, "memory": memory, "labels": labels, "geometry": geometry, "wind": wind,
                 "course_view": course_view, "geofence": geofence, "depth_source": depth_source,
                 "clean_twin": clean_twin}
        if worlds == "shipped":
            return MultiWorldEnv(shipped_worlds(), reward=reward_config, **state)
        if worlds != "fixed":
            return StreamEnv(seed, index, episodes_per_world, stream_kinds(worlds, without_kinds, kind_weights),
                             reward=reward_config, air=air, altitudes=altitudes, near_starts=near_starts,
                             near_kinds=near_kinds, depth_noise=depth_noise, looks=looks, **state)
        return MultiWorldEnv(training_worlds(TRAIN_SEEDS), reward=reward_config, **state)
    return thunk


@dataclass
class Progress:
    updates: int = 0
    episodes: int = 0
    steps: int = 0
    wall_s: float = 0.0


def vector_env(env_fns, backend: Backend = LOCAL) -> gym.vector.VectorEnv:
    """The envs in processes of their own (one: in this one; or Ray actors), reset on the step
    an episode ends."""
    if backend.is_ray:
        from fwcli.cluster.envs import RayVectorEnv

        # Locally the envs' thunk also runs here (a vector env builds one to read its spaces)
        # and leaves the learner on one thread; so here too, or the learner's sums would differ.
        torch.set_num_threads(1)
        return RayVectorEnv(env_fns, backend)
    mode = gym.vector.AutoresetMode.SAME_STEP
    if len(env_fns) > 1:
        return gym.vector.AsyncVectorEnv(env_fns, autoreset_mode=mode)
    return gym.vector.SyncVectorEnv(env_fns, autoreset_mode=mode)


def stream_positions(envs) -> list[int] | None:
    """Each env's position in its stream of worlds (None: the envs fly fixed worlds). Every env
    a trainer runs has the attribute: in a worker process a missing one would close its pipe."""
    try:
        positions = envs.get_attr("worlds_drawn")
    except AttributeError:  # an env of another kind in this process (the tests' toy worlds)
        return None
    return None if any(d is None for d in positions) else [int(d) for d in positions]


def go_on_from(envs, checkpoint: dict) -> None:
    """Put a resumed run's envs where its checkpoint left their streams (a checkpoint from
    before positions were kept: the streams start again from their first world)."""
    positions = checkpoint.get("worlds_drawn")
    if positions is not None:
        envs.set_attr("worlds_drawn", [int(d) for d in positions])


class SuccessBuffer:
    """The newest ``size`` (state, action) pairs of successful episodes: the journal version's
    high-quality experience, which the imitation term 'buffer' pulls the policy towards."""

    def __init__(self, size: int):
        self.size = size
        self.states: torch.Tensor | None = None
        self.actions: torch.Tensor | None = None

    def add(self, states: torch.Tensor, actions: torch.Tensor) -> None:
        if len(actions) == 0:
            return
        if self.states is not None:
            states, actions = torch.cat([self.states, states]), torch.cat([self.actions, actions])
        self.states, self.actions = states[-self.size:], actions[-self.size:]


def train(config: IPOConfig, out: Path, env_fns, on_update: Callable[[dict], None] | None = None,
          manifest: dict | None = None, init: Path | None = None, backend: Backend = LOCAL,
          rollouts: str = "lockstep") -> Path:
    """Train until ``config.episodes`` episodes (the last batch is cut short at the budget, so a
    run of N episodes trains on N, give or take the episodes parallel envs end on the same step);
    returns the final weights path. ``init``: a policy (weights stem) the actor-critic starts
    from (e.g. the DAgger student; its state must be the envs'). ``rollouts``: the envs stepped
    together ('lockstep') or each collecting on its own ('workers', local processes;
    ``fwcli.learning.rollouts``)."""
    from fwcli.perception.weights import load_weights, read_manifest

    run = TrainingRun(out, LOG_FIELDS, "checkpoint.pt", manifest)
    if rollouts == "workers" and backend.is_ray:
        raise ValueError("rollouts 'workers' run in local processes, not on Ray")
    envs = RolloutWorkers(env_fns) if rollouts == "workers" else vector_env(env_fns, backend)
    source = envs if rollouts == "workers" else Lockstep(envs)
    torch.manual_seed(config.seed)  # after the envs: building them may draw on torch's generator
    state_dim = envs.single_observation_space.shape[0]
    hidden, normalize = config.hidden, False
    if init is not None:
        init_config = read_manifest(init)["config"]
        hidden, normalize = int(init_config["hidden"]), bool(init_config.get("normalize", False))
    model = ActorCritic(state_dim, envs.single_action_space.n, hidden, normalize)
    if init is not None:
        load_weights(model, init)
    try:
        memory, geometry = bool(envs.get_attr("memory")[0]), bool(envs.get_attr("geometry")[0])
    except AttributeError:  # an env of another kind (the tests' toy worlds)
        memory = geometry = False
    policy_config = {"state_dim": state_dim, "n_actions": int(model.n_actions), "hidden": hidden, "memory": memory,
                     "geometry": geometry, "normalize": normalize}
    buffer = SuccessBuffer(config.buffer_size)
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    progress = Progress()
    generator = torch.Generator().manual_seed(config.seed)
    if run.checkpoint_path.is_file():
        state = torch.load(run.checkpoint_path, map_location="cpu", weights_only=True)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["opt"])
        generator.set_state(state["generator"])
        progress = Progress(int(state["updates"]), int(state["episodes"]), int(state["steps"]), float(state["wall_s"]))
        go_on_from(envs, state)
    run.resume("update", progress.updates)
    source.start(config.seed + 1000 * progress.updates, progress.episodes, config.imitation == "expert")
    while progress.episodes < config.episodes:
        t0 = time.perf_counter()
        batch, succeeded = source.collect(model, config, config.episodes - progress.episodes)
        if config.imitation == "buffer":
            buffer.add(batch.states[succeeded], batch.actions[succeeded])
            batch.imitate_states, batch.imitate_actions = buffer.states, buffer.actions
        stats = update(model, opt, batch, config, generator, progress.updates)
        before = progress.episodes
        progress.updates += 1
        progress.episodes += batch.episodes
        progress.steps += len(batch.actions)
        progress.wall_s += time.perf_counter() - t0
        row = {"update": progress.updates, "episodes": progress.episodes, "steps": progress.steps,
               "successes": batch.successes, "batch_episodes": batch.episodes,
               "success_rate": batch.successes / max(batch.episodes, 1), "mean_return": batch.mean_return,
               "entropy_weight": stats["entropy_weight"], "entropy": stats["entropy"], "value": stats["value"],
               "clip": stats["clip"], "sigma_mean": stats["sigma_mean"],
               "imitation_weight": round(stats["imitation_weight"], 5), "imitation": stats["imitation"],
               "wall_s": round(progress.wall_s, 2)}
        run.log(row)
        checkpoint = {"model": model.state_dict(), "opt": opt.state_dict(), "generator": generator.get_state(),
                      "updates": progress.updates, "episodes": progress.episodes, "steps": progress.steps,
                      "wall_s": progress.wall_s, "worlds_drawn": stream_positions(envs)}
        run.checkpoint(functools.partial(torch.save, checkpoint))
        run.snapshot(model, before, progress.episodes, policy_config, progress.steps)
        if on_update is not None:
            on_update(row)
    envs.close()
    return run.finish(model, {
        **(manifest or {}), "config": policy_config,
        "algorithm": config.to_dict(), "episodes": progress.episodes,
        **({"init": {"weights": str(init), **{k: read_manifest(init).get(k) for k in ("command", "git_revision")}}}
           if init is not None else {}),
        "steps": progress.steps, "wall_s": round(progress.wall_s, 1)})
