"""Run a method over a mission's episodes, in parallel, resumably (``fwcli evaluate``)."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import multiprocessing as mp
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from fwcli.cluster import LOCAL, Backend
from fwcli.errors import UserError
from fwcli.evaluate import conditions as cond
from fwcli.evaluate.episode import EpisodeRecord, episode_columns, run_episode
from fwcli.evaluate.rundir import RunDir
from fwcli.methods.base import Method
from fwcli.methods.registry import make_method
from fwcli.models import policy_dirs
from fwcli.processes import raise_if_interrupted, tie_to_parent
from fwcli.provenance import file_sha256, provenance
from fwcli.simulation import Simulation, episode_spec
from fwcli.world.mission import Mission, load_mission, own_mission, parse_mission, resolve_mission, scene_for
from fwcli.world.raycast import heightmap
from fwcli.world.scene import Scene, load_scene

DEFAULT_SCENE = "valley"
"""What flies when neither a scene nor a mission is given: the main job of README.md."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that decides a run's episodes (written to the manifest, read back on resume)."""

    scene: str | None
    """A shipped scene's name or the path of a scene TOML or mesh; None: the mission's own."""
    mission: str | None
    """A mission TOML; None: the scene's own."""
    method: str
    episodes: int
    seed: int
    method_options: dict = field(default_factory=dict)
    depth_source: str = "oracle"
    label: str | None = None
    """How reports name the run; None: the method (a --weights run names its weights)."""
    conditions: dict = field(default_factory=dict)
    """Flight conditions over the mission and the defaults (``fwcli.evaluate.conditions``)."""
    runtime: str = "torch"
    """How a learned policy runs: torch, or its exported graph on onnxruntime (onnx, onnx-int8)."""

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls) if f.name in d})


def load_world(config: RunConfig) -> tuple[Scene, Mission]:
    """The run's scene and mission (its conditions applied): a mission flies over the scene its
    own ``scene`` key names, unless a scene is given, which must then be that scene."""
    scene, mission = _load_world(config)
    cond.check(config.conditions, mission)
    return scene, cond.apply_to_mission(mission, config.conditions)


def _load_world(config: RunConfig) -> tuple[Scene, Mission]:
    if config.mission is None:
        scene = load_scene(config.scene or DEFAULT_SCENE)
        mission, _ = load_mission(own_mission(scene), scene)
        return scene, mission
    own = scene_for(parse_mission(resolve_mission(config.mission)))
    scene = own
    if config.scene is not None:
        scene = load_scene(config.scene)
        if scene.sha256 != own.sha256:
            raise UserError(f"--scene {config.scene} is not the scene mission {config.mission} names "
                            f"('{own.name}', {own.mesh_path}); drop --scene, or point the mission's 'scene' key at it")
    mission, _ = load_mission(config.mission, scene)
    return scene, mission


def plan_run(scene: str | None, mission: str | None, method: str, episodes: int | None, seed: int,
             options: dict, depth_source: str = "oracle", conditions: dict | None = None,
             runtime: str = "torch") -> tuple[RunConfig, Scene]:
    """Check everything a run needs before any work, and fill in what the mission decides;
    returns the run's config and its scene."""
    from fwcli.methods import plugins
    from fwcli.perception.sources import check_depth_source

    method = plugins.normalise(method) if plugins.is_reference(method) else method
    method_obj = make_method(method, options=options)  # bad names and parameters fail here
    check_depth_source(depth_source)
    config = RunConfig(scene=scene, mission=mission, method=method, episodes=episodes or 1, seed=seed,
                       method_options=options, depth_source=depth_source, label=weights_label(method_obj),
                       conditions=dict(conditions or {}), runtime=runtime)
    if runtime != "torch":  # export once here, before any worker needs the graph
        from fwcli.deploy.runtime import check_runtime, export_dir

        check_runtime(runtime)
        export_dir(method, options.get("weights"), runtime == "onnx-int8")
    cond.noise(config.conditions, depth_source)  # depth conditions over a source they cannot change fail here
    cond.look(config.conditions, depth_source)
    the_scene, the_mission = load_world(config)
    return dataclasses.replace(config, episodes=episodes or the_mission.episodes), the_scene


def weights_label(method: Method) -> str | None:
    """'ipo [ppo-ent0.01-s0/policy]' for a method flying weights other than its shipped ones."""
    weights = (getattr(method, "provenance", None) or {}).get("weights")
    if weights is None:
        return None
    path = Path(weights)
    shipped = {d.resolve() for _, d in policy_dirs()}
    return None if path.parent.resolve() in shipped else f"{method.name} [{path.parent.name}/{path.stem}]"


def default_run_dir(config: RunConfig, scene: Scene) -> Path:
    """runs/SCENE-METHOD[-DEPTH][-CONDITIONS]-sSEED."""
    suffix = "" if config.depth_source == "oracle" else f"-{config.depth_source}"
    suffix += f"-{cond.label(config.conditions)}" if config.conditions else ""
    suffix += f"-{config.runtime}" if config.runtime != "torch" else ""
    from fwcli.methods.plugins import slug

    return Path("runs") / f"{scene.name}-{slug(config.method)}{suffix}-s{config.seed}"


