"""The Gymnasium env of the paper's MDP: API checks and reward terms by hand."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import fwcli.env as fenv
from fwcli.env import FixedWingAvoidEnv, RewardConfig
from fwcli.mdp import KEEP_WAYPOINT, EpisodeSpec, Waypoint, action_to_waypoint
from tests.worlds import write_world


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    folder = tmp_path_factory.mktemp("envworld")
    return write_world(folder, boxes=[((400.0, 150.0, 50.0), (40.0, 40.0, 100.0))], target=(400.0, 0.0))


class Recorder:
    """A stand-in actor: records the states it is asked about and answers action 0."""

    def __init__(self):
        self.seen: list[np.ndarray] = []

    def pi(self, s):
        import torch

        self.seen.append(s.numpy().copy())
        return torch.zeros(8)

    def eval(self):
        return self


def test_gymnasium_and_sb3_checkers_pass(world):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    scene, mission = world
    env = gym.make(fenv.ENV_ID, scene=str(scene), mission=str(mission))
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(FixedWingAvoidEnv(str(scene), str(mission)), warn=False)


def test_reward_terms_match_a_hand_computation_on_a_scripted_flight(world):
    scene, mission = world
    env = FixedWingAvoidEnv(str(scene), str(mission))
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.0, target_xy=(400.0, 0.0))
    obs, info = env.reset(seed=0, options={"spec": spec})
    assert obs["target"] == pytest.approx([360.0 / 1300.0, 0.0], abs=1e-3)
    origin = np.array(spec.start_xy)
    target = np.array(spec.target_xy)
    total, steps = 0.0, 0
    actions = [0, 1, 2, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    prev = np.array(env.sim.state.position[:2])
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        now = np.array(env.sim.state.position[:2])
        r_dis = 0.5 * (np.linalg.norm(target - prev) - np.linalg.norm(target - now))
        t_rel, e_rel = target - origin, now - origin
        r_track = float(t_rel @ e_rel / (np.linalg.norm(t_rel) * np.linalg.norm(e_rel)))
        r_goal = 30.0 if info["outcome"] == "success" else 0.0
        assert reward == pytest.approx(r_dis + r_track + r_goal, abs=1e-6)
        total += reward
        steps += 1
        prev = now
        if terminated or truncated:
            break
    assert info["outcome"] == "success" and terminated and not truncated
    # Progress sums to the distance covered: 0.5 (360 - final distance) plus ~1 per step of tracking.
    final = np.linalg.norm(target - prev)
    assert total == pytest.approx(0.5 * (360.0 - final) + 30.0 + sum([1.0] * steps), abs=0.5)


def test_collision_pays_c2_and_terminates(world):
    scene, mission = world
    env = FixedWingAvoidEnv(str(scene), str(mission))
    spec = EpisodeSpec(index=0, path="a", start_xy=(400.0, 0.0), heading_rad=math.pi / 2, target_xy=(40.0, 0.0))
    env.reset(options={"spec": spec})
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step(0)  # straight into the box 130 m north
        if terminated:
            break
    assert info["outcome"] == "collision"
    assert info["reward_terms"]["collision"] == -30.0


def test_timeout_is_a_truncation(world, tmp_path):
    scene, mission = world
    text = mission.read_text().replace("episodes = 4", "episodes = 4\nmax_decisions = 3")
    short = tmp_path / "short.toml"
    short.write_text(text.replace('scene = "test.toml"', f'scene = "{scene}"'))
    env = FixedWingAvoidEnv(str(scene), str(short))
    env.reset(seed=3)
    out = [env.step(0) for _ in range(3)]
    _, _, terminated, truncated, info = out[-1]
    assert truncated and not terminated and info["outcome"] == "timeout"


def test_normalised_distance_option_scales_r_dis(world):
    scene, mission = world
    env = FixedWingAvoidEnv(str(scene), str(mission), reward=RewardConfig(distance_units="normalised"))
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.0, target_xy=(400.0, 0.0))
    env.reset(options={"spec": spec})
    _, _, _, _, info = env.step(0)
    # ~30 m of progress in a second: 0.5 * 30 / 1300
    assert info["reward_terms"]["distance"] == pytest.approx(0.5 * 30.0 / 1300.0, rel=0.05)


def test_actions_turn_the_waypoint_by_the_paper_yaw_changes():
    from fwcli.mdp import Observation

    obs = Observation(np.zeros((2, 2), np.float32), 0.0, (100.0, 50.0, 40.0), math.radians(30), math.radians(30),
                      0.0, 0.0, 30.0, (1000.0, 0.0), 30.0)
    expected = {0: 0, 1: 30, 2: -30, 3: 45, 4: -45, 5: 60, 6: -60}
    for action, yaw in expected.items():
        w = action_to_waypoint(action, obs, None, 60.0)
        heading = math.degrees(math.atan2(w.y_m - 50.0, w.x_m - 100.0))
        assert heading == pytest.approx(30 + yaw)
        assert math.hypot(w.x_m - 100.0, w.y_m - 50.0) == pytest.approx(60.0)
    previous = Waypoint(5.0, 6.0)
    assert action_to_waypoint(7, obs, previous, 60.0) is previous


def test_same_seed_same_episode(world):
    scene, mission = world
    a, b = FixedWingAvoidEnv(str(scene), str(mission)), FixedWingAvoidEnv(str(scene), str(mission))
    oa, ia = a.reset(seed=11)
    ob, ib = b.reset(seed=11)
    assert ia["spec"] == ib["spec"]
    np.testing.assert_array_equal(oa["depth"], ob["depth"])
    for act in (1, 2, 0):
        ra, rb = a.step(act), b.step(act)
        assert ra[1] == rb[1]


def test_the_env_state_is_the_state_a_policy_flies_with(world):
    """One policy input: the env's observation with an encoder equals fwcli.mdp.policy_state of
    the same depth and pose, which is what PolicyMethod feeds its actor."""
    from fwcli.mdp import D_MAX_M, policy_state
    from fwcli.methods.policy import PolicyMethod
    from tests.test_ipo import PooledDepth

    scene, mission = world
    env = FixedWingAvoidEnv(str(scene), str(mission), encoder=PooledDepth())
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.3, target_xy=(400.0, 0.0))
    state, _ = env.reset(options={"spec": spec})
    assert env.observation_space.contains(state) and state.shape == (PooledDepth.latent_dim + 2,)
    obs = env.sim.observe()
    np.testing.assert_array_equal(state, policy_state(PooledDepth()(obs.depth), obs))
    # The target features by hand: 360 m away over d_max, bearing -0.3 rad over pi.
    assert state[-2:] == pytest.approx([360.0 / D_MAX_M, -0.3 / math.pi], abs=2e-3)

    recorder = Recorder()
    method = PolicyMethod("probe", recorder, PooledDepth())
    method.reset(env.mission, spec)
    method.act(obs)
    np.testing.assert_array_equal(recorder.seen[0], state)


def test_the_clean_twin_is_the_oracle_frames_latent_beside_the_estimates_state(world):
    """A student on estimated depth, a teacher on the clean frame: with ``clean_twin`` the info
    holds the latent an oracle env gives of the same episode's frames, while the state is the
    estimate's; on the oracle source the two are one."""
    from tests.test_ipo import PooledDepth

    scene, mission = world
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.1, target_xy=(400.0, 0.0))
    oracle = FixedWingAvoidEnv(str(scene), str(mission), encoder=PooledDepth(), clean_twin=True)
    noisy = FixedWingAvoidEnv(str(scene), str(mission), encoder=PooledDepth(), depth_source="noisy", clean_twin=True)
    k = PooledDepth.latent_dim
    runs = [[env.reset(options={"spec": spec})] + [env.step(2)[::4] for _ in range(3)] for env in (oracle, noisy)]
    for (o_state, o_info), (n_state, n_info) in zip(*runs, strict=True):
        np.testing.assert_array_equal(o_info["clean_latent"], o_state[:k])
        np.testing.assert_array_equal(n_info["clean_latent"], o_state[:k])  # the same flight: actions only
        assert np.abs(n_state[:k] - o_state[:k]).max() > 1e-3  # the student reads the estimate
        np.testing.assert_array_equal(n_state[k:], o_state[k:])
    plain = FixedWingAvoidEnv(str(scene), str(mission), encoder=PooledDepth())
    assert "clean_latent" not in plain.reset(options={"spec": spec})[1]


