"""``python -m agents.benchmark``: see :mod:`agents.benchmark.run`."""

import sys

from agents.benchmark.run import main

sys.exit(main())
