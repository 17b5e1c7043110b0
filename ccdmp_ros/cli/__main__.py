"""``python -m ccdmp_ros.cli``: the ``ccdmp`` command line."""
import sys

from ccdmp_ros.cli import main

sys.exit(main())
