"""``python -m amaps_mj``: the ``amaps-mj`` command line."""

import sys

try:
    from amaps_mj.cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line itself loads
    from amaps_mj.interrupts import forget_unhandled_interrupt

    print("amaps-mj: interrupted", file=sys.stderr)
    forget_unhandled_interrupt()
    sys.exit(130)

sys.exit(main())
