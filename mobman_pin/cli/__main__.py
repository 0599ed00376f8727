"""``python -m mobman_pin.cli``: the ``mobman`` command."""

import sys

from mobman_pin.cli import main

sys.exit(main())
