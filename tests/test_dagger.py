"""DAgger: labels belong to the states they label, the mixture, the aggregate, resume, and a
student that learns a scripted expert on a toy world until it succeeds as the expert does."""

from __future__ import annotations

import csv
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from torch import nn

from fwcli.learning.dagger import (
    Aggregate,
    DaggerConfig,
    aim_costs,
    expert_labeller,
    fit,
    mixture_actions,
    soft_targets,
    tied,
    train_dagger,
)
from fwcli.methods.ipo import ActorCritic, Standardize

LIMIT = 6


class Corridor(gym.Env):
    """A walk on a line to a goal: step +1 (action 0) or -1 (action 1), anything else stands
    still. The state is (goal - x) / LIMIT; the scripted expert steps towards the goal. Leaving
    |goal - x| <= LIMIT fails, reaching the goal succeeds, 3 * LIMIT steps time out."""

    observation_space = spaces.Box(-2.0, 2.0, (1,), np.float32)
    action_space = spaces.Discrete(8)
    worlds_drawn = None  # what the trainers ask of their envs: no stream of worlds here

    @staticmethod
    def expert(state: np.ndarray) -> np.ndarray:
        return np.where(np.asarray(state)[..., 0] > 0, 0, 1)

    def costs(self) -> np.ndarray:
        """Steps to go after each action (as ``Expert.action_costs``: the argmin is the expert's)."""
        after = np.array([self.x + {0: 1, 1: -1}.get(a, 0) for a in range(8)])
        return np.abs(self.goal - after).astype(np.float64)

    def _obs(self) -> np.ndarray:
        return np.array([(self.goal - self.x) / LIMIT], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = 0, 0
        self.goal = int(self.np_random.choice([-4, -3, -2, 2, 3, 4]))
        obs = self._obs()
        return obs, {"expert_action": int(self.expert(obs)), "expert_costs": self.costs()}

    def step(self, action):
        self.x += {0: 1, 1: -1}.get(int(action), 0)
        self.t += 1
        obs = self._obs()
        outcome = "success" if self.x == self.goal else "out_of_bounds" if abs(self.goal - self.x) > LIMIT else None
        truncated = outcome is None and self.t >= 3 * LIMIT
        if truncated:
            outcome = "timeout"
        ended = outcome is not None
        info = {"outcome": outcome, "expert_action": -1 if ended else int(self.expert(obs)),
                "expert_costs": np.full(8, np.nan) if ended else self.costs()}
        return obs, float(outcome == "success"), outcome not in (None, "timeout"), truncated, info


def test_the_mixture_takes_the_expert_with_probability_beta():
    rng = np.random.default_rng(0)
    student, expert = np.zeros(20_000, dtype=int), np.ones(20_000, dtype=int)
    for beta in (0.0, 0.25, 1.0):
        action, from_expert = mixture_actions(student, expert, beta, rng)
        assert np.array_equal(action, np.where(from_expert, 1, 0))
        assert abs(from_expert.mean() - beta) < 0.015  # 3 sigma of a binomial mean at n = 20000


def test_the_aggregate_keeps_every_batch_in_order():
    data = Aggregate(2)
    batches = [(np.full((n, 2), k, dtype=np.float32), np.full(n, k)) for k, n in enumerate((3, 1500, 7))]
    for s, y in batches:
        data.add(s, y)
    states, labels, targets = data.arrays()
    assert data.n == 1510 and len(states) == 1510
    assert np.array_equal(labels, np.concatenate([y for _, y in batches]))
    assert np.array_equal(states[:, 0], labels.astype(np.float32))
    assert np.array_equal(targets.argmax(axis=1), labels) and np.all(targets.sum(axis=1) == 1.0)


def test_soft_targets_weigh_each_action_by_its_cost_gap():
    costs = np.array([[30.0, 10.0, np.inf, 20.0, 10.0, np.inf, np.inf, 50.0]])
    w = np.exp(-np.array([20.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 40.0]) / 10.0) * np.array([1, 1, 0, 1, 1, 0, 0, 1])
    np.testing.assert_allclose(soft_targets(costs, 10.0)[0], w / w.sum(), rtol=1e-6)
    # T = 0: the expert's own choice, ties to the lowest action, as its argmin takes.
    assert soft_targets(costs, 0.0)[0].tolist() == [0, 1, 0, 0, 0, 0, 0, 0]
    # Costs near -1e6 (sequences that reach the goal) lose no precision: only gaps count.
    np.testing.assert_allclose(soft_targets(costs - 1e6, 10.0), soft_targets(costs, 10.0), rtol=1e-6)


def test_aimed_labels_add_the_aim_per_radian_of_facing_to_the_costs():
    """Hand-computed: aim 10 m per radian, T = 1 m. Row 0 ties every cost, so the facing alone
    decides; row 1 has clear costs and the aim on top; row 2 is a state after an episode's end
    (the expert's -1), which stays -1."""
    inf, nan = np.inf, np.nan
    info = {"expert_costs": np.array([[5.0] * 8, [0, 2, inf, 2, inf, 2, inf, 0], [nan] * 8]),
            "expert_facing": np.array([[0.2, 0.1, 0.3, 0.1, 0.3, 0.1, 0.3, 0.2], [1.0, 0, 0, 0, 0, 0, 0, 1.0],
                                       [nan] * 8]),
            "expert_action": np.array([0, 0, -1])}
    with np.errstate(invalid="ignore"):  # row 2 has no costs, so no target either
        labels, targets = expert_labeller(1.0, 10.0)(np.zeros((3, 4)), info)
    assert labels.tolist() == [1, 1, -1]  # the first of the cheapest aimed, not the expert's own 0
    # Row 0: aimed costs 7, 6, 8, 6, 8, 6, 8, 7, so weights e^-1, 1, e^-2, ...
    w = np.array([math.exp(-1), 1, math.exp(-2), 1, math.exp(-2), 1, math.exp(-2), math.exp(-1)])
    np.testing.assert_allclose(targets[0], w / w.sum(), rtol=1e-6)
    # Row 1: aimed 10, 2, inf, 2, inf, 2, inf, 10: the left turns share all but e^-8 of it.
    w = np.array([math.exp(-8), 1, 0, 1, 0, 1, 0, math.exp(-8)])
    np.testing.assert_allclose(targets[1], w / w.sum(), rtol=1e-6)
    # Capped at 3 m: a facing f adds 3 (1 - e^(-10 f / 3)), never more than 3 m.
    np.testing.assert_allclose(aim_costs(np.array([0.0, 0.1, 1.0, math.pi]), 10.0, 3.0),
                               [0.0, 3 * (1 - math.exp(-1 / 3)), 3 * (1 - math.exp(-10 / 3)),
                                3 * (1 - math.exp(-10 * math.pi / 3))], rtol=1e-12)
    with np.errstate(invalid="ignore"):
        capped, capped_targets = expert_labeller(1.0, 10.0, 3.0)(np.zeros((3, 4)), info)
    assert capped.tolist() == [1, 1, -1]
    # Row 1 aimed: straight and keep 0 + 2.893, the left turns 2 + 0: gap 0.893 m, not 8.
    gap = 3 * (1 - math.exp(-10 / 3)) - 2
    w = np.array([math.exp(-gap), 1, 0, 1, 0, 1, 0, math.exp(-gap)])
    np.testing.assert_allclose(capped_targets[1], w / w.sum(), rtol=1e-6)
    # No aim: the expert's own action and the costs' own targets.
    with np.errstate(invalid="ignore"):
        plain, plain_targets = expert_labeller(1.0)(np.zeros((3, 4)), info)
    assert plain.tolist() == [0, 0, -1]
    np.testing.assert_allclose(plain_targets[:2], soft_targets(info["expert_costs"][:2], 1.0))


def test_aim_only_at_ties_leaves_costs_the_expert_tells_apart():
    """Hand-made: with the gate at 1 m, row 0 (every cost 5) is tied and aimed as without the
    gate; row 1 (costs 0 and 2 m apart) is not, so its labels are the costs' own; row 2 spreads
    0.9 m over its clear actions (inf ones do not count) and is aimed."""
    inf, nan = np.inf, np.nan
    costs = np.array([[5.0] * 8, [0, 2, inf, 2, inf, 2, inf, 0], [0.9, 0, inf, 0, inf, 0, inf, 0.9], [nan] * 8])
    facing = np.array([[0.2, 0.1, 0.3, 0.1, 0.3, 0.1, 0.3, 0.2], [1.0, 0, 0, 0, 0, 0, 0, 1.0],
                       [0, 1.0, 0, 1.0, 0, 1.0, 0, 0], [nan] * 8])
    assert tied(costs, 1.0).tolist() == [True, False, True, False]
    info = {"expert_costs": costs, "expert_facing": facing, "expert_action": np.array([0, 0, 1, -1])}
    with np.errstate(invalid="ignore"):
        labels, targets = expert_labeller(1.0, 10.0, aim_ties_m=1.0)(np.zeros((4, 4)), info)
        everywhere, everywhere_targets = expert_labeller(1.0, 10.0)(np.zeros((4, 4)), info)
    assert labels.tolist() == [1, 0, 0, -1]  # row 2: straight aimed at 0.9 beats the turns' 0 + 10
    np.testing.assert_allclose(targets[0], everywhere_targets[0])
    np.testing.assert_allclose(targets[1], soft_targets(costs[1:2], 1.0)[0])
    # Row 2 aimed: 0.9, 10, inf, 10, inf, 10, inf, 0.9: straight and keep share all but 3 e^-9.1.
    w = np.array([1, math.exp(-9.1), 0, math.exp(-9.1), 0, math.exp(-9.1), 0, 1])
    np.testing.assert_allclose(targets[2], w / w.sum(), rtol=1e-6)
    assert everywhere.tolist()[1] == 1  # without the gate the aim overrides row 1's 2 m


def test_fit_to_a_soft_target_reproduces_the_distribution():
    """Cross-entropy to a distribution q is least where the policy is q: one input state, and
    the trained policy's probabilities come out as q."""
    torch.manual_seed(0)
    q = np.array([0.5, 0.3, 0.2, 0, 0, 0, 0, 0], dtype=np.float32)
    x = np.zeros((256, 1), dtype=np.float32)
    model = ActorCritic(1, 8, 16)
    opt = torch.optim.Adam(model.pi.parameters(), lr=1e-2)
    fit(model, opt, x, np.zeros(256, dtype=np.int64), np.tile(q, (256, 1)), 200, 256, torch.Generator().manual_seed(0))
    with torch.no_grad():
        p = torch.softmax(model.pi(torch.zeros(1, 1)), -1)[0].numpy()
    np.testing.assert_allclose(p[:3], q[:3], atol=0.01)


def test_standardize_maps_its_states_to_zero_mean_unit_scale():
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.normal(5.0, 3.0, 1000), np.full(1000, 2.0), rng.uniform(0, 0.01, 1000)])
    layer = Standardize(3)
    layer.fit(states.astype(np.float32))
    out = layer(torch.from_numpy(states.astype(np.float32))).numpy()
    np.testing.assert_allclose(out[:, [0, 2]].mean(axis=0), 0.0, atol=1e-4)
    np.testing.assert_allclose(out[:, [0, 2]].std(axis=0), 1.0, atol=1e-3)
    assert np.allclose(out[:, 1], 0.0)  # a constant feature: centred, its scale left at 1


