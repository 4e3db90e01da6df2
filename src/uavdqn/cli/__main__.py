"""``python -m uavdqn.cli``: the ``uavdqn`` command."""

import sys

from uavdqn.cli import main

sys.exit(main())
