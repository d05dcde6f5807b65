"""Subcommands of the ``dessim`` command line, one module per group."""
