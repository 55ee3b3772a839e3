"""``python -m uuv_envs``: the same as the ``uuv-envs`` command."""

import sys

from uuv_envs.cli import main

sys.exit(main())
