"""``python -m laelaps``: the same as the ``laelaps`` console script."""

import sys

from laelaps.cli import main

sys.exit(main())
