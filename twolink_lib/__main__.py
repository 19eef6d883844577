"""``python -m twolink_lib``: see :mod:`twolink_lib.cli`."""

import sys

from .cli import main

sys.exit(main())
