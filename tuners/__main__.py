"""``python -m tuners``: the same as the ``uuv-tune`` command."""

import sys

from tuners.cli import main

sys.exit(main())
