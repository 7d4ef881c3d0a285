"""``python -m toon_core`` runs the ``toon-core`` command."""

import sys

from .cli import main

sys.exit(main())
