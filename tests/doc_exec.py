"""Run a Markdown page's code blocks in order and check that the output it shows is what the code prints now.

Used for docs/tutorial.md (``tests/test_tutorial.py``). What is executed:

* a ```` ```console ```` block: each ``$ command`` line runs in bash (the venv's ``bin/`` first on PATH, so
  ``tlsph`` and ``python`` are the venv's); the lines after it, up to the next ``$`` line, are its expected output
  (stdout and stderr together, as on a terminal; a non-zero exit adds a line ``[exit status N]``);
* a ```` ```python ```` block: run in one namespace shared by all python blocks of the page; what it prints
  (stdout) is compared with the ```` ```text ```` block that follows it (only blank lines between); a python
  block without one must print nothing;
* every other block (```` ``` ````, ```` ```text ```` not after a python block, ```` ```toml ````, ...) is left
  alone, and so is a python block right after the line ``<!-- doc-exec: skip -->`` (an excerpt of a script).

Everything runs in a fresh temporary folder (``examples/`` linked into it), so ``runs/...`` in the page is that
folder's and nothing is written into the repository.

An expected output may leave lines out with a line ``...`` (any number of lines, none included). The lines before
the first ``...`` are the first lines of the output, those after the last ``...`` its last lines, and each group
in between is found in the output by its shape (the lines with numbers and hashes masked, whitespace collapsed;
else by its first line), so ``--write`` can update the numbers and keep the cut.

Compared after masking on both sides: wall-clock times (``wall_s``, ``setup_s``, ``jit_s``), numbers below 1e-12 in
magnitude written with an exponent (round-off, ``2.8e-17``), and the paths of the temporary folder and the
repository, which are written as ``.`` and ``<repo>``. Lines that announce numba compiling (printed only when
the cache is cold) are dropped from the output.

    python tests/doc_exec.py [PAGE]           # check (default docs/tutorial.md); exit 1 and a diff if it differs
    python tests/doc_exec.py --write [PAGE]   # rewrite the page's output blocks with what the code prints
"""

from __future__ import annotations

import contextlib
import difflib
import io
import os
import re
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "tutorial.md"
SKIP = "<!-- doc-exec: skip -->"
ELLIPSIS = "..."
REGENERATE = ".venv/bin/python tests/doc_exec.py --write"

_FENCE = re.compile(r"^```\s*([\w+-]*)\s*$")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_HASH = re.compile(r"\b[0-9a-f]{16}\b")
_TINY = re.compile(r"[-+]?\d+(?:\.\d+)?[eE]-(?:1[2-9]|[2-9]\d|\d{3,})\b")
_TIMES = re.compile(r"\b((?:wall|setup|jit)_s\b\W*)[-+0-9.eE]+")
_DROP = re.compile(r"(?i)\bcompil(?:e|es|ing)\b.*\bkernels?\b")


@dataclass
class Block:
    lang: str
    start: int  # index of the opening fence line
    end: int  # index of the closing fence line
    lines: list[str]  # the body
    skip: bool = False


@dataclass
class Check:
    """One thing run and the lines of the page that show its output: lines[a:b] (b = a: none yet, insert)."""

    kind: str  # "console" or "python"
    code: str
    line: int  # 1-based line of the code in the page, for messages
    a: int
    b: int
    insert: bool = False  # no output block yet: --write inserts a ```text block at a
    got: list[str] = field(default_factory=list)
    new: list[str] | None = None  # what the output lines should be (None: cannot say, see problem)
    problem: str = ""


