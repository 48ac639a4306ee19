"""The ``tlsph`` command: ``cases``, ``show``, ``run``, ``view``, ``compare``, ``reproduce``, ``calibrate``, ``bench``,
``sensitivity``, ``sweep``, ``catalogue`` (also ``python -m tlsph``).

Bad input (a config key, a value, a file, a case, an output folder) prints one message naming the key, the value
and what is allowed, and exits with status 2, never with a traceback. Commands that run no solver import no
solver code (they answer in well under 2 s).

The long commands (:data:`LONG_COMMANDS`) take ``--threads`` (also before the command), ``--quiet`` and
``--verbose``: one switch (:mod:`tlsph.log`) for their progress and log lines.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import textwrap
import time
from pathlib import Path

from tlsph import __version__
from tlsph import log
from tlsph.errors import (EXIT_FAILED, EXIT_INPUT, InputError, InputErrors, Interrupted, StudyError, WriteError,
                          exit_codes_text)


LONG_COMMANDS = ("run", "reproduce", "calibrate", "sensitivity", "sweep", "bench")
"""The commands that run solvers: they take --threads after the command too, --quiet and --verbose."""
THREADS_HELP = "numba threads (default: one for a small run, else all cores)"


def _err(msg: str) -> None:
    print(f"tlsph: error: {msg}", file=sys.stderr)


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilog's layout (the exit codes) and appends each option's default to its help, unless there is
    none worth saying (None, False, an empty list) or the help already says it."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if (not action.option_strings or "default" in text or d is None or d is False or d is argparse.SUPPRESS
                or d == []):
            return text
        return f"{text} (default: %(default)s)"

    def _split_lines(self, text, width):
        # argparse's own, without breaking at hyphens: file names (docs/sph-sensitivity.md) and options stay whole
        return textwrap.wrap(self._whitespace_matcher.sub(" ", text).strip(), width, break_on_hyphens=False)


def _long_options(s: argparse.ArgumentParser) -> None:
    """--threads, --quiet and --verbose of a long command. --threads after the command means what it means before
    it (SUPPRESS: given only before the command, the value set there stays)."""
    s.add_argument("--threads", type=int, default=argparse.SUPPRESS, metavar="N", help=THREADS_HELP)
    talk = s.add_mutually_exclusive_group()
    talk.add_argument("--quiet", action="store_true", help="print only errors and the final result")
    talk.add_argument("--verbose", action="store_true", help="also print per-run detail")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="tlsph",
        description="Total-Lagrangian SPH and explicit FE for strain-softening bars (units: mm, tonne, s, N, MPa, mJ).",
        epilog=exit_codes_text(), formatter_class=_HelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"tlsph {__version__}")
    p.add_argument("--threads", type=int, default=None, metavar="N", help=THREADS_HELP)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    c = sub.add_parser("cases", help="list the built-in cases")
    c.add_argument("--markdown", action="store_true", help="print docs/cases.md")
    c.add_argument("--group", default=None, help="only this group (fe, nl-fe, sph, exp1, exp2, exp3)")

    for name, helptext in (("show", "print the resolved config of a case, a TOML file or a run folder (with "
                                    "its summary), as TOML with each key's unit and meaning"),
                           ("run", "run a case or TOML file and write its result folder")):
        s = sub.add_parser(name, help=helptext)
        s.add_argument("spec", metavar="CASE|FILE.toml|RUN_DIR" if name == "show" else "CASE|FILE.toml")
        s.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                       help="override a config key, e.g. --set load.velocity=7e4 (repeatable)")
        if name == "run":
            s.add_argument("--out", default=None, help="output folder (default runs/<case>; with --set, "
                           "runs/<case>-<overrides>, e.g. runs/sph-1d-201-velocity70000)")
            s.add_argument("--force", action="store_true",
                           help="replace a complete run of other physics (another config hash) in the folder")
            s.add_argument("--resume", action="store_true",
                           help="continue the folder's checkpoint.h5 (same physics and code; [output] keys may "
                           "change, e.g. --set output.end_time=3 extends a finished run)")

    r = sub.add_parser("reproduce", help="the paper's study: FE mesh study, SPH experiments 1-3, figures, report; "
                       "`reproduce lpanel`: the L-shaped panel study (runs/lpanel/)")
    r.add_argument("study", nargs="?", choices=("lpanel",), default=None,
                   help="lpanel: the L-shaped concrete panel study (SPH sweeps, local and nonlocal FE, its judged "
                   "report in OUT/lpanel/); without it the paper's study")
    r.add_argument("--out", default="runs", help="output root (default runs/)")
    r.add_argument("--quick", action="store_true", help="1D twins and the FE study only (under 2 minutes); with "
                   "lpanel: the two coarsest SPH runs and the coarsest local and nonlocal FE pair")
    r.add_argument("--jobs", type=int, default=1, help="runs in parallel (default 1)")
    r.add_argument("--format", dest="fig_format", choices=("png", "pdf", "svg"), default="png",
                   help="figures as PNG (default), or also as PDF or SVG beside each PNG")

    b = sub.add_parser("bench", help="the fixed benchmark suite (BENCHMARKS.md)")
    b.add_argument("--quick", action="store_true", help="a reduced suite (under 3 minutes)")
    b.add_argument("--json", default=None, metavar="FILE", help="also write the rows as JSON")
    b.add_argument("--thread-counts", dest="bench_threads", default=None, metavar="N[,M]",
                   help="the thread counts the suite runs each case with (default 1,2)")
    b.add_argument("--markdown", default=None, metavar="FILE", help="also write the report (BENCHMARKS.md)")
    b.add_argument("--from-json", dest="from_json", default=None, metavar="FILE",
                   help="render the table (and --markdown) from a --json file instead of running the suite")

    k = sub.add_parser("calibrate", help="the nonlocal length l at which SPH regularises like nonlocal damage, "
                       "and the h that gives a material length (docs/nonlocal.md)")
    k.add_argument("spec", nargs="?", metavar="RUN_DIR|CASE", help="an SPH run folder or case to calibrate; with "
                   "--material-length: the base config (a case, TOML file or run folder: its material, load and SPH "
                   "settings)")
    k.add_argument("--base", default=None, metavar="CASE|FILE.toml|RUN_DIR",
                   help="with --material-length: the base config (as RUN_DIR|CASE)")
    k.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the case or base config, e.g. --set load.velocity=9e4 (repeatable)")
    k.add_argument("--criterion", default=None, help="energy (default: the stable one) or width_half; with "
                   "--material-length, one other than the mapping's is searched by SPH runs")
    k.add_argument("--mesh", type=int, default=None, help="elements of the nonlocal FE reference (default 801)")
    k.add_argument("--material-length", dest="material_length", type=float, default=None, metavar="L",
                   help="recommend SPH settings for a material of characteristic length L [mm]")
    k.add_argument("--dp", type=float, default=None, help="with --material-length: the particle spacing [mm]")
    k.add_argument("--lambda", dest="lam", type=float, default=None, help="with --material-length: h/dp")
    k.add_argument("--dimension", type=int, default=None,
                   help="with --material-length: 1, 2 or 3 (default: the base config's, else 1; 2D is searched: "
                   "the mapping has 1D and 3D fits)")
    k.add_argument("--mapping", default=None, metavar="FILE",
                   help="the mapping to use (default: the one shipped with tlsph); with --fit: where to write it")
    k.add_argument("--max-runs", dest="max_runs", type=int, default=None, metavar="N",
                   help="with --material-length: SPH runs a search may make where the mapping does not cover the "
                   "case (default 8)")
    k.add_argument("--search", action="store_true",
                   help="with --material-length: search h by SPH runs even where the mapping covers the case")
    k.add_argument("--no-verify", dest="verify", action="store_false",
                   help="with --material-length: do not run the SPH bar to check the answer")
    k.add_argument("--fit", nargs="*", default=None, metavar="FOLDER|RUN",
                   help="fit the mapping l = a h + b dp + c: alone, over every experiment run at 1e5 mm/s (1D and "
                   "3D); with run folders or sweep folders, over those runs (written to --mapping FILE)")
    k.add_argument("--quick", action="store_true", help="with --fit alone: 1D only")
    k.add_argument("--out", default="runs", help="run folder root (default runs/)")
    k.add_argument("--json", default=None, metavar="FILE", help="also write the result as JSON")

    s = sub.add_parser("sensitivity", help="the SPH sensitivity study (docs/sph-sensitivity.md)")
    s.add_argument("--out", default="runs/sensitivity", help="run folder root")
    s.add_argument("--doc", default=None, metavar="FILE.md",
                   help="Markdown file to write (default: <out>/sph-sensitivity.md; the shipped file is "
                   "regenerated with --doc docs/sph-sensitivity.md)")
    s.add_argument("--quick", action="store_true", help="1D only")

    w = sub.add_parser("sweep", help="run a sweep file: a base config over varied keys, on a Dask cluster or "
                       "here, with a catalogue of every run (docs/studies.md)")
    w.add_argument("file", metavar="SWEEP.toml")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a LocalCluster here)")
    w.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster worker processes (default: the cores; 1: in this process, no Dask)")
    w.add_argument("--threads-per-worker", dest="threads_per_worker", type=int, default=None, metavar="N",
                   help="numba threads of each run (default 1 on a cluster; --threads, else automatic, in this "
                   "process)")
    w.add_argument("--out", default=None, help="sweep folder (default runs/sweeps/<name or file stem>)")
    w.add_argument("--force", action="store_true",
                   help="run into a sweep folder that holds a sweep of another plan (base, mode, set, vary)")

    g = sub.add_parser("catalogue", help="print (or write as CSV) the catalogue of a sweep folder")
    g.add_argument("dir", metavar="DIR", help="a sweep folder (or its catalogue.parquet)")
    g.add_argument("--where", default=None, metavar="EXPR",
                   help="a pandas query, e.g. \"status == 'complete' and solver.h > 2\"")
    g.add_argument("--csv", nargs="?", const="-", default=None, metavar="FILE",
                   help="every column as CSV, to stdout or to FILE")
    g.add_argument("--columns", default=None, metavar="A,B,...",
                   help="the columns of the table (default: the varied keys, status, the figure keys, wall_s)")

    fields = "omega, eps, sigma or u"
    v = sub.add_parser("view", help="plot a run folder: a field along the bar at the output times, the energy "
                       "history, the particles (2D/3D)")
    v.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (written by `tlsph run`)")
    v.add_argument("--field", default="omega", help=fields)
    v.add_argument("--time", type=float, default=None, metavar="T",
                   help="only this output time [L/c_e] (default: every output time; particles at the report time)")
    v.add_argument("--out", default=None, metavar="F.png", help="the figure, .png, .pdf or .svg (default: "
                   "RUN_DIR/view-<field>.png)")
    m = sub.add_parser("compare", help="overlay a field along the bar of several run folders, with the exact "
                       "solution where it applies")
    m.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run folders (written by `tlsph run`)")
    m.add_argument("--field", default="omega", help=fields)
    m.add_argument("--time", type=float, default=None, metavar="T",
                   help="the output time [L/c_e] (default: the first run's report time)")
    m.add_argument("--out", default=None, metavar="F.png",
                   help="the figure, .png, .pdf or .svg (default: runs/compare-<field>-<folder>-vs-<folder>.png)")

    for name in LONG_COMMANDS:
        _long_options(sub.choices[name])
    for s in sub.choices.values():  # defaults in every command's --help
        s.formatter_class = _HelpFormatter
    return p


def main(argv: list[str] | None = None) -> int:
    # numpy's BLAS must not start threads of its own: they fight numba's workers for the cores (a 3D step ran
    # 2.7x slower). Set before numpy is imported; the user's own setting wins.
    for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")

    args = _parser().parse_args(argv)
    prev_level = log.set_level(log.QUIET if getattr(args, "quiet", False)
                               else log.VERBOSE if getattr(args, "verbose", False) else log.NORMAL)
    prev_term = _terminate_as_interrupt()
    try:
        if args.threads is not None:
            if args.threads < 1:
                raise InputError("--threads", args.threads, "must be a positive integer")
            from tlsph._numba import request_threads

            request_threads(args.threads)  # wins over the one-thread choice for small runs (runner.threads)
        if args.command not in LONG_COMMANDS or args.command == "run":  # run says what it prints itself
            return _dispatch(args)
        t0 = time.time()
        _say_options(args)
        with log.quiet_stderr():  # the study modules print their progress to stderr themselves
            rc = _dispatch(args)
        _after_study(args, rc, t0)
        return rc
    except InputErrors as e:
        for one in e.errors:
            _err(str(one))
        return EXIT_INPUT
    except InputError as e:
        _err(str(e))
        return EXIT_INPUT
    except (WriteError, StudyError) as e:
        _err(str(e))
        return EXIT_FAILED
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", signal.SIGINT)
        what = getattr(e, "message", "") or "stopped"
        _err(f"interrupted by {signal.Signals(signum).name}: {what}; finished runs are kept, and running the "
             "command again continues (`tlsph run ... --resume` for a single run)")
        return 128 + signum
    except BrokenPipeError:
        # output piped into a program that stopped reading (e.g. `| head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        log.set_level(prev_level)
        if prev_term is not None:
            signal.signal(signal.SIGTERM, prev_term)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


def _terminate_as_interrupt():
    """SIGTERM raises :class:`Interrupted`, as Ctrl-C raises KeyboardInterrupt (a run's own loop catches both
    between steps); returns the previous handler, or None where none could be set (not the main thread)."""
    try:
        if signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:
            return None
        return signal.signal(signal.SIGTERM, _raise_interrupted)
    except ValueError:
        return None


OUTPUT_FILES = {  # command: the options that name a file it writes (checked before anything is computed)
    "bench": (("json", "--json"), ("markdown", "--markdown")),
    "calibrate": (("json", "--json"),),
    "sensitivity": (("doc", "--doc"),),
    "view": (("out", "--out"),),
    "compare": (("out", "--out"),),
    "catalogue": (("csv", "--csv"),),  # (a FIFO without a reader: the write would wait for ever; "-" is stdout)
}


def _check_output_files(args) -> None:
    """Refuse, exit 2, an output file option that names a folder, a FIFO, a device or a socket
    (:func:`tlsph.inputs.check_output_file`), before the command computes anything."""
    from tlsph.inputs import check_output_file

    opts = OUTPUT_FILES.get(args.command, ())
    if args.command == "calibrate" and getattr(args, "fit", None) is not None:
        opts = (*opts, ("mapping", "--mapping"))  # with --fit, --mapping is where the mapping is written
    for attr, key in opts:
        value = getattr(args, attr, None)
        if value is not None and str(value).strip() and str(value) != "-":
            check_output_file(value, key)


def _dispatch(args) -> int:
    _check_output_files(args)
    if args.command == "cases":
        return _cmd_cases(args)
    if args.command == "show":
        return _cmd_show(args)
    if args.command == "run":
        return _cmd_run(args)
    if args.command == "reproduce" and args.study == "lpanel":
        from tlsph.paper.lpanel_study import main as lpanel

        if args.fig_format != "png":
            raise InputError("--format", args.fig_format, "png: the L-panel study writes its figures as PNG only")
        return lpanel(out=args.out, quick=args.quick, jobs=args.jobs)
    if args.command == "reproduce":
        from tlsph.paper.reproduce import main as rep

        return rep(out=args.out, quick=args.quick, jobs=args.jobs, fig_format=args.fig_format)
    if args.command == "bench":
        from tlsph.bench import main as bench

        return bench(quick=args.quick, json_path=args.json, threads=_thread_counts(args.bench_threads),
                     markdown=args.markdown, from_json=args.from_json)
    if args.command == "calibrate":
        from tlsph.cli.calibration import main as cal

        return cal(args)
    if args.command == "sensitivity":
        from tlsph.paper.sensitivity import main as sens

        doc = args.doc if args.doc is not None else str(Path(args.out) / "sph-sensitivity.md")  # not over docs/
        return sens(out=args.out, doc=doc, quick=args.quick)
    if args.command == "sweep":
        return _cmd_sweep(args)
    if args.command == "catalogue":
        return _cmd_catalogue(args)
    if args.command in ("view", "compare"):
        return _cmd_view(args)
    raise AssertionError(args.command)


def _thread_counts(text: str | None) -> str | None:
    """bench's --thread-counts checked here, so that the message names the option as the user typed it."""
    if text is None:
        return None
    try:
        counts = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        counts = []
    if not counts or any(n < 1 for n in counts):
        raise InputError("--thread-counts", text, "must be positive integers separated by commas, e.g. 1,2")
    return ",".join(map(str, counts))