def test_the_env_is_made_by_id_after_importing_fwcli_alone(world):
    import subprocess
    import sys

    scene, mission = world
    for prelude, env_id in (("import gymnasium as gym, fwcli", "fwcli/FixedWingAvoid-v0"),
                            ("import gymnasium as gym", "fwcli:fwcli/FixedWingAvoid-v0")):
        code = (f"{prelude}; env = gym.make({env_id!r}, scene={str(scene)!r}, mission={str(mission)!r});"
                "obs, info = env.reset(seed=0); print(sorted(obs), info['spec'].path)")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        assert out.strip() == "['depth', 'target'] a"


def test_memory_features_by_hand():
    from fwcli.mdp import MEMORY_DIM, memory_features

    f = memory_features(math.radians(22.5), 3)
    assert len(f) == MEMORY_DIM == 9
    assert f[0] == pytest.approx(0.5) and f[1 + 3] == 1.0 and f[1:].sum() == 1.0
    assert memory_features(-math.pi / 2, None).tolist() == [-2.0] + [0.0] * 8  # clipped; no action yet


def test_the_memory_state_and_the_labels_are_what_the_flying_policy_and_the_expert_see(world):
    """With memory, the env's state ends with the bank and the action just taken, and a
    PolicyMethod with memory builds the same state; with labels, each state's label is the
    action the expert chooses there, given the waypoint actually flown."""
    from fwcli.mdp import policy_state
    from fwcli.methods.expert import Expert
    from fwcli.methods.policy import PolicyMethod
    from tests.test_ipo import PooledDepth

    scene, mission = world
    env = FixedWingAvoidEnv(str(scene), str(mission), encoder=PooledDepth(), memory=True, labels=True)
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.3, target_xy=(400.0, 0.0))
    state, info = env.reset(options={"spec": spec})
    assert state.shape == (PooledDepth.latent_dim + 2 + 9,) and env.observation_space.contains(state)
    assert state[-8:].sum() == 0.0  # no previous action at the start
    expert = Expert()
    expert.see_scene(env.sim.scene)
    expert.reset(env.mission, spec)
    assert info["expert_action"] == expert.label(env.sim.observe(), None)

    state, _, _, _, info = env.step(5)
    obs = env.sim.observe()
    assert state[-8:].tolist() == [0.0] * 5 + [1.0, 0.0, 0.0]
    assert state[-9] == pytest.approx(obs.bank_rad / (math.pi / 4), abs=1e-6)
    assert info["expert_action"] == expert.label(obs, env._waypoint)
    # The costs behind the label: it is their argmin, and they are the expert's for this state.
    costs = info["expert_costs"]
    assert costs.shape == (8,) and np.isfinite(costs).any()
    assert info["expert_action"] == int(np.argmin(costs))
    np.testing.assert_array_equal(costs, expert.label_costs(obs, env._waypoint))

    recorder = Recorder()
    method = PolicyMethod("probe", recorder, PooledDepth(), memory=True)
    method.reset(env.mission, spec)
    method._previous = 5
    method.act(obs)
    np.testing.assert_array_equal(recorder.seen[0], policy_state(PooledDepth()(obs.depth), obs, state[-9:]))
    np.testing.assert_array_equal(recorder.seen[0], state)


