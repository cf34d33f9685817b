"""The method table: every name ``--method`` takes, what it is, and how it is built.

Adding a method is one class and one ``register`` line, and making it trainable is its trainer in
that line (``trainer=``); the CLI's choices and help, the list of trainable methods, ``fwcli
methods`` and the shipped variants (policies such as ``ipo-distonly``, which fly as methods of
their own) all come from this table.
"""

from __future__ import annotations

import functools
import json
import re
import shlex
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Any

from fwcli.config import read_toml
from fwcli.errors import UserError
from fwcli.models import find_policy, policy_names

if TYPE_CHECKING:  # the table is read by the CLI's help: it stays free of the heavy imports (numpy too)
    from fwcli.methods.base import Method
    from fwcli.world.camera import CameraConfig

Factory = Callable[[dict[str, Any], "CameraConfig"], "Method"]


@dataclass(frozen=True)
class MethodEntry:
    name: str
    factory: Factory
    help: str
    kind: str
    """'learned', 'planner', 'privileged' (sees the scene: a teacher and a ceiling, not a
    competitor), 'reference' (a floor) or 'plug-in' (someone's own, ``fwcli.methods.plugins``)."""
    trainer: Callable[[Any], Path] | str | None = None
    """What ``fwcli train --method NAME`` calls with the checked request (a
    ``fwcli.learning.train.Training``) to train it, returning the policy's path; a callable, or
    'module:function', imported when training starts (the built-in ones are named so: the table
    stays free of the trainers' imports). None: not trainable."""

    @property
    def trainable(self) -> bool:
        return self.trainer is not None


_TABLE: dict[str, MethodEntry] = {}


def register(name: str, factory: Factory, help: str, *, kind: str = "planner",
             trainer: Callable[[Any], Path] | str | None = None) -> None:
    """Add a method; ``factory(options, camera)`` builds it, ``options`` from --method-config;
    ``trainer`` (``MethodEntry.trainer``) makes it trainable by ``fwcli train``."""
    if name in _TABLE:
        raise ValueError(f"method '{name}' is registered already")
    _TABLE[name] = MethodEntry(name, factory, help, kind, trainer)


def unregister(name: str) -> None:
    _TABLE.pop(name, None)


def policy_manifest(name: str) -> dict | None:
    """The manifest of the policy ``name`` (shipped, the user's or the zoo's), or None when none is found."""
    stem = find_policy(name)
    return None if stem is None else json.loads(stem.with_name(stem.name + ".json").read_text())


def shipped_variants() -> list[str]:
    """Policies found (``fwcli.models.policy_names``) that are not a registered method's own
    weights (e.g. 'ipo-distonly', the reward ablation): each flies as a learned method of its own."""
    return sorted(n for n in policy_names() if n not in _TABLE)


_VARIANTS: dict[tuple, list[MethodEntry]] = {}


def entries() -> list[MethodEntry]:
    """Every method, registered ones first (in registration order), then the shipped variants,
    then the installed packages' plug-ins (entry points ``fwcli.methods``)."""
    from fwcli.methods import plugins
    from fwcli.models import policy_dirs

    # The CLI's help asks for the table dozens of times; the variants change only when a policy
    # directory does (a file added or removed changes its mtime).
    key = tuple((str(d), d.stat().st_mtime_ns) for _, d in policy_dirs())
    if key not in _VARIANTS:
        _VARIANTS.clear()
        _VARIANTS[key] = [MethodEntry(n, _learned(n), _variant_help(n), "learned") for n in shipped_variants()]
    variants = _VARIANTS[key]
    taken = {*_TABLE, *(v.name for v in variants)}  # a plug-in cannot take a built-in's name
    installed = [_plugin_entry(n, ref) for n, ref in plugins.entry_point_methods().items() if n not in taken]
    return [*_TABLE.values(), *variants, *installed]


def plugin_ref(name: str) -> str | None:
    """The 'module:Class' or 'file.py:Class' a plug-in method flies, or None for a built-in."""
    from fwcli.methods import plugins

    if plugins.is_reference(name):
        return name
    return plugins.entry_point_methods().get(name) if name not in _TABLE else None


def _plugin_entry(name: str, ref: str) -> MethodEntry:
    from fwcli.methods import plugins

    return MethodEntry(name, lambda options, camera: plugins.build(ref, options, camera), f"a plug-in: {ref}",
                       "plug-in")


def method_names() -> list[str]:
    return [e.name for e in entries()]


def trainable_methods() -> list[str]:
    return [e.name for e in _TABLE.values() if e.trainable]


