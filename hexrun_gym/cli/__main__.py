"""``python -m hexrun_gym.cli``: the ``hexrun`` command."""

import sys

from hexrun_gym.cli import main

sys.exit(main())
