"""``python -m ftarm``: the command line."""

import sys

from ftarm.cli import main

sys.exit(main())
