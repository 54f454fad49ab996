"""``python -m kite_exudyn`` runs the command line (same as the ``kite-exudyn`` script)."""

import sys

from kite_exudyn.commands import main

sys.exit(main())