# -- workers ---------------------------------------------------------------------------------

_WORKER: dict = {}


def make_simulation(config: RunConfig, scene: Scene, mission: Mission) -> Simulation:
    return Simulation(scene, mission, cond.camera(config.conditions), depth_source=config.depth_source,
                      noise=cond.noise(config.conditions, config.depth_source),
                      look=cond.look(config.conditions, config.depth_source))


def make_run_method(config: RunConfig) -> Method:
    if config.runtime != "torch":
        from fwcli.deploy.runtime import onnx_method

        return onnx_method(config.method, config.method_options.get("weights"), config.runtime == "onnx-int8")
    return make_method(config.method, cond.camera(config.conditions), config.method_options)


def fly_episode(sim: Simulation, method: Method, config: RunConfig, index: int) -> EpisodeRecord:
    return run_episode(sim, method, episode_spec(sim.mission, index, config.seed), config.seed,
                       cond.latency_s(config.conditions))


def build_worker(config: RunConfig) -> tuple[Simulation, Method, str]:
    """A worker's simulation and method for the run, and the geometry hash of its scene."""
    scene, mission = load_world(config)
    return make_simulation(config, scene, mission), make_run_method(config), scene.sha256


def _worker_init(config: RunConfig) -> None:
    tie_to_parent()
    _WORKER["sim"], _WORKER["method"], _ = build_worker(config)
    _WORKER["config"] = config


def _worker_episode(index: int) -> EpisodeRecord:
    return fly_episode(_WORKER["sim"], _WORKER["method"], _WORKER["config"], index)


def _failed_record(index: int, config: RunConfig, mission: Mission, columns: list[str],
                   reason: str) -> EpisodeRecord:
    """The row of an episode whose worker crashed or raised: outcome sim_error, NaN metrics."""
    import pandas as pd

    from fwcli.simulation import TRAJECTORY_COLUMNS

    spec = episode_spec(mission, index, config.seed)
    known = {"episode": index, "path": spec.path, "seed": config.seed, "outcome": "sim_error",
             "start_x_m": spec.start_xy[0], "start_y_m": spec.start_xy[1],
             "start_heading_deg": math.degrees(spec.heading_rad), "decisions": 0}
    row = {c: known.get(c, math.nan) for c in columns}
    return EpisodeRecord(row, pd.DataFrame(columns=TRAJECTORY_COLUMNS), pd.DataFrame({"error": [reason]}))


# -- the run ---------------------------------------------------------------------------------


