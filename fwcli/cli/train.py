"""``fwcli train``: train IPO, PPO, a baseline or the DAgger student on the training worlds."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import AddressOption, ShipToOption, on_interrupt, out_console, progress, shipped_line
from fwcli.methods.registry import entry, trainable_methods

TRAINABLE = trainable_methods()


def train(
    method: Annotated[str, typer.Option(help="; ".join(f"{m}: {entry(m).help}" for m in TRAINABLE) + ".")] = "ipo",
    episodes: Annotated[int, typer.Option(help="Training budget in episodes (the paper's 3000).", min=1)] = 3000,
    seed: Annotated[int, typer.Option(help="Seed of the networks' initialisation, the exploration and the episode order (the training worlds are the same for every seed).", min=0)] = 0,
    entropy: Annotated[float | None, typer.Option(help="ppo: the fixed entropy weight (default 0.01; 0.001 in the paper's ablation). ipo: w2, the scale of the adaptive weight (default 0.1, Table I).", min=0.0)] = None,
    distance_only: Annotated[bool, typer.Option(help="The reward ablation: distance term only (C3 = 1, C4 = 0), terminal terms kept.")] = False,
    envs: Annotated[int, typer.Option(help="Parallel environments (one process each, or one Ray actor each with --backend ray).", min=1)] = 2,
    backend: Annotated[str, typer.Option(help="Where the envs run: local processes, or ray actors (dagger, ipo, ppo; pip install -e \".\\[ray]\"). The learner stays here.")] = "local",
    address: AddressOption = None,
    out: Annotated[Path | None, typer.Option(help="Run directory (default runs/train/TAG-sSEED, e.g. ipo-s0, ppo-ent0.001-s1); an existing one is resumed, with the options it started with (its recipe.json: others are refused, but for --episodes, --encoder-runtime and --backend).")] = None,
    worlds: Annotated[str, typer.Option(help="stream: a fresh expert-checked world of the five base kinds each --episodes-per-world episodes (the default); stream-hard: the hard tier's three kinds too, at drawn difficulties; stream-wide: and the rough kinds, procedural terrain flown 12-150 m up and clutter composed of parts (never the held-out kinds: canyons, arches, aerostats); fixed: the nine worlds of seeds 1-3 the first shipped policies trained on; shipped: the three shipped scenes themselves, the paper's protocol (its scores there are seen-scene figures).")] = "stream",
    episodes_per_world: Annotated[int, typer.Option(help="With --worlds stream or stream-hard: episodes flown in each world before the next.", min=1)] = 4,
    memory: Annotated[bool, typer.Option(help="dagger: add the UAV's bank and its previous action to the state (fixed-wing dynamics have memory).")] = False,
    geometry: Annotated[bool, typer.Option(help="dagger: add the target in turn radii (x, y ahead and to the left, and its distance from either minimum-radius turn circle) to the state.")] = False,
    wind_state: Annotated[bool, typer.Option(help="dagger: add the wind estimate (ground velocity less air velocity, in the course frame, as an autopilot's estimator gives it) to the state.")] = False,
    course_view: Annotated[bool, typer.Option(help="dagger: the student reads the depth frame re-projected onto the ground course, as a camera along the track would see it (in a crosswind the nose, and the camera, point upwind of the track).")] = False,
    geofence: Annotated[bool, typer.Option(help="dagger: the student reads the depth frame with the mission's bounds drawn in as walls, where nearer than what the camera sees (leaving them ends an episode; an autopilot knows them as its geofence).")] = False,
    label_temperature: Annotated[float | None, typer.Option(help="dagger: T in metres of the soft targets, exp(-(cost - best) / T) over the expert's per-action costs (default 1); 0: the expert's action alone.", min=0.0)] = None,
    label_aim: Annotated[float | None, typer.Option(help="dagger: metres added to an action's cost in the labels per radian the course is off the target after it (e.g. 10): over open ground, where the expert's costs tie, the labels then aim at the target; default: none.", min=0.0)] = None,
    label_aim_cap: Annotated[float | None, typer.Option(help="With --label-aim: the most the aim adds to a cost, metres (it saturates smoothly, so every large error costs about the cap); default: no cap.", min=0.01)] = None,
    label_aim_ties: Annotated[float | None, typer.Option(help="With --label-aim: aim only where every clear action's cost is within this many metres of the best (e.g. 1, the soft targets' T), so the aim never reorders actions the expert tells apart; default: everywhere.", min=0.01)] = None,
    teacher: Annotated[str | None, typer.Option(help="dagger: learn this trained policy's choices (a shipped one's name, e.g. dagger-ensemble3, or a policy file) in the privileged expert's place, on hard labels: distillation into one actor. Its state (memory, geometry, encoder) is the student's.")] = None,
    int8_consistency: Annotated[float, typer.Option(help="dagger: lambda of the int8 term: the student also learns each state with its frame's latent on the int8 path (the deploy extra's onnxruntime, as fwcli export --int8 quantises), plus lambda x the squared difference of its logits on the two, so that its int8 graph chooses as it does (e.g. 100); 0 (default): none.", min=0.0)] = 0.0,
    init: Annotated[str | None, typer.Option(help="ipo, ppo: start from this policy (a shipped one's name, e.g. dagger, or a policy file); the critic learns alone for --critic-warmup updates first.")] = None,
    critic_warmup: Annotated[int, typer.Option(help="With --init: updates in which only the critic learns.", min=0)] = 5,
    imitation: Annotated[str, typer.Option(help="ipo, ppo: the soft imitation term, to actions of our own successful episodes (buffer) or to the expert's labels (expert); none (default).")] = "none",
    imitation_weight: Annotated[float, typer.Option(help="The imitation term's weight at the first update (it decays by 0.97 an update).", min=0.0)] = 0.1,
    wind_mps: Annotated[float, typer.Option(help="With a stream: each world's steady wind is drawn from 0 to this (m/s, from any direction); 0: calm air, as before.", min=0.0, max=15.0)] = 0.0,
    wind_draw: Annotated[str, typer.Option(help="With --wind-mps: how the steady wind is drawn: speed (uniform from 0 to the most) or vector (uniform over the disc of wind vectors: strong winds as common as their share of it, 56 % of the worlds above 2/3 of the most).")] = "speed",
    turbulence: Annotated[str, typer.Option(help="With a stream: each world's turbulence is drawn from none up to this severity (none, light, moderate, severe), each equally likely.")] = "none",
    gust_mps: Annotated[float, typer.Option(help="With a stream: half the worlds get one 1 - cos gust of up to this peak (m/s, from any direction, 2-20 s into the flight); 0: none.", min=0.0, max=15.0)] = 0.0,
    latency_ms: Annotated[float, typer.Option(help="With a stream: each world's decision latency is drawn in whole 50 ms guidance periods from 0 to this (ms; the UAV flies on under its last command meanwhile); 0: none.", min=0.0, max=500.0)] = 0.0,
    altitudes: Annotated[str, typer.Option(help="With a stream: how the open and field worlds draw their height above the ground, 20-120 m: uniform (as before), or log (log-uniform, each doubling as often: 20-30 m in 23 % of them, not 10 %).")] = "uniform",
    near_starts: Annotated[float, typer.Option(help="With a stream: this share of the episodes start late on their path, 0.5-3 turn radii of it before the target and heading up to 60 deg off it: the approach's last seconds, where a student that just misses the goal disc orbits it; 0 (default): every episode from the path's start.", min=0.0, max=1.0)] = 0.0,
    near_kinds: Annotated[str | None, typer.Option(help="With --near-starts: only the worlds of these stream kinds (comma-separated, e.g. open,field) start episodes late; default: every kind.")] = None,
    depth_noise: Annotated[bool, typer.Option(help="With a stream: each episode's depth error is drawn (a quarter clean; else scale error up to 15 %, blur up to 2 px, dropouts up to 8 %, as --depth-source noisy models them), so that the student does not lean on the oracle's exactness.")] = False,
    without_kinds: Annotated[str | None, typer.Option(help="With a stream: hold these of its kinds out of training (comma-separated, e.g. city,city-hard), so that their worlds can be flown as kinds the policy never saw.")] = None,
    encoder: Annotated[str | None, typer.Option(help="The depth encoder the policy reads: a shipped one's name (default: encoder; with --init, that policy's own) or a weights file; the manifest names it.")] = None,
    encoder_runtime: Annotated[str, typer.Option(help="Where the envs run the frozen encoder: torch, or onnx (onnxruntime, the deploy extra: the same latent within 1e-4, several times cheaper; exported once into the run directory).")] = "torch",
    rollouts: Annotated[str, typer.Option(help="ipo, ppo: how the envs collect a batch: lockstep (stepped together by the learner, as every shipped policy trained) or workers (each env process with a copy of the policy, collecting on its own: no env waits for another's step or world draw; faster, with episodes of its own).")] = "lockstep",
    ship: Annotated[bool, typer.Option(help="Copy the trained policy and its manifest (as NAME: the method, or e.g. ipo-distonly for a variant) into your policy directory or --ship-to.")] = False,
    ship_to: ShipToOption = None,
) -> None:
    """Train a policy on worlds of other seeds than the shipped and validation ones.

    Writes log.csv (every update), a checkpoint to resume from, policy snapshots every 500
    episodes (for fwcli select), the final weights and reward_curve.png."""
    from fwcli.cluster import Backend
    from fwcli.config import claim_output_dir
    from fwcli.errors import UserError
    from fwcli.learning.runs import SNAPSHOT_EVERY_EPISODES, check_recipe, method_of, run_tag
    from fwcli.learning.train import ENCODER_RUNTIMES, policy_stem, train_method, training_encoder
    from fwcli.learning.train import teacher_config as taught_state
    from fwcli.learning.worlds import WORLD_MODES
    from fwcli.methods.ipo import IMITATION_MODES
    from fwcli.perception.noise import DrawnNoise
    from fwcli.perception.weights import read_manifest
    from fwcli.provenance import command
    from fwcli.report.training_plot import plot_reward_curves

    if method not in TRAINABLE:
        raise UserError(f"unknown method '{method}' (choose from {', '.join(TRAINABLE)})")
    if worlds not in WORLD_MODES:
        raise UserError(f"--worlds must be one of {', '.join(WORLD_MODES)}, got '{worlds}'")
    from fwcli.flight.wind import TURBULENCE
    from fwcli.world.stream import ALTITUDE_DRAWS, WIND_DRAWS, DrawnAir

    if turbulence not in TURBULENCE:
        raise UserError(f"--turbulence must be one of {', '.join(TURBULENCE)}, got '{turbulence}'")
    if wind_draw not in WIND_DRAWS:
        raise UserError(f"--wind-draw must be one of {', '.join(WIND_DRAWS)}, got '{wind_draw}'")
    air = DrawnAir(wind_mps, turbulence, gust_mps, latency_ms, wind_draw)
    if not air.calm and worlds in ("fixed", "shipped"):
        raise UserError(f"--wind-mps, --turbulence, --gust-mps and --latency-ms draw each stream world's air; the {worlds} worlds "
                        "stay as built")
    if altitudes not in ALTITUDE_DRAWS:
        raise UserError(f"--altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{altitudes}'")
    if altitudes != "uniform" and worlds in ("fixed", "shipped"):
        raise UserError(f"--altitudes draws each stream world's height; the {worlds} worlds stay as built")
    if depth_noise and worlds in ("fixed", "shipped"):
        raise UserError(f"--depth-noise draws each stream episode's depth error; the {worlds} worlds fly as built")
    if near_starts > 0 and worlds in ("fixed", "shipped"):
        raise UserError(f"--near-starts moves a stream episode's start; the {worlds} worlds' episodes stay as built")
    from fwcli.learning.worlds import stream_kinds

    held_out: tuple[str, ...] = ()
    if without_kinds is not None:
        held_out = tuple(dict.fromkeys(k.strip() for k in without_kinds.split(",") if k.strip()))
        if worlds in ("fixed", "shipped"):
            raise UserError(f"--without-kinds holds kinds out of a stream; the {worlds} worlds stay as built")
        unknown = [k for k in held_out if k not in stream_kinds(worlds)]
        if not held_out or unknown:
            raise UserError(f"--without-kinds: {', '.join(unknown) or 'none given'} not among the kinds of --worlds "
                            f"{worlds} ({', '.join(stream_kinds(worlds))})")
        if not stream_kinds(worlds, held_out):
            raise UserError(f"--without-kinds {without_kinds}: no kind of --worlds {worlds} is left to train on")
    near_kind_list = None
    if near_kinds is not None:
        near_kind_list = tuple(k.strip() for k in near_kinds.split(",") if k.strip())
        if near_starts == 0:
            raise UserError("--near-kinds says where --near-starts applies; give --near-starts too")
        unknown = [k for k in near_kind_list if k not in stream_kinds(worlds, held_out)]
        if not near_kind_list or unknown:
            raise UserError(f"--near-kinds: {', '.join(unknown) or 'none given'} not among the kinds trained on "
                            f"({', '.join(stream_kinds(worlds, held_out))})")
    if entropy is not None and method not in ("ipo", "ppo"):
        raise UserError("--entropy applies to --method ipo or ppo only")
    if (label_aim_cap is not None or label_aim_ties is not None) and not label_aim:
        raise UserError("--label-aim-cap and --label-aim-ties shape --label-aim; give --label-aim too")
    if (memory or geometry or wind_state or course_view or geofence or label_temperature is not None
            or label_aim is not None) and method != "dagger":
        raise UserError("--memory, --geometry, --wind-state, --course-view, --geofence, --label-temperature and "
                        "--label-aim apply to --method dagger only")
    if teacher is not None:
        if method != "dagger":
            raise UserError("--teacher applies to --method dagger only")
        if label_temperature is not None or label_aim is not None:
            raise UserError("--label-temperature and --label-aim weigh the expert's costs; a --teacher's choice is "
                            "the label itself")
        teacher_stem = policy_stem(teacher, option="--teacher ")
        teacher_config = taught_state(teacher, teacher_stem)
        for flag, key, wanted in (("memory", "memory", memory), ("geometry", "geometry", geometry),
                                  ("wind-state", "wind", wind_state)):
            if wanted and not teacher_config.get(key):
                raise UserError(f"--{flag}: the --teacher {teacher} reads a state without it; the student reads its teacher's")
        memory, geometry = bool(teacher_config.get("memory")), bool(teacher_config.get("geometry"))
        wind_state = bool(teacher_config.get("wind"))
        if course_view and not teacher_config.get("course_view"):
            raise UserError(f"--course-view: the --teacher {teacher} reads the frame as seen; the student reads its "
                            "teacher's")
        course_view = bool(teacher_config.get("course_view"))
        if geofence and not teacher_config.get("geofence"):
            raise UserError(f"--geofence: the --teacher {teacher} reads the frame without it; the student reads its "
                            "teacher's")
        geofence = bool(teacher_config.get("geofence"))
    if (init is not None or imitation != "none") and method not in ("ipo", "ppo"):
        raise UserError("--init and --imitation apply to --method ipo or ppo only")
    where = Backend(backend, address)
    if where.is_ray and method not in ("dagger", "ipo", "ppo"):
        raise UserError("--backend ray runs dagger's, ipo's and ppo's envs; the baselines train in local processes")
    from fwcli.learning.rollouts import ROLLOUT_MODES

    if rollouts not in ROLLOUT_MODES:
        raise UserError(f"--rollouts must be one of {', '.join(ROLLOUT_MODES)}, got '{rollouts}'")
    if rollouts != "lockstep" and (method not in ("ipo", "ppo") or where.is_ray):
        raise UserError(f"--rollouts {rollouts} collects ipo's and ppo's batches in local processes "
                        "(not --backend ray)")
    if imitation not in IMITATION_MODES:
        raise UserError(f"--imitation must be one of {', '.join(IMITATION_MODES)}, got '{imitation}'")
    if encoder_runtime not in ENCODER_RUNTIMES:
        raise UserError(f"--encoder-runtime must be one of {', '.join(ENCODER_RUNTIMES)}, got '{encoder_runtime}'")
    if int8_consistency > 0 and method != "dagger":
        raise UserError("--int8-consistency applies to --method dagger only")
    if encoder_runtime == "onnx" or int8_consistency > 0:
        from fwcli.deploy.onnxrt import onnx_libs

        onnx_libs()  # not installed: the install hint, in one line, before any work
    init_stem = None if init is None else policy_stem(init)
    if teacher is None:
        training_encoder(encoder, init_stem)  # an unknown or mismatched encoder: one line, before any work
    else:
        training_encoder(encoder, teacher_stem, option="--teacher")
    tag = run_tag(method, entropy, distance_only, memory, finetuned=init is not None, imitation=imitation,
                  hard_labels=label_temperature == 0, geometry=geometry, distilled=teacher is not None,
                  aimed=bool(label_aim), int8=int8_consistency > 0, wind=wind_state, course_view=course_view,
                  geofence=geofence)
    ship_name = method_of(tag)  # the method's own name, or the variant's (e.g. ipo-distonly)
    run = out or Path("runs/train") / f"{tag}-s{seed}"
    claim_output_dir(run, "training run directory")
    # What decides a run's episodes and updates: resuming with other values would mix two runs.
    check_recipe(run, {
        "method": method, "seed": seed, "envs": envs, "worlds": worlds, "episodes_per_world": episodes_per_world,
        "entropy": entropy, "distance_only": distance_only, "memory": memory, "geometry": geometry,
        "label_temperature": label_temperature, "label_aim": label_aim, "label_aim_cap": label_aim_cap,
        "label_aim_ties": label_aim_ties, "int8_consistency": int8_consistency or None,
        "teacher": teacher, "init": init, "critic_warmup": critic_warmup,
        "imitation": imitation, "imitation_weight": imitation_weight, "wind_mps": wind_mps,
        **({"gust_mps": gust_mps} if gust_mps > 0 else {}), **({"latency_ms": latency_ms} if latency_ms > 0 else {}),
        **({"wind_draw": wind_draw} if wind_draw != "speed" else {}),
        **({"wind_state": True} if wind_state else {}), **({"course_view": True} if course_view else {}),
        **({"geofence": True} if geofence else {}),
        "turbulence": turbulence, "altitudes": altitudes, "near_starts": near_starts,
        "near_kinds": None if near_kind_list is None else list(near_kind_list), "encoder": encoder,
        "without_kinds": list(held_out) or None, **({"depth_noise": True} if depth_noise else {}),
        "rollouts": None if rollouts == "lockstep" else rollouts})
    on_interrupt(lambda: f"the last checkpoint is kept in {run}; the same command carries on from it: {command()}")
    with progress() as bar:
        task = bar.add_task(f"training {tag}", total=episodes)

        drawn = {"mark": None}  # the snapshot mark the curve was last drawn at (None: not yet seen)

        def on_update(row: dict) -> None:
            bar.update(task, completed=min(row["episodes"], episodes), description=(
                f"training {tag} (success {row['success_rate']:.0%}, return {row['mean_return']:.1f}"
                + (f", entropy w {row['entropy_weight']:.3f}" if "entropy_weight" in row else "")
                + (f", agrees with the {'teacher' if teacher else 'expert'} {row['agreement']:.0%}"
                   if "agreement" in row else "") + ")"))
            # The curve redrawn at every snapshot mark: a run of many sessions can be looked at as it trains.
            mark = int(row["episodes"]) // SNAPSHOT_EVERY_EPISODES
            if drawn["mark"] is not None and mark > drawn["mark"]:
                plot_reward_curves({tag: run / "log.csv"}, run / "reward_curve.png", f"{tag}: training")
            drawn["mark"] = mark

        final = train_method(method, episodes, seed, run, entropy, distance_only, envs, on_update, worlds,
                             episodes_per_world, memory, None if init_stem is None else str(init_stem), imitation,
                             imitation_weight, critic_warmup, label_temperature, where, encoder, air,
                             encoder_runtime, geometry, altitudes, teacher, near_starts, near_kind_list, label_aim,
                             label_aim_cap, label_aim_ties, rollouts=rollouts, without_kinds=held_out,
                             int8_consistency=int8_consistency, wind_state=wind_state, course_view=course_view,
                             depth_noise=DrawnNoise() if depth_noise else None, geofence=geofence)
    png = plot_reward_curves({tag: run / "log.csv"}, run / "reward_curve.png", f"{tag}: training")
    trained = read_manifest(final.with_suffix(""))
    out_console.print(f"trained {trained['episodes']} episodes ({trained['steps']} env steps; asked for {episodes}: "
                      "the last update ends with the episode that reaches the budget)")
    out_console.print(f"wrote {final}, {run / 'log.csv'}, {png}")
    if ship:
        from fwcli.methods.policy import ship_policy

        out_console.print(shipped_line(ship_policy(final.with_suffix(""), ship_name, png, ship_to), ship_name))
