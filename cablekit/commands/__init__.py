"""Subcommands of the ``cablekit`` command line, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets
``run`` (a function of the parsed arguments returning an exit code) as the
parser's default. :data:`COMMANDS` lists the modules in ``--help`` order.
"""

COMMANDS = (
    "cablekit.commands.info",
    "cablekit.commands.reproduce",
    "cablekit.commands.view",
    "cablekit.commands.plan",
    "cablekit.commands.hw",
)
