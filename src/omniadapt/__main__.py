"""``python -m omniadapt`` is the ``omniadapt`` command."""

from .cli.main import run

run()
