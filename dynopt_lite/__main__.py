"""``python -m dynopt_lite``: the command line (see :mod:`dynopt_lite.cli`)."""

import sys

from .cli import main

sys.exit(main())
