"""The one study driver: run a list of runs here or on a Dask cluster, reuse what is complete, return a manifest.

>>> from tlsph.driver.study import RunSpec, run_specs
>>> specs = [RunSpec("sph-1d-201", {"solver.h": h}, f"runs/h{h:g}", params={"solver.h": h}) for h in (2, 3, 4)]
>>> m = run_specs(specs, workers=2)            # a LocalCluster of 2 worker processes
>>> [e.status for e in m], m[0].load().summary["width_half"]

Every study (a sweep file, and the studies of the paper that call it) goes through :func:`run_specs`:

* **keys**: each run is keyed by its folder and its config (hash, tlsph version, output settings): identical
  specs into one folder run once (every spec still gets its own manifest entry, in the order given); two
  different configs into one folder are refused before anything runs;
* **reuse**: a folder that holds a complete, checksum-verified result of the same config and tlsph version
  (:func:`tlsph.driver.runner.reuse_problem`) is not submitted at all (no cluster starts when nothing is missing); every
  other run goes through :func:`tlsph.driver.runner.run_cached`, which checks again where it runs;
* **invalid specs**: every config is validated here first. ``invalid="raise"`` (the default, what ``tlsph sweep``
  uses) raises :class:`~tlsph.errors.InputErrors` naming each bad key before anything runs; ``invalid="record"``
  records those runs with status ``invalid`` and the message, and runs the others;
* **serial**: ``serial=True``, or ``workers=1`` without a scheduler, runs in this process one run after another,
  with no Dask at all (``distributed`` is not even imported): the path of ``tlsph reproduce --jobs 1``, bit for bit
  what :func:`tlsph.driver.runner.run_cached` gives, with the numba threads of this process (``threads_per_worker=None``:
  the runner's own choice, or ``--threads``);
* **Dask**: without ``scheduler`` a :class:`distributed.LocalCluster` of ``workers`` (default: the cores; never more
  than the runs to do, and a notice above the cores, :func:`local_workers`) worker processes of one Dask thread
  each (started by "spawn", Dask's default: GNU OpenMP is not fork-safe), each run with ``threads_per_worker``
  numba threads (default 1); ``scheduler="tcp://HOST:PORT"`` submits to a running
  scheduler (``distributed.Client(address)``; its workers must see the same file system). Larger runs are
  started first (priority: the pair or element count);
* **failures**: a run that fails (its summary says ``failed``, or the task raised) is recorded with its error and
  the others go on. A worker that dies mid-run (killed, out of memory) is not a failure of the run: the scheduler
  runs the task again on another worker, up to ``distributed.scheduler.allowed-failures`` deaths (set to
  :data:`ALLOWED_FAILURES` for the LocalCluster; a remote scheduler's own setting applies, Dask's default is also
  3); the dead worker's folder lock went with its process, and the new attempt continues the run's last checkpoint
  when it wrote one (every 60 s of wall time by default), else starts the folder afresh. Runs
  already finished are never touched. A run that kills every worker it meets is recorded ``failed`` (KilledWorker);
* **Ctrl-C / SIGTERM**: pending runs are cancelled, the cluster is closed, the manifest (if asked for) is written
  with the unfinished runs ``cancelled`` (a run whose folder then holds its complete result, one that finished while
  the cluster shut down, ``complete``), and :class:`~tlsph.errors.Interrupted` is raised (the CLI exits 130 or
  143 with one line). The LocalCluster's workers ignore SIGINT (:func:`dask_setup`): the driver stops them. Complete
  folders stay, so the same call again continues; a run stopped on a worker continues from its last periodic
  checkpoint (``output.checkpoint_seconds``), in this process from the checkpoint written when it stopped;
* **progress** (stderr): on a terminal a live line (runs done / running / failed / left, ETA, the Dask dashboard
  address when there is one); otherwise one line per finished run and a summary line; ``progress`` may also be a
  callable that receives every :class:`Event` (and no display is drawn).

The manifest (:class:`Manifest`, a list of :class:`Entry`) is returned, and written as JSON when ``manifest`` names
a file; read each result back with ``entry.load()``. Third-party modules (``distributed``, ``rich``) are imported
only where they are used, so importing this module and a serial study stay fast.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import socket
import sys
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

from tlsph import __version__, log
from tlsph.config import Config, load_config
from tlsph.driver.runner import reuse_problem, run_cached, threads, work_size
from tlsph.errors import InputError, InputErrors, Interrupted, StudyError
from tlsph.inputs import read_record
from tlsph.io.atomic import write_errors, write_text_atomic
from tlsph.io.folder import load_result
from tlsph.io.result import Result
from tlsph.problem.build import Problem, build

ALLOWED_FAILURES = 3  # worker deaths a task survives on the LocalCluster (distributed.scheduler.allowed-failures)
SCHEDULER_PROBE_S = 5.0  # seconds a study waits for a --scheduler address to accept a connection, before any folder
STATUSES = ("complete", "failed", "interrupted", "invalid", "cancelled")
MANIFEST_VERSION = 1


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: ``spec`` (a case name, a TOML path or a config dict; or a Config) with ``overrides``
    (``{"solver.h": 2.5}`` or ``["solver.h=2.5"]``), written into ``folder``. ``label`` names it in progress lines
    (default: the folder's name); ``params`` are the varied values it stands for (the catalogue's columns)."""

    spec: Any
    overrides: Any
    folder: str | Path
    label: str | None = None
    params: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.label or Path(self.folder).name


