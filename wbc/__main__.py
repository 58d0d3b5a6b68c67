"""``python -m wbc``: the ``wbc`` command (:func:`wbc.cli.main`)."""

import sys

from wbc.cli import main

sys.exit(main())
