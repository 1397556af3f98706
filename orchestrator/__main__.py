"""``python -m orchestrator`` is the ``vereniki-cosim`` command line."""

import sys

from .cli import main

sys.exit(main())
