"""``python -m kite_exudyn`` runs the command line (same as the ``kite-exudyn`` script)."""

import sys

from .commands import main

sys.exit(main())