@dataclass
class Entry:
    """One run of a manifest. ``status``: complete, failed, interrupted (Ctrl-C), invalid (its config was
    refused; never run) or cancelled (the study was stopped before it finished). ``reused``: read back, not run.
    ``wall_s``: seconds this study spent on it (about 0 when reused; the run's own time is its summary's wall_s).
    ``attempts``: how many times a worker started it (more than 1 after a worker died under it)."""

    folder: str
    label: str
    spec: Any
    overrides: Any
    params: dict
    config_hash: str | None
    tlsph_version: str
    status: str = "cancelled"
    error: str | None = None
    reused: bool = False
    wall_s: float | None = None
    attempts: int = 0

    @property
    def key(self) -> str:
        """The run's identity: config hash and tlsph version (with the folder, what a study deduplicates on)."""
        return f"{self.config_hash}-{self.tlsph_version}"

    def load(self) -> Result:
        """The run's :class:`~tlsph.io.result.Result`, read from its folder."""
        return load_result(self.folder)

    def as_dict(self) -> dict:
        return asdict(self)


class Manifest(list):
    """The entries of a study, in the order of its specs (one per spec, duplicates included)."""

    def require_results(self, what: str = "the study") -> None:
        """Raise :class:`~tlsph.errors.StudyError` naming every run that left no result to read (killed too
        often, a folder in use, a write that failed...), with its error. A result is result.h5 with its
        summary.json: a folder without summary.json holds no complete result (a write that failed after
        result.h5, a run killed while writing), whatever result.h5 says."""
        lost = [e for e in self if not ((Path(e.folder) / "result.h5").is_file()
                                        and (Path(e.folder) / "summary.json").is_file())]
        if lost:
            raise StudyError(f"{what}: {len(lost)} run(s) left no result: " + "; ".join(
                f"{e.label} ({e.status}: {e.error or 'no error recorded'})" for e in lost[:5])
                + (" ..." if len(lost) > 5 else ""))

    @property
    def complete(self) -> bool:
        """True when every run is complete."""
        return all(e.status == "complete" for e in self)

    @property
    def failed(self) -> list[Entry]:
        """The entries that are not complete."""
        return [e for e in self if e.status != "complete"]

    def counts(self) -> dict[str, int]:
        out = {s: 0 for s in STATUSES}
        for e in self:
            out[e.status] = out.get(e.status, 0) + 1
        out["reused"] = sum(e.reused for e in self)
        return out

    def as_dict(self) -> dict:
        return {"manifest_version": MANIFEST_VERSION, "tlsph_version": __version__,
                "entries": [e.as_dict() for e in self]}

    def write(self, path: str | Path) -> Path:
        """Write the manifest as JSON (atomically); a failed write is a :class:`~tlsph.errors.WriteError` naming
        the file (no temporary left)."""
        p = Path(path)
        with write_errors(p.parent, "cannot create the folder"):
            p.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(p, json.dumps(self.as_dict(), indent=1, default=str) + "\n")
        return p

    @classmethod
    def read(cls, path: str | Path) -> "Manifest":
        data = json.loads(read_record(path))  # (a FIFO in its place: an OSError, not a wait)
        known = set(Entry.__dataclass_fields__)
        return cls(Entry(**{k: v for k, v in e.items() if k in known}) for e in data["entries"])


