"""The `cpt` command line.

Each subcommand is one module in this package that defines ``COMMAND`` (its name),
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. ``main`` discovers
them, so adding a subcommand never touches a shared file.
"""