def _threads_text(args) -> str:
    return str(args.threads) if args.threads is not None else "automatic (one for a small run, else all cores)"


def _say_options(args) -> None:
    """--verbose: what a long command is about to do."""
    out = getattr(args, "out", None)
    log.detail(f"tlsph {args.command}: numba threads {_threads_text(args)}"
               + (f"; output under {out}" if out is not None else ""))


def _run_line(folder, summary: dict) -> str:
    """One line of per-run detail: the folder, its status and its key numbers."""
    def num(key: str, unit: str = "") -> str:
        v = summary.get(key)
        return f"{key} {v:.4g}{unit}" if isinstance(v, (int, float)) and not isinstance(v, bool) else f"{key} -"

    wall, jit = summary.get("wall_s"), summary.get("jit_s")
    took = f" in {wall:.3g} s" if isinstance(wall, (int, float)) else ""
    if isinstance(jit, (int, float)) and jit > 0:
        took += f" (and {jit:.3g} s in numba's compiler)"
    return (f"{folder}: {summary.get('status', '?')}, {summary.get('steps', '?')} steps{took}; "
            f"{num('peak_damage')}, {num('width_half', ' mm')}, {num('energy_error')}")


def _after_study(args, rc: int, t0: float) -> None:
    """The final result line of reproduce, and --verbose's per-run detail: one line for each run folder the
    command wrote (summary.json newer than its start; reused runs are not listed)."""
    out = getattr(args, "out", None)
    if args.command == "reproduce":
        from tlsph.plan import lpanel
        from tlsph.plan.paper import REPORT_DIR

        report = (Path(out) / lpanel.STUDY_DIR / f"{lpanel.REPORT_NAME}.md" if args.study == "lpanel"
                  else Path(out) / REPORT_DIR / "report.md")
        what = "complete" if rc == 0 else "runs incomplete, see the report"
        print(f"reproduce{' lpanel' if args.study else ''}: {what}: {report}")
    if log.level() < log.VERBOSE or out is None or args.command == "sweep":  # sweep lists its manifest itself
        return
    from tlsph.io.folder import read_summary

    for f in sorted(Path(out).rglob("summary.json")):
        try:
            if f.stat().st_mtime < t0 - 1:
                continue
        except OSError:
            continue
        summary = read_summary(f.parent)
        if summary is not None:
            log.detail(_run_line(f.parent, summary))


