"""Errors a user can cause. The CLI turns them into one line on stderr and exit code 2."""


class UserError(ValueError):
    """Bad input from the user: a path, a file's contents, an option's value."""


class SimError(RuntimeError):
    """The simulation left its valid envelope (NaN, divergence): the episode ends, the run goes on."""
