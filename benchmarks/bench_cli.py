"""How fast the command line answers: ``fwcli --help``, ``methods`` and ``scene list``, the time
from ``fwcli evaluate`` to its first episode, and the run report of 100 episodes.

Each command runs in a fresh interpreter, as a user starts it; the raw counterpart is a bare
``python -c pass`` timed in the same run (what no Python tool can beat). Medians of --repeats.

    python benchmarks/bench_cli.py [--repeats 5] [--start-only]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Patches the runner so that the child prints the wall time at which its first episode begins.
FIRST_EPISODE = """
import sys, time
import fwcli.evaluate.runner as runner
fly = runner.fly_episode
def first(*args, **kwargs):
    if not getattr(first, "done", False):
        first.done = True
        print(f"FIRST {time.time():.6f}", file=sys.stderr, flush=True)
    return fly(*args, **kwargs)
runner.fly_episode = first
from fwcli.cli import run
sys.exit(run(sys.argv[1:]))
"""

REPORT = """
import sys, time
from pathlib import Path
from fwcli.report.build import build_run_report
t = time.perf_counter()
build_run_report(Path(sys.argv[1]))
print(f"BUILT {time.perf_counter() - t:.6f}", file=sys.stderr, flush=True)
"""


def wall(args: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def first_episode(args: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.time()
            err = subprocess.run([sys.executable, "-c", FIRST_EPISODE, *args, "--out", f"{tmp}/run"],
                                 check=True, capture_output=True, text=True).stderr
        times.append(float(next(x for x in err.splitlines() if x.startswith("FIRST")).split()[1]) - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--start-only", action="store_true", help="the three quick commands alone")
    a = ap.parse_args()
    python = wall([sys.executable, "-c", "pass"], a.repeats)
    fwcli = [sys.executable, "-m", "fwcli"]
    print(f"python -c pass: {python:.3f} s (the raw counterpart)")
    print("| command | wall (s) | over a bare interpreter |")
    print("|---|---|---|")
    for args in (["--help"], ["methods"], ["scene", "list"]):
        t = wall([*fwcli, *args], a.repeats)
        print(f"| fwcli {' '.join(args)} | {t:.3f} | {t / python:.1f}x |")
    if a.start_only:
        return
    from fwcli.methods.registry import default_method

    for method in (default_method(), "mpp"):
        args = ["evaluate", "--scene", "city", "--method", method, "--episodes", "1", "--workers", "1"]
        t = first_episode(args, a.repeats)
        print(f"| fwcli {' '.join(args)}: to the first episode | {t:.3f} | {t / python:.1f}x |")
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run100"
        subprocess.run([*fwcli, "evaluate", "--scene", "city", "--episodes", "100", "--workers", "2",
                        "--out", str(run)], check=True, capture_output=True)
        built = statistics.median(
            float(subprocess.run([sys.executable, "-c", REPORT, str(run)], check=True, capture_output=True,
                                 text=True).stderr.split("BUILT")[1]) for _ in range(a.repeats))
        t = wall([*fwcli, "report", str(run)], a.repeats)
    print(f"| the run report of 100 episodes (built in-process) | {built:.3f} | |")
    print(f"| fwcli report RUN of 100 episodes (with its imports) | {t:.3f} | {t / python:.1f}x |")


if __name__ == "__main__":
    main()
