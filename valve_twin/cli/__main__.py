"""`python -m valve_twin.cli` = `valve-twin`."""

import sys

from valve_twin.cli import main

sys.exit(main())
