import os
import shutil
import subprocess

import pytest

# Tests run with at most 2 numba threads (the CI machine has 2 cores).
os.environ.setdefault("NUMBA_NUM_THREADS", "2")


@pytest.fixture
def tmp_out(tmp_path):
    return tmp_path / "out"
# numpy's BLAS threads fight numba's workers for the two cores (see tlsph/cli/main.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
# Under pytest-xdist (`make test` runs two workers) each worker's OpenMP threads would spin while they wait for work,
# taking the cores the other worker needs (the nonlocal FE tests ran 4-7x slower); a passive wait costs a parallel
# launch a few microseconds more and changes no result (the kernels give the same bits on any thread count).
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


@pytest.fixture
def small_disk(tmp_path):
    """A 200 KiB tmpfs, mounted for the test and always unmounted; skipped where it cannot be mounted."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    if shutil.which("mount") is None or shutil.which("umount") is None:
        pytest.skip("no mount command")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mnt)], capture_output=True, check=False,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs (needs root): {' '.join(r.stderr.split())}")
    try:
        yield mnt
    finally:
        if subprocess.run(["umount", str(mnt)], capture_output=True, check=False).returncode != 0:
            subprocess.run(["umount", "-l", str(mnt)], capture_output=True, check=False)
