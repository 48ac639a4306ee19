"""``python -m tlsph.bench --child JOB``: one job of the suite in a fresh process (the command is `tlsph bench`)."""

import sys

from tlsph.bench.child import entry

if len(sys.argv) > 2 and sys.argv[1] == "--child":
    sys.exit(entry(sys.argv[2:]))
sys.exit("usage: python -m tlsph.bench --child JOB (the benchmark command is `tlsph bench`)")
