"""``python -m ecodrive`` runs the command line."""

import sys

from ecodrive.cli import main

sys.exit(main())