@dataclass
class Event:
    """What a progress callback receives. ``kind``: ``"start"`` (a worker, or this process, started the run;
    ``pid`` and ``worker`` say where), ``"end"`` (``entry`` is final) or ``"info"`` (``message``, e.g. the
    dashboard address). ``counts``: total, done, running, failed, left; ``eta_s``: None while unknown."""

    kind: str
    index: int | None = None
    label: str | None = None
    entry: Entry | None = None
    pid: int | None = None
    worker: str | None = None
    attempt: int = 0
    message: str | None = None
    counts: dict = field(default_factory=dict)
    eta_s: float | None = None


# -- planning ----------------------------------------------------------------------------------------------------------


def _spec_json(spec: Any) -> Any:
    if isinstance(spec, Config):
        return spec.as_dict()
    if isinstance(spec, Path):
        return str(spec)
    return spec


def _resolve_spec(spec: Any) -> Any:
    """A TOML path made absolute (a worker may run elsewhere); anything else unchanged."""
    if isinstance(spec, (str, Path)):
        s = str(spec)
        if s.endswith(".toml") or Path(s).is_file():
            return str(Path(s).absolute())
    return spec


@dataclass
class _Run:
    """A unique run to do: its config, folder, work size and the spec indices it stands for."""

    cfg: Config
    folder: str
    label: str
    work: int
    indices: list[int]
    attempts: int = 0
    problem: Problem | None = None  # built once here, sent with the config (the run derives nothing again)
    started: float | None = None


def _with_run(e: InputError, labels: list[str]) -> InputError:
    more = f" and {len(labels) - 3} more" if len(labels) > 3 else ""
    which = ", ".join(labels[:3]) + more
    return InputError(e.key, e.value, f"{e.allowed} (run{'s' if len(labels) > 1 else ''} {which})")


def plan_runs(specs: Iterable[RunSpec], invalid: str = "raise") -> tuple[Manifest, list[_Run]]:
    """Validate every spec; the manifest (entries not yet run) and the unique runs to do.

    ``invalid="raise"``: raise :class:`InputErrors` (each message once, naming the runs) when any spec is bad;
    ``"record"``: those entries get status ``invalid``."""
    if invalid not in ("raise", "record"):
        raise InputError("invalid", invalid, "must be 'raise' or 'record'")
    specs = list(specs)
    manifest = Manifest()
    runs: dict[str, _Run] = {}
    errors: dict[str, tuple[InputError, list[str]]] = {}
    for i, s in enumerate(specs):
        if not isinstance(s, RunSpec):
            raise TypeError(f"run_specs takes RunSpec items, got {type(s).__name__}")
        folder = os.path.abspath(os.fspath(s.folder)) if str(s.folder).strip() else ""
        entry = Entry(folder=folder, label=s.name, spec=_spec_json(s.spec), overrides=s.overrides or {},
                      params=dict(s.params), config_hash=None, tlsph_version=__version__)
        manifest.append(entry)
        found: list[InputError] = []
        cfg = None
        if not folder:
            found.append(InputError("folder", str(s.folder), "must name a folder"))
        else:
            try:
                cfg = load_config(_resolve_spec(s.spec), s.overrides or None)
            except InputErrors as e:
                found += e.errors
            except InputError as e:
                found.append(e)
        if cfg is not None and not found:
            entry.config_hash = cfg.hash
            other = runs.get(folder)
            if other is None:
                problem = build(cfg)
                runs[folder] = _Run(cfg, folder, s.name, work_size(cfg, problem.derived), [i], problem=problem)
            elif other.cfg.as_dict() == cfg.as_dict():
                other.indices.append(i)  # the same run into the same folder: run once
            else:
                found.append(InputError("folder", folder, f"is the folder of two different runs ({other.label}: "
                                        f"config {other.cfg.hash}, {s.name}: config {cfg.hash}); give each run "
                                        "its own folder"))
        for e in found:
            entry.status, entry.error = "invalid", str(e)
            msg = str(e)
            errors.setdefault(msg, (e, []))[1].append(s.name)
    if errors and invalid == "raise":
        raise InputErrors([_with_run(e, labels) for e, labels in errors.values()])
    return manifest, list(runs.values())


