"""``python -m orchestrate.cli``: the ``wmr-cosim`` command."""

import sys

from orchestrate.cli import main

sys.exit(main())
