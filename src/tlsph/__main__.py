"""``python -m tlsph``: the ``tlsph`` command (:mod:`tlsph.cli`), for an environment whose scripts are not on PATH."""

import sys

from tlsph.cli import main

if __name__ == "__main__":
    sys.exit(main())
