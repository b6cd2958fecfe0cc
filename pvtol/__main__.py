"""``python -m pvtol``: the command line, as ``pvtol``."""

import sys

from .cli.script import main

sys.exit(main())
