"""One writer per run directory, and workers that end with their parent however it ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from fwcli.config import claim_output_dir
from fwcli.errors import UserError
from tests.worlds import write_world

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    folder = tmp_path_factory.mktemp("procworld")
    return write_world(folder, [((350.0, 10.0, 50.0), (30.0, 30.0, 100.0))], target=(700.0, 0.0), episodes=6)


def children_of(pid: int) -> set[int]:
    """The live processes whose parent is ``pid`` (from /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rfind(")") + 2:].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                found.add(int(entry.name))
    return found


def alive(pids: set[int]) -> set[int]:
    left = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if state[state.rfind(")") + 2] != "Z":
            left.add(pid)
    return left


def left_after(pids: set[int], seconds: float) -> set[int]:
    """Those of ``pids`` still alive after waiting up to ``seconds`` for them to end."""
    deadline = time.monotonic() + seconds
    while alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive(pids)


def start_evaluation(mission: Path, out: Path, workers: int, episodes: int = 400) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fwcli", "evaluate", "--mission", str(mission), "--method",
                             "direct", "--episodes", str(episodes), "--workers", str(workers), "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def wait_for_rows(proc: subprocess.Popen, out: Path, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not (out / "episodes.csv").is_file():
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else "slow"
        time.sleep(0.2)


def test_a_directory_is_one_processs_and_a_killed_holder_leaves_no_stale_lock(tmp_path):
    held = tmp_path / "held"
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from pathlib import Path; "
                               "from fwcli.config import claim_output_dir; claim_output_dir(Path(sys.argv[1])); "
                               "print('held', flush=True); time.sleep(60)", str(held)],
                              cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(UserError, match="being written by another fwcli process"):
            claim_output_dir(held, "run directory")
    finally:
        holder.kill()
        holder.wait()
    claim_output_dir(held, "run directory")  # the OS released the lock with its holder
    claim_output_dir(held, "run directory")  # and this process may claim what it holds


def test_a_second_writer_of_a_run_is_refused_in_one_line_and_writes_nothing(world, tmp_path, cli):
    _, mission = world
    out = tmp_path / "run"
    first = start_evaluation(mission, out, workers=1, episodes=40)
    try:
        wait_for_rows(first, out)
        second = cli("evaluate", "--mission", str(mission), "--method", "direct", "--episodes", "40",
                     "--out", str(out))
        resumed = cli("evaluate", "--resume", str(out))
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        first.kill()
    for r in (second, resumed):
        assert r.code == 2 and r.err.strip() == (f"fwcli: error: run directory {out} is being written by another "
                                                 "fwcli process; wait for it to end, or pick another directory")
        assert r.out == ""
    episodes = pd.read_csv(out / "episodes.csv")["episode"]
    assert sorted(episodes) == list(range(40))  # each once


def test_a_repeated_episode_index_is_refused_by_report_and_resume(world, tmp_path, cli):
    _, mission = world
    out = tmp_path / "run"
    assert cli("evaluate", "--mission", str(mission), "--method", "direct", "--episodes", "3",
               "--out", str(out)).code == 0
    lines = (out / "episodes.csv").read_text().splitlines(keepends=True)
    (out / "episodes.csv").write_text("".join(lines + [lines[2]]))  # episode 1 again, as two writers leave it
    for r in (cli("report", str(out)), cli("evaluate", "--resume", str(out), "--episodes", "4")):
        assert r.code == 2, r.err
        assert r.err.startswith(f"fwcli: error: {out / 'episodes.csv'}: episode 1 is recorded more than once"), r.err
        assert len(r.err.strip().splitlines()) == 1


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL, signal.SIGSEGV], ids=["term", "kill", "crash"])
def test_the_workers_end_with_their_parent_however_it_ends(world, tmp_path, sig):
    _, mission = world
    out = tmp_path / "run"
    proc = start_evaluation(mission, out, workers=2)
    try:
        wait_for_rows(proc, out)
        workers = children_of(proc.pid)
        assert len(workers) >= 2  # the pool's two workers (and its resource tracker)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert not left_after(workers, 5.0), f"left running after {sig.name}: {alive(workers)}"
    finally:
        proc.kill()
    if sig == signal.SIGTERM:  # handled as Ctrl-C: what was kept, how to go on, 128 + 15
        assert proc.returncode == 143, err
        kept = len(pd.read_csv(out / "episodes.csv"))
        assert err.strip().splitlines()[-1] == (f"fwcli: terminated; kept {kept} finished episodes in {out}; "
                                                f"finish them with: fwcli evaluate --resume {out}")
    else:
        assert proc.returncode == -sig


def test_a_ctrl_c_that_a_library_swallows_still_ends_the_run_as_an_interruption(world, tmp_path, cli):
    """trimesh imports its optional parts under ``except BaseException``; a Ctrl-C that lands
    there is swallowed. A method that swallows one the same way: the run still ends at the next
    episode with exit 130 and says what it kept."""
    from fwcli.methods import registry
    from fwcli.methods.base import Direct

    class Swallower(Direct):
        def act(self, obs):
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.1)
            except BaseException:  # noqa: BLE001 - as the library does
                pass
            return super().act(obs)

    registry.register("swallower", lambda options, camera: Swallower(), "a test's", kind="reference")
    try:
        _, mission = world
        out = tmp_path / "run"
        r = cli("evaluate", "--mission", str(mission), "--method", "swallower", "--episodes", "3", "--out", str(out))
    finally:
        registry.unregister("swallower")
    assert r.code == 130, r.err
    assert r.err.strip().splitlines()[-1].startswith(f"fwcli: interrupted; kept 0 finished episodes in {out}")


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc")
def test_a_local_ray_instance_ends_with_its_driver_killed(world, tmp_path):
    """--backend ray starts a local Ray instance (GCS, raylet, its agents and actors); the
    driver killed with SIGKILL leaves none of them after 5 s."""
    pytest.importorskip("ray")
    _, mission = world
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "fwcli", "evaluate", "--mission", str(mission), "--method",
                             "direct", "--episodes", "400", "--workers", "2", "--backend", "ray", "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for_rows(proc, out, timeout_s=180)
        time.sleep(1.0)  # the watcher has seen the instance's agents too

        def tree(pid: int) -> set[int]:
            found = set()
            for child in children_of(pid):
                found |= {child} | tree(child)
            return found

        started = tree(proc.pid)
        assert len(started) >= 4  # the GCS, the raylet, two actors (and the watcher, the agents)
        proc.kill()
        proc.wait()
        assert not left_after(started, 5.0), f"left running: {alive(started)}"
    finally:
        proc.kill()
