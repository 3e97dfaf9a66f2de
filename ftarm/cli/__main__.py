"""``python -m ftarm.cli``: the command line (as ``python -m ftarm``)."""

import sys

from ftarm.cli import main

sys.exit(main())