# -- the task ----------------------------------------------------------------------------------------------------------


def _announce(topic: str | None, index: int) -> None:
    """Tell the client that this worker starts a run (its pid: what a test kills); nothing outside Dask."""
    if topic is None:
        return
    try:
        from distributed import get_worker

        w = get_worker()
        w.log_event(topic, {"index": index, "pid": os.getpid(), "worker": w.address})
    except Exception:  # noqa: BLE001 - progress only: never fail a run over it
        pass


def execute(cfg: Config, folder: str, n_threads: int | None = None, topic: str | None = None,
            index: int = 0, problem: Problem | None = None) -> dict:
    """Run (or reuse) one config into ``folder``, where this is called (this process or a Dask worker); returns
    a small dict (status, error, reused, wall_s, config_hash, pid), never the result itself. A failure of any
    kind is returned as status ``failed`` with its message; Ctrl-C / SIGTERM (:class:`Interrupted`) propagates."""
    _announce(topic, index)
    t0 = time.perf_counter()
    out: dict[str, Any] = {"pid": os.getpid(), "config_hash": cfg.hash}
    try:
        problem = problem if problem is not None else build(cfg)
        with threads(n_threads, cfg, problem.derived):
            res = run_cached(cfg, None, folder, problem=problem)
    except (InputErrors, InputError) as e:
        out.update(status="failed", error=str(e), reused=False)
    except Exception as e:  # noqa: BLE001 - recorded, the study goes on
        out.update(status="failed", error=f"{type(e).__name__}: {e}", reused=False)
    else:
        out.update(status=res.summary.get("status", "failed"), error=res.summary.get("error"), reused=res.reused,
                   config_hash=res.summary.get("config_hash", cfg.hash))
    out["wall_s"] = round(time.perf_counter() - t0, 4)
    return out


# -- progress ----------------------------------------------------------------------------------------------------------


