"""The shipped weights (encoders, monocular depth, policies), each with its manifest, and
where else policies are found.

The package ships what the default, Table II's methods and the mono pipeline need. A policy is
looked for in three places, in turn: the package (``POLICY_DIR``); the user's own
(``user_policy_dir()``: what ``--ship`` writes, never into an installed package); and the zoo,
the repository's ``zoo/`` folder of superseded students and ablations, which the wheel leaves
out (``zoo_dir()``: a checkout's, or ``FWCLI_ZOO=DIR``).
"""

from __future__ import annotations

import os
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent
POLICY_DIR = MODELS_DIR / "policies"
CHECKOUT_ZOO = MODELS_DIR.parents[1] / "zoo"
"""The zoo beside the package in a checkout (absent from an installed wheel)."""
ZOO_POLICIES = ("dagger", "dagger-ensemble", "dagger-ensemble3", "dagger-hard", "dagger-int8", "dagger-soft",
                "ipo-distonly", "ipo-ent0.03", "ipo-stream10x", "ppo-ent0.001", "ppo-stream10x", "dagger-wide",
                "dagger-wind-s0", "dagger-wind-s1", "dagger-wind-ens3", "dagger-switch", "dagger-wind",
                "dagger-widecalm-s0", "dagger-widecalm-s1", "dagger-widegf", "dagger-encwide2", "dagger-clutteronly",
                "dagger-aim6", "dagger-multi", "dagger-mono", "dagger-mono-s1", "dagger-mono-ens2")
"""The zoo's policies (``zoo/registry.toml``), named here so that an installation without the
zoo says where one is, not that it does not exist."""
ZOO_HINT = ("it is in the zoo, the repository's zoo/ folder (superseded students and ablations, left out of the "
            "wheel): clone the repository and run from it, or set FWCLI_ZOO to its zoo/ folder")


def zoo_dir() -> Path | None:
    """``FWCLI_ZOO``, else the checkout's ``zoo/``, if it holds a zoo (its ``policies/``)."""
    zoo = Path(os.environ["FWCLI_ZOO"]) if os.environ.get("FWCLI_ZOO") else CHECKOUT_ZOO
    return zoo if (zoo / "policies").is_dir() else None


def user_policy_dir() -> Path:
    """Where ``--ship`` writes: ``FWCLI_DATA/policies``, else the XDG data home's fwcli/policies."""
    if os.environ.get("FWCLI_DATA"):
        return Path(os.environ["FWCLI_DATA"]) / "policies"
    data = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return data / "fwcli" / "policies"


def policy_dirs() -> list[tuple[str, Path]]:
    """(where, directory) of every policy directory that exists: package, user, zoo."""
    zoo = zoo_dir()
    found = [("package", POLICY_DIR), ("user", user_policy_dir()), *([("zoo", zoo / "policies")] if zoo else [])]
    return [(where, d) for where, d in found if d.is_dir()]


def model_dirs() -> list[Path]:
    """Where encoders are looked for by name: the package, then the zoo's ``models/`` (the
    encoders only its policies read)."""
    zoo = zoo_dir()
    return [MODELS_DIR, *([zoo / "models"] if zoo and (zoo / "models").is_dir() else [])]


def find_policy(name: str) -> Path | None:
    """The stem of policy ``name`` (its .pt and .json), the first found, or None."""
    for _, d in policy_dirs():
        if (d / f"{name}.json").is_file():
            return d / name
    return None


def policy_names() -> dict[str, str]:
    """{name: where} of every policy found, package first (a name found twice is the first's)."""
    names: dict[str, str] = {}
    for where, d in policy_dirs():
        for p in sorted(d.glob("*.json")):
            names.setdefault(p.stem, where)
    return names
