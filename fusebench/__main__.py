"""``python -m fusebench`` runs the command-line interface."""

import sys

from .cli import main

if __name__ == "__main__":  # not when a doctest collector imports the module
    sys.exit(main())