def _hms(s: float | None) -> str:
    if s is None:
        return "?"
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class _Tracker:
    """Counts, ETA and the display (a rich live line on a terminal, plain lines otherwise, or a callback)."""

    def __init__(self, name: str, runs: list[_Run], manifest: Manifest, progress):
        self.name, self.runs, self.manifest = name, runs, manifest
        self.callback = progress if callable(progress) else None
        self.quiet = not progress or self.callback is not None
        self.total = len(runs)
        self.done = self.failed = 0
        self.running: set[int] = set()
        self.ended: set[int] = set()
        self.work_done = 0
        self.work_left = sum(r.work for r in runs)
        self.t0 = time.perf_counter()
        self.t_first: float | None = None
        self.dashboard: str | None = None
        self.where = "this process"
        self.live = None
        self.console = None
        self.last_refresh = 0.0
        self.k = 0
        self.slots: int | None = None  # worker threads (Dask), None: unknown

    # counts and ETA
    def counts(self) -> dict:
        # start and end reports travel separately: never show more running than there are worker threads
        running = min(len(self.running), self.slots) if self.slots else len(self.running)
        left = self.total - self.done - self.failed - running
        return {"total": self.total, "done": self.done, "running": running, "failed": self.failed, "left": left}

    def eta(self) -> float | None:
        if not self.work_done or self.t_first is None:
            return None
        rate = self.work_done / max(time.perf_counter() - self.t_first, 1e-9)
        running = sum(self.runs[i].work for i in self.running)
        return max(0.0, (self.work_left - 0.5 * running) / rate)

    def line(self) -> str:
        c = self.counts()
        return (f"{self.name}: {c['done']}/{c['total']} done, {c['running']} running, {c['failed']} failed, "
                f"{c['left']} left, ETA {_hms(self.eta())}, elapsed {_hms(time.perf_counter() - self.t0)}")

    def _emit(self, ev: Event) -> None:
        ev.counts, ev.eta_s = self.counts(), self.eta()
        if self.callback is not None:
            self.callback(ev)

    def _print(self, msg: str) -> None:
        if self.quiet:
            return
        if self.console is not None:
            self.console.print(msg, markup=False, highlight=False)
        else:
            print(msg, file=sys.stderr, flush=True)

    # lifecycle
    def begin(self, where: str, dashboard: str | None, reused: int) -> None:
        self.where, self.dashboard = where, dashboard or None
        todo = self.total
        head = (f"{self.name}: {len(self.manifest)} runs, {reused} reused, {todo} to run on {where}"
                + (f"; dashboard {self.dashboard}" if self.dashboard else ""))
        if not todo:
            head = f"{self.name}: {len(self.manifest)} runs, {reused} reused (complete in their folders), none to run"
        if self.dashboard:
            self._emit(Event("info", message=f"dashboard {self.dashboard}"))
        if self.quiet:
            return
        if sys.stderr.isatty() and todo:
            from rich.console import Console
            from rich.live import Live

            self.console = Console(stderr=True)
            self.console.print(head, markup=False, highlight=False)
            self.live = Live(self.line(), console=self.console, refresh_per_second=4, transient=True)
            self.live.start()
        else:
            self._print(head)

    def start(self, index: int, pid: int | None = None, worker: str | None = None) -> None:
        if index in self.ended:  # a recomputation after the run's end (its result lost with a worker): no attempt
            return
        r = self.runs[index]
        r.attempts += 1
        if self.t_first is None:
            self.t_first = time.perf_counter()
        if r.started is None:
            r.started = time.perf_counter()
        self.running.add(index)
        if r.attempts > 1:
            self._print(f"{r.label}: started again (attempt {r.attempts}; the worker running it died)")
        self._emit(Event("start", index, r.label, pid=pid, worker=worker, attempt=r.attempts))
        self.tick(force=True)

    def end(self, index: int, entry: Entry) -> None:
        r = self.runs[index]
        self.running.discard(index)
        self.ended.add(index)
        if entry.status == "complete":
            self.done += 1
        else:
            self.failed += 1
        self.work_left -= r.work
        if not entry.reused:
            self.work_done += r.work
        self.k += 1
        what = "reused" if entry.reused else f"{entry.status} in {entry.wall_s or 0:.1f} s"
        if entry.status != "complete" and entry.error:
            what += f": {entry.error}"
        c = self.counts()
        if self.live is None or entry.status != "complete":
            self._print(f"[{self.k}/{self.total}] {r.label}: {what} ({c['running']} running, {c['failed']} failed, "
                        f"{c['left']} left, ETA {_hms(self.eta())})")
        self._emit(Event("end", index, r.label, entry=entry, attempt=r.attempts))
        self.tick(force=True)

    def tick(self, force: bool = False) -> None:
        now = time.perf_counter()
        if self.live is not None and (force or now - self.last_refresh > 0.5):
            self.live.update(self.line())
            self.last_refresh = now

    def finish(self, interrupted: bool = False) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None
        c = self.manifest.counts()
        parts = [f"{c['complete']} complete ({c['reused']} reused)"]
        parts += [f"{c[s]} {s}" for s in STATUSES[1:] if c.get(s)]
        self._print(f"{self.name}: {len(self.manifest)} runs: {', '.join(parts)} in "
                    f"{time.perf_counter() - self.t0:.1f} s" + (" (interrupted)" if interrupted else ""))


# -- the driver --------------------------------------------------------------------------------------------------------


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _positive(key: str, value) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise InputError(key, value, "must be a positive integer")


