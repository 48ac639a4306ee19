"""Checkpoints: the state value of a run and its observers' data, saved so that ``tlsph run --resume`` continues
the run and ends bit for bit where an uninterrupted run ends.

A checkpoint is ``checkpoint.h5`` in the run folder (HDF5, readable with h5py): the attributes ``config_hash``,
``tlsph_version``, ``commit``, ``step``, ``time`` [s], ``wall_s`` (wall time spent before it) and ``output`` (the
``[output]`` section, JSON), the group ``state`` (every field of :class:`tlsph.time.integrate.State`; the material dict
as a subgroup) and the group ``observers`` (each observer's ``data()`` by its name). It is written atomically
(a temporary name, then a rename) between two steps:

* every ``output.checkpoint_steps`` steps and every ``output.checkpoint_seconds`` of wall time (either or both;
  0 turns one off; the default, 60 s, leaves runs under a minute without one);
* when the run is interrupted (Ctrl-C, SIGTERM) at a step boundary;
* at the end of a run that wrote one before, so the finished run can be extended (``--resume --set
  output.end_time=3``).

A checkpoint is only continued by the same physics and the same code: :func:`mismatch` compares the config hash,
the tlsph version, the commit and a hash of the package's sources (:func:`source_hash`: uncommitted changes
count). Output keys may change. It is only continued as it was written: the root attribute ``checksums`` holds a
SHA-256 (16 hex digits) of every object of the file (each dataset's dtype, shape and bytes, each object's
attributes; :func:`digests`), checked when it is read (:attr:`Checkpoint.damaged`); a checkpoint changed after it
was written, or of the format before checksums (1), is refused naming the dataset or the format.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tlsph import __version__
from tlsph.io.atomic import h5_file
from tlsph.io.provenance import git_commit
from tlsph.time.integrate import State

NAME = "checkpoint.h5"
FORMAT = 2  # 2: with checksums (tlsph 0.2, issue 29); 1 had none
CHECKSUMS = "checksums"
_SOURCE_HASH: str | None = None


def source_hash() -> str:
    """SHA-256 (16 hex digits) of the package's Python sources: the code that runs, committed or not."""
    global _SOURCE_HASH
    if _SOURCE_HASH is None:
        h = hashlib.sha256()
        root = Path(__file__).resolve().parents[1]  # the tlsph package (this module sits in tlsph/io/)
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
        _SOURCE_HASH = h.hexdigest()[:16]
    return _SOURCE_HASH


# -- a small tree codec: dicts, lists, tuples, arrays, numbers, strings, None ------------------------------------


def _put(g: h5py.Group, key: str, value: Any) -> None:
    if isinstance(value, dict):
        sub = g.create_group(key)
        sub.attrs["kind"] = "dict"
        sub.attrs["keys"] = json.dumps(list(value))
        for i, (k, v) in enumerate(value.items()):
            _put(sub, str(i), v)
    elif isinstance(value, list) and value and all(isinstance(v, (float, np.floating)) for v in value):
        ds = g.create_dataset(key, data=np.asarray(value, dtype=np.float64))
        ds.attrs["kind"] = "floats"  # a series of floats (the history's): one dataset, exact, read back as floats
    elif isinstance(value, (list, tuple)):
        sub = g.create_group(key)
        sub.attrs["kind"] = "tuple" if isinstance(value, tuple) else "list"
        sub.attrs["n"] = len(value)
        for i, v in enumerate(value):
            _put(sub, str(i), v)
    elif isinstance(value, np.ndarray):
        ds = g.create_dataset(key, data=value)
        ds.attrs["kind"] = "array"
    elif value is None or isinstance(value, (bool, int, float, str, np.generic)):
        # json keeps a float exactly (repr round-trips), inf and nan included
        ds = g.create_dataset(key, data=json.dumps(value.item() if isinstance(value, np.generic) else value))
        ds.attrs["kind"] = "json"
    else:
        raise TypeError(f"checkpoint: cannot store a {type(value).__name__} ({key})")


