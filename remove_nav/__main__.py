"""``python -m remove_nav``: the ``remove-nav`` command, where its entry point is not on PATH."""

import sys

from remove_nav.commands.cli import main

sys.exit(main())
