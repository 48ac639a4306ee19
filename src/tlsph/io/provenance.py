"""Where a result comes from: the commit of the source tree and the versions of tlsph, numpy and numba (the
summary's ``commit``, ``tlsph_version``, ``numpy_version``, ``numba_version``; a checkpoint's and a report's)."""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

import numba
import numpy as np

from tlsph import __version__


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """Commit of the source tree the package was imported from, if it is a git checkout (asked once per process:
    the code that runs is the code imported at its start)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if out.returncode == 0:
            commit = out.stdout.strip()
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            return commit + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return None


def versions() -> dict[str, str]:
    return {"tlsph_version": __version__, "numpy_version": np.__version__, "numba_version": numba.__version__}
