"""``python -m flexchain`` runs the command line."""

import sys

from flexchain.cli.main import main

sys.exit(main())
