"""Methods: everything that flies. One protocol, so one runner evaluates them all."""
