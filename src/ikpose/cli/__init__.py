"""The ``ikpose`` command line: :mod:`ikpose.cli.main` is the entry point, and each
sub-command is a module here providing ``add_arguments(parser)`` and ``run(args) -> int``."""
