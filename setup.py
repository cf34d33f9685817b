"""Only what pyproject.toml cannot say: scenes/ and missions/ install as fwcli.scenes and
fwcli.missions (package data found through importlib.resources), from the top of the checkout."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["fwcli*"]), "fwcli.scenes", "fwcli.missions"],
    package_dir={"fwcli.scenes": "scenes", "fwcli.missions": "missions"},
)
