"""``python -m ecodrive`` runs the command line."""

import sys

from ecodrive.cli import main

if __name__ == "__main__":  # guarded: worker processes started with "spawn" re-import this module
    sys.exit(main())