def entry(name: str) -> MethodEntry:
    from fwcli.methods import plugins

    if plugins.is_reference(name):
        return _plugin_entry(name, name)
    for e in entries():
        if e.name == name:
            return e
    from fwcli.models import ZOO_HINT, ZOO_POLICIES, zoo_dir

    if name in ZOO_POLICIES and zoo_dir() is None:
        raise UserError(f"policy '{name}' is not in this installation: {ZOO_HINT}")
    import difflib

    close = difflib.get_close_matches(name, method_names(), n=1, cutoff=0.6)
    if close:
        raise UserError(f"unknown method '{name}'; did you mean '{close[0]}'? ('fwcli methods' lists them)")
    raise UserError(f"unknown method '{name}' (choose from {', '.join(method_names())}; 'fwcli methods' lists them)")


def is_privileged(name: str) -> bool:
    """Whether a method sees the scene itself (its rows are marked: a ceiling, not a competitor)."""
    return name in _TABLE and _TABLE[name].kind == "privileged"


DEFAULT_POLICY = "dagger-one"
"""The shipped default: one actor taught by the six-actor dagger-aim6, reading the course view onto
the wind's course; level with the six in calm air, on fresh worlds and in the crosswind at a
fraction of the decision's cost (docs/results.md, "The default as one network")."""


def default_method() -> str:
    """``DEFAULT_POLICY`` when it is found, else the paper's IPO policy, else the planner."""
    for name in (DEFAULT_POLICY, "ipo"):
        if find_policy(name) is not None:
            return name
    return "mpp"


def method_options(path: Path | None) -> dict[str, Any]:
    """Parameters for a method from a TOML file (flat keys), or none."""
    return {} if path is None else dict(read_toml(path))


def make_method(name: str, camera: CameraConfig | None = None, options: dict[str, Any] | None = None) -> Method:
    """Build a method by name; ``options`` override its config's defaults."""
    from fwcli.world.camera import CameraConfig

    return entry(name).factory(dict(options or {}), camera or CameraConfig())


# -- the built-in methods ----------------------------------------------------------------------


def _config(cls, options: dict[str, Any], what: str):
    """A method's config dataclass from --method-config's keys; one line for a bad key or value."""
    from dataclasses import fields

    unknown = sorted(set(options) - {f.name for f in fields(cls)})
    if unknown:
        raise UserError(f"{what} config: unknown parameter(s): {', '.join(unknown)}")
    try:
        return cls(**options)
    except (TypeError, ValueError) as exc:
        raise UserError(f"{what} config: {exc}") from None


def _planner(options: dict[str, Any], camera: CameraConfig) -> Method:
    from fwcli.methods.mpp import MotionPrimitivePlanner, MPPConfig

    return MotionPrimitivePlanner(_config(MPPConfig, options, "planner"), camera)


def _expert(options: dict[str, Any], camera: CameraConfig) -> Method:
    from fwcli.methods.expert import Expert, ExpertConfig

    return Expert(_config(ExpertConfig, options, "expert"))


def _direct(options: dict[str, Any], camera: CameraConfig) -> Method:
    from fwcli.methods.base import Direct

    if options:
        raise UserError("method 'direct' takes no parameters")
    return Direct()


def _learned(name: str) -> Factory:
    """A trained policy's factory. One option: which weights fly (default: the shipped ones;
    e.g. a training run's policy, another seed's)."""

    def factory(options: dict[str, Any], camera: CameraConfig) -> Method:
        from fwcli.methods.base import VIEWS, frame_view
        from fwcli.methods.policy import load_policy

        if set(options) - {"weights", *VIEWS}:
            raise UserError(f"method '{name}' takes 'weights' (a policy file; default: the shipped one), "
                            "'course_view' (true: the depth frame re-projected onto the ground course; 'wind': "
                            "onto the course the mission's steady wind makes of the heading) and "
                            "'geofence' (true: the mission's bounds drawn into the depth frame as walls)")
        weights = None if options.get("weights") is None else Path(options["weights"])
        if weights is not None and weights.suffix in (".pt", ".json"):
            weights = weights.with_suffix("")
        trainable = name in _TABLE and _TABLE[name].trainable
        method = (load_policy(name, weights, f"fwcli train --method {name} --ship") if trainable
                  else load_policy(name, weights))
        for key in set(options) & set(VIEWS):
            if not isinstance(options[key], bool) and not (key == "course_view" and options[key] == "wind"):
                raise UserError(f"method '{name}': {key} is true or false{' or wind' if key == 'course_view' else ''}, "
                                f"got {options[key]!r}")
            policies = [p for p in (method, *getattr(method, "members", ())) if hasattr(p, key)]
            if options[key] and not policies:
                what = key.replace("_", " ")
                raise UserError(f"method '{name}' is not one of our learned policies: it has no {what}")
            for p in policies:
                setattr(p, key, frame_view(key, camera, options[key]) if options[key] else None)
        return method

    return factory


_RUN_FLAGS = {"--method", "--episodes", "--seed", "--envs", "--out", "--ship", "--ship-as", "--backend",
              "--address", "--encoder-runtime", "--rollouts"}
"""Flags of a training command that say where and how long it ran, not what it learns."""


