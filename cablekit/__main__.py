"""``python -m cablekit`` runs the command line."""

from cablekit.cli import console

if __name__ == "__main__":  # not when a tool imports the module (documentation builders)
    raise SystemExit(console())
