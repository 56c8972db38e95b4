"""Subcommands of the ``kinegraph`` CLI (see ``kinegraph.cli``)."""


class CLIError(Exception):
    """A user error: printed as ``kinegraph: error: ...`` with exit status 2."""
