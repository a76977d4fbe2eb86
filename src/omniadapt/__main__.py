"""``python -m omniadapt`` is the ``omniadapt`` command."""

import sys

from .cli.main import main

sys.exit(main())
