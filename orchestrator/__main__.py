"""``python -m orchestrator`` is the ``vereniki-cosim`` command line."""

from .cli import entry

entry()
