"""Where a trainer's experience comes from: its envs stepped together, or each on its own.

``Lockstep`` (the default, and how every shipped policy was trained) steps all envs at once from
the learner, one policy call for the lot: each step waits for the slowest env, and on the world
stream for any env drawing its next world. ``RolloutWorkers`` gives each env process a copy of
the policy instead: every worker collects its share of the batch on its own, and the learner
sends the weights and gets the experience back once per update. The algorithm is the same
(each env runs the same number of steps under the same policy); only the random streams differ,
so a run's episodes are its own, and the same seed gives the same run.
"""

from __future__ import annotations

import io
import math
import multiprocessing as mp
import pickle
import signal
import traceback
from dataclasses import replace
from multiprocessing.connection import Connection

import gymnasium as gym
import numpy as np
import torch

from fwcli.methods.ipo import ActorCritic, Batch, IPOConfig, gae
from fwcli.processes import tie_to_parent

ROLLOUT_MODES = ("lockstep", "workers")
"""``fwcli train --rollouts``: how ipo's and ppo's envs collect a batch."""

EPISODE_ID_STRIDE = 10**7
"""Env i numbers its episodes from i * this: ids stay unique within a batch."""


class Lockstep:
    """The envs (a gymnasium vector env) stepped together by the learner, carrying the state one
    batch leaves to the next: the current observations, episode ids and returns, expert labels."""

    def __init__(self, envs: gym.vector.VectorEnv):
        self.envs = envs

    def start(self, seed: int, first_episode: int, labels: bool) -> None:
        """Reset the envs (env i with ``seed + i``); episodes numbered on from ``first_episode``;
        ``labels``: carry the expert's action for every state (imitation 'expert')."""
        obs, info = self.envs.reset(seed=seed)
        self.obs = obs
        self.labels = np.asarray(info["expert_action"]) if labels else None
        self.episode_ids = np.arange(self.envs.num_envs) * EPISODE_ID_STRIDE + first_episode
        self.next_id = int(self.episode_ids.max()) + 1
        self.ep_return = np.zeros(self.envs.num_envs)

    def collect(self, model: ActorCritic, config: IPOConfig, episodes_left: int) -> tuple[Batch, torch.Tensor]:
        """One batch (``collect``) and which of its steps belong to episodes that ended in success."""
        batch, self.obs, self.episode_ids, self.next_id, self.ep_return, self.labels, succeeded = collect(
            self.envs, model, self.obs, config, self.episode_ids, self.next_id, self.ep_return, episodes_left,
            self.labels)
        return batch, succeeded


def collect(envs, model: ActorCritic, obs: np.ndarray, config: IPOConfig, episode_ids: np.ndarray, next_id: int,
            ep_return: np.ndarray, episodes_left: int | None = None, labels: np.ndarray | None = None):
    """Step all envs until ``batch_steps`` steps, or until ``episodes_left`` episodes have ended;
    returns the batch in per-env time order, the envs' state to carry on from, and which of the
    batch's steps belong to episodes that ended in success. ``labels``: the expert's actions for
    ``obs`` (from the envs' info), carried along and put in the batch for imitation 'expert'."""
    n_envs = envs.num_envs
    per_env = math.ceil(config.batch_steps / n_envs)
    buf = {k: [[] for _ in range(n_envs)] for k in
           ("state", "action", "logp", "reward", "value", "next_value", "terminated", "end", "episode", "label")}
    succeeded_ids: set[int] = set()
    successes = episodes = 0
    done_returns: list[float] = []
    state = obs
    for t in range(per_env):
        if episodes_left is not None and episodes >= episodes_left:
            break  # the budget is spent: a short last batch
        with torch.no_grad():
            s = torch.from_numpy(state)
            dist = model.dist(s)
            action = dist.sample()
            logp = dist.log_prob(action)
            value = model.value(s)
        obs, reward, terminated, truncated, info = envs.step(action.numpy())
        next_state = obs
        step_labels, labels = labels, (np.asarray(info["expert_action"]) if labels is not None else None)
        done = terminated | truncated
        # With same-step autoreset, obs holds the new episode's first state where done; the
        # ended episode's last state is in final_obs (needed to bootstrap a timeout).
        boot_state = next_state.copy()
        if done.any() and "final_obs" in info:
            for i in np.flatnonzero(done):
                boot_state[i] = info["final_obs"][i]
        with torch.no_grad():
            next_value = model.value(torch.from_numpy(boot_state)).numpy()
        last = t == per_env - 1 or (episodes_left is not None and episodes + int(done.sum()) >= episodes_left)
        for i in range(n_envs):
            buf["state"][i].append(state[i])
            buf["action"][i].append(int(action[i]))
            buf["logp"][i].append(float(logp[i]))
            buf["reward"][i].append(float(reward[i]))
            buf["value"][i].append(float(value[i]))
            buf["next_value"][i].append(float(next_value[i]))
            buf["terminated"][i].append(bool(terminated[i]))
            buf["end"][i].append(bool(done[i]) or last)
            buf["episode"][i].append(int(episode_ids[i]))
            buf["label"][i].append(-1 if step_labels is None else int(step_labels[i]))
            ep_return[i] += reward[i]
            if done[i]:
                episodes += 1
                # Same-step autoreset: info now describes the new episode; the ended one's
                # outcome is in final_info.
                outcome = info["final_info"]["outcome"][i]
                successes += outcome == "success"
                if outcome == "success":
                    succeeded_ids.add(int(episode_ids[i]))
                done_returns.append(float(ep_return[i]))
                ep_return[i] = 0.0
                episode_ids[i] = next_id
                next_id += 1
        state = next_state
    adv, ret, flat = [], [], {k: [] for k in buf}
    for i in range(n_envs):
        a, r = gae(np.array(buf["reward"][i]), np.array(buf["value"][i]), np.array(buf["next_value"][i]),
                   np.array(buf["terminated"][i]), np.array(buf["end"][i]), config.gamma, config.gae_lambda)
        adv.append(a)
        ret.append(r)
        for k in buf:
            flat[k].extend(buf[k][i])
    batch = Batch(
        states=torch.from_numpy(np.stack(flat["state"])), actions=torch.tensor(flat["action"]),
        logp_old=torch.tensor(flat["logp"], dtype=torch.float32),
        advantages=torch.from_numpy(np.concatenate(adv)).float(), returns=torch.from_numpy(np.concatenate(ret)).float(),
        episode=torch.tensor(flat["episode"]), successes=int(successes), episodes=int(episodes),
        mean_return=float(np.mean(done_returns)) if done_returns else 0.0,
    )
    if labels is not None:
        batch.imitate_states, batch.imitate_actions = batch.states, torch.tensor(flat["label"])
    succeeded = torch.tensor([e in succeeded_ids for e in flat["episode"]], dtype=torch.bool)
    return batch, obs, episode_ids, next_id, ep_return, labels, succeeded


