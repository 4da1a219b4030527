"""``python -m dockfit``: the command line."""

import sys

from dockfit.cli import main

sys.exit(main())