def check_options(scheduler: str | None = None, workers: int | None = None,
                  threads_per_worker: int | None = None, reach: bool = False) -> None:
    """Refuse (InputError naming the option) a worker or thread count below 1 and a malformed scheduler
    address; with ``reach``, also a scheduler address that accepts no connection (:func:`check_scheduler`):
    what a study checks before it makes its folder."""
    _positive("--workers", workers)
    _positive("--threads-per-worker", threads_per_worker)
    if scheduler is not None:
        _check_address(scheduler)
        if reach:
            check_scheduler(scheduler)


def _no_scheduler(address: str, e: BaseException) -> InputError:
    return InputError("--scheduler", address, f"no Dask scheduler answers there ({type(e).__name__}: {e}); give "
                      "its address as tcp://HOST:PORT (`dask scheduler` prints it)")


def check_scheduler(address: str, timeout: float = SCHEDULER_PROBE_S) -> None:
    """Refuse (InputError naming ``--scheduler``) a tcp:// or tls:// address where nothing accepts a connection
    within ``timeout`` seconds (a host that does not resolve, a port with no listener, a host that does not
    answer). Only the connection is tried, not Dask's handshake (the client does that when it connects); other
    schemes are left to the client."""
    from distributed.comm.addressing import parse_address, parse_host_port

    scheme, loc = parse_address(address)
    if scheme not in ("tcp", "tls"):
        return
    host, port = parse_host_port(loc)
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except (OSError, ValueError) as e:  # socket.timeout and gaierror are OSErrors
        raise _no_scheduler(address, e) from None


def local_workers(workers: int | None, runs: int) -> int:
    """The LocalCluster's worker processes: ``workers`` (default: the cores), never more than the ``runs`` to do
    (a worker beyond them would only start and idle). Above the cores, a notice: the runs then share the cores,
    each slower, with more memory in use and no run finished sooner."""
    cores = _cores()
    n = max(1, min(workers or cores, runs))
    if n > cores:
        log.notice(f"--workers {workers}: {n} worker processes on {cores} core{'s' if cores > 1 else ''}: the runs "
                   f"share the cores (each slower, more memory in use); --workers {cores} or fewer is faster")
    return n


def run_specs(specs: Iterable[RunSpec], scheduler: str | None = None, workers: int | None = None,
              threads_per_worker: int | None = None, progress: bool | Callable[[Event], None] = True,
              serial: bool = False, manifest: str | Path | None = None, invalid: str = "raise",
              name: str = "study", dashboard: bool = True) -> Manifest:
    """Run every spec that is not already complete in its folder; returns the :class:`Manifest` (one entry per
    spec, in order) and writes it as JSON to ``manifest`` when given. See the module docstring for the modes
    (``serial``, ``workers``, ``scheduler``), ``threads_per_worker`` (numba threads per run), ``invalid``,
    ``progress`` and what happens on failures, worker deaths and Ctrl-C. ``name`` heads the progress lines;
    ``dashboard=False`` starts the LocalCluster without its dashboard."""
    check_options(scheduler, workers, threads_per_worker)
    entries, runs = plan_runs(specs, invalid)
    todo: list[_Run] = []
    for r in runs:
        if reuse_problem(r.folder, r.cfg) is None:  # complete, same config and version, checksums verified
            _record(entries, r, {"status": "complete", "error": None, "reused": True, "wall_s": 0.0,
                                 "config_hash": r.cfg.hash})
        else:
            todo.append(r)
    tracker = _Tracker(name, todo, entries, progress)
    in_process = serial or (scheduler is None and workers == 1)
    try:
        if not todo:
            tracker.begin("", None, len(runs))
        elif in_process:
            tracker.begin("this process (serial)", None, len(runs) - len(todo))
            _run_serial(todo, entries, threads_per_worker, tracker)
        else:
            n_workers = workers if scheduler is not None else local_workers(workers, len(todo))
            _run_dask(todo, entries, scheduler, n_workers, threads_per_worker, tracker, dashboard,
                      len(runs) - len(todo))
    except KeyboardInterrupt as e:
        _finished_meanwhile(todo, entries)
        tracker.finish(interrupted=True)
        if manifest is not None:
            entries.write(manifest)
        signum = getattr(e, "signum", signal.SIGINT)
        c = entries.counts()
        raise Interrupted(signum, f"{name}: {c['complete']} of {len(entries)} runs complete, the others "
                          "cancelled or interrupted") from None
    tracker.finish()
    if manifest is not None:
        entries.write(manifest)
    return entries