def _cmd_view(args) -> int:
    from tlsph.viz import view

    if args.command == "view":  # a folder without a complete run (no summary.json) is refused, exit 2
        res = view.open_viewable(args.run_dir)
        fig = view.view_figure(res, args.field, args.time)
        out = args.out if args.out is not None else view.default_view_path(res, args.field)
    else:
        runs = [view.open_viewable(d) for d in args.run_dirs]
        fig = view.compare_figure(runs, args.field, args.time)
        out = args.out if args.out is not None else view.default_compare_path(runs, args.field)
    print(view.save(fig, out))
    return 0


def _cmd_cases(args) -> int:
    from tlsph.plan import cases

    if args.markdown:
        from tlsph.cli.casedoc import markdown

        sys.stdout.write(markdown())
        return 0
    names = cases.names(args.group)
    if not names:
        groups = sorted({c.group for c in cases.REGISTRY.values()})
        raise InputError("--group", args.group, f"must be one of {', '.join(groups)}")
    width = max(len(n) for n in names)
    for n in names:
        c = cases.REGISTRY[n]
        alias = f"  (same run as {c.alias_of})" if c.alias_of else ""
        print(f"{n:<{width}}  {c.description}{alias}")
    return 0


def _velocity_block(cfg, d) -> list[str]:
    """The bar's wave speed and end velocity against the softening window (a body: its wave speed only)."""
    if not cfg.is_bar:
        return [f"c_e = sqrt(M/rho) = {d.c_e:.6g} mm/s (M = {d.M:.6g} MPa)"] + [f"WARNING: {w}" for w in d.warnings]
    lines = d.velocity_lines(cfg)
    return lines + [f"WARNING: {w}" for w in d.warnings]