def blocks(lines: list[str]) -> list[Block]:
    out, i = [], 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if m is None:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        if j == len(lines):
            raise ValueError(f"line {i + 1}: code block not closed")
        prev = next((lines[k].strip() for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        out.append(Block(m.group(1).lower(), i, j, lines[i + 1:j], skip=prev == SKIP))
        i = j + 1
    return out


def checks(lines: list[str]) -> list[Check]:
    """The page's checks in the order they run."""
    bs = blocks(lines)
    out = []
    for n, b in enumerate(bs):
        if b.lang == "console":
            cmd = None
            for k, text in enumerate(b.lines):
                at = b.start + 1 + k  # the index of this line in the page
                if text.startswith("$ "):
                    if cmd is not None:
                        cmd.b = at
                        out.append(cmd)
                    cmd = Check("console", text[2:].strip(), at + 1, at + 1, at + 1)
                elif cmd is None:
                    raise ValueError(f"line {at + 1}: console output before any `$ ` line")
            if cmd is not None:
                cmd.b = b.end
                out.append(cmd)
        elif b.lang == "python" and not b.skip:
            code = "\n".join(b.lines) + "\n"
            nxt = bs[n + 1] if n + 1 < len(bs) else None
            if nxt is not None and nxt.lang == "text" and all(not s.strip() for s in lines[b.end + 1:nxt.start]):
                out.append(Check("python", code, b.start + 2, nxt.start + 1, nxt.end))
            else:
                out.append(Check("python", code, b.start + 2, b.end + 1, b.end + 1, insert=True))
    return out


# -- comparing ------------------------------------------------------------------------------------------------------


def clean(text: str, tmp: Path) -> list[str]:
    """The output as the page shows it: the temporary folder as `.`, the repository as `<repo>`, no compile notes."""
    text = text.replace(str(tmp) + "/", "").replace(str(tmp), ".").replace(str(REPO), "<repo>")
    return [s.rstrip() for s in text.rstrip("\n").split("\n") if not _DROP.search(s)] if text.strip() else []


def masked(s: str) -> str:
    """A line as compared: times and round-off masked."""
    return _TINY.sub("<~0>", _TIMES.sub(r"\1<time>", s.rstrip()))


def shape(s: str) -> str:
    """A line with every number and hash masked and whitespace collapsed: where a group of lines is found."""
    return " ".join(_NUMBER.sub("#", _HASH.sub("<hash>", masked(s))).split())


def _find(got: list[str], group: list[str], lo: int, hi: int) -> int | None:
    for key in ([shape(s) for s in group], [shape(group[0])]):
        for p in range(lo, hi - len(group) + 1):
            if [shape(s) for s in got[p:p + len(key)]] == key:
                return p
    return None


def fit(want: list[str], got: list[str]) -> tuple[list[str] | None, str]:
    """What the output lines should read, keeping `want`'s `...` cuts; (None, why) where a group is not found."""
    if ELLIPSIS not in want:
        return got, ""
    groups, cur = [], []
    for s in want:
        if s.strip() == ELLIPSIS:
            groups.append(cur)
            cur = []
        else:
            cur.append(s)
    groups.append(cur)
    head, middle, tail = groups[0], groups[1:-1], groups[-1]
    lo, hi = len(head), len(got) - len(tail)
    if hi < lo:
        return None, f"the output has {len(got)} lines, fewer than the page shows around its `...`"
    new = got[:len(head)] + [ELLIPSIS]
    for g in middle:
        if not g:
            continue
        p = _find(got, g, lo, hi)
        if p is None:
            return None, f"the lines starting {g[0]!r} are not in the output"
        new += got[p:p + len(g)] + [ELLIPSIS]
        lo = p + len(g)
    return new + got[hi:], ""


# -- running ----------------------------------------------------------------------------------------------------------


def _env() -> dict[str, str]:
    venv = REPO / ".venv" / "bin"
    bin_dir = venv if venv.is_dir() else Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", "PYTHONUNBUFFERED": "1",
           "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1", "COLUMNS": "120"}
    env.pop("VIRTUAL_ENV", None)
    return env


def run_console(cmd: str, tmp: Path, env: dict[str, str]) -> str:
    r = subprocess.run(["bash", "-c", cmd], cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
    return r.stdout + (f"[exit status {r.returncode}]\n" if r.returncode else "")


def run_python(code: str, ns: dict, name: str) -> str:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        try:
            exec(compile(code, name, "exec"), ns)
        except Exception:
            print("".join(traceback.format_exc()), end="")
    return buf.getvalue()


def execute(page: Path = DOC, verbose: bool = False) -> tuple[list[str], list[Check]]:
    """Run every check of the page; returns the page's lines and the checks with `got`, `new` and `problem`."""
    lines = page.read_text().split("\n")
    todo = checks(lines)
    old_cwd, env = os.getcwd(), _env()
    ns: dict = {"__name__": "__tutorial__"}
    saved = {k: os.environ.get(k) for k in ("MPLBACKEND",)}
    os.environ["MPLBACKEND"] = "Agg"
    with tempfile.TemporaryDirectory(prefix="tlsph-doc-") as d:
        tmp = Path(d).resolve()
        (tmp / "examples").symlink_to(REPO / "examples", target_is_directory=True)
        os.chdir(tmp)
        try:
            for c in todo:
                t0 = time.perf_counter()
                raw = run_console(c.code, tmp, env) if c.kind == "console" else \
                    run_python(c.code, ns, f"{page.name}:{c.line}")
                c.got = clean(raw, tmp)
                want = lines[c.a:c.b]
                if c.insert and c.got:
                    c.problem = "prints output, but no ```text block follows"
                c.new, why = fit(want, c.got)
                if c.new is None:
                    c.problem = why
                elif [masked(s) for s in c.new] != [masked(s) for s in want] and not c.problem:
                    c.problem = "the output differs"
                if verbose:
                    print(f"{page.name}:{c.line} ({c.kind}, {time.perf_counter() - t0:.1f} s) "
                          f"{c.problem or 'ok'}", file=sys.stderr)
        finally:
            os.chdir(old_cwd)
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return lines, todo


def report(page: Path, lines: list[str], todo: list[Check]) -> str:
    """The differences, as unified diffs of the page's lines against what they should read."""
    rel = page.relative_to(REPO) if page.is_relative_to(REPO) else page
    out = []
    for c in todo:
        if not c.problem:
            continue
        first = c.code.strip().splitlines()[0] if c.code.strip() else ""
        out.append(f"{rel}:{c.line}: {c.kind} `{first}`: {c.problem}")
        want = lines[c.a:c.b]
        new = c.new if c.new is not None else c.got
        out += difflib.unified_diff(want, new, f"{rel} (line {c.a + 1})", "what the code prints", lineterm="")
    return "\n".join(out)


def write(page: Path, lines: list[str], todo: list[Check]) -> list[str]:
    """Rewrite the page's output blocks; returns what could not be updated (a group not found: the full output is
    written instead, to be cut again by hand)."""
    left = []
    new_lines = list(lines)
    for c in reversed(todo):
        if not c.problem:
            continue
        new = c.new
        if new is None:
            new = c.got
            left.append(f"{page.name}:{c.line}: {c.problem}; wrote the whole output, cut it again with `...`")
        if c.insert:
            new_lines[c.a:c.a] = ["", "```text", *new, "```"] if new else []
        else:
            new_lines[c.a:c.b] = new
    page.write_text("\n".join(new_lines))
    return left


def main(argv: list[str]) -> int:
    args = [a for a in argv if not a.startswith("-")]
    page = Path(args[0]).resolve() if args else DOC
    t0 = time.perf_counter()
    lines, todo = execute(page, verbose="--verbose" in argv or "-v" in argv)
    took = time.perf_counter() - t0
    if "--write" in argv:
        left = write(page, lines, todo)
        changed = [c for c in todo if c.problem]
        print(f"{page.name}: {len(todo)} blocks run in {took:.0f} s, {len(changed)} output blocks rewritten")
        for c in changed:
            print(f"  {page.name}:{c.line}: {c.problem}")
        for s in left:
            print(s)
        return 0
    text = report(page, lines, todo)
    if text:
        print(text)
        cmd = REGENERATE if page == DOC else f"{REGENERATE} {page}"
        print(f"\n{page.name} shows other output than the code prints; after checking the change, run `{cmd}`")
        return 1
    print(f"{page.name}: {len(todo)} blocks run in {took:.0f} s, every output as shown")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
