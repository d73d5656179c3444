"""``python -m twodof`` runs the command line (same as the ``twodof`` script)."""

import sys

from twodof.cli import main

sys.exit(main())
