"""fwcli: a bench for monocular obstacle avoidance of a fixed-wing UAV (Skywalker X8).

Importing fwcli registers its Gymnasium environment, ``fwcli/FixedWingAvoid-v0`` (the env module
itself loads only when one is made). Without an import, ``gym.make("fwcli:fwcli/FixedWingAvoid-v0")``
does the same: Gymnasium 1.x imports the module named before the colon.
"""

__version__ = "0.1.0"

ENV_ID = "fwcli/FixedWingAvoid-v0"


def _register_env() -> None:
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="fwcli.env:FixedWingAvoidEnv")


_register_env()
