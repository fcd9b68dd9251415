"""``python -m upspu_pin``: the command-line interface."""

import sys

from upspu_pin.cli import main

sys.exit(main())
