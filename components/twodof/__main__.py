"""``python -m twodof`` runs the command line (same as the ``twodof`` script)."""

import sys

from twodof.app.cli import main

if __name__ == "__main__":  # sweep workers are spawned: they import this module too
    sys.exit(main())