def _finished_meanwhile(todo: list[_Run], entries: Manifest) -> None:
    """After a Ctrl-C: record ``complete`` a run recorded cancelled or interrupted whose folder holds its complete
    result all the same (:func:`tlsph.driver.runner.reuse_problem`: its summary of its config hash, checksums
    verified), one that finished while the cluster shut down: its worker wrote it before it was stopped."""
    for r in todo:
        e = entries[r.indices[0]]
        if e.status in ("cancelled", "interrupted") and reuse_problem(r.folder, r.cfg) is None:
            _record(entries, r, {"status": "complete", "error": None, "reused": False, "wall_s": e.wall_s,
                                 "config_hash": r.cfg.hash})


def _record(entries: Manifest, r: _Run, out: dict) -> Entry:
    for i in r.indices:
        e = entries[i]
        e.status = out["status"] if out["status"] in STATUSES else "failed"
        e.error = out.get("error")
        e.reused = bool(out.get("reused"))
        e.wall_s = out.get("wall_s")
        e.config_hash = out.get("config_hash") or e.config_hash
        ran = out["status"] not in ("cancelled", "invalid") and not (e.reused and not r.attempts)
        e.attempts = max(r.attempts, 1) if ran else r.attempts
    return entries[r.indices[0]]


def _run_serial(todo: list[_Run], entries: Manifest, n_threads: int | None, tracker: _Tracker) -> None:
    for k, r in enumerate(todo):
        tracker.start(k, os.getpid(), None)
        try:
            out = execute(r.cfg, r.folder, n_threads, problem=r.problem)
        except KeyboardInterrupt as e:
            res = getattr(e, "result", None)
            _record(entries, r, {"status": "interrupted", "reused": False,
                                 "error": res.summary.get("error") if res is not None else "interrupted"})
            raise
        tracker.end(k, _record(entries, r, out))


@contextlib.contextmanager
def _environ_kept(keys):
    """Restore these environment variables afterwards (a Nanny sets its pre-spawn variables in this process)."""
    old = {k: os.environ.get(k) for k in keys}
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def dask_setup(worker) -> None:
    """The Dask preload hook of the LocalCluster's workers (``preload=["tlsph.driver.study"]``): they ignore SIGINT. A
    Ctrl-C on a terminal reaches the whole process group; the driver cancels the runs and closes the cluster, and
    the workers would only print tracebacks of their own. For the same reason they drop the traceback of a
    heartbeat that finds the scheduler gone: the LocalCluster's scheduler goes only when the driver closes it, and
    under load a worker's heartbeat can race that close (seen once in a full test run)."""
    with contextlib.suppress(ValueError):  # not the main thread: nothing to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("distributed.worker").addFilter(_HeartbeatAfterClose())


class _HeartbeatAfterClose(logging.Filter):
    """Drops distributed's "Failed to communicate with scheduler during heartbeat" (see :func:`dask_setup`)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Failed to communicate with scheduler during heartbeat")


def _check_address(address) -> None:
    rule = "must be a Dask scheduler address, e.g. tcp://10.0.0.5:8786 (`dask scheduler` prints it)"
    if not isinstance(address, str) or not address.strip():
        raise InputError("--scheduler", address, rule)
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address)
        if scheme in ("tcp", "tls", "ws", "wss", "ucx"):
            parse_host_port(loc)
    except (ValueError, TypeError) as e:
        raise InputError("--scheduler", address, f"{rule} ({e})") from None


def _connect(scheduler: str | None, workers: int | None, dashboard: bool):
    """(client, cluster or None): a Client of the given scheduler, or of a new LocalCluster."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(str(scheduler), timeout=15, set_as_default=False), None
        except (OSError, TimeoutError, ValueError, TypeError) as e:
            raise _no_scheduler(scheduler, e) from None
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                          "distributed.worker.multiprocessing-method": "spawn"}):
        cluster = LocalCluster(n_workers=workers or _cores(), threads_per_worker=1, processes=True,
                               memory_limit=0, dashboard_address=":0" if dashboard else None,
                               silence_logs=logging.ERROR, preload=["tlsph.driver.study"])
    try:
        return Client(cluster, set_as_default=False), cluster
    except BaseException:
        cluster.close()
        raise


