"""The command line in a child process of its own, without paying its imports at every call.

Tests that check what a user sees (the exit status, stderr, no traceback) run ``python -m tlsph.cli.main ARGS`` in a
child. Each such child spent 0.5-1.8 s before its command began: Python's and numba's imports (0.65 s) and numba's
set-up of its CPU target (0.75 s, scipy's BLAS included), about 160 of the fast suite's 390 CPU-seconds. Here one
*zygote* process per test process and environment does those imports once, and forks a child for each call: the
child is a separate process as before (its own exit status, stdout and stderr, working folder, environment and
process group; a crash, a hang or ``os._exit`` touches only it), which runs the module as ``python -m`` does
(:func:`runpy.run_module` as ``__main__``, with ``sys.argv`` set). It differs from a fresh interpreter only in the
modules already imported, so a test of what a command imports or of how long it takes to start
(tests/test_cli_errors.py) passes ``fresh=True`` for a real one. The zygote has run no parallel kernel (no worker
threads exist to be lost in the fork); numba's settings come from the environment at its start, so each distinct
environment gets its own zygote.

Call :func:`run` as :func:`subprocess.run` with ``capture_output=True, text=True``: a
:class:`subprocess.CompletedProcess`, or :class:`subprocess.TimeoutExpired` after killing the child's process
group."""

from __future__ import annotations

import atexit
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

_ZYGOTE = r'''
import json, os, runpy, sys, traceback
import numba
import tlsph.cli.main, tlsph.driver.runner  # what every command imports, and what running one does


@numba.njit(cache=False)
def _one(x):
    return x + 1


_one(1)  # numba's CPU target set up; no parallel kernel runs here, so no thread is lost in the fork
requests = os.fdopen(0, "r")
answers = os.fdopen(int(sys.argv[1]), "w")
answers.write("ready\n")
answers.flush()
for line in requests:
    req = json.loads(line)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 70
        try:
            os.setpgid(0, 0)
            answers.close()
            os.chdir(req["cwd"])
            os.environ.clear()
            os.environ.update(req["env"])
            null = os.open(os.devnull, os.O_RDONLY)
            os.dup2(null, 0)
            for fd, path in ((1, req["out"]), (2, req["err"])):
                os.dup2(os.open(path, os.O_WRONLY | os.O_TRUNC), fd)
            sys.stdin = open(os.devnull)
            sys.argv = [req["module"], *req["args"]]
            sys.modules.pop(req["module"], None)  # run afresh as __main__, as `python -m` would (runpy warns else)
            code = 0
            try:
                runpy.run_module(req["module"], run_name="__main__", alter_sys=True)
            except SystemExit as e:  # as the interpreter maps it
                if e.code is None:
                    code = 0
                elif isinstance(e.code, int):
                    code = e.code & 0xFF
                else:
                    print(e.code, file=sys.stderr)
                    code = 1
            except BaseException:
                traceback.print_exc()
                code = 1
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    answers.write(json.dumps({"pid": pid}) + "\n")
    answers.flush()
    _, status = os.waitpid(pid, 0)
    answers.write(json.dumps({"status": os.waitstatus_to_exitcode(status)}) + "\n")
    answers.flush()
'''


class _Zygote:
    def __init__(self, env: dict):
        r, w = os.pipe()
        self.proc = subprocess.Popen([sys.executable, "-c", _ZYGOTE, str(w)], stdin=subprocess.PIPE, env=env,
                                     pass_fds=(w,), text=True, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        os.close(w)
        self.answers = r
        self.buf = b""
        self.lock = threading.Lock()
        if self._line(120) != "ready":
            raise RuntimeError("the CLI zygote did not start")

    def _line(self, timeout: float | None) -> str | None:
        """The next line of the zygote's answers, or None after ``timeout`` seconds (None: wait for ever)."""
        while b"\n" not in self.buf:
            ready, _, _ = select.select([self.answers], [], [], timeout)
            if not ready:
                return None
            chunk = os.read(self.answers, 65536)
            if not chunk:
                raise RuntimeError("the CLI zygote ended")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return line.decode()

    def run(self, module: str, args: list[str], cwd, env: dict, timeout: float | None):
        with tempfile.TemporaryDirectory(prefix="tlsph-cli-") as tmp:
            out, err = Path(tmp, "out"), Path(tmp, "err")
            out.touch()
            err.touch()
            req = {"module": module, "args": args, "cwd": str(cwd or os.getcwd()), "env": env, "out": str(out),
                   "err": str(err)}
            self.proc.stdin.write(json.dumps(req) + "\n")
            self.proc.stdin.flush()
            pid = json.loads(self._line(60))["pid"]
            line = self._line(timeout)
            if line is None:
                try:
                    os.killpg(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self._line(60)
                raise subprocess.TimeoutExpired([sys.executable, "-m", module, *args], timeout,
                                                out.read_text(errors="replace"), err.read_text(errors="replace"))
            code = json.loads(line)["status"]
            return subprocess.CompletedProcess([sys.executable, "-m", module, *args], code,
                                               out.read_text(errors="replace"), err.read_text(errors="replace"))

    def close(self):
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
        except Exception:  # noqa: BLE001 - at exit, whatever state it is in
            self.proc.kill()
        os.close(self.answers)


_zygotes: dict[tuple, _Zygote] = {}
_create = threading.Lock()


def _close_all():
    for z in _zygotes.values():
        z.close()


atexit.register(_close_all)


def run(args, *, module: str = "tlsph.cli.main", cwd=None, env: dict | None = None, timeout: float | None = None,
        fresh: bool = False) -> subprocess.CompletedProcess:
    """``python -m MODULE ARGS`` in a child process (forked from a zygote unless ``fresh``): its exit status, stdout
    and stderr as text. A call while another is in progress in this process (a test running two at once) gets a
    fresh interpreter, as does ``fresh=True``."""
    args = [str(a) for a in args]
    env = dict(os.environ if env is None else env)
    if not fresh:
        key = tuple(sorted(env.items()))
        with _create:
            z = _zygotes.get(key)
            if z is None:
                z = _zygotes[key] = _Zygote(env)
        if z.lock.acquire(blocking=False):
            try:
                return z.run(module, args, cwd, env, timeout)
            finally:
                z.lock.release()
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=timeout)
