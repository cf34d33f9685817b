"""A training request: every option of ``fwcli train``, with its help and its checks, in one place.

The CLI builds its options from these fields and hands the request on in one call; a library user
builds one the same way. ``validated()`` runs every check once (a ``UserError``, one line, before any
work) and returns the request with what it implies filled in (a teacher's state); ``recipe()`` is what
a run keeps in its recipe.json, so that a resume with other options is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any


def option(default: Any, help: str, **bounds: Any) -> Any:
    """A field with its ``--help`` text and its bounds (min, max; file_okay), as the CLI shows them."""
    return field(default=default, metadata={"help": help, **bounds})


@dataclass(frozen=True)
class TrainRequest:
    """One training run's options, as ``fwcli train`` takes them (its flags are these fields' names)."""

    method: str = option("ipo", "The method to train: one of the method table's trainable ones.")
    episodes: int = option(3000, "Training budget in episodes (the paper's 3000).", min=1)
    seed: int = option(0,
        "Seed of the networks' initialisation, the exploration and the episode order (the training worlds are "
        "the same for every seed).", min=0)
    entropy: float | None = option(None,
        "ppo: the fixed entropy weight (default 0.01; 0.001 in the paper's ablation). ipo: w2, the scale of "
        "the adaptive weight (default 0.1, Table I).", min=0.0)
    distance_only: bool = option(False,
        "The reward ablation: distance term only (C3 = 1, C4 = 0), terminal terms kept.")
    envs: int = option(2, "Parallel environments (one process each, or one Ray actor each with --backend ray).", min=1)
    backend: str = option("local",
        'Where the envs run: local processes, or ray actors (dagger, ipo, ppo; pip install -e ".[ray]"). The learner '
        "stays here.")
    address: str | None = option(None,
        "With --backend ray: a running Ray cluster ('auto', HOST:PORT or ray://HOST:PORT); default: a Ray instance "
        "started on this machine.")
    out: Path | None = option(None,
        "Run directory (default runs/train/TAG-sSEED, e.g. ipo-s0, ppo-ent0.001-s1); an existing one is resumed, with "
        "the options it started with (its recipe.json: others are refused, but for --episodes, --encoder-runtime and "
        "--backend).")
    worlds: str = option("stream",
        "stream: a fresh expert-checked world of the five base kinds each --episodes-per-world episodes (the default);"
        " stream-hard: the hard tier's three kinds too, at drawn difficulties; stream-wide: and the rough kinds, "
        "procedural terrain flown 12-150 m up and clutter composed of parts (never the held-out kinds: canyons, "
        "arches, aerostats); fixed: the nine worlds of seeds 1-3 the first shipped policies trained on; shipped: the "
        "three shipped scenes themselves, the paper's protocol (its scores there are seen-scene figures).")
    episodes_per_world: int = option(4,
        "With --worlds stream or stream-hard: episodes flown in each world before the next.", min=1)
    memory: bool = option(False,
        "dagger: add the UAV's bank and its previous action to the state (fixed-wing dynamics have memory).")
    geometry: bool = option(False,
        "dagger: add the target in turn radii (x, y ahead and to the left, and its distance from either minimum-radius"
        " turn circle) to the state.")
    wind_state: bool = option(False,
        "dagger: add the wind estimate (ground velocity less air velocity, in the course frame, as an autopilot's "
        "estimator gives it) to the state.")
    course_view: bool = option(False,
        "dagger: the student reads the depth frame re-projected onto the ground course, as a camera along the track "
        "would see it (in a crosswind the nose, and the camera, point upwind of the track).")
    geofence: bool = option(False,
        "dagger: the student reads the depth frame with the mission's bounds drawn in as walls, where nearer than what"
        " the camera sees (leaving them ends an episode; an autopilot knows them as its geofence).")
    label_temperature: float | None = option(None,
        "dagger: T in metres of the soft targets, exp(-(cost - best) / T) over the expert's per-action costs "
        "(default 1); 0: the expert's action alone.", min=0.0)
    label_aim: float | None = option(None,
        "dagger: metres added to an action's cost in the labels per radian the course is off the target after"
        " it (e.g. 10): over open ground, where the expert's costs tie, the labels then aim at the target; "
        "default: none.", min=0.0)
    label_aim_cap: float | None = option(None,
        "With --label-aim: the most the aim adds to a cost, metres (it saturates smoothly, so every large "
        "error costs about the cap); default: no cap.", min=0.01)
    label_aim_ties: float | None = option(None,
        "With --label-aim: aim only where every clear action's cost is within this many metres of the best "
        "(e.g. 1, the soft targets' T), so the aim never reorders actions the expert tells apart; default: "
        "everywhere.", min=0.01)
    teacher: str | None = option(None,
        "dagger: learn this trained policy's choices (a shipped one's name, e.g. dagger-ensemble3, or a policy file) "
        "in the privileged expert's place, on hard labels: distillation into one actor. Its state (memory, geometry, "
        "encoder) is the student's.")
    kind_teachers: str | None = option(None,
        "dagger, with --teacher and a stream: on worlds of these kinds another policy teaches, KIND=POLICY "
        "comma-separated (e.g. clutter=runs/clutter/selected.pt: a specialist of that kind), so that one student "
        "learns each kind from its best teacher. Each reads the --teacher's state and encoder.")
    int8_consistency: float = option(0.0,
        "dagger: lambda of the int8 term: the student also learns each state with its frame's latent on the "
        "int8 path (the deploy extra's onnxruntime, as fwcli export --int8 quantises), plus lambda x the "
        "squared difference of its logits on the two, so that its int8 graph chooses as it does (e.g. 100); 0"
        " (default): none.", min=0.0)
    init: str | None = option(None,
        "ipo, ppo: start from this policy (a shipped one's name, e.g. dagger, or a policy file); the critic learns "
        "alone for --critic-warmup updates first.")
    critic_warmup: int = option(5, "With --init: updates in which only the critic learns.", min=0)
    imitation: str = option("none",
        "ipo, ppo: the soft imitation term, to actions of our own successful episodes (buffer) or to the expert's "
        "labels (expert); none (default).")
    imitation_weight: float = option(0.1,
        "The imitation term's weight at the first update (it decays by 0.97 an update).", min=0.0)
    wind_mps: float = option(0.0,
        "With a stream: each world's steady wind is drawn from 0 to this (m/s, from any direction);"
        " 0: calm air, as before.", min=0.0, max=15.0)
    wind_draw: str = option("speed",
        "With --wind-mps: how the steady wind is drawn: speed (uniform from 0 to the most) or vector (uniform over the"
        " disc of wind vectors: strong winds as common as their share of it, 56 % of the worlds above 2/3 of the "
        "most).")
    turbulence: str = option("none",
        "With a stream: each world's turbulence is drawn from none up to this severity (none, light, moderate, "
        "severe), each equally likely.")
    gust_mps: float = option(0.0,
        "With a stream: half the worlds get one 1 - cos gust of up to this peak (m/s, from any "
        "direction, 2-20 s into the flight); 0: none.", min=0.0, max=15.0)
    latency_ms: float = option(0.0,
        "With a stream: each world's decision latency is drawn in whole 50 ms guidance periods "
        "from 0 to this (ms; the UAV flies on under its last command meanwhile); 0: none.", min=0.0, max=500.0)
    altitudes: str = option("uniform",
        "With a stream: how the open and field worlds draw their height above the ground, 20-120 m: uniform (as "
        "before), or log (log-uniform, each doubling as often: 20-30 m in 23 % of them, not 10 %).")
    near_starts: float = option(0.0,
        "With a stream: this share of the episodes start late on their path, 0.5-3 turn radii of it "
        "before the target and heading up to 60 deg off it: the approach's last seconds, where a "
        "student that just misses the goal disc orbits it; 0 (default): every episode from the "
        "path's start.", min=0.0, max=1.0)
    near_kinds: str | None = option(None,
        "With --near-starts: only the worlds of these stream kinds (comma-separated, e.g. open,field) start episodes "
        "late; default: every kind.")
    depth_noise: bool = option(False,
        "With a stream: each episode's depth error is drawn (a quarter clean; else scale error up to 15 %, blur up to "
        "2 px, dropouts up to 8 %, as --depth-source noisy models them), so that the student does not lean on the "
        "oracle's exactness.")
    depth_source: str = option("oracle",
        "The depth the policy reads in training: oracle (the ray-cast frame), noisy, mono or mono-drawn (the "
        "network's estimate from the rendered RGB frame), as fwcli evaluate --depth-source flies them; the expert "
        "labels from what it knows, a --teacher from the clean ray-cast frame.")
    looks: str = option("shipped",
        "With a stream and --depth-source mono or mono-drawn: each world's RGB frame in its kind's shipped look, or "
        "drawn (a look of its own, drawn from the world's seed: palette, texture, sun, haze, exposure, sensor).")
    without_kinds: str | None = option(None,
        "With a stream: hold these of its kinds out of training (comma-separated, e.g. city,city-hard), so that their "
        "worlds can be flown as kinds the policy never saw.")
    kind_weights: str | None = option(None,
        "With a stream: draw these of its kinds more often, KIND=W comma-separated (e.g. clutter=3: three "
        "clutter worlds a turn of the kinds, the others one each; whole numbers 1-10); default: each once.")
    encoder: str | None = option(None,
        "The depth encoder the policy reads: a shipped one's name (default: encoder; with --init, that policy's own) "
        "or a weights file; the manifest names it.")
    encoder_runtime: str = option("torch",
        "Where the envs run the frozen encoder: torch, or onnx (onnxruntime, the deploy extra: the same latent within "
        "1e-4, several times cheaper; exported once into the run directory).")
    rollouts: str = option("lockstep",
        "ipo, ppo: how the envs collect a batch: lockstep (stepped together by the learner, as every shipped policy "
        "trained) or workers (each env process with a copy of the policy, collecting on its own: no env waits for "
        "another's step or world draw; faster, with episodes of its own).")
    ship: bool = option(False,
        "Copy the trained policy and its manifest (as NAME: the method, or e.g. ipo-distonly for a variant) into your "
        "policy directory or --ship-to.")
    ship_to: Path | None = option(None,
        "With --ship: the directory to ship into (default: your own policy directory, "
        "FWCLI_DATA/policies or ~/.local/share/fwcli/policies, never the installed package; a "
        "maintainer shipping a default gives fwcli/models/policies).", file_okay=False)

    @classmethod
    def options(cls) -> list:
        """The fields, in the order ``fwcli train --help`` lists them."""
        return list(fields(cls))

    @property
    def held_out(self) -> tuple[str, ...]:
        """--without-kinds as a tuple (empty: none held out)."""
        return _names(self.without_kinds)

    @property
    def weights(self) -> dict[str, int] | None:
        """--kind-weights as {kind: weight} (None: each kind once a turn); checked by ``validated``."""
        if self.kind_weights is None:
            return None
        pairs = [p.partition("=") for p in self.kind_weights.split(",") if p.strip()]
        return {k.strip(): int(w) if w.strip().isdigit() else 0 for k, _, w in pairs}

    @property
    def specialists(self) -> dict[str, str]:
        """--kind-teachers as {kind: policy} (empty: the --teacher teaches everywhere)."""
        pairs = [p.partition("=") for p in (self.kind_teachers or "").split(",") if p.strip()]
        return {k.strip(): ref.strip() for k, _, ref in pairs}

    @property
    def near_kind_list(self) -> tuple[str, ...] | None:
        return None if self.near_kinds is None else _names(self.near_kinds)

    @property
    def air(self):
        """Each stream world's air is drawn within this (``fwcli.world.stream.DrawnAir``)."""
        from fwcli.world.stream import DrawnAir

        return DrawnAir(self.wind_mps, self.turbulence, self.gust_mps, self.latency_ms, self.wind_draw)

    @property
    def noise(self):
        """Each stream episode's depth error is drawn within this (None: the depth as cast)."""
        from fwcli.perception.noise import DrawnNoise

        return DrawnNoise() if self.depth_noise else None

    @property
    def stream(self) -> bool:
        return self.worlds not in ("fixed", "shipped")

    @property
    def tag(self) -> str:
        """The run's name before '-sSEED' (``fwcli.learning.runs.run_tag``)."""
        from fwcli.learning.runs import run_tag

        return run_tag(self.method, self.entropy, self.distance_only, self.memory, finetuned=self.init is not None,
                       imitation=self.imitation, hard_labels=self.label_temperature == 0, geometry=self.geometry,
                       distilled=self.teacher is not None, aimed=bool(self.label_aim),
                       int8=self.int8_consistency > 0, wind=self.wind_state, course_view=self.course_view,
                       geofence=self.geofence)

    @property
    def run_dir(self) -> Path:
        return self.out or Path("runs/train") / f"{self.tag}-s{self.seed}"

    @property
    def ship_name(self) -> str:
        """The name --ship gives the policy: the method's own, or the variant's (e.g. ipo-distonly)."""
        from fwcli.learning.runs import method_of

        return method_of(self.tag)

    def validated(self) -> TrainRequest:
        """Every check, in one place: a ``UserError`` (one line) for the first option that is wrong or
        does not fit the others; else the request with its teacher's state filled in (a distilled
        student reads what its teacher reads)."""
        from fwcli.errors import UserError
        from fwcli.flight.wind import TURBULENCE
        from fwcli.learning.rollouts import ROLLOUT_MODES
        from fwcli.learning.worlds import WORLD_MODES, stream_kinds
        from fwcli.methods.registry import trainable_methods
        from fwcli.world.stream import ALTITUDE_DRAWS, WIND_DRAWS

        trainable = trainable_methods()
        if self.method not in trainable:
            raise UserError(f"unknown method '{self.method}' (choose from {', '.join(trainable)})")
        for flag, value, allowed in (("worlds", self.worlds, WORLD_MODES), ("turbulence", self.turbulence, TURBULENCE),
                                     ("wind-draw", self.wind_draw, WIND_DRAWS)):
            if value not in allowed:
                raise UserError(f"--{flag} must be one of {', '.join(allowed)}, got '{value}'")
        fixed = not self.stream
        if not self.air.calm and fixed:
            raise UserError(f"--wind-mps, --turbulence, --gust-mps and --latency-ms draw each stream world's air; the "
                            f"{self.worlds} worlds stay as built")
        if self.altitudes not in ALTITUDE_DRAWS:
            raise UserError(f"--altitudes must be one of {', '.join(ALTITUDE_DRAWS)}, got '{self.altitudes}'")
        if self.altitudes != "uniform" and fixed:
            raise UserError(f"--altitudes draws each stream world's height; the {self.worlds} worlds stay as built")
        if self.depth_noise and fixed:
            raise UserError(f"--depth-noise draws each stream episode's depth error; the {self.worlds} worlds fly as "
                            "built")
        from fwcli.perception.sources import check_depth_source, check_looks

        check_depth_source(self.depth_source)
        if self.depth_source != "oracle" and self.depth_noise:
            raise UserError(f"--depth-noise draws an error into the oracle's frame; --depth-source {self.depth_source}"
                            " is an error of its own: give one of the two")
        check_looks(self.looks, self.depth_source)
        if self.looks != "shipped" and fixed:
            raise UserError(f"--looks {self.looks} draws each stream world's RGB look; the {self.worlds} worlds fly "
                            "as built, not on a stream")
        if self.near_starts > 0 and fixed:
            raise UserError(f"--near-starts moves a stream episode's start; the {self.worlds} worlds' episodes stay "
                            "as built")
        held_out = self.held_out
        if self.without_kinds is not None:
            if fixed:
                raise UserError(f"--without-kinds holds kinds out of a stream; the {self.worlds} worlds stay as built")
            unknown = [k for k in held_out if k not in stream_kinds(self.worlds)]
            if not held_out or unknown:
                raise UserError(f"--without-kinds: {', '.join(unknown) or 'none given'} not among the kinds of "
                                f"--worlds {self.worlds} ({', '.join(stream_kinds(self.worlds))})")
            if not stream_kinds(self.worlds, held_out):
                raise UserError(f"--without-kinds {self.without_kinds}: no kind of --worlds {self.worlds} is left to "
                                "train on")
        if self.kind_weights is not None:
            if fixed:
                raise UserError(f"--kind-weights weighs a stream's kinds; the {self.worlds} worlds stay as built")
            trained = stream_kinds(self.worlds, held_out)
            bad = [k for k, w in self.weights.items() if k not in trained or not 1 <= w <= 10]
            if not self.weights or bad:
                raise UserError(f"--kind-weights: {', '.join(bad) or 'none given'}: give KIND=W, W a whole number "
                                f"1-10, for kinds trained on ({', '.join(trained)})")
        if self.near_kinds is not None:
            near, trained = self.near_kind_list, stream_kinds(self.worlds, held_out)
            if self.near_starts == 0:
                raise UserError("--near-kinds says where --near-starts applies; give --near-starts too")
            unknown = [k for k in near if k not in trained]
            if not near or unknown:
                raise UserError(f"--near-kinds: {', '.join(unknown) or 'none given'} not among the kinds trained on "
                                f"({', '.join(trained)})")
        if self.entropy is not None and self.method not in ("ipo", "ppo"):
            raise UserError("--entropy applies to --method ipo or ppo only")
        if (self.label_aim_cap is not None or self.label_aim_ties is not None) and not self.label_aim:
            raise UserError("--label-aim-cap and --label-aim-ties shape --label-aim; give --label-aim too")
        if (self.memory or self.geometry or self.wind_state or self.course_view or self.geofence
                or self.label_temperature is not None or self.label_aim is not None) and self.method != "dagger":
            raise UserError("--memory, --geometry, --wind-state, --course-view, --geofence, --label-temperature and "
                            "--label-aim apply to --method dagger only")
        request = self if self.teacher is None else self._taught()
        if self.kind_teachers is not None:
            self._check_specialists(held_out)
        if (self.init is not None or self.imitation != "none") and self.method not in ("ipo", "ppo"):
            raise UserError("--init and --imitation apply to --method ipo or ppo only")
        if self.backend_place.is_ray and self.method not in ("dagger", "ipo", "ppo"):
            raise UserError("--backend ray runs dagger's, ipo's and ppo's envs; the baselines train in local processes")
        if self.rollouts not in ROLLOUT_MODES:
            raise UserError(f"--rollouts must be one of {', '.join(ROLLOUT_MODES)}, got '{self.rollouts}'")
        if self.rollouts != "lockstep" and (self.method not in ("ipo", "ppo") or self.backend_place.is_ray):
            raise UserError(f"--rollouts {self.rollouts} collects ipo's and ppo's batches in local processes "
                            "(not --backend ray)")
        from fwcli.methods.ipo import IMITATION_MODES

        if self.imitation not in IMITATION_MODES:
            raise UserError(f"--imitation must be one of {', '.join(IMITATION_MODES)}, got '{self.imitation}'")
        if self.encoder_runtime not in ENCODER_RUNTIMES:
            raise UserError(f"--encoder-runtime must be one of {', '.join(ENCODER_RUNTIMES)}, got "
                            f"'{self.encoder_runtime}'")
        if self.int8_consistency > 0 and self.method != "dagger":
            raise UserError("--int8-consistency applies to --method dagger only")
        if self.encoder_runtime == "onnx" or self.int8_consistency > 0:
            from fwcli.deploy.onnxrt import onnx_libs

            onnx_libs()  # not installed: the install hint, in one line, before any work
        if self.teacher is None:  # an unknown or mismatched encoder: one line, before any work
            training_encoder(self.encoder, None if self.init is None else policy_stem(self.init))
        else:
            training_encoder(self.encoder, policy_stem(self.teacher, option="--teacher "), option="--teacher")
        return request

    @property
    def backend_place(self):
        """Where the envs run (``fwcli.cluster.Backend``)."""
        from fwcli.cluster import Backend

        return Backend(self.backend, self.address)

    def _taught(self) -> TrainRequest:
        """A distilled student reads its teacher's state: the request with it filled in (asking for a
        part of the state the teacher does not read is refused)."""
        from fwcli.errors import UserError

        if self.method != "dagger":
            raise UserError("--teacher applies to --method dagger only")
        if self.label_temperature is not None or self.label_aim is not None:
            raise UserError("--label-temperature and --label-aim weigh the expert's costs; a --teacher's choice is "
                            "the label itself")
        taught = teacher_config(self.teacher, policy_stem(self.teacher, option="--teacher "))
        for flag, key, wanted in (("memory", "memory", self.memory), ("geometry", "geometry", self.geometry),
                                  ("wind-state", "wind", self.wind_state)):
            if wanted and not taught.get(key):
                raise UserError(f"--{flag}: the --teacher {self.teacher} reads a state without it; the student reads "
                                "its teacher's")
        for flag, key, wanted, seen in (("course-view", "course_view", self.course_view, "as seen"),
                                        ("geofence", "geofence", self.geofence, "without it")):
            if wanted and not taught.get(key):
                raise UserError(f"--{flag}: the --teacher {self.teacher} reads the frame {seen}; the student reads "
                                "its teacher's")
        return replace(self, memory=bool(taught.get("memory")), geometry=bool(taught.get("geometry")),
                       wind_state=bool(taught.get("wind")), course_view=bool(taught.get("course_view")),
                       geofence=bool(taught.get("geofence")))

    def _check_specialists(self, held_out: tuple[str, ...]) -> None:
        """Each --kind-teachers policy teaches a trained kind, and reads what the --teacher reads."""
        from fwcli.errors import UserError
        from fwcli.learning.worlds import stream_kinds
        from fwcli.perception.models import encoder_record

        if self.teacher is None or not self.stream:
            raise UserError("--kind-teachers gives some kinds of a stream their own teacher; give --teacher and a "
                            "stream too")
        trained = stream_kinds(self.worlds, held_out)
        bad = [k for k, ref in self.specialists.items() if k not in trained or not ref]
        if not self.specialists or bad:
            raise UserError(f"--kind-teachers: {', '.join(bad) or 'none given'}: give KIND=POLICY for kinds trained "
                            f"on ({', '.join(trained)})")
        # In calm air the course view is the frame itself: a specialist with or without it reads alike.
        keys = [k for k in STATE_KEYS if not (k == "course_view" and self.air.calm)]
        teacher_stem = policy_stem(self.teacher, option="--teacher ")
        state = {k: bool(teacher_config(self.teacher, teacher_stem).get(k)) for k in keys}
        encoder = encoder_record(training_encoder(None, teacher_stem, option="--teacher"))["weights_sha256"]
        for kind, ref in self.specialists.items():
            stem = policy_stem(ref, option=f"--kind-teachers {kind}=")
            theirs = {k: bool(teacher_config(ref, stem).get(k)) for k in keys}
            reads = encoder_record(training_encoder(None, stem, option="--kind-teachers"))["weights_sha256"]
            if theirs != state or reads != encoder:
                raise UserError(f"--kind-teachers {kind}={ref} reads another state or encoder than the --teacher "
                                f"{self.teacher}; a student reads one")

    def recipe(self) -> dict:
        """What decides a run's episodes and updates, as its recipe.json keeps it: resuming with other
        values would mix two runs (the budget, the encoder's runtime and where the envs run may change).
        Options added after the first runs are written only when set, so that those runs resume."""
        return {
            "method": self.method, "seed": self.seed, "envs": self.envs, "worlds": self.worlds,
            "episodes_per_world": self.episodes_per_world, "entropy": self.entropy,
            "distance_only": self.distance_only, "memory": self.memory, "geometry": self.geometry,
            "label_temperature": self.label_temperature, "label_aim": self.label_aim,
            "label_aim_cap": self.label_aim_cap, "label_aim_ties": self.label_aim_ties,
            "int8_consistency": self.int8_consistency or None, "teacher": self.teacher, "init": self.init,
            "critic_warmup": self.critic_warmup, "imitation": self.imitation,
            "imitation_weight": self.imitation_weight, "wind_mps": self.wind_mps,
            **({"gust_mps": self.gust_mps} if self.gust_mps > 0 else {}),
            **({"latency_ms": self.latency_ms} if self.latency_ms > 0 else {}),
            **({"wind_draw": self.wind_draw} if self.wind_draw != "speed" else {}),
            **({"wind_state": True} if self.wind_state else {}),
            **({"course_view": True} if self.course_view else {}),
            **({"geofence": True} if self.geofence else {}),
            "turbulence": self.turbulence, "altitudes": self.altitudes, "near_starts": self.near_starts,
            "near_kinds": None if self.near_kinds is None else list(self.near_kind_list), "encoder": self.encoder,
            "without_kinds": list(self.held_out) or None, **({"depth_noise": True} if self.depth_noise else {}),
            **({"depth_source": self.depth_source} if self.depth_source != "oracle" else {}),
            **({"looks": self.looks} if self.looks != "shipped" else {}),
            **({"kind_weights": self.weights} if self.kind_weights is not None else {}),
            **({"kind_teachers": self.specialists} if self.kind_teachers is not None else {}),
            "rollouts": None if self.rollouts == "lockstep" else self.rollouts}


