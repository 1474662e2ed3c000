"""``python -m cablekit`` runs the command line."""

from cablekit.cli import main

raise SystemExit(main())