def _get(node) -> Any:
    kind = node.attrs["kind"]
    if kind == "dict":
        keys = json.loads(node.attrs["keys"])
        return {k: _get(node[str(i)]) for i, k in enumerate(keys)}
    if kind in ("list", "tuple"):
        items = [_get(node[str(i)]) for i in range(int(node.attrs["n"]))]
        return tuple(items) if kind == "tuple" else items
    if kind == "floats":
        return [float(x) for x in node[()]]
    if kind == "array":
        return np.array(node[()])
    raw = node[()]
    return json.loads(raw.decode() if isinstance(raw, bytes) else raw)


# -- saving and loading ----------------------------------------------------------------------------------------------


@dataclass
class Checkpoint:
    meta: dict[str, Any]  # config_hash, tlsph_version, commit, step, time, wall_s, output
    state: State
    observers: dict[str, Any]
    damaged: str | None = None  # what does not match the checksums written with it (None: all of it matches)


def _attr_bytes(v: Any) -> bytes:
    if isinstance(v, np.ndarray):
        return v.dtype.str.encode() + repr(v.shape).encode() + v.tobytes()
    return repr(v.item() if isinstance(v, np.generic) else v).encode()


def digests(f: h5py.File) -> dict[str, str]:
    """SHA-256 (16 hex digits) of every object of an open checkpoint, by its path ("/" the root): its attributes
    (names and values, but the root's ``checksums``) and, for a dataset, its dtype, shape and bytes."""
    out: dict[str, str] = {}

    def one(name: str, obj) -> None:
        h = hashlib.sha256()
        for k in sorted(obj.attrs):
            if name == "/" and k == CHECKSUMS:
                continue
            h.update(k.encode() + b"\0" + _attr_bytes(obj.attrs[k]) + b"\0")
        if isinstance(obj, h5py.Dataset):
            a = np.asarray(obj[()])
            h.update(a.dtype.str.encode() + repr(a.shape).encode() + a.tobytes())
        out[name] = h.hexdigest()[:16]

    one("/", f)
    f.visititems(one)
    return out


def _damage(stored: dict[str, str], now: dict[str, str]) -> str | None:
    """The first object whose digest differs from the one written with the checkpoint, in words."""
    for name in sorted(set(stored) | set(now)):
        if name not in now:
            return f"{name} is missing (it was written with the checkpoint)"
        if name not in stored:
            return f"{name} was added after the checkpoint was written"
        if stored[name] != now[name]:
            what = "its attributes" if name == "/" else name
            return f"{what} changed after the checkpoint was written (the checksum written with it differs)"
    return None


def save(path: Path, cfg, state: State, observers, wall_s: float, final: bool = False) -> None:
    """Write the checkpoint of ``state`` (between two steps) and the observers' data, atomically; ``final``
    marks the end state of a finished run (which only an explicit ``--resume`` extends)."""
    with h5_file(Path(path)) as f:  # built in memory, written by Python: a full disk is a WriteError
        meta = {"format": FORMAT, "config_hash": cfg.hash, "tlsph_version": __version__,
                "commit": git_commit() or "", "source_hash": source_hash(), "step": int(state.step),
                "time": float(state.t), "wall_s": float(wall_s), "output": json.dumps(cfg.as_dict()["output"]),
                "final": bool(final)}
        f.attrs.update(meta)
        g = f.create_group("state")
        for fl in fields(State):
            _put(g, fl.name, getattr(state, fl.name))
        obs = f.create_group("observers")
        for ob in observers:
            data = ob.data()
            if data is not None:
                _put(obs, ob.name, data)
        f.attrs[CHECKSUMS] = json.dumps(digests(f), sort_keys=True)  # last: over everything written above


