"""DAgger (Ross, Gordon and Bagnell 2011): a student that flies from the camera, taught by the
privileged expert.

Each iteration flies ``episodes_per_iteration`` episodes on the world stream under a mixture:
at every decision the expert's action with probability beta_i (1 in the first iteration, then
``beta_decay`` ** i), else the student's. Every visited state is labelled with the expert's
action (the env computes it, ``labels=True``), the labels are added to everything gathered so
far, and the student is trained again on the whole by cross-entropy. The target is the expert's
choice, or with ``label_temperature_m`` > 0 a soft one: every action weighted by
exp(-(its cost - the best cost) / T), its cost being the metres to go after its best clear
sequence (``Expert.action_costs``). Where two actions are all but equally good, the expert's
pick between them is noise the student cannot see from a frame; the soft target says so.

The student sees what the paper's policy sees, ``fwcli.mdp.policy_state`` (with ``memory``:
also the bank and the previous action), and is the actor of the IPO actor-critic, so
``ipo --init dagger`` can start from it.

The student's agreement with the expert on each iteration's new states, measured before it is
trained on them, is its accuracy on worlds it has never seen; the log records it.

With a ``teacher`` (a trained policy that reads the same state) in the expert's place, the same
loop is policy distillation (Rusu et al. 2016): the teacher's most probable action is the label,
one-hot. An ensemble's mean has near-exact ties between actions its members prefer (12 % of
flight states, docs/deploy.md), which any reduced precision flips; one actor taught its choices
on hard labels draws a boundary there instead, and flies as one network.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from fwcli.cluster import LOCAL, Backend
from fwcli.learning.runs import TrainingRun
from fwcli.learning.trainer import go_on_from, stream_positions, vector_env
from fwcli.mdp import WIND_DIM, WIND_SCALE_MPS
from fwcli.methods.ipo import ActorCritic

LOG_FIELDS = ["iteration", "beta", "episodes", "steps", "successes", "batch_episodes", "success_rate",
              "mean_return", "expert_share", "agreement", "samples", "loss", "train_accuracy", "wall_s"]


@dataclass(frozen=True)
class DaggerConfig:
    episodes: int = 3000
    """Rollout episodes in all (the paper's RL budget)."""
    episodes_per_iteration: int = 250
    beta_decay: float = 0.5
    """beta_i = beta_decay ** i: the expert flies the first iteration alone."""
    memory: bool = False
    """Add the bank and the previous action to the state (``fwcli.mdp.memory_features``)."""
    geometry: bool = False
    """Add the target in turn radii to the state (``fwcli.mdp.geometry_features``)."""
    wind: bool = False
    """Add the wind estimate to the state (``fwcli.mdp.wind_features``)."""
    course_view: bool = False
    """The student reads the depth frame re-projected onto the ground course (its envs' view;
    recorded so that it flies so)."""
    geofence: bool = False
    """The student reads the depth frame with the mission's bounds drawn in as walls (its envs'
    view; recorded so that it flies so)."""
    epochs: int = 4
    """Passes over the aggregated labels after each iteration."""
    lr: float = 1e-3
    minibatch: int = 512
    weight_decay: float = 1e-4
    hidden: int = 256
    episodes_per_world: int = 4
    label_temperature_m: float = 1.0
    """T of the soft targets, metres to go; 0: the expert's action alone (one-hot). Turns of
    30, 45 and 60 deg fly the same first second (the bank command saturates), so they tie
    exactly and share their weight; the three kinds of move (straight, left, right) differ by
    a few metres in most states (docs/dagger.md)."""
    label_aim_m: float = 0.0
    """Metres added to an action's cost, in the labels only, per radian that the course is off
    the target when its first second ends (``Expert.first_facing``). Over open ground the
    expert's costs tie for every action (its cost-to-go lattice is 7-9 m coarse, and a few
    degrees off at 800 m cost less than that), so the soft targets are uniform there and the
    student learns nothing of aiming until the last 150 m, where one that drifted then misses
    the goal disc (docs/dagger.md); the aim breaks such ties towards the target. 0: the costs
    as they are."""
    label_aim_cap_m: float | None = None
    """The most the aim adds to a cost: it adds cap (1 - exp(-aim facing / cap)), aim per radian
    near zero and never more than the cap, so it can reorder actions only within that many
    metres of each other. None: no cap (up to aim x pi, 31 m at aim 10, enough to override real
    cost differences in the hard city, docs/dagger.md). Measured to lose the aim's open-field
    gain too: past the cap every large error costs about the same, so a turn from 90 deg off
    towards the target gains almost nothing."""
    label_aim_ties_m: float | None = None
    """Aim only at decisions where the expert's labels say little: every clear action's cost
    within this many metres of the best (at 1 m, the soft targets' T, no action is weighted more
    than e times another). The aim's full slope there, the costs as they are elsewhere, so it
    never reorders actions that the expert tells apart. None: aim at every decision."""
    normalize: bool = True
    """Standardise the state by the statistics of the first iteration's states."""
    int8_consistency: float = 0.0
    """lambda of the int8 term: each state is also learned with its frame's latent on the int8
    path (its envs' ``info["int8_latent"]``, ``fwcli.deploy.runtime.Int8TwinEncoder``), the same
    target on both, plus lambda x the mean squared difference of the logits on the two. int8's
    error in the latent then flips fewer of the student's choices (docs/deploy.md). 0: none."""
    seed: int = 0

    def __post_init__(self) -> None:
        if self.episodes < 1 or self.episodes_per_iteration < 1 or not 0 <= self.beta_decay <= 1:
            raise ValueError("episodes >= 1, episodes_per_iteration >= 1, 0 <= beta_decay <= 1")
        cap, ties = self.label_aim_cap_m, self.label_aim_ties_m
        if (self.label_temperature_m < 0 or self.label_aim_m < 0 or (cap is not None and not cap > 0)
                or (ties is not None and not ties > 0) or self.int8_consistency < 0):
            raise ValueError("label_temperature_m >= 0, label_aim_m >= 0, label_aim_cap_m > 0, label_aim_ties_m > 0, "
                             "int8_consistency >= 0")

    def beta(self, iteration: int) -> float:
        return self.beta_decay ** iteration

    def to_dict(self) -> dict:
        return asdict(self)


def soft_targets(costs: np.ndarray, temperature_m: float) -> np.ndarray:
    """(N, 8) target distributions from (N, 8) per-action costs (inf: not clear): one-hot on
    the cheapest (ties to the lowest action) when ``temperature_m`` is 0, else a softmax of
    -(cost - best) / T over the finite ones."""
    best = np.argmin(costs, axis=1)
    if temperature_m == 0:
        return np.eye(costs.shape[1], dtype=np.float32)[best]
    gap = costs - costs[np.arange(len(costs)), best][:, None]
    weights = np.where(np.isfinite(gap), np.exp(-np.where(np.isfinite(gap), gap, 0.0) / temperature_m), 0.0)
    return (weights / weights.sum(axis=1, keepdims=True)).astype(np.float32)


Labeller = Callable[[np.ndarray, dict], tuple[np.ndarray, np.ndarray]]
"""(labels, target distributions) of a batch of states, given the envs' info for them."""


def aim_costs(facing: np.ndarray, aim_m: float, cap_m: float | None = None) -> np.ndarray:
    """What the aim adds to each cost: ``aim_m`` per radian of ``facing``, saturating at ``cap_m``
    (``DaggerConfig.label_aim_cap_m``; None: no cap)."""
    if cap_m is None:
        return aim_m * facing
    return cap_m * -np.expm1(-aim_m * facing / cap_m)


def tied(costs: np.ndarray, within_m: float) -> np.ndarray:
    """(N,) whether every clear (finite) action's cost is within ``within_m`` of the best."""
    finite = np.isfinite(costs)
    spread = np.where(finite, costs, -np.inf).max(axis=1) - np.where(finite, costs, np.inf).min(axis=1)
    return finite.any(axis=1) & (spread <= within_m)


def expert_labeller(temperature_m: float, aim_m: float = 0.0, aim_cap_m: float | None = None,
                    aim_ties_m: float | None = None) -> Labeller:
    """The privileged expert's action and soft targets, computed by the envs (``labels=True``);
    with ``aim_m`` > 0 both from its costs plus ``aim_costs`` of ``expert_facing`` (with
    ``aim_ties_m``, only where the costs are ``tied`` within it)."""
    def label(states: np.ndarray, info: dict) -> tuple[np.ndarray, np.ndarray]:
        costs = np.asarray(info["expert_costs"], dtype=np.float64)
        if aim_m == 0:
            return np.asarray(info["expert_action"], dtype=np.int64), soft_targets(costs, temperature_m)
        aim = aim_costs(np.asarray(info["expert_facing"], dtype=np.float64), aim_m, aim_cap_m)
        if aim_ties_m is not None:
            aim = np.where(tied(costs, aim_ties_m)[:, None], aim, 0.0)
        aimed = costs + aim
        expert = np.asarray(info["expert_action"], dtype=np.int64)  # -1 (no state) stays
        return np.where(expert < 0, expert, np.argmin(np.nan_to_num(aimed, nan=np.inf), axis=1)), \
            soft_targets(aimed, temperature_m)
    return label


class SwitchTeacher(nn.Module):
    """A wind switch as one teacher: on each state, the wind student's choice where the state's
    wind estimate is above ``above_mps``, else the calm policy's on the state without it. (The
    switch that flies smooths the estimate; a label has one state, so this one reads it raw.)"""

    def __init__(self, calm: nn.Module, windy: nn.Module, above_mps: float):
        super().__init__()
        self.calm, self.windy, self.above_mps = calm, windy, above_mps
        self.n_actions = windy.n_actions

    def pi(self, states: torch.Tensor) -> torch.Tensor:
        wind = WIND_SCALE_MPS * torch.linalg.vector_norm(states[:, -WIND_DIM:], dim=-1)
        calm = self.calm.pi(states[:, :-WIND_DIM]).softmax(-1)
        windy = self.windy.pi(states).softmax(-1)
        return torch.where((wind > self.above_mps)[:, None], windy, calm)


def teacher_labeller(teacher: nn.Module, by_kind: dict[str, nn.Module] | None = None) -> Labeller:
    """A trained policy's most probable action (``teacher.pi`` over the same state), one-hot; with
    ``by_kind``, on the worlds of each kind in it that kind's teacher's instead (specialists
    distilled into one student). An env's kind is what its last reset said (``info["kind"]``, a
    stream env's; a vector env masks it with ``info["_kind"]`` to the envs that reset). Where the
    envs give each frame's clean latent (``info["clean_latent"]``), the teachers read the state with
    it in the latent's place: the student learns from an estimate what they choose on the clean frame."""
    teachers = [teacher, *(by_kind or {}).values()]
    for t in teachers:
        t.eval()
    kinds = np.zeros(0, dtype=object)

    def label(states: np.ndarray, info: dict) -> tuple[np.ndarray, np.ndarray]:
        nonlocal kinds
        if len(kinds) != len(states):
            kinds = np.full(len(states), None, dtype=object)
        if "kind" in info:
            reset = np.asarray(info.get("_kind", np.ones(len(states), dtype=bool)), dtype=bool)
            kinds[reset] = np.asarray(info["kind"], dtype=object)[reset]
        if "clean_latent" in info:  # the latent comes first in the state
            latent = np.asarray(info["clean_latent"], dtype=np.float32)
            states = np.concatenate([latent, states[:, latent.shape[1]:]], axis=1)
        actions = student_actions(teacher, states)
        for kind, specialist in (by_kind or {}).items():
            here = kinds == kind
            if here.any():
                actions[here] = student_actions(specialist, states[here])
        return actions, np.eye(teacher.n_actions, dtype=np.float32)[actions]
    return label


class Aggregate:
    """Every labelled state so far (state, the expert's action, the target distribution, and
    with ``twins`` the state on the int8 path), in arrays that grow by doubling."""

    def __init__(self, state_dim: int, n_actions: int = 8, twins: bool = False):
        self.states = np.zeros((0, state_dim), dtype=np.float32)
        self.labels = np.zeros(0, dtype=np.int64)
        self.targets = np.zeros((0, n_actions), dtype=np.float32)
        self.twins = np.zeros((0, state_dim), dtype=np.float32) if twins else None
        self.n = 0

    def add(self, states: np.ndarray, labels: np.ndarray, targets: np.ndarray | None = None,
            twins: np.ndarray | None = None) -> None:
        """``targets`` default to the one-hot of ``labels``; ``twins`` are due if the aggregate keeps them."""
        if targets is None:
            targets = np.eye(self.targets.shape[1], dtype=np.float32)[labels]
        if (twins is None) != (self.twins is None):
            raise ValueError("int8 twins are given for every state of an aggregate that keeps them, or never")
        need = self.n + len(states)
        new = {"states": states, "labels": labels, "targets": targets, **({} if twins is None else {"twins": twins})}
        if need > len(self.states):
            size = max(need, 2 * len(self.states), 1024)
            for name in new:
                a = getattr(self, name)
                grown = np.zeros((size - self.n, *a.shape[1:]), dtype=a.dtype)
                setattr(self, name, np.concatenate([a[:self.n], grown]))
        for name, values in new.items():
            getattr(self, name)[self.n:need] = values
        self.n = need

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.states[:self.n], self.labels[:self.n], self.targets[:self.n]

    def twin_states(self) -> np.ndarray | None:
        return None if self.twins is None else self.twins[:self.n]


def mixture_actions(student: np.ndarray, expert: np.ndarray, beta: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Per decision, the expert's action with probability beta, else the student's; and where
    the expert's was taken."""
    from_expert = rng.random(len(student)) < beta
    return np.where(from_expert, expert, student), from_expert


def student_actions(model: ActorCritic, states: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return torch.argmax(model.pi(torch.from_numpy(states)), dim=-1).numpy()


def fit(model: ActorCritic, opt: torch.optim.Optimizer, states: np.ndarray, labels: np.ndarray,
        targets: np.ndarray, epochs: int, minibatch: int, generator: torch.Generator,
        twins: np.ndarray | None = None, consistency: float = 0.0) -> tuple[float, float]:
    """Cross-entropy of the actor to the target distributions, ``epochs`` passes; with ``twins``
    (each state on the int8 path) the same on them, plus ``consistency`` x the mean squared
    difference of the logits on the two. Returns the last pass's mean loss and the accuracy on
    the expert's actions after it."""
    x, y, p = torch.from_numpy(states), torch.from_numpy(labels), torch.from_numpy(targets)
    x8 = None if twins is None else torch.from_numpy(twins)
    loss_fn = nn.CrossEntropyLoss()  # with class probabilities as the target
    mean = 0.0
    for _ in range(epochs):
        order = torch.randperm(len(y), generator=generator)
        total = 0.0
        for start in range(0, len(y), minibatch):
            idx = order[start:start + minibatch]
            logits = model.pi(x[idx])
            loss = loss_fn(logits, p[idx])
            if x8 is not None:
                logits8 = model.pi(x8[idx])
                loss = loss + loss_fn(logits8, p[idx]) + consistency * ((logits - logits8) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        mean = total / len(y)
    with torch.no_grad():
        accuracy = float((torch.argmax(model.pi(x), dim=-1) == y).float().mean())
    return mean, accuracy


@dataclass
class Rollouts:
    states: np.ndarray
    labels: np.ndarray
    targets: np.ndarray
    """The target distribution at each state (its label's one-hot, or the expert's soft one)."""
    student: np.ndarray
    """The student's own choice at each state (before this iteration's training)."""
    twins: np.ndarray | None
    """Each state with its frame's int8-path latent (None: the envs give none)."""
    episodes: int
    successes: int
    expert_share: float
    mean_return: float


def roll_out(envs: gym.vector.VectorEnv, model: ActorCritic, obs: np.ndarray, info: dict, beta: float,
             episodes: int, rng: np.random.Generator, ep_return: np.ndarray,
             label: Labeller) -> tuple[Rollouts, np.ndarray, dict]:
    """Step every env under the mixture until ``episodes`` episodes have ended. Returns the
    labelled states and the envs' current observations and info (episodes carry on into the
    next iteration, as a vector env does)."""
    states, taught, targets, chosen, twins = [], [], [], [], []
    done_count = successes = expert_steps = steps = 0
    returns: list[float] = []
    while done_count < episodes:
        labels, target = label(obs, info)
        student = student_actions(model, obs)
        action, from_expert = mixture_actions(student, labels, beta, rng)
        states.append(obs.copy())
        if "int8_latent" in info:  # the latent comes first in the state
            latent = np.asarray(info["int8_latent"], dtype=np.float32)
            twins.append(np.concatenate([latent, obs[:, latent.shape[1]:]], axis=1))
        taught.append(labels)
        targets.append(target)
        chosen.append(student)
        expert_steps += int(from_expert.sum())
        steps += len(action)
        obs, reward, terminated, truncated, info = envs.step(action)
        ep_return += reward
        for i in np.flatnonzero(terminated | truncated):
            done_count += 1
            successes += info["final_info"]["outcome"][i] == "success"
            returns.append(float(ep_return[i]))
            ep_return[i] = 0.0
    if twins and len(twins) != len(states):
        raise ValueError("some envs' info lacked the int8 latent")
    out = Rollouts(np.concatenate(states), np.concatenate(taught), np.concatenate(targets), np.concatenate(chosen),
                   np.concatenate(twins) if twins else None, done_count, successes, expert_steps / max(steps, 1),
                   float(np.mean(returns)) if returns else 0.0)
    return out, obs, info


def train_dagger(config: DaggerConfig, out: Path, env_fns, on_iteration=None, manifest: dict | None = None,
                 backend: Backend = LOCAL, teacher: nn.Module | None = None,
                 kind_teachers: dict[str, nn.Module] | None = None) -> Path:
    """Run DAgger into ``out`` (resuming a run there); returns the final student's path.
    ``backend``: where the envs run (processes here, or Ray actors); never what they do.
    ``teacher``: label with this policy's actions (distillation; its envs need no expert labels)
    instead of the expert's; ``kind_teachers``: on worlds of these kinds, with theirs."""
    run = TrainingRun(out, LOG_FIELDS, "checkpoint.pt", manifest)
    envs = vector_env(env_fns, backend)
    torch.manual_seed(config.seed)  # after the envs: building them may draw on torch's generator
    state_dim = envs.single_observation_space.shape[0]
    n_actions = int(envs.single_action_space.n)
    model = ActorCritic(state_dim, n_actions, config.hidden, config.normalize)
    policy_config = {"state_dim": state_dim, "n_actions": n_actions, "hidden": model.hidden,
                     "memory": config.memory, "geometry": config.geometry, "normalize": config.normalize,
                     **({"wind": True} if config.wind else {}),
                     **({"course_view": True} if config.course_view else {}),
                     **({"geofence": True} if config.geofence else {})}
    opt = torch.optim.AdamW(model.pi.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    generator = torch.Generator().manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    data = Aggregate(state_dim, n_actions, twins=config.int8_consistency > 0)
    iteration = episodes_done = steps = 0
    wall = 0.0
    data_path = out / "aggregate.npz"
    if run.checkpoint_path.is_file():
        state = torch.load(run.checkpoint_path, map_location="cpu", weights_only=True)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["opt"])
        generator.set_state(state["generator"])
        rng = np.random.default_rng(int(state["rng_seed"]))
        iteration, episodes_done, steps, wall = (int(state["iteration"]), int(state["episodes"]),
                                                 int(state["steps"]), float(state["wall_s"]))
        with np.load(data_path) as saved:  # written before the checkpoint: it may hold more
            n = int(state["samples"])
            targets = saved["targets"][:n] if "targets" in saved else None  # a run from before soft targets
            twins = saved["twins"][:n] if "twins" in saved else None
            data.add(saved["states"][:n], saved["labels"][:n], targets, twins)
        go_on_from(envs, state)
    run.resume("iteration", iteration)
    # A resumed run starts its envs' episodes afresh (their seeds move on with the iteration),
    # its streams where they were.
    obs, info = envs.reset(seed=config.seed + 1000 * iteration)
    ep_return = np.zeros(len(env_fns))
    label = (expert_labeller(config.label_temperature_m, config.label_aim_m, config.label_aim_cap_m,
                             config.label_aim_ties_m) if teacher is None
             else teacher_labeller(teacher, kind_teachers))
    while episodes_done < config.episodes:
        t0 = time.perf_counter()
        beta = config.beta(iteration)
        before = episodes_done
        batch = min(config.episodes_per_iteration, config.episodes - episodes_done)
        got, obs, info = roll_out(envs, model, obs, info, beta, batch, rng, ep_return, label)
        agreement = float((got.student == got.labels).mean())
        if config.normalize and data.n == 0:
            model.pi[0].fit(got.states)
        if data.twins is not None and got.twins is None:
            raise ValueError("int8_consistency needs envs whose encoder has an int8 twin")
        data.add(got.states, got.labels, got.targets, got.twins if data.twins is not None else None)
        loss, accuracy = fit(model, opt, *data.arrays(), config.epochs, config.minibatch, generator,
                             data.twin_states(), config.int8_consistency)
        iteration += 1
        episodes_done += got.episodes
        steps += len(got.labels)
        wall += time.perf_counter() - t0
        row = {"iteration": iteration, "beta": round(beta, 6), "episodes": episodes_done, "steps": steps,
               "successes": got.successes, "batch_episodes": got.episodes,
               "success_rate": got.successes / max(got.episodes, 1), "mean_return": round(got.mean_return, 2),
               "expert_share": round(got.expert_share, 4), "agreement": round(agreement, 4), "samples": data.n,
               "loss": round(loss, 4), "train_accuracy": round(accuracy, 4), "wall_s": round(wall, 1)}
        run.log(row)
        _save_aggregate(run, data, data_path)
        checkpoint = {"model": model.state_dict(), "opt": opt.state_dict(), "generator": generator.get_state(),
                      "rng_seed": int(rng.integers(2**62)), "iteration": iteration, "episodes": episodes_done,
                      "steps": steps, "wall_s": wall, "samples": data.n, "worlds_drawn": stream_positions(envs)}
        rng = np.random.default_rng(checkpoint["rng_seed"])  # what a resumed run would draw from
        run.checkpoint(functools.partial(torch.save, checkpoint))
        run.snapshot(model, before, episodes_done, policy_config, steps)
        if on_iteration is not None:
            on_iteration(row)
    envs.close()
    return run.finish(model, {**(manifest or {}), "config": policy_config, "algorithm": config.to_dict(),
                              "method": "dagger", "episodes": episodes_done, "steps": steps,
                              "labels": data.n, "wall_s": round(wall, 1)})


def _save_aggregate(run: TrainingRun, data: Aggregate, path: Path) -> None:
    states, labels, targets = data.arrays()
    twins = {} if data.twins is None else {"twins": data.twin_states()}
    run.checkpoint(lambda fh: np.savez(fh, states=states, labels=labels, targets=targets, **twins), path)
