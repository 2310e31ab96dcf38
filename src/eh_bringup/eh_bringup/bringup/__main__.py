"""``python -m eh_bringup.bringup``: the same as ``eh-bringup``."""

import sys

from eh_bringup.bringup.cli import main

sys.exit(main())