def load(path: Path) -> Checkpoint:
    """Read a checkpoint (raises OSError, KeyError or ValueError when it is missing or unreadable)."""
    with h5py.File(Path(path), "r") as f:
        meta = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        if int(meta.get("format", 0)) != FORMAT:
            raise ValueError(f"checkpoint format {meta.get('format')} (this tlsph reads {FORMAT}, whose checkpoints "
                             "carry checksums)")
        if CHECKSUMS not in meta:
            raise ValueError(f"its root attribute {CHECKSUMS} is missing (a checkpoint of format {FORMAT} carries "
                             "one): it was changed after it was written")
        raw = meta.pop(CHECKSUMS)
        try:
            stored = json.loads(raw) if isinstance(raw, (str, bytes)) else None
        except ValueError:
            stored = None
        if not (isinstance(stored, dict) and all(isinstance(v, str) for v in stored.values())):
            raise ValueError(f"its root attribute {CHECKSUMS} is not the digests written with it (an object of "
                             "hex digests by path): it was changed after it was written")
        damaged = _damage(stored, digests(f))
        try:
            st = {fl.name: _get(f["state"][fl.name]) for fl in fields(State)}
            obs = {k: _get(f["observers"][k]) for k in f["observers"]}
        except (KeyError, ValueError, TypeError):
            if damaged is not None:  # what the checksums found, rather than the decoder's complaint about it
                raise ValueError(damaged) from None
            raise
    for k in ("t", "dt_prev", "dt"):
        st[k] = float(st[k])
    for k in ("step", "observed"):
        st[k] = int(st[k])
    return Checkpoint(meta, State(**st), obs, damaged)


def mismatch(ck: Checkpoint, problem) -> str | None:
    """Why ``ck`` cannot continue a run of ``problem`` (a :class:`tlsph.problem.build.Problem`) with this code
    (None when it can): other physics, other code (checked first: they name what differs), or a checkpoint changed
    after it was written (:func:`digests`)."""
    m = ck.meta
    if m.get("config_hash") != problem.config_hash:
        return (f"it holds a run of other physics (config hash {m.get('config_hash')}, this config "
                f"{problem.config_hash}): only [output] keys may change on --resume")
    if m.get("tlsph_version") != __version__:
        return f"it was written by tlsph {m.get('tlsph_version')}, this is tlsph {__version__}"
    commit = git_commit() or ""
    if m.get("commit") != commit or m.get("source_hash") != source_hash():
        return (f"it was written by other code (commit {m.get('commit') or 'unknown'}, sources "
                f"{m.get('source_hash')}; this is commit {commit or 'unknown'}, sources {source_hash()})")
    if ck.damaged is not None:
        return ck.damaged
    return None


def missing_outputs(ck: Checkpoint, problem) -> list[float]:
    """The output times [L/c_e] of ``problem`` (a :class:`tlsph.problem.build.Problem`: its times and report time)
    that lie before the checkpoint but were not recorded in it: a run continued from it could never produce
    them."""
    t_c = problem.t_c
    if "profiles" in ck.observers:
        recorded = [t / t_c for t, _ in ck.observers["profiles"]]
    else:  # a body has no profiles: its history records a row at every output time
        recorded = [t / t_c for t in (ck.observers.get("history") or {}).get("time", [])]
    wanted = sorted(set(problem.output.times_c) | {problem.output.report_time_c})
    t_ck = ck.state.t / t_c
    return [t for t in wanted if t < t_ck - 1e-9 and not any(abs(t - r) < 1e-9 for r in recorded)]


def restore(ck: Checkpoint, observers) -> None:
    """Give each observer back the data it had when the checkpoint was written."""
    for ob in observers:
        if ob.name in ck.observers:
            ob.restore(ck.observers[ob.name])


class Checkpointer:
    """The observer that writes checkpoints between steps (every ``steps`` steps, every ``seconds`` of wall
    time; 0 turns either off). ``observers`` are the run's other observers, whose data it saves; ``wall_before``
    the wall time of earlier sessions of the run [s]."""

    name = "checkpoint"

    def __init__(self, path: Path, cfg, observers: list, steps: int = 0, seconds: float = 0.0,
                 wall_before: float = 0.0):
        self.path, self.cfg, self.observers = Path(path), cfg, observers
        self.steps, self.seconds, self.wall_before = int(steps), float(seconds), float(wall_before)
        self.t0 = self._last = time.perf_counter()
        self.written = 0

    def observe(self, integ, state: State, ev) -> None:
        pass

    def after_step(self, integ, state: State) -> None:
        now = time.perf_counter()
        due = (self.steps > 0 and state.step % self.steps == 0) or (
            self.seconds > 0 and now - self._last >= self.seconds)
        if due:
            self.save(state)

    def save(self, state: State, final: bool = False) -> None:
        now = time.perf_counter()
        save(self.path, self.cfg, state, self.observers, self.wall_before + now - self.t0, final)
        self._last = now
        self.written += 1

    def data(self) -> Any:
        return None

    def restore(self, data: Any) -> None:
        pass
