"""``python -m toon_core`` runs the ``toon-core`` command."""

import sys

from .batch.cli import main

sys.exit(main())
