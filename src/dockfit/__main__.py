"""``python -m dockfit``: the command line."""

import sys

from dockfit._console import main

sys.exit(main())
