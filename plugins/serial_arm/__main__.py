"""`python -m uvs_plugins.serial_arm`: the arm emulator, same as `uvs arm-emulator`."""

import sys

from .cli import main

sys.exit(main())
