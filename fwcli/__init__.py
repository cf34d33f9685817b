"""fwcli: a bench for monocular obstacle avoidance of a fixed-wing UAV (Skywalker X8).

Importing fwcli registers its Gymnasium environment, ``fwcli/FixedWingAvoid-v0``, with
Gymnasium: at once if Gymnasium is loaded, else the moment it is (importing Gymnasium pulls in
numpy, a third of a second the command line's ``--help`` does not need). Without an import,
``gym.make("fwcli:fwcli/FixedWingAvoid-v0")`` does the same: Gymnasium 1.x imports the module
named before the colon.
"""

import importlib.abc
import importlib.util
import sys

__version__ = "0.1.0"

ENV_ID = "fwcli/FixedWingAvoid-v0"


def _register_env() -> None:
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="fwcli.env:FixedWingAvoidEnv")


class _RegisterOnGymnasiumImport(importlib.abc.MetaPathFinder):
    """Finds nothing itself: on the first import of ``gymnasium`` it wraps that module's loader so
    that the environment is registered right after Gymnasium has run, then steps aside."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        run_module = spec.loader.exec_module

        def exec_module(module):
            run_module(module)
            _register_env()

        spec.loader.exec_module = exec_module
        return spec


if "gymnasium" in sys.modules:
    _register_env()
elif not any(isinstance(f, _RegisterOnGymnasiumImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterOnGymnasiumImport())
