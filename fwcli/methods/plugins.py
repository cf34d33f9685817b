"""Methods of one's own, without editing fwcli: ``--method pkg.module:ClassName``,
``--method path/to/file.py:ClassName``, or a name an installed package registers under the
entry-point group ``fwcli.methods`` (docs/methods.md).

A plug-in class follows the ``Method`` protocol: ``reset(mission, spec)`` and ``act(obs)``
returning a ``Waypoint`` or ``Bank``; ``name``, ``decision_period_s``, ``stat_names`` and
``episode_stats()`` may be left out (they default to the reference, the mission's period, none
and none). It sees the same ``Observation`` the built-in methods do, never the simulator.
Options from ``--method-config`` are passed to its constructor as keyword arguments, and a
constructor with a ``camera`` parameter also gets the run's ``CameraConfig``.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from fwcli.errors import UserError

ENTRY_POINT_GROUP = "fwcli.methods"
REQUIRED = ("reset", "act")


def is_reference(name: str) -> bool:
    """'module:Class' or 'file.py:Class' (a built-in name never holds a colon)."""
    return ":" in name


def normalise(ref: str) -> str:
    """A file reference made absolute, so workers, resumes and manifests find the same file."""
    target, _, cls = ref.rpartition(":")
    return f"{Path(target).resolve()}:{cls}" if target.endswith(".py") else ref


def short(ref: str) -> str:
    """How tables name a plug-in: 'mine.py:Forward' for a file, 'pkg.module:Class' as it is."""
    target, _, cls = ref.rpartition(":")
    return f"{Path(target).name}:{cls}" if target.endswith(".py") else ref


def slug(name: str) -> str:
    """A method's name as one folder name (a plug-in reference holds ':' and maybe '/')."""
    return short(name).replace(":", "-").replace("/", "_") if is_reference(name) else name


def entry_point_methods() -> dict[str, str]:
    """{name: 'module:Class'} of the installed packages' ``fwcli.methods`` entry points."""
    return dict(_entry_points(tuple(sys.path)))


@functools.lru_cache(maxsize=4)
def _entry_points(search_path: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    # Scanning every installed distribution takes ~10 ms, and the CLI's help asks for the method
    # list dozens of times; what is installed changes only with the search path.
    return tuple((ep.name, ep.value) for ep in metadata.entry_points(group=ENTRY_POINT_GROUP))


def load_class(ref: str) -> type:
    """The class ``ref`` names; one line saying what is wrong when it cannot be had."""
    target, sep, cls_name = ref.rpartition(":")
    if not sep or not target or not cls_name.isidentifier():
        raise UserError(f"--method {ref}: give MODULE:CLASS or FILE.py:CLASS")
    if target.endswith(".py"):
        module = _import_file(Path(target), ref)
    else:
        try:
            module = importlib.import_module(target)
        except ImportError as exc:
            raise UserError(f"--method {ref}: cannot import module '{target}' ({exc})") from None
    cls = getattr(module, cls_name, None)
    if not inspect.isclass(cls):
        raise UserError(f"--method {ref}: '{target}' has no class '{cls_name}'")
    missing = [m for m in REQUIRED if not callable(getattr(cls, m, None))]
    if missing:
        raise UserError(f"--method {ref}: {cls_name} is not a Method: it has no {' or '.join(missing)}() "
                        "(a method needs reset(mission, spec) and act(obs); docs/methods.md)")
    return cls


def build(ref: str, options: dict[str, Any], camera) -> Any:
    """An instance of the plug-in ``ref``, with the protocol's optional members filled in."""
    cls = load_class(ref)
    kwargs = dict(options)
    if "camera" in inspect.signature(cls).parameters:
        kwargs["camera"] = camera
    try:
        method = cls(**kwargs)
    except TypeError as exc:
        raise UserError(f"--method {ref}: {cls.__name__}({', '.join(options) or ''}) failed: {exc}") from None
    for attr, default in (("name", short(ref)), ("decision_period_s", None), ("stat_names", ())):
        if not hasattr(method, attr):
            setattr(method, attr, default)
    if not callable(getattr(method, "episode_stats", None)):
        method.episode_stats = dict
    return method


def provenance(ref: str) -> dict:
    """What a run's manifest says of a plug-in: its module, file, the file's SHA-256 and the
    version of the package it comes from (if it is one)."""
    target = ref.rpartition(":")[0]
    if target.endswith(".py"):
        path, module, version = Path(target), None, None
    else:
        module = importlib.import_module(target)
        path = Path(getattr(module, "__file__", "") or "")
        version = _package_version(target)
    sha = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None
    return {"plugin": ref, "module": module.__name__ if module else None, "file": str(path) if path.name else None,
            "file_sha256": sha, "version": version}


def _import_file(path: Path, ref: str):
    if not path.is_file():
        raise UserError(f"--method {ref}: no such file {path}")
    name = "fwcli_plugin_" + hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's file: say where it broke, in one line
        del sys.modules[name]
        raise UserError(f"--method {ref}: importing {path} failed: {type(exc).__name__}: {exc}") from None
    return module


def _package_version(module_name: str) -> str | None:
    for dist in metadata.packages_distributions().get(module_name.split(".")[0], []):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return None
