"""``python -m tlsph``: the ``tlsph`` command (:mod:`tlsph.cli.main`), where the scripts are not on PATH."""

import sys

from tlsph.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
