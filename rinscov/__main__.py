"""``python -m rinscov``: the ``rinscov`` command (as ``python -m rinscov.cli``)."""
import sys

from .cli.main import main

sys.exit(main())
