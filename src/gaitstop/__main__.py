"""``python -m gaitstop``: the command line, as the ``gaitstop`` script."""

import sys

from gaitstop.cli import main

sys.exit(main())
