"""``python -m fireflyp.cli``."""

import sys

from . import main

sys.exit(main())
