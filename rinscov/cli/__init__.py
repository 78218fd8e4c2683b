"""The ``rinscov`` command line: argument parsing (:mod:`.main`) and the
text the commands print; the work is done by the layers below."""
from .main import EXIT_BAD_INPUT, EXIT_FAIL, EXIT_OK, build_parser, main

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAIL", "EXIT_OK", "build_parser", "main"]