def _cmd_show(args) -> int:
    from tlsph.cli.show import run_folder, run_text, spec_text

    folder = run_folder(args.spec)
    if folder is None:
        sys.stdout.write(spec_text(args.spec, args.overrides))
        return 0
    if args.overrides:
        raise InputError("--set", args.overrides[0], f"applies to a case or a TOML file, not to a run folder "
                         f"({folder}): `tlsph show CASE --set ...`")
    from tlsph.io.folder import open_run, read_summary

    res = open_run(folder)
    summary = read_summary(res.path)  # written last: without it the run did not end as result.h5 says
    if not (isinstance(summary, dict) and summary.get("config_hash") == res.summary.get("config_hash")):
        why = ("no summary.json" if not (Path(res.path) / "summary.json").exists() else
               "its summary.json cannot be read" if not isinstance(summary, dict) else
               "its summary.json is of another run")
        res.summary = {**res.summary, "status": f"incomplete: {why} (result.h5 says {res.summary.get('status')}; a "
                                                f"run killed or failed while it wrote its result)"}
    sys.stdout.write(run_text(res, folder))
    return 0


class _Progress:
    """A rich progress bar on a terminal, plain lines every 10% otherwise."""

    def __init__(self, end_c: float, label: str, quiet: bool):
        self.end_c, self.quiet, self.label = end_c, quiet, label
        self.tty = sys.stderr.isatty()
        self.bar = None
        self.next_mark = 0.1
        if self.tty and not quiet:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                TextColumn("t = {task.completed:.3f} / {task.total:g} L/c_e"),
                                TextColumn("step {task.fields[step]}"), TimeElapsedColumn(), transient=False)
            self.task = self.bar.add_task(label, total=end_c, step=0)
            self.bar.start()

    def __call__(self, t_c: float, step: int) -> None:
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(self.task, completed=min(t_c, self.end_c), step=step)
        elif t_c >= self.next_mark * self.end_c - 1e-12:
            print(f"{self.label}: t = {t_c:.3f} L/c_e, step {step}", file=sys.stderr, flush=True)
            while self.next_mark * self.end_c <= t_c + 1e-12:
                self.next_mark += 0.1

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def print_summary(summary: dict, out: Path | None = None) -> None:
    """The run's summary, each number with its unit (:data:`tlsph.problem.measures.SUMMARY_UNITS`)."""
    from tlsph.problem.measures import SUMMARY_UNITS

    keys = ["status", "case", "method", "n_free", "n_driven", "n_ghost", "n_pairs", "dp", "h", "lambda", "c_e", "v",
            "report_time", "peak_damage", "width_1pct", "width_half", "width_full", "count_full", "crack_opening",
            "centre_strain", "centre_stress", "dissipated_damage", "dissipated_numerical", "energy_error", "steps",
            "wall_s", "jit_s", "error"]
    rows = []
    for k in keys:
        v = summary.get(k)
        if v is None and k in ("error", "h", "lambda", "jit_s"):
            continue
        unit = SUMMARY_UNITS.get(k, "-")
        text = f"{v:.6g}" if isinstance(v, float) else str(v)
        rows.append((k, text if v is None or unit == "-" else f"{text} {unit}"))
    if sys.stdout.isatty():
        from rich.console import Console
        from rich.table import Table

        t = Table(title=f"summary{f' ({out})' if out else ''}", show_header=False)
        for k, v in rows:
            t.add_row(k, v)
        Console().print(t)
    else:
        for k, v in rows:
            print(f"{k:>22}: {v}")


