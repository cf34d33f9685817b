"""The Ray backend: the same episodes, rows and training logs as the local one; a worker killed
mid-episode is retried once on another worker, then marked; a driver killed mid-run resumes.
All on a local Ray instance (2 CPUs) started once for the module."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from fwcli.cluster import Backend
from fwcli.errors import UserError
from fwcli.evaluate.runner import RunConfig, run_evaluation
from tests.test_dagger import Corridor
from tests.test_evaluate import deterministic_part
from tests.worlds import write_world

ray = pytest.importorskip("ray")
ROOT = Path(__file__).resolve().parents[1]
RAY = Backend("ray")


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    os.environ.setdefault("RAY_worker_niceness", "0")  # as fwcli.cluster.connect's own instance
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rayworld")
    return write_world(folder, [((350.0, 10.0, 50.0), (30.0, 30.0, 100.0))], target=(700.0, 0.0), episodes=4)


# A plug-in method that stalls the first episode that reaches its second decision (once: a
# marker file says it happened, and which process), so that a test can kill that process.
STALL = textwrap.dedent('''
    import os, pathlib, time

    from fwcli.methods.base import Direct


    class Stall(Direct):
        def __init__(self, marker="", die_on=-1, camera=None):
            super().__init__()
            self.marker, self.die_on = pathlib.Path(marker), die_on

        def reset(self, mission, spec):
            super().reset(mission, spec)
            self.index, self.decisions = spec.index, 0

        def act(self, obs):
            self.decisions += 1
            if self.index == self.die_on:
                os._exit(3)  # this episode kills every worker that flies it
            if self.decisions == 2 and self.marker.name:
                try:  # one worker claims the stall: two in lockstep would both stall otherwise
                    fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                except FileExistsError:
                    return super().act(obs)
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                time.sleep(600)
            return super().act(obs)
''')


def stall_config(world, tmp_path, **options) -> RunConfig:
    scene, mission = world
    plugin = tmp_path / "stall.py"
    plugin.write_text(STALL)
    return RunConfig(scene=str(scene), mission=str(mission), method=f"{plugin}:Stall", episodes=4, seed=2,
                     method_options=options)


# Out of the default run since 2026-12-24: on two xdist workers of the full suite its worker has
# twice been ended by a KeyboardInterrupt that no code of ours raises (Ray's core worker
# interrupts its driver's main thread), never alone nor in a single process; the cause is open.
# Ray still flies episodes in the default run: the killed-worker test below, and dagger's training.
@pytest.mark.slow
def test_ray_flies_the_episodes_of_the_local_pool_through_the_cli(cli, world, tmp_path):
    scene, mission = world
    local = run_evaluation(RunConfig(scene=str(scene), mission=str(mission), method="mpp", episodes=2, seed=3),
                           tmp_path / "local", workers=1)
    r = cli("evaluate", "--mission", str(mission), "--method", "mpp", "--episodes", "2", "--seed", "3",
            "--backend", "ray", "--workers", "2", "--out", str(tmp_path / "ray"))
    assert r.code == 0, r.err
    pd.testing.assert_frame_equal(deterministic_part(local.episodes_csv),
                                  deterministic_part(tmp_path / "ray" / "episodes.csv"), check_exact=True)
    assert (tmp_path / "ray" / "summary.md").is_file()


@pytest.mark.slow  # 16 s; evaluate through Ray stays in the default run
def test_compare_and_sweep_fly_through_ray(cli, world, tmp_path):
    import json

    _, mission = world
    r = cli("compare", "--scenes", str(mission), "--methods", "direct,mpp", "--episodes", "1", "--backend", "ray",
            "--workers", "2", "--out", str(tmp_path / "cmp"))
    assert r.code == 0, r.err
    assert "| mpp |" in (tmp_path / "cmp" / "table2.md").read_text()
    backend = json.loads((tmp_path / "cmp" / "test-mission-mpp" / "manifest.json").read_text())["backend"]
    assert backend["name"] == "ray" and backend["actors_started"] == 1 and len(backend["nodes"]) == 1
    r = cli("sweep", "--scene", str(mission), "--methods", "direct", "--param", "latency_ms=0,100", "--episodes", "1",
            "--backend", "ray", "--out", str(tmp_path / "sweep"))
    assert r.code == 0, r.err
    assert len(pd.read_csv(tmp_path / "sweep" / "sweep.csv")) == 2


def test_backend_options_are_refused_in_one_line(cli, world):
    _, mission = world
    r = cli("evaluate", "--mission", str(mission), "--backend", "slurm")
    assert r.code == 2 and "--backend must be one of local, ray" in r.err and len(r.err.strip().splitlines()) == 1
    r = cli("compare", "--scenes", str(mission), "--address", "auto")
    assert r.code == 2 and "needs --backend ray" in r.err
    r = cli("train", "--method", "ddpg", "--backend", "ray")
    assert r.code == 2 and "baselines train in local processes" in r.err


def test_without_the_extra_backend_ray_says_how_to_install_it(cli, world, monkeypatch):
    _, mission = world
    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without ray imports
    r = cli("evaluate", "--mission", str(mission), "--backend", "ray")
    assert r.code == 2 and r.err.strip().endswith('this needs the ray extra: pip install -e ".[ray]"')
    assert len(r.err.strip().splitlines()) == 1


def test_a_worker_killed_mid_episode_is_replaced_and_the_episode_flown_again(world, tmp_path):
    marker = tmp_path / "stalled.pid"
    config = stall_config(world, tmp_path, marker=str(marker))
    reference = run_evaluation(stall_config(world, tmp_path), tmp_path / "reference", workers=1)

    def kill_when_stalled():
        deadline = time.time() + 120
        while not marker.exists() and time.time() < deadline:
            time.sleep(0.2)
        time.sleep(0.5)  # the pid is written before the stall begins
        os.kill(int(marker.read_text()), signal.SIGKILL)

    import threading

    killer = threading.Thread(target=kill_when_stalled)
    killer.start()
    run = run_evaluation(config, tmp_path / "killed", workers=2, backend=RAY)
    killer.join()
    # Every episode flew to its end, as without the kill; nothing was marked.
    pd.testing.assert_frame_equal(deterministic_part(reference.episodes_csv), deterministic_part(run.episodes_csv),
                                  check_exact=True)
    assert not (tmp_path / "killed" / "errors.log").exists()


@pytest.mark.slow  # 8 s; the killed-worker retry stays in the default run
def test_an_episode_that_kills_every_worker_is_marked_after_one_retry(world, tmp_path):
    reference = run_evaluation(stall_config(world, tmp_path), tmp_path / "reference", workers=1)
    run = run_evaluation(stall_config(world, tmp_path, die_on=1), tmp_path / "dies", workers=2, backend=RAY)
    df, ref = deterministic_part(run.episodes_csv), deterministic_part(reference.episodes_csv)
    assert df.outcome.tolist() == [ref.outcome[0], "sim_error", ref.outcome[2], ref.outcome[3]]
    pd.testing.assert_frame_equal(df.drop(index=1), ref.drop(index=1), check_exact=True)
    log = (tmp_path / "dies" / "errors.log").read_text()
    assert log.count("--- episode 1 ") == 1 and "died running this episode, 2 times" in log


@pytest.mark.slow  # 40 s: two Ray starts in subprocesses
def test_a_killed_ray_driver_resumes_to_the_uninterrupted_result(world, tmp_path):
    scene, mission = world
    full = run_evaluation(RunConfig(scene=str(scene), mission=str(mission), method="mpp", episodes=4, seed=1),
                          tmp_path / "full", workers=1)
    out = tmp_path / "killed"
    args = [sys.executable, "-m", "fwcli", "evaluate", "--mission", str(mission), "--method", "mpp", "--seed", "1",
            "--episodes", "4", "--backend", "ray", "--workers", "1"]
    proc = subprocess.Popen([*args, "--out", str(out)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    csv = out / "episodes.csv"
    deadline = time.time() + 120
    while time.time() < deadline and not (csv.is_file() and csv.read_text().count("\n") >= 2):
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = pd.read_csv(csv)
    assert 1 <= len(done) < 4
    subprocess.run([sys.executable, "-m", "fwcli", "evaluate", "--resume", str(out), "--backend", "ray"], cwd=ROOT,
                   check=True, capture_output=True)
    pd.testing.assert_frame_equal(deterministic_part(full.episodes_csv), deterministic_part(csv), check_exact=True)


# -- training ------------------------------------------------------------------------------


def test_the_ray_vector_env_steps_like_the_local_one_across_episode_ends():
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    from fwcli.learning.trainer import vector_env

    local = SyncVectorEnv([Corridor] * 2, autoreset_mode=AutoresetMode.SAME_STEP)
    remote = vector_env([Corridor] * 2, RAY)
    rng = np.random.default_rng(0)
    a, info_a = local.reset(seed=5)
    b, info_b = remote.reset(seed=5)
    ends = 0
    for _ in range(60):
        np.testing.assert_array_equal(a, b)
        assert info_a.keys() == info_b.keys()
        for key in info_a:
            if key == "final_info":
                for k in info_a[key]:
                    np.testing.assert_array_equal(info_a[key][k], info_b[key][k])
            else:
                np.testing.assert_array_equal(info_a[key], info_b[key])
        actions = rng.integers(0, 3, size=2)
        a, ra, ta, ua, info_a = local.step(actions)
        b, rb, tb, ub, info_b = remote.step(actions)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(ua, ub)
        ends += int((ta | ua).sum())
    assert ends >= 3  # the comparison crossed autoresets
    assert remote.get_attr("observation_space")[0] == Corridor.observation_space
    remote.close()
    local.close()
    with pytest.raises(UserError, match="the Ray cluster has 2 CPUs"):  # a third actor would wait for ever
        vector_env([Corridor] * 3, RAY)


class Walk(Corridor):
    memory = geometry = False  # what the IPO trainer asks its envs (the fwcli env's state options)

    def __init__(self):
        super().__init__()
        torch.nn.Linear(4, 4)  # as an encoder built in the env would, this draws on torch's generator


@pytest.mark.parametrize("method", ["dagger", pytest.param("ipo", marks=pytest.mark.slow)])
def test_training_through_ray_gives_the_local_log_and_weights(tmp_path, method):
    from fwcli.learning.dagger import DaggerConfig, train_dagger
    from fwcli.learning.trainer import train
    from fwcli.methods.ipo import IPOConfig

    def fit(out: Path, backend: Backend) -> dict:
        if method == "dagger":
            config = DaggerConfig(episodes=60, episodes_per_iteration=20, epochs=3, hidden=16, minibatch=64, seed=0)
            path = train_dagger(config, out, [Walk, Walk], backend=backend)
        else:
            config = IPOConfig(batch_steps=128, minibatch=64, episodes=40, seed=0, hidden=16)
            path = train(config, out, [Walk, Walk], backend=backend)
        return torch.load(path, weights_only=True)

    local, remote = fit(tmp_path / "local", Backend()), fit(tmp_path / "ray", RAY)
    logs = [pd.read_csv(tmp_path / d / "log.csv").drop(columns="wall_s") for d in ("local", "ray")]
    pd.testing.assert_frame_equal(*logs, check_exact=True)
    assert local.keys() == remote.keys()
    for k in local:
        torch.testing.assert_close(local[k], remote[k], rtol=0, atol=0)
