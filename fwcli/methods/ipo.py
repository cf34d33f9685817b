"""Inverse PPO (IPO), the paper's method, and PPO as the same code with its extras off.

Read top to bottom: the config, the policy, GAE, the state-distribution ratio sigma, the
entropy weight, the loss, one update, and the training loop.

Our reading of the paper (Chai et al., arXiv 2411.18009, Eqs. 18-20, 24), in docs/ipo.md:
- The surrogate is min(rho_t sigma_t A_t, clip(rho_t, 1 - eps, 1 + eps) A_t), where rho_t is
  the action probability ratio pi_new(a_t|s_t) / pi_old(a_t|s_t) and sigma_t estimates the
  ratio of state distributions pi_new(s_t) / pi_old(s_t) as the product of rho over the earlier
  steps of the same episode, clipped to [1 / sigma_clip, sigma_clip] and not differentiated.
- The entropy weight adapts to the batch: w2 * (successful episodes / episodes in the batch)
  (Eq. 20); the return-based form (Eq. 19, our reading: w2 * clip(mean return / return_scale,
  0, 1)) and a fixed weight are options.
- The loss is L_clip - w1 L_vf + w2' L_ent, maximised.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

IMITATION_MODES = ("none", "buffer", "expert")


@dataclass(frozen=True)
class IPOConfig:
    """Hyperparameters; defaults from the paper's Table I where it gives them."""

    lr: float = 3e-4
    gamma: float = 0.95
    gae_lambda: float = 0.95
    """Not in Table I: the common choice."""
    clip: float = 0.3
    epochs: int = 2
    batch_steps: int = 2048
    """Environment steps per update."""
    minibatch: int = 256
    """Not in Table I."""
    value_coef: float = 0.5
    """w1."""
    entropy_coef: float = 0.1
    """w2."""
    entropy_mode: str = "success"
    """'success' (Eq. 20), 'return' (Eq. 19) or 'fixed'."""
    return_scale: float = 100.0
    """For entropy_mode 'return': the mean return at which the weight reaches w2."""
    use_sigma: bool = True
    """False: plain PPO."""
    sigma_clip: float = 2.0
    hidden: int = 256
    max_grad_norm: float = 0.5
    episodes: int = 3000
    seed: int = 0
    critic_warmup_updates: int = 0
    """Updates in which only the critic learns: an actor initialised from a student keeps what
    it knows until the value estimates behind its advantages mean something."""
    imitation: str = "none"
    """The soft imitation term (our reading of the journal version, docs/ipo.md): 'buffer', the
    cross-entropy to actions of our own successful episodes; 'expert', to the expert's labels of
    the batch's states; 'none'."""
    imitation_weight: float = 0.0
    """lambda_0 of the term; lambda_k = lambda_0 * imitation_decay ** k at update k."""
    imitation_decay: float = 0.97
    buffer_size: int = 50_000
    """States kept from successful episodes (the newest), for imitation 'buffer'."""

    def __post_init__(self) -> None:
        if self.entropy_mode not in ("success", "return", "fixed"):
            raise ValueError("entropy_mode must be 'success', 'return' or 'fixed'")
        if self.imitation not in IMITATION_MODES:
            raise ValueError(f"imitation must be one of {', '.join(IMITATION_MODES)}")
        if self.imitation_weight < 0 or not 0 < self.imitation_decay <= 1 or self.critic_warmup_updates < 0:
            raise ValueError("imitation_weight >= 0, 0 < imitation_decay <= 1, critic_warmup_updates >= 0")
        if self.sigma_clip < 1.0 or not 0 < self.clip < 1 or not 0 < self.gamma <= 1:
            raise ValueError("sigma_clip >= 1, 0 < clip < 1, 0 < gamma <= 1")

    def to_dict(self) -> dict:
        return asdict(self)


