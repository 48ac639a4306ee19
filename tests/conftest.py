import os

import pytest

# Tests run with at most 2 numba threads (the CI machine has 2 cores).
os.environ.setdefault("NUMBA_NUM_THREADS", "2")


@pytest.fixture
def tmp_out(tmp_path):
    return tmp_path / "out"
# numpy's BLAS threads fight numba's workers for the two cores (see tlsph/cli.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
