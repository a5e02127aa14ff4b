"""``python -m grammps``: the same as the ``grammps`` command."""

import sys

from grammps.cli import main

sys.exit(main())
