"""``python -m cadpath`` runs the command line."""

import sys

from cadpath.cli import main

sys.exit(main())
