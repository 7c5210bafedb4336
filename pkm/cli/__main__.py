"""``python -m pkm.cli``."""

import sys

from pkm.cli.main import main

sys.exit(main())
