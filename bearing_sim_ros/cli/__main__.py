"""``python -m bearing_sim_ros.cli``: the same as the ``bearing-sim`` console script."""

import sys

from . import script

sys.exit(script())