def test_geometry_features_by_hand_and_against_the_turn_circle_chord():
    """The target in turn radii, and the sign of e: a target at distance d and bearing b (left
    positive) lies inside the left minimum-radius turn circle exactly when d < 2 R sin b (the
    circle through the aircraft, centred R to its left, has that chord along the bearing)."""
    from fwcli.mdp import TURN_RADIUS_M as R
    from fwcli.mdp import Observation, geometry_features, state_bounds

    def at(x_m, y_m, course=0.0):
        return Observation(None, 0.0, (0.0, 0.0, 50.0), course, course, 0.0, 0.0, 30.0, (x_m, y_m), 30.0)

    assert R == pytest.approx(900.0 / (9.80665 * math.tan(math.radians(40.0))))
    ahead = geometry_features(at(3 * R, 0.0))
    np.testing.assert_allclose(ahead, [3.0, 0.0, math.sqrt(10) - 1, math.sqrt(10) - 1], atol=1e-5)
    # On the far side of the left circle, at its centre, and behind-right; heading north (course pi/2).
    np.testing.assert_allclose(geometry_features(at(0.0, 2 * R)), [0.0, 2.0, 0.0, 2.0], atol=1e-5)
    np.testing.assert_allclose(geometry_features(at(-R, 0.0, math.pi / 2)), [0.0, 1.0, -1.0, 1.0], atol=1e-5)
    np.testing.assert_allclose(geometry_features(at(1e5, 0.0, math.pi)), [-8.0, 0.0, 4.0, 4.0], atol=1e-5)
    rng = np.random.default_rng(0)
    lo, hi = state_bounds(0, geometry=True)
    for d, b in zip(rng.uniform(1.0, 4 * R, 500), rng.uniform(-math.pi, math.pi, 500), strict=True):
        f = geometry_features(at(d * math.cos(b), d * math.sin(b)))
        assert np.all(f >= lo[2:]) and np.all(f <= hi[2:])
        chord = 2 * R * abs(math.sin(b))
        if abs(d - chord) > 1e-3 * R:
            assert ((f[2] if b > 0 else f[3]) < 0) == (d < chord)
            assert (f[3] if b > 0 else f[2]) >= 0  # never inside the circle on the other side


