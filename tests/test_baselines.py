"""The SB3 baselines: they train on our env, checkpoint, resume, and load back safely as Methods."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import torch

from tests.test_ipo import PooledDepth, easy_world


def test_yaw_to_action_picks_the_nearest_yaw_change():
    from fwcli.mdp import YAW_CHANGES_RAD
    from fwcli.methods.sb3 import yaw_to_action

    for a, yaw in enumerate(YAW_CHANGES_RAD):
        assert yaw_to_action(yaw / (math.pi / 3)) == a
    assert yaw_to_action(0.2) == 0            # 12 deg: nearer 0 than 30 deg
    assert yaw_to_action(0.3) == 1            # 18 deg: nearer 30 deg
    assert yaw_to_action(-5.0) == 6           # clipped to -60 deg


def test_snapshots_fall_due_once_per_mark():
    from fwcli.learning.runs import SNAPSHOT_EVERY_EPISODES as N
    from fwcli.learning.runs import snapshot_due

    assert snapshot_due(0, N - 1) is None and snapshot_due(N - 1, N) == N
    assert snapshot_due(N, N + 5) is None and snapshot_due(N - 3, 2 * N + 1) == 2 * N


def test_a_failed_checkpoint_write_keeps_the_old_one_and_trim_drops_later_rows(tmp_path):
    from fwcli.learning.runs import trim_log, write_atomic

    ckpt = tmp_path / "checkpoint.zip"
    write_atomic(ckpt, lambda fh: fh.write(b"first"))

    def dies_midway(fh):
        fh.write(b"sec")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(ckpt, dies_midway)
    assert ckpt.read_bytes() == b"first" and [p.name for p in tmp_path.iterdir()] == ["checkpoint.zip"]

    log = tmp_path / "log.csv"
    log.write_text("update,steps\n1,100\n2,200\n3,300\n")
    assert [r["update"] for r in trim_log(log, "update", 2)] == ["1", "2"]
    assert log.read_text() == "update,steps\n1,100\n2,200\n"
    assert trim_log(tmp_path / "none.csv", "update", 2) == []


@pytest.mark.parametrize("name", [pytest.param("trpo", marks=pytest.mark.slow), "a3c",
                                  pytest.param("dqn", marks=pytest.mark.slow), "ddpg"])
def test_a_baseline_trains_resumes_and_flies_from_its_weights(tmp_path, name, monkeypatch):
    from fwcli.env import MultiWorldEnv
    from fwcli.evaluate.episode import run_episode
    from fwcli.learning.baselines import LOG_EVERY_EPISODES, train_baseline
    from fwcli.methods.policy import load_policy
    from fwcli.perception.weights import read_manifest
    from fwcli.simulation import Simulation, episode_spec
    from fwcli.world.camera import CameraConfig

    torch.set_num_threads(1)
    scene, mission = easy_world(tmp_path)
    camera = CameraConfig(16, 16, 90.0, 200.0)

    class NumberedWorlds(MultiWorldEnv):
        """The world as a stream: each episode 'draws' the next world, numbered by its position."""

        flown: list[int] = []
        drawn = 0

        @property
        def worlds_drawn(self) -> int:
            return self.drawn

        @worlds_drawn.setter
        def worlds_drawn(self, drawn: int) -> None:
            self.drawn = drawn

        def reset(self, *, seed=None, options=None):
            self.drawn += 1
            NumberedWorlds.flown.append(self.drawn)
            return super().reset(seed=seed, options=options)

    def make():
        return NumberedWorlds([(scene, mission)], camera=camera, encoder=PooledDepth())

    run = tmp_path / name
    monkeypatch.setattr("fwcli.learning.runs.SNAPSHOT_EVERY_EPISODES", LOG_EVERY_EPISODES)
    pt = train_baseline(name, [make], LOG_EVERY_EPISODES, 0, run, manifest={"seed": 0})
    log = pd.read_csv(run / "log.csv")
    assert log["episodes"].tolist() == [LOG_EVERY_EPISODES] and (run / "checkpoint.zip").is_file()

    off_policy = name in ("dqn", "ddpg")
    assert (run / "replay.pkl").is_file() == off_policy
    # A kill between a log row and its checkpoint leaves a row the checkpoint does not have.
    pd.concat([log, log.assign(steps=log["steps"] + 1, episodes=log["episodes"] + 1)]).to_csv(
        run / "log.csv", index=False)

    # The checkpoint keeps the env's place in its stream: the world of the episode SB3's
    # autoreset began after the last one logged.
    kept = json.loads((run / "streams.json").read_text())
    assert NumberedWorlds.flown[0] == 1 and kept == [NumberedWorlds.flown[-1]] == [LOG_EVERY_EPISODES + 1]

    # Resuming with a larger budget continues the log (without the stray row) and the step
    # count, on worlds after the checkpoint's; the budget's last episodes (fewer than a log
    # row's) get a row of their own.
    NumberedWorlds.flown.clear()
    train_baseline(name, [make], 2 * LOG_EVERY_EPISODES + 5, 0, run, manifest={"seed": 0})
    assert NumberedWorlds.flown[0] == kept[0] + 1
    log2 = pd.read_csv(run / "log.csv")
    if off_policy:
        # The replay buffer came through the resume: it holds every step (one env) but the one
        # each run saved at, since SB3 calls back before it stores that step's transition.
        from stable_baselines3.common.save_util import load_from_pkl

        assert load_from_pkl(run / "replay.pkl").size() == log2["steps"].iloc[-1] - 2
    assert log2["episodes"].tolist() == [LOG_EVERY_EPISODES, 2 * LOG_EVERY_EPISODES, 2 * LOG_EVERY_EPISODES + 5]
    assert log2["batch_episodes"].tolist() == [LOG_EVERY_EPISODES, LOG_EVERY_EPISODES, 5]
    assert log2["steps"].is_monotonic_increasing and log2["wall_s"].is_monotonic_increasing

    snapshots = sorted(p.stem for p in (run / "snapshots").glob("*.json"))
    assert snapshots == [f"policy-ep{LOG_EVERY_EPISODES}", f"policy-ep{2 * LOG_EVERY_EPISODES}"]
    manifest = read_manifest(pt.with_suffix(""))
    assert manifest["config"] == {"sb3": name, "state_dim": PooledDepth.latent_dim + 2, "n_actions": 8}
    assert manifest["curve"]["episodes"] == log2["episodes"].tolist()

    # The shipped form (policy weights alone, rebuilt from the spaces) acts as the trained model
    # does: SB3's own loader on the final checkpoint (our file, so unpickling it is safe here).
    from fwcli.methods.sb3 import make_baseline, yaw_to_action

    method = load_policy(name, pt.with_suffix(""))
    method.encoder = PooledDepth()
    algo = type(make_baseline(name, make_vec(make, name), 0, buffer_size=1)).load(run / "checkpoint.zip", device="cpu")
    states = np.random.default_rng(0).normal(size=(64, PooledDepth.latent_dim + 2)).astype(np.float32)
    ours = [method.action(s) for s in states]
    theirs = [algo.predict(s, deterministic=True)[0] for s in states]
    theirs = [yaw_to_action(float(a[0])) if name == "ddpg" else int(a) for a in theirs]
    assert ours == theirs and all(0 <= a < 8 for a in ours)
    rec = run_episode(Simulation(scene, mission, camera), method, episode_spec(mission, 0, 0), 0)
    assert rec.row["decisions"] >= 1


def make_vec(make, name):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from fwcli.learning.baselines import ContinuousYaw

    return DummyVecEnv([lambda: ContinuousYaw(make()) if name == "ddpg" else make()])


def test_a_baseline_policy_with_tampered_weights_is_refused(tmp_path):
    from fwcli.env import MultiWorldEnv
    from fwcli.errors import UserError
    from fwcli.learning.baselines import LOG_EVERY_EPISODES, train_baseline
    from fwcli.methods.policy import load_policy
    from fwcli.world.camera import CameraConfig

    scene, mission = easy_world(tmp_path)
    camera = CameraConfig(16, 16, 90.0, 200.0)
    pt = train_baseline("a3c", [lambda: MultiWorldEnv([(scene, mission)], camera=camera, encoder=PooledDepth())],
                        LOG_EVERY_EPISODES, 0, tmp_path / "a3c")
    pt.write_bytes(pt.read_bytes() + b"x")
    with pytest.raises(UserError, match="SHA-256"):
        load_policy("a3c", pt.with_suffix(""))