def test_fit_reduces_cross_entropy_to_the_labels():
    torch.manual_seed(0)
    x = np.random.default_rng(0).uniform(-1, 1, (512, 1)).astype(np.float32)
    y = Corridor.expert(x)
    model = ActorCritic(1, 8, 32)
    opt = torch.optim.Adam(model.pi.parameters(), lr=1e-2)
    loss, accuracy = fit(model, opt, x, y, np.eye(8, dtype=np.float32)[y], 30, 64, torch.Generator().manual_seed(0))
    # Untrained: near-uniform over 8 actions, cross-entropy ln 8 = 2.08.
    assert loss < 0.2 and accuracy > 0.97


@pytest.mark.parametrize("temperature, normalize", [(0.0, False), (0.5, True)])
def test_a_student_learns_the_scripted_expert_and_every_label_is_the_experts_for_its_state(
        tmp_path, temperature, normalize):
    config = DaggerConfig(episodes=240, episodes_per_iteration=40, beta_decay=0.5, epochs=20, lr=3e-3,
                          minibatch=64, hidden=32, label_temperature_m=temperature, normalize=normalize, seed=0)
    env_fns = [Corridor, Corridor]
    train_dagger(config, tmp_path, env_fns)
    with (tmp_path / "log.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["iteration"]) for r in rows] == list(range(1, 7))
    assert float(rows[0]["beta"]) == 1.0 and float(rows[0]["expert_share"]) == 1.0
    # The expert alone always succeeds; the student, flying nearly alone by the last iteration
    # (beta = 1/32), succeeds as often, and agrees with the expert on states it had not seen.
    assert float(rows[0]["success_rate"]) == 1.0
    assert float(rows[-1]["beta"]) == 0.5**5
    assert float(rows[-1]["success_rate"]) >= 0.95 and float(rows[-1]["agreement"]) >= 0.95
    with np.load(tmp_path / "aggregate.npz") as saved:
        states, labels, targets = saved["states"], saved["labels"], saved["targets"]
    assert len(labels) == int(rows[-1]["samples"]) == int(rows[-1]["steps"])
    # No label is an end-of-episode placeholder, and each is the expert's action for its state
    # (an off-by-one across the vector env's autoreset would pair a state with the next one's).
    assert labels.min() >= 0
    assert np.array_equal(labels, Corridor.expert(states))
    # The targets are the soft targets of the costs of each state (steps to go after each action).
    d = np.rint(states[:, 0] * LIMIT)
    costs = np.abs(d[:, None] - np.array([1, -1, 0, 0, 0, 0, 0, 0])[None, :])
    np.testing.assert_allclose(targets, soft_targets(costs, temperature), rtol=1e-6)


def test_a_killed_run_resumes_from_its_last_iteration(tmp_path):
    config = DaggerConfig(episodes=60, episodes_per_iteration=20, epochs=2, hidden=16, minibatch=64, seed=1)
    train_dagger(DaggerConfig(**{**config.to_dict(), "episodes": 40}), tmp_path, [Corridor])
    with np.load(tmp_path / "aggregate.npz") as saved:
        first = len(saved["labels"])
    train_dagger(config, tmp_path, [Corridor])
    with (tmp_path / "log.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    with np.load(tmp_path / "aggregate.npz") as saved:
        assert len(saved["labels"]) == int(rows[-1]["samples"]) > first


class StreamCorridor(Corridor):
    """The corridor as a stream of worlds: every episode a new one, numbered by its position."""

    flown: list[int] = []  # the positions flown, whichever env instance the trainer built

    def __init__(self):
        super().__init__()
        self.worlds_drawn = 0

    def reset(self, *, seed=None, options=None):
        self.worlds_drawn += 1
        StreamCorridor.flown.append(self.worlds_drawn)
        return super().reset(seed=seed, options=options)


@pytest.mark.parametrize("method", ["dagger", "ipo"])
def test_a_resumed_run_goes_on_to_new_worlds(tmp_path, method):
    """The checkpoint keeps each env's stream position; the resumed run's envs start there."""
    from fwcli.learning.trainer import train
    from fwcli.methods.ipo import IPOConfig

    def fit(episodes: int) -> None:
        if method == "dagger":
            train_dagger(DaggerConfig(episodes=episodes, episodes_per_iteration=10, epochs=1, hidden=8, minibatch=32,
                                      seed=0), tmp_path, [StreamCorridor])
        else:
            train(IPOConfig(batch_steps=64, minibatch=32, episodes=episodes, seed=0, hidden=8), tmp_path,
                  [StreamCorridor])

    StreamCorridor.flown.clear()
    fit(10)
    assert StreamCorridor.flown[0] == 1
    kept = torch.load(tmp_path / "checkpoint.pt", weights_only=True)["worlds_drawn"]
    assert kept == [StreamCorridor.flown[-1]] and kept[0] >= 10
    StreamCorridor.flown.clear()
    fit(20)
    assert StreamCorridor.flown[0] == kept[0] + 1


class UnlabelledCorridor(Corridor):
    """The corridor without the expert's labels, as a distillation run's envs are built."""

    def reset(self, *, seed=None, options=None):
        obs, _ = super().reset(seed=seed, options=options)
        return obs, {}

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, {"outcome": info["outcome"]}


def scripted_teacher() -> ActorCritic:
    """An actor whose most probable action is the corridor expert's: logit 0 is 10 s, logit 1 is
    -10 s, the rest -100, over the state s = (goal - x) / LIMIT (never 0 before the goal)."""
    teacher = ActorCritic(1, 8, 4)
    layer = nn.Linear(1, 8)
    with torch.no_grad():
        layer.weight.zero_()
        layer.weight[0, 0], layer.weight[1, 0] = 10.0, -10.0
        layer.bias.fill_(-100.0)
        layer.bias[:2] = 0.0
    teacher.pi = nn.Sequential(layer)
    return teacher


def test_a_student_distils_a_teacher_from_its_choices_alone(tmp_path):
    """With a teacher, the labels are its argmax, one-hot, and the envs' info carries no expert
    (a lookup of it would fail); the student learns to fly as the teacher does."""
    config = DaggerConfig(episodes=240, episodes_per_iteration=40, beta_decay=0.5, epochs=20, lr=3e-3,
                          minibatch=64, hidden=32, label_temperature_m=1.0, seed=0)
    teacher = scripted_teacher()
    assert np.array_equal(torch.argmax(teacher.pi(torch.tensor([[0.5], [-0.5]])), -1).numpy(), [0, 1])
    train_dagger(config, tmp_path, [UnlabelledCorridor, UnlabelledCorridor], teacher=teacher)
    with (tmp_path / "log.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[0]["expert_share"]) == 1.0 and float(rows[0]["success_rate"]) == 1.0
    assert float(rows[-1]["success_rate"]) >= 0.95 and float(rows[-1]["agreement"]) >= 0.95
    with np.load(tmp_path / "aggregate.npz") as saved:
        states, labels, targets = saved["states"], saved["labels"], saved["targets"]
    assert len(labels) == int(rows[-1]["samples"])
    assert np.array_equal(labels, Corridor.expert(states))
    # Hard labels whatever the config's temperature: the teacher's choice is the label itself.
    assert np.array_equal(targets, np.eye(8, dtype=np.float32)[labels])


class TwinCorridor(Corridor):
    """The corridor whose 'encoder' has an int8 twin: its latent (the whole state here) on the
    int8 path is the state plus a fixed step, as ``FixedWingAvoidEnv`` puts it in the info."""

    STEP = 0.25

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        return obs, {**info, "int8_latent": obs + self.STEP}

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, {**info, "int8_latent": obs + self.STEP}


def test_the_int8_term_keeps_each_states_twin_beside_it_through_a_resume(tmp_path):
    """Every state of the aggregate has its own frame's twin (across the envs' autoresets and a
    resume); envs without twins are refused when the term asks for them."""
    config = DaggerConfig(episodes=60, episodes_per_iteration=20, epochs=2, hidden=16, minibatch=64, seed=1,
                          int8_consistency=10.0)
    train_dagger(DaggerConfig(**{**config.to_dict(), "episodes": 40}), tmp_path, [TwinCorridor, TwinCorridor])
    train_dagger(config, tmp_path, [TwinCorridor, TwinCorridor])
    with np.load(tmp_path / "aggregate.npz") as saved:
        states, twins, labels = saved["states"], saved["twins"], saved["labels"]
    assert len(twins) == len(states) == len(labels) > 0
    np.testing.assert_array_equal(twins, states + np.float32(TwinCorridor.STEP))
    with pytest.raises(ValueError, match="int8 twin"):
        train_dagger(config, tmp_path / "plain", [Corridor])


def test_the_int8_term_makes_the_logits_agree_on_a_state_and_its_twin():
    """Labels flip at x0 = 0, and each twin is its state with noise of its own: on new states the
    term leaves the logits on a state and its twin a tenth as far apart, and the choices right."""
    rng = np.random.default_rng(0)

    def data(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = rng.normal(size=(n, 4)).astype(np.float32)
        return x, (x + rng.normal(scale=0.3, size=x.shape)).astype(np.float32), (x[:, 0] < 0).astype(np.int64)

    (x, x8, y), (tx, tx8, _) = data(4000), data(4000)
    result = {}
    for lam in (0.0, 100.0):
        torch.manual_seed(0)
        model = ActorCritic(4, 8, 32)
        opt = torch.optim.Adam(model.pi.parameters(), lr=3e-3)
        fit(model, opt, x, y, np.eye(8, dtype=np.float32)[y], 20, 256, torch.Generator().manual_seed(0),
            twins=x8, consistency=lam)
        with torch.no_grad():
            a, b = model.pi(torch.from_numpy(tx)), model.pi(torch.from_numpy(tx8))
        right = float((a.argmax(1).numpy() == (tx[:, 0] < 0)).mean())
        result[lam] = (float(((a - b) ** 2).mean()), right)
    (mse0, right0), (mse1, right1) = result[0.0], result[100.0]
    assert mse1 < 0.1 * mse0 and min(right0, right1) > 0.98


def test_kind_teachers_label_the_worlds_of_their_kinds():
    """Specialists distilled into one student: each env's states are labelled by its kind's
    teacher, the kind being what its last reset said (masked to the envs that reset, as a vector
    env gives it); other kinds, and an env before any kind is known, by the main teacher."""
    from fwcli.learning.dagger import teacher_labeller

    main, clutter = scripted_teacher(), scripted_teacher()
    with torch.no_grad():  # the specialist always chooses 5
        clutter.pi[0].weight.zero_()
        clutter.pi[0].bias.zero_()
        clutter.pi[0].bias[5] = 1.0
    label = teacher_labeller(main, {"clutter": clutter})
    states = np.array([[0.5], [-0.5], [0.5]], dtype=np.float32)  # the main teacher: 0, 1, 0
    actions, targets = label(states, {"kind": np.array(["city", "clutter", "terrain"], dtype=object)})
    assert actions.tolist() == [0, 5, 0] and np.array_equal(targets, np.eye(8, dtype=np.float32)[actions])
    # Env 0 resets into a clutter world, env 1 into a city; env 2 steps on in its terrain world.
    info = {"kind": np.array(["clutter", "city", None], dtype=object), "_kind": np.array([True, True, False])}
    assert label(states, info)[0].tolist() == [5, 1, 0]
    assert label(states, {})[0].tolist() == [5, 1, 0]  # steps without a reset keep each env's kind


def test_a_teacher_reads_the_clean_latent_where_the_envs_give_it():
    """The student's state holds the estimate's latent, the teacher labels the same state with the
    clean frame's latent in its place (the rest of the state kept)."""
    from fwcli.learning.dagger import teacher_labeller

    label = teacher_labeller(scripted_teacher())  # 0 where the state's first number is > 0, else 1
    states = np.array([[0.5], [-0.5]], dtype=np.float32)
    assert label(states, {})[0].tolist() == [0, 1]
    assert label(states, {"clean_latent": -states})[0].tolist() == [1, 0]


class KindCorridor(UnlabelledCorridor):
    """The unlabelled corridor whose resets say the world's kind, as a stream env's do."""

    KIND = "city"

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        return obs, {**info, "kind": self.KIND}


class ClutterCorridor(KindCorridor):
    KIND = "clutter"


def test_a_run_with_a_kind_teacher_learns_its_kind_from_it(tmp_path):
    """Through the training loop: the clutter env's states are labelled by the specialist (it
    stands still: 5), the city env's by the main teacher (0 or 1), and the run's labels are
    exactly those."""
    still = scripted_teacher()
    with torch.no_grad():
        still.pi[0].weight.zero_()
        still.pi[0].bias.zero_()
        still.pi[0].bias[5] = 1.0
    config = DaggerConfig(episodes=8, episodes_per_iteration=4, beta_decay=1.0, epochs=1, hidden=8, minibatch=64,
                          seed=0)
    train_dagger(config, tmp_path, [KindCorridor, ClutterCorridor], teacher=scripted_teacher(),
                 kind_teachers={"clutter": still})
    with np.load(tmp_path / "aggregate.npz") as saved:
        labels = saved["labels"]
    # The teacher flies (beta 1): the clutter walker stands until it times out, 3 * LIMIT steps an episode.
    assert set(labels.tolist()) == {0, 1, 5} and (labels == 5).sum() >= 3 * LIMIT
