"""``python -m ivs_drake``: the same command line as ``ivs-drake``."""

import sys

from .cli import main

sys.exit(main())