def _cmd_run(args) -> int:
    from tlsph.config import load_config

    # the config before the solver's modules (numba, h5py, scipy): a mistake in it is told in 0.3 s instead of 0.7 s
    cfg = load_config(args.spec, args.overrides)
    from tlsph.driver.runner import (body_model, check_memory, check_not_study, check_replace, default_out, kind_of,
                                     prepare_out, run)
    from tlsph.problem.build import build
    from tlsph.problem.methods import method_of

    problem = build(cfg)  # the run's one derivation of the config: the run below takes it
    d = problem.derived
    check_memory(cfg, d)
    # a body's conditions are checked on its particles, before anything is written
    model = body_model(cfg, problem, args.threads) if kind_of(problem).model_first else None
    out = prepare_out(default_out(cfg) if args.out is None else args.out)
    if not args.force and not args.resume:
        check_not_study(out)  # before any output; both checked again when the run holds the folder's lock
        check_replace(out, cfg)
    for line in _velocity_block(cfg, d):
        log.info(line)
    if model is not None:
        b = problem.body
        log.detail(f"{cfg.case or 'run'}: {b.body.dim}D SPH body ({cfg.body.shape or cfg.body.file}), "
                   f"{model.counts['n_free']} particles and {model.counts['n_driven']} in boundary layers, "
                   f"dp = {model.dp:.4g} mm, h = {d.h:.4g} mm; time step at most {d.dt_max:.4g} s, at least "
                   f"{cfg.output.end_time / d.dt_max:.0f} steps to {cfg.output.end_time:g} s; config hash {cfg.hash}")
    else:
        what = method_of(cfg.solver.method).text(d)
        log.detail(f"{cfg.case or 'run'}: {cfg.geometry.dimension}D {cfg.solver.method.upper()}, {what}; time step "
                   f"at most {d.dt_max:.4g} s, at least {cfg.output.end_time * d.t_c / d.dt_max:.0f} steps to "
                   f"{cfg.output.end_time:g} L/c_e; config hash {cfg.hash}")
    log.detail(f"output {out}; numba threads {_threads_text(args)}")
    prog = _Progress(cfg.output.end_time, cfg.case or "run", args.quiet)
    interrupted = None
    try:
        res = run(cfg, out=out, progress=prog, n_threads=args.threads, resume=args.resume, problem=problem,
                  force=args.force, model=model)
    except Interrupted as e:
        if e.result is None:
            raise
        res, interrupted = e.result, e
    finally:
        prog.close()
    if args.quiet:
        print(_run_line(out, res.summary))  # the final result line
    else:
        print_summary(res.summary, out)
    for name in sorted(p.name for p in out.iterdir() if p.is_file() and not p.name.startswith(".")):
        log.detail(f"  {out / name}: {(out / name).stat().st_size} bytes")
    status = res.summary["status"]
    if status != "complete":
        _err(f"run {status}: {res.summary.get('error')}" + (
            f"; `tlsph run ... --resume --out {out}` continues it" if status == "interrupted" else ""))
    if interrupted is not None:
        return 128 + interrupted.signum
    return EXIT_FAILED if status == "failed" else 0


