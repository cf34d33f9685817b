"""The Ray backend against the local process pool on the same episodes, in one run.

    python benchmarks/bench_ray.py [--scene valley] [--method dagger] [--episodes 40] [--workers 2]
                                   [--address HOST:PORT]

Flies the same episodes twice, first on the local pool (``--workers`` processes), then as Ray
actors (as many), and prints each one's wall time. Ray's own start-up (``ray.init``: a local
instance, or connecting to ``--address``) is timed apart; the actors' start-up (each builds the
scene and the method, as a pool worker does) is inside the backend's time, as the pool's is.
Checks that the two episodes.csv agree (timing columns aside) and fails if they do not, and
reports one actor's peak resident memory after an episode.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import pandas as pd


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", default="valley")
    parser.add_argument("--method", default="dagger")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--address", default=None)
    args = parser.parse_args()
    from fwcli.cluster import Backend, connect
    from fwcli.evaluate.runner import plan_run, run_evaluation

    config, _ = plan_run(args.scene, None, args.method, args.episodes, 0, {})
    backend = Backend("ray", args.address)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        local = run_evaluation(config, Path(tmp) / "local", workers=args.workers)
        t_local = time.perf_counter() - t0
        t0 = time.perf_counter()
        ray = connect(backend)
        t_init = time.perf_counter() - t0
        t0 = time.perf_counter()
        remote = run_evaluation(config, Path(tmp) / "ray", workers=args.workers, backend=backend)
        t_ray = time.perf_counter() - t0
        nodes = len([n for n in ray.nodes() if n["Alive"]])
        used = len(remote.read_manifest()["backend"]["nodes"])
        rss_mb = actor_rss_mb(ray, config)
        a, b = (pd.read_csv(r.episodes_csv) for r in (local, remote))
        keep = [c for c in a.columns if not c.startswith("time_")]
        pd.testing.assert_frame_equal(a[keep], b[keep], check_exact=True)
    print(f"{args.episodes} episodes of {args.method} on {args.scene}, {args.workers} workers, "
          f"Ray cluster of {nodes} node(s), actors on {used}; episodes.csv identical (timing columns aside)")
    print("| backend | wall s | / local |")
    print("|---|---|---|")
    print(f"| local process pool | {t_local:.1f} | 1.00 |")
    print(f"| ray actors | {t_ray:.1f} | {t_ray / t_local:.2f} |")
    print(f"| ray start-up (ray.init), apart | {t_init:.1f} | {t_init / t_local:.2f} |")
    print(f"one actor's resident memory after an episode: {rss_mb:.0f} MB")


def actor_rss_mb(ray, config) -> float:
    """What one actor holds once it has flown an episode (its simulation, method and imports)."""
    import resource

    from fwcli.cluster.episodes import EpisodeWorker
    from fwcli.evaluate.runner import build_worker, fly_episode

    class Measured(EpisodeWorker):
        def rss_mb(self) -> float:
            return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    actor = ray.remote(num_cpus=1)(Measured).remote(config, build_worker, fly_episode)
    ray.get(actor.episode.remote(0))
    rss = ray.get(actor.rss_mb.remote())
    ray.kill(actor)
    return rss


if __name__ == "__main__":
    main()