class RolloutWorkers:
    """One process per env, each with the env and a copy of the policy, collecting on its own.
    Offers what the trainer asks of a vector env (spaces, attributes, close) and ``Lockstep``'s
    ``start`` and ``collect``."""

    def __init__(self, env_fns: list):
        from gymnasium.vector.utils import CloudpickleWrapper

        context = mp.get_context("spawn")  # torch and Embree threads do not survive fork well
        self.num_envs = len(env_fns)
        self._pipes: list[Connection] = []
        self._procs = []
        for index, env_fn in enumerate(env_fns):
            parent, child = context.Pipe()
            proc = context.Process(target=_work, args=(index, CloudpickleWrapper(env_fn), child, parent),
                                   name=f"fwcli-rollouts-{index}", daemon=True)
            proc.start()
            child.close()
            self._pipes.append(parent)
            self._procs.append(proc)
        self.single_observation_space, self.single_action_space = self._ask(0, "spaces")
        # The learner on one torch thread, as in lockstep (whose vector env builds an env here, and
        # an env sets one thread): its updates' sums depend on the number of threads.
        torch.set_num_threads(1)

    def _ask(self, index: int, command: str, *args):
        self._pipes[index].send((command, args))
        return _raised(self._answer(index))

    def _answer(self, index: int) -> tuple[str, object]:
        try:
            return self._pipes[index].recv()
        except (EOFError, ConnectionResetError):
            return "error", RuntimeError(f"rollout worker {index} died (exit code {self._procs[index].exitcode})")

    def _all(self, command: str, args_of=lambda i: ()) -> list:
        for i, pipe in enumerate(self._pipes):  # every worker at work before waiting on the first
            pipe.send((command, args_of(i)))
        answers = [self._answer(i) for i in range(self.num_envs)]  # all of them, or the next call reads stale ones
        return [_raised(a) for a in answers]

    def get_attr(self, name: str) -> list:
        return self._all("get_attr", lambda i: (name,))

    def set_attr(self, name: str, values: list) -> None:
        self._all("set_attr", lambda i: (name, values[i]))

    def start(self, seed: int, first_episode: int, labels: bool) -> None:
        """As ``Lockstep.start``; worker i also seeds its own sampling from (seed, i)."""
        self._all("start", lambda i: (seed + i, first_episode + i * EPISODE_ID_STRIDE, labels,
                                      int(np.random.SeedSequence([seed, i]).generate_state(1)[0])))

    def collect(self, model: ActorCritic, config: IPOConfig, episodes_left: int) -> tuple[Batch, torch.Tensor]:
        """Every worker's share of the batch (the steps of ``config.batch_steps`` split evenly, the
        episodes left split as evenly), joined in worker order as ``Lockstep`` joins its envs'."""
        buffer = io.BytesIO()
        torch.save({"spec": model_spec(model), "state": model.state_dict()}, buffer)
        weights = buffer.getvalue()
        share = replace(config, batch_steps=math.ceil(config.batch_steps / self.num_envs))
        quotas = [episodes_left // self.num_envs + (i < episodes_left % self.num_envs) for i in range(self.num_envs)]
        parts = [pickle.loads(p) for p in self._all("collect", lambda i: (weights, share, quotas[i])) if p is not None]
        return join([b for b, _ in parts]), torch.cat([s for _, s in parts])

    def close(self) -> None:
        for i, pipe in enumerate(self._pipes):
            try:
                pipe.send(("close", ()))
                self._answer(i)
            except (BrokenPipeError, ConnectionResetError):
                pass  # a dead worker has nothing left to close
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()


def _raised(answer: tuple[str, object]):
    status, value = answer
    if status == "error":
        raise value
    return value


def model_spec(model: ActorCritic) -> tuple[int, int, int, bool]:
    """What builds a network of ``model``'s shape: state size, actions, hidden width, standardised."""
    return int(model.state_dim), int(model.n_actions), int(model.hidden), bool(model.normalize)


def join(batches: list[Batch]) -> Batch:
    """The workers' batches as one, in their order (each keeps its episodes' steps contiguous)."""
    episodes = sum(b.episodes for b in batches)
    imitate = batches[0].imitate_states is not None
    return Batch(
        states=torch.cat([b.states for b in batches]), actions=torch.cat([b.actions for b in batches]),
        logp_old=torch.cat([b.logp_old for b in batches]), advantages=torch.cat([b.advantages for b in batches]),
        returns=torch.cat([b.returns for b in batches]), episode=torch.cat([b.episode for b in batches]),
        successes=sum(b.successes for b in batches), episodes=episodes,
        # Each mean is over its batch's ended episodes: weighted by their number, the mean over all.
        mean_return=sum(b.mean_return * b.episodes for b in batches) / episodes if episodes else 0.0,
        imitate_states=torch.cat([b.imitate_states for b in batches]) if imitate else None,
        imitate_actions=torch.cat([b.imitate_actions for b in batches]) if imitate else None)


def _work(index: int, env_fn, pipe: Connection, parent: Connection) -> None:
    """A worker: its env, a copy of the policy, and the state between batches, until the learner
    says close or is gone."""
    parent.close()
    tie_to_parent()
    # Ctrl-C is the learner's to handle (it keeps the last checkpoint and says how to go on); the
    # workers, daemons, end with it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)  # one worker per core
    try:
        _serve(index, env_fn.fn, pipe)
    except (EOFError, BrokenPipeError, ConnectionResetError):
        pass  # the learner is gone: nobody to answer


def _serve(index: int, env_fn, pipe: Connection) -> None:
    try:
        source = Lockstep(gym.vector.SyncVectorEnv([env_fn], autoreset_mode=gym.vector.AutoresetMode.SAME_STEP))
    except Exception as exc:  # an env that cannot be built: the learner's first question gets why
        pipe.recv()
        _send_error(pipe, index, exc)
        return
    envs, model = source.envs, None
    while True:
        command, args = pipe.recv()
        if command == "close":
            envs.close()
            pipe.send(("ok", None))
            return
        try:
            if command == "spaces":
                value = (envs.single_observation_space, envs.single_action_space)
            elif command == "get_attr":
                value = envs.get_attr(args[0])[0]
            elif command == "set_attr":
                value = envs.set_attr(args[0], [args[1]])
            elif command == "start":
                seed, first_episode, labels, sampling_seed = args
                torch.manual_seed(sampling_seed)
                value = source.start(seed, first_episode, labels)
            elif command == "collect":
                weights, config, quota = args
                saved = torch.load(io.BytesIO(weights), weights_only=True)
                if model is None:
                    with torch.random.fork_rng():  # its initial weights are overwritten: the sampling
                        model = ActorCritic(*saved["spec"])  # stream must not pay for them
                model.load_state_dict(saved["state"])
                # Pickled here, so the learner gets plain copies (torch would send its tensors
                # through shared memory, one file descriptor each).
                value = pickle.dumps(source.collect(model, config, quota)) if quota > 0 else None
            else:
                raise ValueError(f"unknown command '{command}'")
            pipe.send(("ok", value))  # pickled before anything is written: a value that does not pickle is an error
        except (BrokenPipeError, ConnectionResetError):
            raise
        except Exception as exc:  # the learner raises it; the worker keeps serving
            _send_error(pipe, index, exc)


def _send_error(pipe: Connection, index: int, exc: Exception) -> None:
    try:
        pipe.send(("error", exc))
    except (BrokenPipeError, ConnectionResetError):
        raise
    except Exception:  # an exception that does not pickle: its text
        pipe.send(("error", RuntimeError(f"rollout worker {index}: {traceback.format_exc()}")))
