"""The ``tlsph`` command: argument parsing and what each sub-command prints (:mod:`tlsph.cli.main`)."""
