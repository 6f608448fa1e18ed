"""``python -m cadpath`` runs the command line, ``studio`` included (as the ``cadpath`` script)."""

import importlib
import sys

# the studio is the UI layer above the library: imported by name here, at the entry point only
sys.exit(importlib.import_module("cadpath.studio.cli").main())