def manifest(config: RunConfig, scene: Scene, mission: Mission, method: Method) -> dict:
    from fwcli.flight import AutopilotGains, Rates

    method_config = dataclasses.asdict(method.config) if hasattr(method, "config") else {}
    return {
        **provenance(),
        "config": dataclasses.asdict(config),
        "scene": {"name": scene.name, "mesh": str(scene.mesh_path), "geometry_sha256": scene.sha256,
                  "mesh_file_sha256": file_sha256(scene.mesh_path), "bounds_min": scene.bounds_min,
                  "bounds_max": scene.bounds_max, "geo": dataclasses.asdict(scene.geo)},
        "mission": {"file": str(mission.source), "file_sha256": file_sha256(mission.source),
                    "resolved": {k: v for k, v in dataclasses.asdict(mission).items() if k != "paths"},
                    "paths": [p.name for p in mission.paths]},
        "method": {"name": config.method, "config": method_config, "plugin": _plugin_provenance(config.method),
                   "decision_period_s": method.decision_period_s or mission.decision_period_s,
                   "weights": getattr(method, "provenance", None)},
        "camera": dataclasses.asdict(cond.camera(config.conditions)),
        "rates": dataclasses.asdict(Rates(decision_period_s=mission.decision_period_s)),
        "autopilot": dataclasses.asdict(AutopilotGains()),
        "started_at": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _plugin_provenance(name: str) -> dict | None:
    from fwcli.methods import plugins
    from fwcli.methods.registry import plugin_ref

    ref = plugin_ref(name)
    return None if ref is None else plugins.provenance(ref)


def save_scene_map(run: RunDir, scene: Scene, mission: Mission) -> None:
    """What the report needs to draw trajectories over the scene without the mesh."""
    z, extent = heightmap(scene, cell_m=2.0)
    paths = {p.name: p.expected_array for p in mission.paths}
    np.savez_compressed(run.path / "scene_map.npz", z=z, extent=np.array(extent),
                        altitude_m=mission.altitude_m, goal_radius_m=mission.goal_radius_m,
                        path_names=np.array(list(paths)), **{f"expected_{k}": v for k, v in paths.items()},
                        **{f"target_{p.name}": np.array(p.target_xy) for p in mission.paths})


def check_resume(run: RunDir, extend_to: int | None) -> None:
    """What a resume needs of a run directory, one line each: a manifest, and no fewer episodes."""
    if not run.manifest_path.is_file():
        raise UserError(f"{run.path}: not a run directory (no manifest.json) to resume")
    episodes = run.read_manifest()["config"]["episodes"]
    if extend_to is not None and extend_to < episodes:
        raise UserError(f"--episodes {extend_to} is fewer than the run's {episodes}: a run only grows")


def run_evaluation(
    config: RunConfig,
    out: Path,
    workers: int = 1,
    resume: bool = False,
    on_episode: Callable[[dict], None] | None = None,
    extend_to: int | None = None,
    backend: Backend = LOCAL,
) -> RunDir:
    """Run (or finish) the episodes of ``config`` into ``out``; returns the run directory. On
    resume, the run's manifest decides everything but ``extend_to``, a larger episode count.
    ``backend``: where the episodes fly (``workers`` processes here, or Ray actors)."""
    run = RunDir(out)
    run.check()
    if resume:
        check_resume(run, extend_to)
    run.claim()
    if resume:
        m = run.read_manifest()
        config = RunConfig.from_dict(m["config"])
        if extend_to is not None and extend_to != config.episodes:
            config = dataclasses.replace(config, episodes=extend_to)
            run.write_manifest({**m, "config": dataclasses.asdict(config)})
    elif run.episodes_csv.exists():
        raise UserError(f"{out} already holds a run; use --resume {out} to finish it, or another --out")
    if config.episodes < 1:
        raise UserError("--episodes must be at least 1")
    if workers < 1:
        raise UserError("--workers must be at least 1")
    scene, mission = load_world(config)
    method = make_run_method(config)
    sim = make_simulation(config, scene, mission)  # a missing model or bad depth source fails here, once
    run.create()
    if not resume:
        run.write_manifest({**manifest(config, scene, mission, method), "backend": backend.describe()})
        save_scene_map(run, scene, mission)
    pending = [i for i in range(config.episodes) if i not in run.done()]
    columns = episode_columns(method)

    def record(rec: EpisodeRecord) -> None:
        raise_if_interrupted()  # a Ctrl-C that a library's import swallowed ends the run here
        run.append(rec)
        if on_episode is not None:
            on_episode(rec.row)

    def fail(i: int, text: str, reason: str) -> None:
        _log_error(run, i, text)
        record(_failed_record(i, config, mission, columns, reason))

    if backend.is_ray:
        from fwcli.cluster.episodes import run_episodes

        flown_on = run_episodes(config, scene.sha256, pending, workers, backend, build_worker, fly_episode,
                                record, fail)
    elif workers == 1:
        for i in pending:
            try:
                rec = fly_episode(sim, method, config, i)
            except Exception:  # a bug in one episode must not cost the run: logged, marked
                fail(i, traceback.format_exc(), "exception (see errors.log)")
                continue
            record(rec)
    else:
        _run_pool(config, pending, workers, record, fail)
    finished = run.finalize()
    m = run.read_manifest()
    if backend.is_ray:  # this invocation's; a resumed run may have flown elsewhere before
        m["backend"] = {**backend.describe(), **flown_on}
    m["finished_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    m["episodes_recorded"] = int(len(finished))
    run.write_manifest(m)
    return run


def _log_error(run: RunDir, index: int, text: str) -> None:
    with (run.path / "errors.log").open("a") as fh:
        fh.write(f"--- episode {index} ({datetime.now(UTC).isoformat(timespec='seconds')})\n{text}\n")
    print(f"fwcli: episode {index} failed and is marked sim_error (see {run.path / 'errors.log'})",
          file=sys.stderr)


def _run_pool(config: RunConfig, pending: list[int], workers: int, record: Callable[[EpisodeRecord], None],
              fail: Callable[[int, str, str], None]) -> None:
    """Episodes over a process pool, at most ``workers`` in flight. A worker that dies breaks
    the pool: the episodes then in flight are re-run one at a time in a fresh pool, and the one
    that kills its worker again is recorded as sim_error."""
    context = mp.get_context("spawn")  # torch and Embree threads do not survive fork well
    queue = list(pending)
    suspects: list[int] = []
    while queue or suspects:
        solo = bool(suspects)
        batch = [suspects.pop(0)] if solo else queue
        with cf.ProcessPoolExecutor(1 if solo else workers, mp_context=context,
                                    initializer=_worker_init, initargs=(config,)) as pool:
            in_flight: dict[cf.Future, int] = {}
            broken = False
            while (batch or in_flight) and not broken:
                while batch and len(in_flight) < (1 if solo else workers):
                    i = batch.pop(0)
                    in_flight[pool.submit(_worker_episode, i)] = i
                done, _ = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    i = in_flight.pop(fut)
                    try:
                        rec = fut.result()
                    except cf.process.BrokenProcessPool:
                        broken = True
                        if solo:
                            fail(i, "the worker process died running this episode, twice", "worker crashed")
                        else:
                            suspects.append(i)
                        continue
                    except Exception:  # as in the in-process loop: logged, marked, the run goes on
                        fail(i, traceback.format_exc(), "exception (see errors.log)")
                        continue
                    record(rec)
            if broken:
                suspects.extend(in_flight.values())
                suspects.sort()
            if not solo:
                queue = batch
