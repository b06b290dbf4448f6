"""``python -m conedea``: the same as the ``conedea`` command."""

import sys

from conedea.cli import main

sys.exit(main())