def policy_stem(ref: str, option: str = "--init ") -> Path:
    """A policy to start from: a shipped policy's name (e.g. 'dagger') or a weights path;
    ``option`` begins the message when it is neither."""
    from fwcli.errors import UserError
    from fwcli.models import find_policy
    from fwcli.perception.weights import beside

    path = Path(ref)
    stem = path.with_name(path.stem) if path.suffix in (".pt", ".json") else path
    for candidate in (find_policy(ref), stem):
        if candidate is not None and beside(candidate, ".json").is_file() and beside(candidate, ".pt").is_file():
            return candidate
    raise UserError(f"{option}{ref}: neither a shipped policy nor a policy file (with its .json beside it)")


def teacher_config(ref: str, stem: Path) -> dict:
    """The state config a teacher's student reads: its own, or a wind switch's wind student's (whose
    state is the calm policy's with the wind estimate after it; another pair is refused)."""
    from fwcli.errors import UserError
    from fwcli.perception.weights import read_manifest

    cfg = read_manifest(stem)["config"]
    if "sb3" in cfg:
        raise UserError(f"--teacher {ref}: only our actor-critic students (dagger, ipo, ppo, their ensembles) teach")
    if "switch" not in cfg:
        return cfg
    calm, windy = cfg["calm"], cfg["windy"]
    from fwcli.mdp import WIND_DIM

    if (any(bool(calm.get(k)) != bool(windy.get(k)) for k in ("memory", "geometry", "course_view", "geofence"))
            or calm.get("wind") or calm["state_dim"] != windy["state_dim"] - WIND_DIM):
        raise UserError(f"--teacher {ref}: a wind switch teaches one student only when its calm policy's state is "
                        "its wind student's without the wind estimate (the same memory, geometry and view)")
    return windy