class Standardize(nn.Module):
    """(x - mean) / scale per feature, from fixed statistics (buffers, saved with the weights):
    without it the two target features drown among 256 latent dimensions of their own scale."""

    def __init__(self, dim: int):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("scale", torch.ones(dim))

    def fit(self, states: np.ndarray) -> None:
        """Take the statistics of ``states`` (N, dim); constant features keep a scale of 1."""
        std = states.std(axis=0)
        self.mean.copy_(torch.from_numpy(states.mean(axis=0)))
        self.scale.copy_(torch.from_numpy(np.where(std > 1e-6, std, 1.0)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.scale


class ActorCritic(nn.Module):
    """Separate MLPs for the policy (8 logits) and the value, over the flat state; with
    ``normalize``, both read it through one ``Standardize`` (``actor.pi[0]``)."""

    def __init__(self, state_dim: int, n_actions: int = 8, hidden: int = 256, normalize: bool = False):
        super().__init__()
        self.state_dim, self.n_actions, self.hidden, self.normalize = state_dim, n_actions, hidden, normalize
        first = [Standardize(state_dim)] if normalize else []

        def mlp(out: int) -> nn.Sequential:
            return nn.Sequential(*first, nn.Linear(state_dim, hidden), nn.Tanh(), nn.Linear(hidden, hidden),
                                 nn.Tanh(), nn.Linear(hidden, out))

        self.pi = mlp(n_actions)
        self.v = mlp(1)
        with torch.no_grad():  # near-uniform initial policy
            self.pi[-1].weight.mul_(0.01)
            self.pi[-1].bias.zero_()

    def dist(self, state: torch.Tensor) -> Categorical:
        return Categorical(logits=self.pi(state))

    def value(self, state: torch.Tensor) -> torch.Tensor:
        return self.v(state).squeeze(-1)


class MeanPolicy(nn.Module):
    """An ensemble's actor: the log of its members' mean action probabilities. Students of one
    recipe differ a lot from seed to seed and from one checkpoint to the next (docs/dagger.md);
    the mean keeps what they agree on. Over one state, so one encoder latent serves them all."""

    def __init__(self, members: list[nn.Module]):
        super().__init__()
        self.members = nn.ModuleList(members)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        logp = torch.stack([torch.log_softmax(m(state), dim=-1) for m in self.members])
        return torch.logsumexp(logp, dim=0) - math.log(len(self.members))


class Ensemble(nn.Module):
    """Actor-critics flown as one policy (``MeanPolicy``); only their actors are kept."""

    def __init__(self, members: list[ActorCritic]):
        super().__init__()
        first = members[0]
        self.state_dim, self.n_actions, self.hidden, self.normalize = (first.state_dim, first.n_actions,
                                                                        first.hidden, first.normalize)
        self.pi = MeanPolicy([m.pi for m in members])


# -- advantages ------------------------------------------------------------------------------


def gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray, terminated: np.ndarray,
        ends: np.ndarray, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation over a batch of consecutive steps of one env.

    ``next_values[t]`` is V(s_{t+1}), zeroed by ``terminated`` (success, collision) but kept
    for a truncation (timeout), so a time limit is not mistaken for failure; ``ends`` marks the
    last step of each episode, where the recursion restarts. Returns (advantages, returns).
    """
    adv = np.zeros(len(rewards), dtype=np.float64)
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        bootstrap = 0.0 if terminated[t] else next_values[t]
        delta = rewards[t] + gamma * bootstrap - values[t]
        running = delta + (0.0 if ends[t] else gamma * lam * running)
        adv[t] = running
    return adv, adv + values


def episode_sigma(log_rho: torch.Tensor, episode: torch.Tensor, clip: float) -> torch.Tensor:
    """sigma_t = prod_{k < t, same episode} rho_k, clipped to [1 / clip, clip], no gradient.

    ``log_rho`` and ``episode`` are per step in time order (steps of an episode contiguous).
    """
    log_rho = log_rho.detach()
    out = torch.zeros_like(log_rho)
    start = 0
    ids = episode.tolist()
    for i in range(1, len(ids) + 1):
        if i == len(ids) or ids[i] != ids[start]:
            seg = log_rho[start:i]
            # exclusive cumulative sum: the product over the *earlier* steps
            out[start:i] = torch.cumsum(seg, 0) - seg
            start = i
    bound = math.log(clip)
    return torch.exp(out.clamp(-bound, bound))


def entropy_weight(config: IPOConfig, successes: int, episodes: int, mean_return: float) -> float:
    """w2' for this batch."""
    if config.entropy_mode == "fixed":
        return config.entropy_coef
    if config.entropy_mode == "success":
        return config.entropy_coef * (successes / episodes if episodes else 0.0)
    return config.entropy_coef * float(np.clip(mean_return / config.return_scale, 0.0, 1.0))


def surrogate(rho: torch.Tensor, sigma: torch.Tensor, adv: torch.Tensor, clip: float) -> torch.Tensor:
    """Per-step IPO surrogate min(rho sigma A, clip(rho) A) (sigma = 1: PPO's)."""
    return torch.min(rho * sigma * adv, torch.clamp(rho, 1.0 - clip, 1.0 + clip) * adv)


def imitation_loss(logits: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """Mean cross-entropy of the policy to the imitated actions (its gradient with respect to
    the logits is (softmax - one_hot) / N)."""
    return nn.functional.cross_entropy(logits, actions)


def imitation_weight(config: IPOConfig, update_index: int) -> float:
    """lambda_k for update ``update_index`` (0-based); 0 when there is no imitation term."""
    if config.imitation == "none":
        return 0.0
    return config.imitation_weight * config.imitation_decay ** update_index


@dataclass
class Batch:
    """One update's experience, steps of each episode contiguous and in time order."""

    states: torch.Tensor
    actions: torch.Tensor
    logp_old: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    episode: torch.Tensor
    successes: int
    episodes: int
    mean_return: float
    imitate_states: torch.Tensor | None = None
    imitate_actions: torch.Tensor | None = None
    """What the imitation term pulls the policy towards (expert labels or the buffer's)."""


def loss_terms(model: ActorCritic, batch: Batch, idx: torch.Tensor, sigma: torch.Tensor, config: IPOConfig,
               w_ent: float, w_imit: float = 0.0, imit_idx: torch.Tensor | None = None,
               critic_only: bool = False) -> tuple[torch.Tensor, dict[str, float]]:
    """The loss to minimise on minibatch ``idx``: -(L_clip - w1 L_vf + w2' L_ent) + lambda L_imit,
    L_imit on the imitation pairs ``imit_idx``; ``critic_only``: w1 L_vf alone (the warm-up)."""
    l_vf = ((model.value(batch.states[idx]) - batch.returns[idx]) ** 2).mean()
    if critic_only:
        return config.value_coef * l_vf, {"clip": 0.0, "value": l_vf.item(), "entropy": 0.0, "imitation": 0.0}
    dist = model.dist(batch.states[idx])
    logp = dist.log_prob(batch.actions[idx])
    rho = torch.exp(logp - batch.logp_old[idx])
    adv = batch.advantages[idx]
    adv = (adv - adv.mean()) / (adv.std() + 1e-8) if len(idx) > 1 else adv
    l_clip = surrogate(rho, sigma[idx], adv, config.clip).mean()
    l_ent = dist.entropy().mean()
    loss = -(l_clip - config.value_coef * l_vf + w_ent * l_ent)
    l_imit = torch.zeros(())
    if w_imit > 0 and imit_idx is not None and len(imit_idx):
        l_imit = imitation_loss(model.pi(batch.imitate_states[imit_idx]), batch.imitate_actions[imit_idx])
        loss = loss + w_imit * l_imit
    return loss, {"clip": l_clip.item(), "value": l_vf.item(), "entropy": l_ent.item(), "imitation": l_imit.item()}


def update(model: ActorCritic, opt: torch.optim.Optimizer, batch: Batch, config: IPOConfig,
           generator: torch.Generator, update_index: int = 0) -> dict[str, float]:
    """K epochs of minibatch steps on one batch. sigma is recomputed from the current policy at
    the start of each epoch (it needs every earlier step of an episode, not just the minibatch).
    ``update_index`` (0-based) sets the warm-up and the imitation weight's decay."""
    w_ent = entropy_weight(config, batch.successes, batch.episodes, batch.mean_return)
    w_imit = imitation_weight(config, update_index)
    critic_only = update_index < config.critic_warmup_updates
    n_imit = 0 if batch.imitate_actions is None else len(batch.imitate_actions)
    n = len(batch.actions)
    stats: dict[str, float] = {}
    for _ in range(config.epochs):
        if config.use_sigma:
            with torch.no_grad():
                log_rho = model.dist(batch.states).log_prob(batch.actions) - batch.logp_old
            sigma = episode_sigma(log_rho, batch.episode, config.sigma_clip)
        else:
            sigma = torch.ones(n)
        order = torch.randperm(n, generator=generator)
        for start in range(0, n, config.minibatch):
            idx = order[start:start + config.minibatch]
            imit_idx = torch.randint(n_imit, (len(idx),), generator=generator) if n_imit else None
            loss, stats = loss_terms(model, batch, idx, sigma, config, w_ent, w_imit, imit_idx, critic_only)
            opt.zero_grad()
            loss.backward()
            # Clip the two heads apart: the value loss is in return units squared (returns run to
            # the hundreds here) and would otherwise shrink every policy step to nothing.
            nn.utils.clip_grad_norm_(model.pi.parameters(), config.max_grad_norm)
            nn.utils.clip_grad_norm_(model.v.parameters(), config.max_grad_norm)
            opt.step()
        stats["sigma_mean"] = float(sigma.mean())
    stats["entropy_weight"] = w_ent
    stats["imitation_weight"] = 0.0 if critic_only else w_imit
    return stats
