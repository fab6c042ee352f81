"""``python -m amaps_mj``: the ``amaps-mj`` command line."""

import sys

from amaps_mj.cli import main

sys.exit(main())
