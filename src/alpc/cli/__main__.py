"""``python -m alpc.cli`` runs the command line, as the ``alpc`` script does."""
import sys

from alpc.cli import main

sys.exit(main())
