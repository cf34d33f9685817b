"""Worker processes that end with their parent, however it ends.

A run's workers (the evaluation pool, training rollouts, the stream's survey) are spawned
processes. Ctrl-C reaches them with their parent (one process group), but a SIGTERM from a
batch scheduler or ``timeout`` reaches the parent alone, and a SIGKILL or a crash of the parent
leaves them orphaned, computing for nobody. ``tie_to_parent`` is the first thing a worker does.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

POLL_S = 0.5


def tie_to_parent() -> None:
    """End this process when its parent does: on Linux the kernel sends SIGKILL the moment the
    parent dies (``PR_SET_PDEATHSIG``); everywhere a daemon thread checks the parent every
    ``POLL_S`` and exits when it is gone (reparented). A no-op outside a multiprocessing child,
    so that env thunks may call it wherever they are built."""
    import multiprocessing as mp

    if mp.parent_process() is None:
        return
    # The parent as multiprocessing recorded it at the start: a worker still starting when its
    # parent died is already reparented, and getppid() alone would take the new one for it.
    parent = mp.parent_process().pid or os.getppid()
    if sys.platform == "linux":
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass  # no prctl in this libc: the thread below still ends the worker
    if os.getppid() != parent:  # the parent died before the kernel was told
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="fwcli-parent-watch", daemon=True).start()


_terminated = False
_interrupted = False


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is: handled as Ctrl-C is (what was kept, the resume
    command), and the exit status is then 143."""


def terminate_on_sigterm() -> None:
    """Turn SIGTERM into ``Terminated`` in the main thread, after ending this process's
    multiprocessing children (SIGTERM reaches the parent alone)."""

    def handler(signum, frame) -> None:
        global _terminated
        _terminated = True
        end_children()
        raise Terminated()

    if threading.current_thread() is threading.main_thread():  # signals are the main thread's
        signal.signal(signal.SIGTERM, handler)


def was_terminated() -> bool:
    """Whether this process has had a SIGTERM (its exit status is then 143)."""
    return _terminated


def end_children() -> None:
    """SIGTERM every live multiprocessing child of this process (pool workers, rollout workers)."""
    import multiprocessing as mp

    for child in mp.active_children():
        child.terminate()


def interrupt_on_sigint() -> None:
    """Ctrl-C as Python raises it, and remembered: some libraries import their optional parts
    under ``except BaseException`` (trimesh does) and swallow a KeyboardInterrupt raised there,
    so the run must look again (``raise_if_interrupted``) at its next safe point."""
    global _interrupted
    _interrupted = False

    def handler(signum, frame) -> None:
        global _interrupted
        _interrupted = True
        raise KeyboardInterrupt()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, handler)


def raise_if_interrupted() -> None:
    """Raise the KeyboardInterrupt of a Ctrl-C that something swallowed."""
    if _interrupted:
        raise KeyboardInterrupt()


_WATCHER = """
import os, signal, sys, time
parent, roots = int(sys.argv[1]), {int(p) for p in sys.argv[2:]}


def descendants():
    children = {}
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else []:
        try:
            stat = open(f"/proc/{entry}/stat").read()
            children.setdefault(int(stat[stat.rfind(")") + 2:].split()[1]), []).append(int(entry))
        except (OSError, ValueError):
            pass
    found, todo = set(), list(roots)
    while todo:
        pid = todo.pop()
        if pid not in found:
            found.add(pid)
            todo += children.get(pid, [])
    return found


known = set(roots)
while os.getppid() == parent:  # kept up while the parent lives: once it dies, children are reparented
    known |= descendants()
    time.sleep(0.5)
for pid in known | descendants():
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        pass
"""


def reap_with_parent(pids: list[int]) -> None:
    """Kill ``pids`` and their descendants when this process ends, however it ends: for processes
    another library spawned for it (a local Ray instance's raylet and GCS, and the raylet's
    workers and agents). A small watcher process polls its parent."""
    import subprocess

    subprocess.Popen([sys.executable, "-c", _WATCHER, str(os.getpid()), *map(str, pids)],
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
