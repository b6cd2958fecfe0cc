"""``python -m pvtol``: the command line, as ``pvtol``."""

import sys

from .cli.main import main

sys.exit(main())
