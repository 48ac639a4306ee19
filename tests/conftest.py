import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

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


WARM_GROUPS = ("sph", "fe")


def pytest_configure(config):
    """Under pytest-xdist, in the controller before its workers start: compile the kernels once, SPH and FE in two
    processes at once (tests/warm_kernels.py), so that the workers load them from numba's cache instead of each
    compiling them (on a fresh clone the two workers compiled the 3D SPH step at the same time). Nothing to do with
    a warm cache but loading it (a few seconds); TLSPH_TEST_WARM=0 skips it. A failure is reported and left to the
    tests to show."""
    if os.environ.get("PYTEST_XDIST_WORKER") or os.environ.get("TLSPH_TEST_WARM") == "0":
        return
    if not getattr(config.option, "numprocesses", None) or config.option.collectonly:
        return
    t0 = time.perf_counter()
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE"}
    script = str(Path(__file__).with_name("warm_kernels.py"))
    procs = [subprocess.Popen([sys.executable, script, g], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env) for g in WARM_GROUPS]
    said = []
    for g, proc in zip(WARM_GROUPS, procs):
        out, err = proc.communicate()
        said.append(out.strip() if proc.returncode == 0 else f"{g}: FAILED ({' '.join(err.split()[-30:])})")
    print(f"tests/warm_kernels.py: numba kernels ready in {time.perf_counter() - t0:.1f} s ({'; '.join(said)})",
          file=sys.stderr)