def _cmd_sweep(args) -> int:
    from tlsph.driver.sweep import load_sweep, run_sweep
    from tlsph.io.folder import read_summary

    for key, v in (("--workers", args.workers), ("--threads-per-worker", args.threads_per_worker)):
        if v is not None and v < 1:
            raise InputError(key, v, "must be a positive integer")
    sw = load_sweep(args.file)
    serial = args.scheduler is None and args.workers == 1  # in this process: --threads applies
    tpw = args.threads_per_worker if args.threads_per_worker is not None else (args.threads if serial else None)
    res = run_sweep(sw, out=args.out, scheduler=args.scheduler, workers=args.workers, threads_per_worker=tpw,
                    progress=not args.quiet, force=args.force)
    for e in res.manifest:  # --verbose: per-run detail
        summary = {"status": e.status} if e.status != "complete" else (read_summary(e.folder) or {})
        log.detail(_run_line(e.folder, summary) + (" (reused)" if e.reused else ""))
    c = res.manifest.counts()
    bad = [e for e in res.manifest if e.status != "complete"]
    print(f"sweep {sw.name}: {len(res.manifest)} runs, {c['complete']} complete ({c['reused']} reused)"
          + "".join(f", {c[k]} {k}" for k in ("failed", "interrupted", "invalid", "cancelled") if c.get(k)))
    print(f"catalogue: {res.catalogue}")
    for f in res.figures:
        print(f"figure: {f}")
    for e in bad:
        _err(f"run {e.label} {e.status}: {e.error}")
    return 0 if not bad else EXIT_FAILED


