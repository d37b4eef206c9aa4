"""``python -m agentsim.cli``: the ``agentsim`` command."""

import sys

from agentsim.cli import main

sys.exit(main())
