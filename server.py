"""Start the teaching studio: ``python server.py`` (see ``--help``)."""

import sys

from app.cli.serve import main

if __name__ == "__main__":
    sys.exit(main())