def test_the_geometry_state_is_what_the_flying_policy_builds(world):
    """With geometry (and memory), the env's state ends with the target in turn radii, after the
    memory features, and a PolicyMethod with both options builds the same state."""
    from fwcli.mdp import geometry_features, memory_features, policy_state
    from fwcli.methods.policy import PolicyMethod
    from tests.test_ipo import PooledDepth

    scene, mission = world
    env = FixedWingAvoidEnv(str(scene), str(mission), encoder=PooledDepth(), memory=True, geometry=True)
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.3, target_xy=(400.0, 0.0))
    env.reset(options={"spec": spec})
    state, *_ = env.step(1)
    obs = env.sim.observe()
    assert state.shape == (PooledDepth.latent_dim + 2 + 9 + 4,) and env.observation_space.contains(state)
    np.testing.assert_array_equal(state[-4:], geometry_features(obs))
    np.testing.assert_array_equal(state[-13:-4], memory_features(obs.bank_rad, 1))
    recorder = Recorder()
    method = PolicyMethod("probe", recorder, PooledDepth(), memory=True, geometry=True)
    method.reset(env.mission, spec)
    method._previous = 1
    method.act(obs)
    np.testing.assert_array_equal(recorder.seen[0], state)
    np.testing.assert_array_equal(recorder.seen[0], policy_state(PooledDepth()(obs.depth), obs, state[-13:]))


def test_wind_features_by_hand_in_a_crosswind_and_a_headwind():
    """Ground velocity = air velocity + wind. Course east at 30 m/s airspeed: a 10 m/s wind
    blowing north makes the UAV crab right by asin(1/3) at sqrt(800) m/s over the ground; the
    feature reads the wind as 10 m/s leftward and none along. A 10 m/s headwind: -1 along."""
    from fwcli.mdp import Observation, wind_features

    def at(heading, ground):
        return Observation(None, 0.0, (0.0, 0.0, 50.0), 0.0, heading, 0.0, 0.0, 30.0, (1e3, 0.0), 30.0, ground)

    np.testing.assert_allclose(wind_features(at(-math.asin(1 / 3), math.sqrt(800.0))), [0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(wind_features(at(math.asin(1 / 3), math.sqrt(800.0))), [0.0, -1.0], atol=1e-6)
    np.testing.assert_allclose(wind_features(at(0.0, 20.0)), [-1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(wind_features(at(0.0, None)), [0.0, 0.0], atol=1e-6)  # no GPS: calm
    np.testing.assert_allclose(wind_features(at(0.0, 90.0)), [2.0, 0.0], atol=1e-6)  # clipped


def test_a_latency_flies_the_last_command_first(world):
    """With a latency of the whole decision period, a step flies only the command before it:
    the first step of a hard turn then goes where a step straight ahead goes without latency."""
    scene, mission = world
    spec = EpisodeSpec(index=0, path="a", start_xy=(40.0, 0.0), heading_rad=0.0, target_xy=(400.0, 0.0))
    late, prompt = FixedWingAvoidEnv(str(scene), str(mission)), FixedWingAvoidEnv(str(scene), str(mission))
    late.latency_s = late.mission.decision_period_s
    for env in (late, prompt):
        env.reset(options={"spec": spec})
    late.step(5)  # 60 deg left
    prompt.step(KEEP_WAYPOINT)
    np.testing.assert_allclose(late.sim.state.position, prompt.sim.state.position, atol=0.5)
    for _ in range(2):  # now the hard turn is flown
        late.step(KEEP_WAYPOINT)
        prompt.step(KEEP_WAYPOINT)
    assert late.sim.state.position[1] > prompt.sim.state.position[1] + 5.0  # to the left (+y)


def test_the_example_in_the_env_guide_runs_as_written(capsys):
    """docs/env.md's example, executed: a random policy over the valley until the episode ends."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "env.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "docs/env.md", "exec"), {})
    first, last = capsys.readouterr().out.strip().splitlines()
    assert first.startswith("(1, 224, 224) [") and first.endswith("Discrete(8)")
    assert last.split()[0] in ("success", "collision", "out_of_bounds", "timeout")