def portable(command: str) -> str:
    """A recorded command without the machine it ran on: each absolute path, a word or a value in
    one (KIND=PATH, comma-separated), is cut to its last two parts ('.../dagger-aimt-s0/selected.pt'),
    which name the run."""
    return shlex.join(_portable_word(w) for w in shlex.split(command))


def _portable_word(word: str) -> str:
    def cut(m: re.Match) -> str:
        path = PurePath(m.group(2))
        return m.group(1) + (f".../{'/'.join(path.parts[-2:])}" if len(path.parts) > 3 else m.group(2))

    return re.sub(r"(^|[=,])(/[^,=]+)", cut, word)


def recipe_flags(command: str) -> str:
    """What a training command changed from its method's defaults: its flags without the run's
    own (method, budget, seed, envs, output), e.g. '--memory --label-temperature 1'."""
    words, kept = shlex.split(command), []
    i = 2 if words[:2] == ["fwcli", "train"] else len(words)  # not a training command: nothing to say
    while i < len(words):
        word, value = words[i], words[i + 1] if i + 1 < len(words) else None
        takes_value = value is not None and not value.startswith("--")
        if word not in _RUN_FLAGS:
            kept += [word, _portable_word(value)] if takes_value else [word]
        i += 2 if takes_value else 1
    return " ".join(kept)


def _variant_help(name: str) -> str:
    """A shipped variant's line in ``fwcli methods``: its recipe, read from its manifest (an
    ensemble's from its members' commands)."""
    stem = find_policy(name)
    return _recipe_help(name, stem.with_name(stem.name + ".json").stat().st_mtime_ns if stem is not None else None)


@functools.lru_cache(maxsize=256)
def _recipe_help(name: str, mtime_ns: int | None) -> str:
    # Cached by the manifest's time: the CLI's help asks for every variant's line dozens of times.
    base, manifest = name.split("-")[0], policy_manifest(name) or {}
    if base not in _TABLE:
        return "a shipped policy"
    switch = manifest.get("config", {}).get("switch")
    members = manifest.get("members")
    if switch:
        calm, windy = (m.get("ref", "?") for m in members)
        return f"a wind switch: {calm} in calm air, {windy} once the wind estimate passes {switch['above_mps']:g} m/s"
    if members:
        recipes = Counter(recipe_flags(m.get("command", "")) or "defaults" for m in members)
        parts = [f"{n} x {r}" if n > 1 else r for r, n in recipes.items()]
        return f"the mean of {len(members)} {base} actors: " + "; ".join(parts)
    flags = recipe_flags(manifest.get("command", ""))
    onto_wind = manifest.get("config", {}).get("course_view") == "wind"
    view = ", reading the course view onto the wind's course" if onto_wind else ""
    return (f"{base} trained with {flags}" if flags else f"a shipped variant of {base}") + view


for _name, _help, _trainer in (
    ("ipo", "the paper's inverse PPO policy (trained by fwcli train, shipped)", "ppo_trainer"),
    ("ppo", "PPO, our code with sigma and the adaptive entropy weight off", "ppo_trainer"),
    ("trpo", "TRPO, sb3-contrib", "sb3_trainer"),
    ("a3c", "A2C over parallel envs: the synchronous variant of A3C", "sb3_trainer"),
    ("dqn", "DQN, Stable-Baselines3", "sb3_trainer"),
    ("ddpg", "DDPG on a continuous yaw change mapped to the actions", "sb3_trainer"),
):
    register(_name, _learned(_name), _help, kind="learned", trainer=f"fwcli.learning.train:{_trainer}")
register("dagger", _learned("dagger"), "the DAgger student: the paper's state and actions, taught by the expert "
         "on the world stream", kind="learned", trainer="fwcli.learning.train:dagger_trainer")
register("mpp", _planner, "the sampling-based motion-primitive planner (Paranjape et al. 2015), its primitives "
         "drifting with the mission's steady wind", kind="planner")
register("mpp-still", lambda options, camera: _planner({"knows_wind": False, **options}, camera),
         "the planner with still-air primitives (wind unknown to it): mpp's before, for wind sweeps", kind="planner")
register("expert", _expert, "privileged: sees the whole scene and flies the 8 actions by look-ahead over a "
         "cost-to-go map (a teacher and a ceiling, not a competitor)", kind="privileged")
def _remote(options: dict[str, Any], camera: CameraConfig) -> Method:
    from fwcli.methods.remote import remote_policy

    unknown = set(options) - {"endpoint", "timeout_ms"}
    if unknown or "endpoint" not in options:
        raise UserError("method 'remote' takes 'endpoint' (tcp://HOST:PORT) and 'timeout_ms'; "
                        "fly it with fwcli evaluate --policy-endpoint")
    return remote_policy(str(options["endpoint"]), int(options.get("timeout_ms", 2000)))


register("remote", _remote, "a policy answered by a policy server (fwcli serve; evaluate --policy-endpoint)",
         kind="remote")
register("direct", _direct, "fly straight at the target, ignoring the camera (a floor to beat)", kind="reference")
