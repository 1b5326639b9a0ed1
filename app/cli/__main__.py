"""``python -m rabbit_pin.app.cli`` runs ``rabbit-pin``."""

import sys

from . import main

sys.exit(main())