def _dashboard(client) -> str | None:
    try:
        return client.dashboard_link or None
    except Exception:  # noqa: BLE001 - no dashboard (bokeh missing, or none served)
        return None


def _failure(f, exc: BaseException | None) -> str:
    from distributed.scheduler import KilledWorker

    if isinstance(exc, KilledWorker):
        return (f"the workers running it died {exc.allowed_failures + 1} times (the last: "
                f"{getattr(exc.last_worker, 'address', exc.last_worker)}); distributed.scheduler.allowed-failures "
                f"= {exc.allowed_failures}")
    if exc is None:
        return f"the task was {f.status} by the scheduler"
    return f"{type(exc).__name__}: {exc}"


def _run_dask(todo: list[_Run], entries: Manifest, scheduler: str | None, workers: int | None,
              n_threads: int | None, tracker: _Tracker, dashboard: bool, reused: int) -> None:
    import dask

    pre_spawn = list(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    n_threads = 1 if n_threads is None else n_threads
    topic = f"tlsph-study-{uuid.uuid4().hex[:12]}"
    events: list = []
    with _environ_kept(pre_spawn + ["PYTHONHASHSEED"]):
        client, cluster = _connect(scheduler, workers, dashboard)
        pending: dict = {}  # future -> index into todo, until its result is read
        try:
            client.subscribe_topic(topic, events.append)
            nthreads = client.nthreads()
            nw, tracker.slots = len(nthreads), sum(nthreads.values()) or None
            where = (f"scheduler {scheduler} ({nw} workers now)" if scheduler else f"a LocalCluster of {nw} workers")
            tracker.begin(where + f", {n_threads} numba thread{'s' if n_threads > 1 else ''} each",
                          _dashboard(client), reused)
            for k, r in enumerate(todo):
                fut = client.submit(execute, r.cfg, r.folder, n_threads, topic, k, r.problem,
                                    key=f"tlsph-run-{k}-{topic[-12:]}", pure=False, priority=r.work)
                pending[fut] = k
            polled = time.perf_counter()
            while pending:
                changed = False
                while events:
                    _, msg = events.pop(0)
                    tracker.start(int(msg["index"]), msg.get("pid"), msg.get("worker"))
                    changed = True
                for f in [f for f in pending if f.done()]:
                    k = pending.pop(f)
                    r = todo[k]
                    if f.status == "finished":
                        out = f.result()
                    else:
                        exc = f.exception() if f.status == "error" else None
                        out = {"status": "failed", "error": _failure(f, exc), "reused": False,
                               "wall_s": round(time.perf_counter() - (r.started or tracker.t0), 4)}
                    # release the result at once: a worker that dies later must not make Dask run it again
                    f.release()
                    tracker.end(k, _record(entries, r, out))
                    changed = True
                if not changed:
                    tracker.tick()
                    time.sleep(0.1)
                    if time.perf_counter() - polled > 2.0:  # workers may come and go (a remote cluster)
                        with contextlib.suppress(Exception):
                            tracker.slots = sum(client.nthreads().values()) or None
                        polled = time.perf_counter()
        except KeyboardInterrupt:
            with contextlib.suppress(Exception):
                client.cancel(list(pending), force=True)
            for k in pending.values():
                _record(entries, todo[k], {"status": "cancelled", "error": "the study was interrupted",
                                           "reused": False, "wall_s": None})
            raise
        finally:
            with contextlib.suppress(Exception):
                client.unsubscribe_topic(topic)
            with contextlib.suppress(Exception):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()
