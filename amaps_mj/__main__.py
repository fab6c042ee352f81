"""``python -m amaps_mj``: the ``amaps-mj`` command line."""

import sys

try:
    from amaps_mj.cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line itself loads
    print("amaps-mj: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