STATE_KEYS = ("memory", "geometry", "wind", "course_view", "geofence")
"""What a policy's state and frame are made of (its manifest's config): a student reads one."""

ENCODER_RUNTIMES = ("torch", "onnx")
"""Where a training env runs its frozen encoder (``fwcli train --encoder-runtime``)."""


def training_encoder(encoder: str | None, init: Path | None, option: str = "--init") -> Path:
    """The weights stem of the encoder a run trains on: ``encoder`` (a shipped name or a path;
    None: the shipped one), or with ``init`` the one that policy reads (another is refused: a
    fine-tuned policy keeps its encoder, a distilled one reads its teacher's); ``option`` names
    ``init`` in the message."""
    from fwcli.errors import UserError
    from fwcli.perception.models import encoder_record, encoder_stem, policy_encoder
    from fwcli.perception.weights import read_manifest

    if init is None:
        return encoder_stem(encoder)
    own = policy_encoder(read_manifest(init)).stem
    if encoder is not None and encoder_record(encoder_stem(encoder)) != encoder_record(own):
        raise UserError(f"--encoder {encoder}: the policy of {option} {init.name} reads another encoder "
                        f"({own.name}); a fine-tuned policy keeps its encoder, a distilled one reads its teacher's")
    return own


def _names(text: str | None) -> tuple[str, ...]:
    """'a, b,,a' -> ('a', 'b'): a comma-separated list, in order, each name once."""
    return tuple(dict.fromkeys(k.strip() for k in (text or "").split(",") if k.strip()))
