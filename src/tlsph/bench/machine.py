"""Machine facts for ``tlsph bench``: what the CPU is and what numba compiles for, how busy the machine is, this
process's memory, and the two rates the hardware floor is measured against (copy bandwidth and the dense
matrix-product rate).

Nothing here imports the solver: :func:`machine_info` runs in the parent, :func:`measure_hardware` in a child
process of its own (:mod:`tlsph.bench.child`) so that its thread count is its own.
"""

from __future__ import annotations

import importlib.metadata as md
import math
import os
import platform
import subprocess
import time
from typing import Any

import numba
import numpy as np

from tlsph import __version__
from tlsph.io.provenance import git_commit

SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512_fp16", "amx_tile")


def _cpuinfo() -> dict[str, str]:
    cpu: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if ":" in line:
                    k, v = (s.strip() for s in line.split(":", 1))
                    cpu.setdefault(k, v)
    except OSError:
        pass
    return cpu


def _lscpu() -> dict[str, str]:
    out: dict[str, str] = {}
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=5).stdout
    except (OSError, subprocess.SubprocessError):
        return out
    for line in text.splitlines():
        k, _, v = line.partition(":")
        k, v = k.strip(), v.strip()
        if k in ("Core(s) per socket", "Socket(s)", "Thread(s) per core", "L2 cache", "L3 cache",
                 "Hypervisor vendor", "Model"):
            out["lscpu_" + k.lower().replace("(s)", "s").replace(" ", "_")] = v
    return out


def numba_target() -> dict[str, Any]:
    """The CPU numba (LLVM) compiles tlsph's kernels for: its name and the SIMD features it uses (LLVM's host CPU
    unless ``NUMBA_CPU_NAME`` says otherwise)."""
    try:
        import llvmlite.binding as ll

        name = numba.config.CPU_NAME or ll.get_host_cpu_name()
        feats = ll.get_host_cpu_features()
        simd = [f for f in ("sse4.2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl", "avx512fp16")
                if feats.get(f)]
    except Exception:  # noqa: BLE001  (informative only)
        return {}
    return {"numba_cpu": str(name), "numba_simd": simd}


def machine_info() -> dict[str, Any]:
    """CPU model, cores, SIMD flags, frequency, memory, OS, library versions and numba's target CPU."""
    info: dict[str, Any] = {"platform": platform.platform(), "python": platform.python_version(),
                            "logical_cpus": os.cpu_count()}
    cpu = _cpuinfo()
    info["cpu_model"] = cpu.get("model name") or platform.processor() or "unknown"
    flags = set(cpu.get("flags", "").split())
    info["simd"] = [f for f in SIMD_FLAGS if f in flags]
    try:
        info["cpu_mhz"] = float(cpu.get("cpu MHz", "nan"))
    except ValueError:
        info["cpu_mhz"] = None
    info.update(_lscpu())
    try:
        cores = int(info.get("lscpu_cores_per_socket", 0)) * int(info.get("lscpu_sockets", 1))
    except ValueError:
        cores = 0
    info["cores"] = cores or os.cpu_count()
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    info["memory_gib"] = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    # nominal double-precision peak: cores x clock x flops/cycle (2 FMA units of 8 doubles with AVX-512,
    # of 4 with AVX2; an assumption: the CPU does not say how many FMA units it has)
    per_cycle = 32 if "avx512f" in flags else 16 if ("avx2" in flags and "fma" in flags) else 4
    if info.get("cpu_mhz"):
        info["nominal_gflops_per_core"] = round(info["cpu_mhz"] / 1000 * per_cycle, 1)
        info["nominal_flops_per_cycle"] = per_cycle
    try:
        info["versions"] = {"tlsph": __version__, **{p: md.version(p) for p in ("numpy", "scipy", "numba")}}
    except Exception:  # noqa: BLE001  (an uninstalled package: versions are informative only)
        info["versions"] = {}
    try:
        info["commit"] = git_commit()
    except Exception:  # noqa: BLE001
        info["commit"] = None
    info.update(numba_target())
    return info


def loadavg() -> list[float] | None:
    try:
        with open("/proc/loadavg") as f:
            return [float(x) for x in f.read().split()[:3]]
    except (OSError, ValueError):
        return None


# -- how busy the machine is -------------------------------------------------------------------------------------


def cpu_busy() -> tuple[float, float, float]:
    """(wall clock, CPU seconds of the whole machine busy, CPU seconds of this process), for :func:`others`."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    busy = float("nan")
    try:
        with open("/proc/stat") as f:
            v = [float(x) for x in f.readline().split()[1:]]
        # user nice system idle iowait irq softirq steal ...: everything but idle and iowait (steal included:
        # the hypervisor gave the time to another machine)
        busy = (sum(v[:8]) - v[3] - v[4]) / tick
    except (OSError, ValueError, IndexError):
        pass
    t = os.times()
    return time.perf_counter(), busy, t.user + t.system


def others(start: tuple[float, float, float], end: tuple[float, float, float]) -> float | None:
    """Average number of cores other processes (or the hypervisor) kept busy between two :func:`cpu_busy`."""
    wall = end[0] - start[0]
    other = (end[1] - start[1]) - (end[2] - start[2])
    if not (wall > 0 and math.isfinite(other)):
        return None
    return max(other, 0.0) / wall


# -- this process's memory ---------------------------------------------------------------------------------------


def status_kb(key: str) -> float | None:
    """A field of /proc/self/status in kB (VmRSS, VmHWM)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


def reset_hwm() -> bool:
    """Reset the peak resident set (VmHWM) to the current one (Linux: write 5 to clear_refs)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


# -- the rates of the hardware floor -----------------------------------------------------------------------------


def measure_hardware(job: dict) -> dict:
    """Copy bandwidth (numba parallel copy, read + write counted), read bandwidth (a parallel sum) and the rate of a
    dense matrix product (numpy's BLAS dgemm), best of a few, at ``job["threads"]`` threads (a child job)."""
    threads = int(job["threads"])
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))

    @numba.njit(parallel=True, cache=False)
    def copy(a, b):
        for i in numba.prange(a.shape[0]):
            b[i] = a[i]

    @numba.njit(parallel=True, cache=False, fastmath=True)
    def total(a):
        s = 0.0
        for i in numba.prange(a.shape[0]):
            s += a[i]
        return s

    n = int(job.get("mbytes", 400)) * 2**20 // 8
    a = np.ones(n)
    b = np.zeros(n)
    copy(a[:8], b[:8])
    total(a[:8])
    tc, tr = [], []
    busy0 = cpu_busy()
    for _ in range(int(job.get("repeats", 5))):
        t0 = time.perf_counter()
        copy(a, b)
        t1 = time.perf_counter()
        total(a)
        t2 = time.perf_counter()
        tc.append(t1 - t0)
        tr.append(t2 - t1)
    del a, b
    m = int(job.get("gemm_n", 2048))
    A = np.random.default_rng(0).standard_normal((m, m))
    B = np.random.default_rng(1).standard_normal((m, m))
    A @ B
    tg = []
    for _ in range(3):
        t0 = time.perf_counter()
        A @ B
        tg.append(time.perf_counter() - t0)
    nbytes = n * 8
    return {"threads": threads, "array_mb": nbytes / 2**20, "others_cores": others(busy0, cpu_busy()),
            "copy_gb_s": 2 * nbytes / min(tc) / 1e9,  # read + write (STREAM's convention)
            "read_gb_s": nbytes / min(tr) / 1e9,
            "dgemm_gflops": 2 * m**3 / min(tg) / 1e9, "dgemm_n": m}
