import os
import shutil
import subprocess
import sys
import tempfile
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
_SESSION: dict[str, float] = {}  # the controller's clock: when the session began, how long the warm-up took


def _rewrite_stale(paths) -> bool:
    """Whether a test module under ``paths`` lacks pytest's cached rewrite (its ``__pycache__/*-pytest-*.pyc``,
    written with its source's hash; pytest reads it even where it does not write bytecode)."""
    import importlib.util

    tag = f"{sys.implementation.cache_tag}-pytest-{pytest.__version__}.pyc"
    for root in paths:
        root = Path(root)
        files = [root] if root.is_file() else [*root.rglob("test_*.py"), *root.rglob("conftest.py")]
        for f in files:
            pyc = f.parent / "__pycache__" / f"{f.stem}.{tag}"
            try:
                with pyc.open("rb") as fp:
                    head = fp.read(16)
                if head[8:16] != importlib.util.source_hash(f.read_bytes())[:8]:
                    return True
            except OSError:
                return True
    return False


def _args_paths(config) -> list[str]:
    """The files and folders this session collects (its arguments without a ``::`` test id)."""
    return [a.split("::")[0] for a in config.args if Path(a.split("::")[0]).exists()]


def pytest_configure(config):
    """Under pytest-xdist, in the controller before its workers start: compile the kernels once, SPH and FE in two
    processes at once (tests/warm_kernels.py), so that the workers load them from numba's cache instead of each
    compiling them (on a fresh clone the two workers compiled the 3D SPH step at the same time). Nothing to do with
    a warm cache but loading it (a few seconds); TLSPH_TEST_WARM=0 skips it. A failure is reported and left to the
    tests to show.

    When the shorter group is done and a test module lacks pytest's rewrite of its asserts, a third process
    (``pytest --collect-only``, allowed to write bytecode) writes the rewrites on the core that group left idle, until
    the longer group ends: with PYTHONDONTWRITEBYTECODE set (as on this machine) each worker otherwise rewrote every
    module it collects, about 8 s of its collection's 12 s."""
    if os.environ.get("PYTEST_XDIST_WORKER") or os.environ.get("TLSPH_TEST_WARM") == "0":
        return
    if not getattr(config.option, "numprocesses", None) or config.option.collectonly:
        return
    t0 = _SESSION["start"] = time.perf_counter()
    env = {**os.environ, "OMP_WAIT_POLICY": "PASSIVE"}
    script = str(Path(__file__).with_name("warm_kernels.py"))
    logs = {g: (tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")) for g in WARM_GROUPS}  # no pipe to fill
    procs = {g: subprocess.Popen([sys.executable, script, g], stdout=logs[g][0], stderr=logs[g][1], text=True,
                                 env=env) for g in WARM_GROUPS}
    paths = _args_paths(config)
    rewrite = None
    said = {}
    while len(said) < len(procs):
        for g, proc in procs.items():
            if g not in said and proc.poll() is not None:
                out, err = (f.seek(0) or f.read() for f in logs[g])
                said[g] = out.strip() if proc.returncode == 0 else f"{g}: FAILED ({' '.join(err.split()[-30:])})"
        if said and rewrite is None and paths:
            rewrite = False
            if _rewrite_stale(paths):
                renv = {k: v for k, v in env.items() if k != "PYTHONDONTWRITEBYTECODE"}
                renv["TLSPH_TEST_WARM"] = "0"
                rewrite = subprocess.Popen([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p",
                                            "no:cacheprovider", *paths], cwd=config.invocation_params.dir,
                                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=renv)
        time.sleep(0.05)
    if rewrite:  # stopped with the warm-up, not waited for: what it has not rewritten yet the workers rewrite
        done = rewrite.poll() is not None
        if not done:
            rewrite.terminate()
        rewrite.wait()
    lines = [said[g] for g in WARM_GROUPS] + ([f"test modules' asserts rewritten{'' if done else ' in part'}"]
                                              if rewrite else [])
    _SESSION["warm"] = time.perf_counter() - t0
    print(f"tests/warm_kernels.py: numba kernels ready in {_SESSION['warm']:.1f} s ({'; '.join(lines)})",
          file=sys.stderr)


def pytest_terminal_summary(terminalreporter):
    """The whole session's time beside pytest's own, which starts after pytest_configure: without the warm-up."""
    if "warm" in _SESSION:
        whole = time.perf_counter() - _SESSION["start"]
        terminalreporter.write_line(f"tests/conftest.py: the whole session took {whole:.1f} s: the warm-up "
                                    f"{_SESSION['warm']:.1f} s (before pytest's own timer starts), then the tests")
