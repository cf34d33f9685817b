"""Errors a user can cause. The CLI turns them into one line on stderr and exit code 2."""

import importlib


class UserError(ValueError):
    """Bad input from the user: a path, a file's contents, an option's value."""


class SimError(RuntimeError):
    """The simulation left its valid envelope (NaN, divergence): the episode ends, the run goes on."""


def require(extra: str, *modules: str) -> tuple:
    """The optional dependencies ``modules`` of the extra ``extra``, imported; a UserError that
    says how to install the extra when one is missing."""
    try:
        return tuple(importlib.import_module(m) for m in modules)
    except ImportError:
        raise UserError(f'this needs the {extra} extra: pip install -e ".[{extra}]"') from None
