"""``python -m squeal_ros`` runs the ``squeal-ros`` command line."""

import sys

from .cli import main

sys.exit(main())
