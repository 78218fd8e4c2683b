"""``python -m rinscov.cli``: the ``rinscov`` command."""
import sys

from .main import main

sys.exit(main())