def _cmd_catalogue(args) -> int:
    from tlsph.driver.sweep import DEFAULT_TABLE_KEYS, catalogue_meta, column_label, load_catalogue, query

    df = load_catalogue(args.dir)
    meta = catalogue_meta(args.dir)
    if args.where is not None:
        df = query(df, args.where)
    if args.csv is not None:
        if args.csv == "-":
            df.to_csv(sys.stdout, index=False)
        else:
            from tlsph.io.atomic import atomic_path

            with atomic_path(Path(args.csv)) as tmp:  # a full disk: exit 1 naming the file, no partial CSV left
                df.to_csv(tmp, index=False)
            print(f"{len(df)} rows written to {args.csv}", file=sys.stderr)
        return 0
    if args.columns:
        cols = [c.strip() for c in args.columns.split(",") if c.strip()]
        unknown = [c for c in cols if c not in df.columns]
        if unknown:
            raise InputError("--columns", unknown[0], f"is not a column; the catalogue has {', '.join(df.columns)}")
    else:
        keys = list(meta.get("figures") or DEFAULT_TABLE_KEYS)
        cols = list(meta.get("params", [])) + ["run", "status"] + keys + ["wall_s", "jit_s"]
        if "error" in df.columns and df["error"].notna().any():
            cols.append("error")
        cols = [c for c in dict.fromkeys(cols) if c in df.columns]
    if df.empty:
        print("(no runs match)" if args.where else "(no runs)")
        return 0
    # the units written with the catalogue (one of an older tlsph has none: the schema's and the summary's)
    table = df[cols].rename(columns=lambda c: column_label(c, units=meta.get("units")))
    print(table.to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
