"""`python -m server.cli` is the same as `exo`."""

import sys

from server.cli.main import main

sys.exit(main())
