"""The ``epa`` command line.

    epa modes MODEL.toml --count N [--json]                 a component's modes
    epa modes SYSTEM.toml --at clock=60 --count N [--json]  a system's modes and gains at an angle
    epa reduce SYSTEM.toml --out DIR [--methods ...] [--projection ...] [--force]
               [--workers N | --scheduler ADDRESS] [--threads N]
    epa evaluate DIR --at NAME=VALUE[,NAME=VALUE] [--method M] [--json]
    epa export DIR --at ... --method M --format mat|npz|op4|vtu --out FILE
    epa galileo [--size paper|small|medium|large] [--out DIR] [--write-model DIR]

Bad input (a :class:`fe.ModelError` or ``ValueError``) prints ``epa: error: ...`` on stderr,
nothing on stdout, and exits with code 2; warnings go to stderr as ``epa: warning: ...`` and, with
``--json``, into the ``warnings`` field too. ``--json`` output is strict JSON
(:func:`reduction.jsonsafe.to_json`: a number that could not be computed is ``null``, with a
note). Anything else that goes wrong is a bug: ``epa: internal error: TYPE: MESSAGE`` and a
request to report it, exit code 3 (``EPA_DEBUG=1`` shows the traceback). A closed output pipe
(``epa modes ... | head``) ends the command quietly.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import re
import sys
import traceback
import warnings
from pathlib import Path

import numpy as np

from fe import ModelError
from fe.resources import STUDY_BYTES_PER_DOF, keep_freed_memory

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 2, 3
BUG_HINT = ("epa: this is a bug in epa, not in your input: please report it with the command "
            "line and the input files (run with EPA_DEBUG=1 to see the traceback)")
FORMATS = ("mat", "npz", "op4", "vtu")


def main(argv=None) -> int:
    """Run ``epa`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    No traceback reaches the user: bad input (and memory that runs out) is exit 2, an
    unexpected exception exit 3.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        _check_environment()
        with _epa_warnings():
            code = args.run(args)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_OK
    except (ModelError, ValueError, OSError) as e:
        print(f"epa: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("epa: interrupted", file=sys.stderr)
        return 130
    except MemoryError as e:  # a request too large for the memory at hand, not a bug
        print(f"epa: error: {_out_of_memory(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - the guard: a bug, reported as one
        if os.environ.get("EPA_DEBUG", "") not in ("", "0"):
            traceback.print_exc()
        print(f"epa: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        print(BUG_HINT, file=sys.stderr)
        return EXIT_INTERNAL


def _out_of_memory(e: MemoryError) -> str:
    """The message of a ``MemoryError`` the estimates before the work did not foresee (a
    ``ulimit -v`` or a container's limit met inside a solver library, other processes'
    memory): what could not be allocated and what limits this process."""
    from .factor import memory_limit

    have, limit = memory_limit()
    what = str(e).strip() or "an allocation failed"
    tail = f" ({limit} {have / 2**30:.1f} GiB)" if have is not None else ""
    return (f"out of memory: {what}{tail}; ask for fewer modes or configurations, a smaller "
            "model or fewer --workers")


@contextlib.contextmanager
def _epa_warnings():
    """Python warnings on stderr as ``epa: warning: ...``, as the command's own (not as
    ``path/to/module.py:123: UserWarning: ...`` and the source line)."""
    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"epa: warning: {message}", file=sys.stderr if file is None else file)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = shown


def _check_environment() -> None:
    """``EPA_FACTOR`` and ``EPA_SPMM``, where set, name a backend that exists here, and
    ``EPA_SOLVE_THREADS``, ``EPA_SWEEP_STREAMS`` are counts (``EPA_WORKER_WAIT`` seconds):
    checked before any work, since a small model never reaches the code that reads them (a
    bad value would be ignored) and a large one would reach it only after its files were
    read."""
    # counts read deep inside a run (a small model never reads EPA_SOLVE_THREADS: 'abc' was
    # ignored there, and a ValueError naming nothing on a large one; -3 streams were one)
    for var, low in (("EPA_SOLVE_THREADS", 0), ("EPA_SWEEP_STREAMS", 1)):
        text = os.environ.get(var, "").strip()
        if text and not (text.isdigit() and int(text) >= low):
            raise ModelError(f"{var}={text!r}: expected a whole number >= {low}")
    if os.environ.get("EPA_WORKER_WAIT", "").strip():
        from .distributed import worker_wait_s

        worker_wait_s()
    if not any(os.environ.get(v, "").strip() for v in ("EPA_FACTOR", "EPA_SPMM")):
        return  # the common case imports nothing
    from .factor import resolve_backend, spmm_backend

    resolve_backend()
    spmm_backend()


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null, so that the interpreter's last flush does
    not complain (the Python documentation's recipe for SIGPIPE)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # a stdout without a file descriptor
        pass


class _StoreOnce(argparse._StoreAction):
    """argparse's ``store``, but an option given twice is an error: argparse keeps the last
    value, and ``--at a=0 --at a=10`` ran at 10 without a word."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(self, "_given", False) and option_string:
            parser.error(f"{option_string} given twice: give it once")
        self._given = True
        super().__call__(parser, namespace, values, option_string)


class _Parser(argparse.ArgumentParser):
    """An argument parser (and its subcommands' parsers) whose options are stored once."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("action", None, _StoreOnce)
        self.register("action", "store", _StoreOnce)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="epa", description="Sparse FE model reduction (P&A / EP&A) of articulated structures.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _modes_parser(sub)
    _reduce_parser(sub)
    _evaluate_parser(sub)
    _export_parser(sub)
    _galileo_parser(sub)
    return parser


def _modes_parser(sub) -> None:
    p = sub.add_parser("modes", help="lowest modes of a component or system file",
                       description="Lowest modes (rigid-body modes included) of a component "
                                   "TOML file or Nastran deck, with its mass properties and "
                                   "model checks, or of a system file at a configuration, with "
                                   "its gains.",
                       epilog="The sparse factorisation is the fastest one installed (PARDISO, "
                              "CHOLMOD, SuperLU); the environment variable "
                              "EPA_FACTOR=pardiso|cholmod|superlu|auto chooses it.")
    p.add_argument("model", metavar="MODEL",
                   help="component (or system) TOML file, a Nastran bulk-data deck (.bdf, .dat, "
                        ".nas, .blk, .bulk) or an Abaqus .inp with sections")
    p.add_argument("--count", "-n", type=int, default=None,
                   help="number of modes (default 20; a Nastran deck without it: the modes its "
                        "EIGRL or EIGR asks for, as the case control's METHOD selects)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--frequency", type=float, default=None, metavar="HZ",
                   help="place the eigensolver's shift near this frequency (default: automatic)")
    p.add_argument("--at", default=None, metavar="NAME=DEG[,NAME=DEG]",
                   help="configuration of a system file, every parameter, e.g. clock=60 "
                        "(default: all zero)")
    p.set_defaults(run=_modes)


def _reduce_parser(sub) -> None:
    r = sub.add_parser("reduce", help="P&A / EP&A reduction of a system file",
                       description="Full order at every design and evaluate configuration, "
                                   "composite mode set, P&A and EP&A reductions, comparisons; "
                                   "writes DIR/summary.json, DIR/report.md, Bode plots and the "
                                   "reduced models under DIR/reduced/<method>/ (staged, then "
                                   "swapped in as a whole).")
    r.add_argument("system", metavar="SYSTEM.toml")
    r.add_argument("--out", required=True, metavar="DIR")
    r.add_argument("--methods", default=None,
                   help="comma-separated: pa, epa-system, epa-component, cb (Craig-Bampton) "
                        "(default: the system file's [reduction] methods, else pa, epa-system "
                        "and epa-component)")
    r.add_argument("--projection", default=None,
                   help="own (default) or a design configuration such as clock=300")
    r.add_argument("--count", type=int, default=None,
                   help="flexible modes kept per design configuration (by MIC)")
    r.add_argument("--cb-modes", type=int, default=None, metavar="N",
                   help="Craig-Bampton: fixed-interface modes per component (a band: "
                        "cb_modes = { band_hz = [low, high] } in [reduction])")
    _output_options(r)
    _sweep_options(r)
    r.set_defaults(run=_reduce)


def _sweep_options(p) -> None:
    d = p.add_mutually_exclusive_group()
    d.add_argument("--workers", type=int, default=None, metavar="N",
                   help="run the full-order configurations on a local Dask cluster of N worker "
                        "processes (needs the dask extra: pip install 'epa-reduction[dask]')")
    d.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run them on a running Dask scheduler (dask-jobqueue, dask-mpi, "
                        "Kubernetes), e.g. tcp://10.0.0.5:8786")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="threads per configuration (MKL, OpenBLAS, concurrent component solves); "
                        "with --workers the default is the cores divided among the workers, "
                        "with --scheduler 1; a serial run with the same count gives the same bits")


def _output_options(p) -> None:
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--force", action="store_true",
                   help="replace an --out folder that is not an earlier epa output")


def _evaluate_parser(sub) -> None:
    e = sub.add_parser("evaluate", help="a saved reduced model at any configuration",
                       description="Reassemble the reduced models that `epa reduce --out DIR` "
                                   "saved at a configuration and print their frequencies and "
                                   "gains; no full-order model is read.")
    e.add_argument("dir", metavar="DIR", help="an `epa reduce` output folder (or one method's)")
    e.add_argument("--at", default=None, metavar="NAME=DEG[,NAME=DEG]",
                   help="the configuration: every articulation parameter, e.g. clock=75")
    e.add_argument("--method", default=None, help="one method (default: all in DIR)")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.set_defaults(run=_evaluate)


def _export_parser(sub) -> None:
    x = sub.add_parser("export", help="a saved reduced model for other tools",
                       description="Write a saved reduced model at a configuration: a MATLAB "
                                   "state space (.mat), our .npz state space, the reduced "
                                   "matrices for Nastran (.op4) or mode shapes for ParaView "
                                   "(.vtu: needs the system's files).")
    x.add_argument("dir", metavar="DIR")
    x.add_argument("--at", default=None, metavar="NAME=DEG[,NAME=DEG]")
    x.add_argument("--method", required=True)
    x.add_argument("--format", required=True, choices=FORMATS)
    x.add_argument("--out", required=True, metavar="FILE")
    x.add_argument("--outputs", default="displacement",
                   choices=("displacement", "velocity", "acceleration"),
                   help="the kind of every output of the state space (default displacement)")
    x.add_argument("--system", default=None, metavar="SYSTEM.toml",
                   help=".vtu: the system file (default: the one the model was reduced from)")
    x.add_argument("--modes", type=int, default=None, help=".vtu: flexible modes (default 12)")
    x.set_defaults(run=_export)


def _galileo_parser(sub) -> None:
    g = sub.add_parser("galileo", help="the Galileo-class benchmark",
                       description="Build the Galileo-class dual-spin spacecraft and run the "
                                   "paper's experiment: own-configuration projection and the "
                                   "paper's variant (projection at 300 deg).")
    g.add_argument("--size", default="small",
                   help="paper (~300 DOFs), small (~1e4), medium (~1e5), large (~1e6), or an "
                        "integer refinement level (default small)")
    g.add_argument("--out", default="galileo-out", metavar="DIR")
    g.add_argument("--write-model", default=None, metavar="DIR",
                   help="write the model as mesh + TOML files (DIR/system.toml) and stop (into "
                        "a folder that is not empty only with --force)")
    g.add_argument("--no-paper-variant", action="store_true",
                   help="skip the second study (projection at 300 deg)")
    g.add_argument("--zeros-at", choices=["all", "design", "none"], default="all",
                   help="full-order transmission zeros at all angles (default), design angles "
                        "only or none")
    g.add_argument("--evaluate-step", type=float, default=15.0, metavar="DEG",
                   help="check the reduced models every DEG degrees between the design angles "
                        "(default 15)")
    _output_options(g)
    _sweep_options(g)
    g.set_defaults(run=_galileo)


def _progress(msg: str) -> None:
    print(f"epa: {msg}", file=sys.stderr, flush=True)


# -- epa reduce / epa galileo --------------------------------------------------------------------
@contextlib.contextmanager
def _sweeps(args, recipe):
    """The sweep factory of ``--workers``/``--scheduler`` (a Dask cluster for the block), or
    ``None`` (serial, under ``--threads`` if given)."""
    from .factor import cpu_count, pinned_threads

    if args.threads is not None and args.threads < 1:
        raise ModelError(f"--threads must be >= 1, got {args.threads}")
    if args.threads is not None and args.scheduler is None and args.threads > cpu_count():
        # more threads than cores here only oversubscribe them (a remote scheduler's workers
        # run on their own machines: not checked)
        print(f"epa: warning: --threads {args.threads}: this machine has {cpu_count()} "
              f"core(s); using {cpu_count()}", file=sys.stderr)
        args.threads = cpu_count()
    if args.workers is not None and args.workers > cpu_count():
        # a LocalCluster's workers share this machine's cores, and each loads the system and
        # factorises its components: beyond the cores they only multiply the memory
        # (--workers 1000000000 ran the machine out of memory, killed by the kernel)
        print(f"epa: warning: --workers {args.workers}: this machine has {cpu_count()} "
              f"core(s); using {cpu_count()}", file=sys.stderr)
        args.workers = cpu_count()
    if args.workers is None and args.scheduler is None:
        with pinned_threads(args.threads):
            yield None
        return
    from .distributed import DaskSweep, cluster

    threads = args.threads or (max(1, cpu_count() // args.workers) if args.workers else 1)
    with cluster(args.workers, args.scheduler, threads, progress=_progress) as client:
        _progress(f"dask: {len(client.scheduler_info().get('workers', {}))} workers at "
                  f"{client.scheduler.address}, {threads} thread(s) each")
        yield functools.partial(DaskSweep, client=client, recipe=recipe(), threads=threads)


def _reduce(args) -> int:
    from .io import read_system
    from .report import check_output, write_outputs
    from .settings import settings_of
    from .study import run_study

    system = read_system(args.system)
    # (fe.resources: freed blocks reused, not faulted in afresh, for a model small beside the
    # memory)
    keep_freed_memory(system.p * BYTES_PER_DOF)
    overrides = {"projection": args.projection, "count": args.count, "cb_modes": args.cb_modes}
    if args.methods is not None:
        overrides["methods"] = [m.strip() for m in args.methods.split(",") if m.strip()]
    settings = settings_of(system, overrides)  # every setting checked before any solve
    if args.cb_modes is not None and "cb" not in settings.methods:
        raise ModelError(f"{system.source}: --cb-modes {args.cb_modes}: applies to method cb, "
                         f"which this run does not build (methods: {', '.join(settings.methods)})")
    if args.projection is not None and set(settings.methods) <= {"cb"}:
        raise ModelError(f"{system.source}: --projection {args.projection}: Craig-Bampton "
                         "projects no system mode; it applies to pa, epa-system and "
                         "epa-component, which this run does not build")
    check_output(args.out, args.force, system.files)
    from .distributed import SystemRecipe

    if not args.no_plots:
        from .canvas import preload

        preload()  # (matplotlib imported beside the study, not after it)
    with _sweeps(args, lambda: SystemRecipe.of_file(args.system, system.file_sha256)) as factory:
        study = run_study(system, overrides, _progress, sweep_factory=factory)
    write_outputs(study, args.out, plots=not args.no_plots, force=args.force)
    _progress(f"wrote {Path(args.out) / 'summary.json'} and {Path(args.out) / 'report.md'} "
              f"({study.timings_s['total']:.1f} s)")
    return EXIT_OK


def _check_write_model_only(args) -> None:
    """``--write-model`` writes the model files and runs nothing: the study's options with it
    are errors (``--out gx`` was never written, ``--evaluate-step 30`` not in the files)."""
    given = [opt for opt, on in (
        ("--out", args.out != "galileo-out"), ("--evaluate-step", args.evaluate_step != 15.0),
        ("--zeros-at", args.zeros_at != "all"), ("--no-plots", args.no_plots),
        ("--no-paper-variant", args.no_paper_variant),
        ("--threads", getattr(args, "threads", None) is not None),
        ("--workers", getattr(args, "workers", None) is not None),
        ("--scheduler", getattr(args, "scheduler", None) is not None)) if on]
    if given:
        raise ModelError(f"{' and '.join(given)}: --write-model writes the model's files and "
                         "runs no study, so it reads no study option (run epa reduce on the "
                         "written system.toml with its own options)")


def _galileo(args) -> int:
    from examples.galileo.model import write_model
    from examples.galileo.report import galileo_job

    need = _check_size(args.size)
    if args.write_model:
        _check_write_model_only(args)
        _check_model_folder(Path(args.write_model), args.force)
        write_model(args.size, args.write_model)
        _progress(f"wrote {Path(args.write_model) / 'system.toml'} and its components")
        return EXIT_OK
    if not (np.isfinite(args.evaluate_step) and 0 < args.evaluate_step <= 360):
        raise ModelError(f"--evaluate-step must be in (0, 360] degrees, got {args.evaluate_step}")
    if 360.0 / args.evaluate_step > MAX_EVALUATED_ANGLES:
        # (1e-9 asked numpy for 3.6e11 angles: a MemoryError, exit 3)
        raise ModelError(f"--evaluate-step {args.evaluate_step:g}: gives "
                         f"{360.0 / args.evaluate_step:.3g} angles, each a full-order solve; "
                         f"give a step of at least {360.0 / MAX_EVALUATED_ANGLES:g} degrees")
    if min(args.evaluate_step % 60.0, 60.0 - args.evaluate_step % 60.0) < 1e-9:
        # (every in-between angle would be a design angle: an error about a file not written)
        raise ModelError(f"--evaluate-step {args.evaluate_step:g}: every angle of that step is "
                         "one of the design angles (0, 60, ..., 300): give a step that leaves "
                         "angles between them (the default 15)")
    from examples.galileo.model import galileo_system
    from reduction.distributed import SystemRecipe

    keep_freed_memory(need)  # (fe.resources: for a model small beside the memory)

    with _sweeps(args, lambda: SystemRecipe(galileo_system, (args.size,))) as factory:
        summary = galileo_job(args.size, args.out, _progress,
                              paper_variant=not args.no_paper_variant, plots=not args.no_plots,
                              zeros_at=args.zeros_at, evaluate_step=args.evaluate_step,
                              force=args.force, sweep_factory=factory)
    _progress(f"wrote {Path(args.out) / 'report.md'} ({summary['timings_s']['total']:.1f} s)")
    return EXIT_OK


MAX_EVALUATED_ANGLES = 3600  # --evaluate-step 0.1: 3,600 full-order configurations

# the Galileo model's size: DOFs ~ 260 level^2, memory ~ 15 kB a DOF (`large`, level 62: 1e6
# DOFs, 14.5 GiB at its peak)
DOFS_PER_LEVEL2, BYTES_PER_DOF = 260, STUDY_BYTES_PER_DOF


def _check_size(size: str) -> float:
    """A refinement level whose model cannot fit in the memory this process may use
    (:func:`reduction.factor.memory_limit`) is an error before any work (``--size 10000``
    was killed by the kernel, with no message; so was ``--size 99``, 2.6e6 DOFs, against
    twice the memory: 24 GB in use after 3 minutes, fuzz round 20). Returns the estimate
    (bytes)."""
    from examples.galileo.model import level_of

    from .factor import memory_limit

    level = level_of(size)
    need = DOFS_PER_LEVEL2 * level**2 * BYTES_PER_DOF
    have, limit = memory_limit()
    if have is not None and need > have:  # (None: not on this system, no check)
        raise ModelError(f"--size {size}: refinement level {level} is about "
                         f"{DOFS_PER_LEVEL2 * level**2:.2g} DOFs, which need about "
                         f"{need / 2**30:.0f} GiB; {limit} {have / 2**30:.0f} GiB")
    return need


def _check_model_folder(d: Path, force: bool) -> None:
    """``--write-model DIR`` writes system.toml and the component files into DIR: a folder that
    is not empty is written into only when it holds an earlier Galileo model (as ``--out``
    replaces an earlier output), or with ``--force`` (another model's system.toml was
    overwritten without a word)."""
    if d.exists() and not d.is_dir():
        raise ModelError(f"{d}: --write-model exists and is not a folder")
    if d.is_dir() and not force and any(d.iterdir()) and not _galileo_model_folder(d):
        raise ModelError(f"{d}: --write-model: the folder is not empty and holds no earlier "
                         "Galileo model (its system.toml), and its files would be overwritten: "
                         "give --force, or another folder")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:  # (was the bare '[Errno 2] No such file or directory: ...')
        raise ModelError(f"{d}: --write-model: cannot create the folder "
                         f"({e.strerror or e})") from None


def _galileo_model_folder(d: Path) -> bool:
    """``d/system.toml`` is one ``--write-model`` wrote (its first line says so)."""
    try:
        with open(d / "system.toml", encoding="utf-8", errors="replace") as f:
            return "(written by examples.galileo)" in f.readline()
    except OSError:
        return False


# -- epa evaluate / epa export -------------------------------------------------------------------
def _models(args) -> dict:
    from .export import open_reduced

    models = open_reduced(args.dir, bases=getattr(args, "format", None) == "vtu")
    if args.method is not None:
        if args.method not in models:
            raise ModelError(f"{args.dir}: --method {args.method!r}: not among the saved models "
                             f"({', '.join(models)})")
        models = {args.method: models[args.method]}
    return models


def _config(args, model) -> dict:
    from .settings import complete_configuration, parse_configuration

    if args.at is None or (not str(args.at).strip() and not model.parameters):
        if model.parameters:
            raise ModelError(f"{args.dir}: --at is required: give every articulation "
                             f"parameter of the model ({', '.join(model.parameters)}), e.g. "
                             f"--at {','.join(f'{p}=0' for p in model.parameters)}")
        return {}  # (a system without articulations: --at had been required, and refused)
    config = parse_configuration(args.at, model.parameters, str(args.dir), "--at")
    # (a missing parameter was named by the model's at(), with no file in the message)
    return complete_configuration(config, model.parameters, f"{args.dir}: --at {args.at}")


def _evaluate(args) -> int:
    from .jsonsafe import dumps
    from .study import gain_dict

    models = _models(args)
    out = {"at": None, "methods": {}}
    for method, model in models.items():
        rs = model.at(_config(args, model))
        out["at"] = rs.config
        out["methods"][method] = {"dofs": rs.n, "rigid_body_modes": rs.rigid_body_modes,
                                  "frequencies_hz": rs.frequencies_hz.tolist(),
                                  "pseudo_static_gain": gain_dict(model.topology, rs.gain())}
    if args.json:
        print(dumps(out, indent=2))
        return EXIT_OK
    print(f"at {', '.join(f'{k} = {v:g} deg' for k, v in out['at'].items())}")
    for method, r in out["methods"].items():
        f = np.asarray(r["frequencies_hz"][r["rigid_body_modes"]:])
        print(f"{method}: {r['dofs']} DOFs, {r['rigid_body_modes']} rigid-body modes; flexible "
              f"[Hz]: {', '.join(f'{x:.6g}' for x in f[:12])}{' ...' if len(f) > 12 else ''}")
        for o, row in r["pseudo_static_gain"].items():
            for i, v in row.items():
                print(f"  pseudo-static gain {o} / {i}: {v:.6e}")
    return EXIT_OK


def _not_an_input(model, targets, system=None) -> None:
    """None of ``targets`` is a file the system was read from (its provenance's, or
    ``system``'s): ``epa export --out system.toml`` wrote VTU over the system file, exit 0."""
    from .export import saved_files

    prov = model.provenance or {}
    inputs = set()
    placed = saved_files(prov)
    if placed is not None:  # (a component file in a subfolder was taken as beside the system's)
        inputs |= {p.resolve() for p in placed}
    if prov.get("source_path"):
        base = Path(prov["source_path"]).parent
        inputs |= {(base / Path(name).name).resolve() for name in prov.get("files") or {}}
        inputs.add(Path(prov["source_path"]).resolve())
    if system is not None:
        inputs |= {Path(f).resolve() for f in getattr(system, "files", []) or []}
    for f in targets:
        if f.resolve() in inputs:
            raise ModelError(f"{f}: --out: is a file the system was read from; give a new file")


def _mesh_suffixes() -> set:
    """The file suffixes meshio takes for a mesh format (``.vtk``, ``.msh``, ``.xdmf``, ...)."""
    try:
        from meshio._helpers import extension_to_filetypes
    except ImportError:  # (a meshio without the table: the usual ones)
        return {".vtk", ".msh", ".xdmf", ".xmf", ".inp", ".bdf", ".nas", ".stl", ".obj", ".ply"}
    return set(extension_to_filetypes)


def _export(args) -> int:
    from . import export

    _check_export_options(args)
    (model,) = _models(args).values()
    rs = model.at(_config(args, model))
    out = Path(args.out)
    if not out.resolve().parent.is_dir():
        raise ModelError(f"{out}: --out: its folder does not exist")
    named = out.suffix.lower().lstrip(".")
    if named in ("mat", "npz", "op4", "vtu") and named != args.format:
        # (a zip archive named x.mat, which MATLAB's load then refuses)
        raise ModelError(f"{out}: --out: its suffix .{named} names the {named} format, and "
                         f"--format is {args.format}: give the file a .{args.format} name or "
                         f"--format {named}")
    side = Path(f"{out}.json")  # op4 and vtu write this sidecar after the file itself
    results = Path(args.dir).resolve()
    if (results / "model.json").is_file() and results.parent.name == "reduced" and \
            (results.parent.parent / "summary.json").is_file():
        # one method's folder of a results folder: the whole folder is the results (--out
        # DIR/summary.json or a sibling method's npz was written over, exit 0)
        results = results.parent.parent
    for f in (out, side) if args.format in ("op4", "vtu") else (out,):
        if f.is_dir():  # checked first: the file without its sidecar would be half a result
            raise ModelError(f"{f}: --out: is a folder; give the file to write")
        if f.exists() and results in f.resolve().parents:
            # (a model's own file: --out DIR/reduced/pa/link1.npz left a model no one can read)
            raise ModelError(f"{f}: --out: is a file of the reduced results in {results}; "
                             "give a new file")
        if f.exists() and not f.is_file():
            raise ModelError(f"{f}: --out: is not a regular file (a device, pipe or socket)")
    _not_an_input(model, (out, side))
    if args.format == "vtu" and named != "vtu" and f".{named}" in _mesh_suffixes():
        # (VTU's XML under .vtk, .msh or .xdmf: written with exit 0, and meshio and ParaView
        # then read it as that format and fail, 'Illegal VTK header': fuzz round 17)
        raise ModelError(f"{out}: --out: its suffix .{named} names another mesh format than "
                         "--format vtu writes: give the file a .vtu name")
    if args.format == "vtu":
        from .io import read_system

        system = read_system(args.system) if args.system else _reduced_from(model)
        _not_an_input(model, (out, side), system)
        export.check_belongs(model, system)
        export.write_vtu(model, rs, system, out, args.modes)
    elif args.format == "op4":
        export.write_op4(model, rs, out)
    else:
        ss = rs.state_space(args.outputs)
        (export.write_mat if args.format == "mat" else export.save_state_space)(
            ss, out, model.provenance)
    _progress(f"wrote {out}")
    return EXIT_OK


def _reduced_from(model):
    """The system ``model`` was reduced from, for ``--format vtu`` without ``--system``: the
    built-in Galileo model rebuilt from its size (``<galileo small>``), else the system file by
    the absolute path recorded at the reduction (``source_path``), else as it was given then
    (relative to this folder: run elsewhere, it was not found)."""
    from .io import read_system

    prov = model.provenance
    src = str(prov.get("source", ""))
    m = re.fullmatch(r"<galileo (\S+)>", src)
    if m:
        from examples.galileo.model import galileo_system

        return galileo_system(m.group(1))
    path = prov.get("source_path")
    if isinstance(path, str) and Path(path).is_file():  # (before a same-named file here)
        return read_system(path)
    return read_system(src)


def _check_export_options(args) -> None:
    """Options that only one format reads are errors with the others (never silently ignored:
    an op4 of displacement rows asked for as velocity would be a wrong model)."""
    if args.outputs != "displacement" and args.format not in ("mat", "npz"):
        raise ModelError(f"--outputs {args.outputs}: applies to --format mat and npz (a state "
                         f"space), not to {args.format}")
    if args.format != "vtu":
        given = [o for o, v in (("--system", args.system), ("--modes", args.modes)) if v is not None]
        if given:
            raise ModelError(f"{' and '.join(given)}: only --format vtu reads "
                             f"{'them' if len(given) > 1 else 'it'}, not {args.format}")
    elif args.modes is not None and args.modes < 1:
        raise ModelError(f"--modes must be >= 1, got {args.modes}")


# -- epa modes -----------------------------------------------------------------------------------
def _modes(args) -> int:
    from .jsonsafe import to_json

    if args.count is not None and args.count < 1:
        raise ModelError(f"--count must be >= 1, got {args.count}")
    if args.frequency is not None and not (np.isfinite(args.frequency) and args.frequency > 0):
        raise ModelError(f"--frequency must be > 0, got {args.frequency}")
    from fe.nastran import is_deck as is_nastran

    path = Path(args.model)
    is_deck = path.suffix.lower() == ".inp" or (  # an Abaqus or Nastran deck: a component
        path.suffix.lower() != ".toml" and is_nastran(path))
    spec = {} if is_deck else _read_toml(path)
    if "components" in spec:
        result = _system_modes(args)
    elif args.at is not None:  # a component has no articulation: --at would be ignored
        raise ModelError(f"{path}: --at {args.at}: a component file has no articulation "
                         "parameters (--at is for a system file)")
    else:
        result = _component_modes(args)
    for w in result["warnings"]:
        print(f"epa: warning: {w}", file=sys.stderr)
    if args.json:
        print(to_json(result, indent=2))
    else:
        print(_table(result))
    return EXIT_OK


def _read_toml(path: Path) -> dict:
    from fe.io import read_toml

    return read_toml(path)


def _messages(caught) -> list[str]:
    return list(dict.fromkeys(str(w.message) for w in caught))


DEFAULT_COUNT = 20
"""``epa modes``' number of modes without ``--count`` (and without a deck's EIGRL)."""

# a residual ||K x - w M x|| / ||K x|| above this is no mode at all (its frequency may be off by
# a percent), where one above the solver's 1e-6 but below this is reported with a warning
NOT_A_MODE = 1e-3


def _solve(K, M, count, frequency, source: str, rigid_count: int | None = None):
    """``reduction.eigen.modes`` and the warnings to pass on: modes whose residuals the solver
    finds too large, though below :data:`NOT_A_MODE`, are still reported (with a warning); an
    eigensolve that fails or returns no modes (``--frequency 1000`` on a rotor whose modes
    start at 0.7 Hz: residuals of 1.06, exit 0) is an error, and so is a pencil whose scale
    makes it meaningless (``eigen.ScaleError``) or a request that cannot fit in memory."""
    from .eigen import ModeMemoryError, ScaleError, modes

    kw = {} if frequency is None else {"frequency": frequency}
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            md = modes(K, M, count, rigid_count=rigid_count, **kw)
        return md, _messages(caught)
    except (ScaleError, ModeMemoryError) as e:
        raise ModelError(f"{source}: {e}") from None
    except (RuntimeError, np.linalg.LinAlgError) as e:
        partial = getattr(e, "modes", None)
        if partial is not None and float(np.max(partial.residuals)) > NOT_A_MODE:
            hint = ("; --frequency places the eigensolver's shift, which must lie near the "
                    "lowest flexible modes: give a lower one, or none" if frequency else "")
            raise ModelError(f"{source}: the eigensolver did not reach its accuracy: {e}"
                             f"{hint}") from None
        if partial is not None:
            return partial, [f"eigensolver accuracy: {e}"]
        if "not positive definite" in str(e) and "of B" in str(e):
            # (the dense path's eigh(M, K - sigma M): its B is the shifted stiffness)
            raise ModelError(f"{source}: the stiffness is indefinite: K - sigma M is not "
                             "positive definite at the eigensolve's shift (sigma < 0), so K "
                             "has a negative eigenvalue: a negative spring or direct input "
                             "term (DMIG, PARAM CK2 < 0), or a property so extreme that "
                             f"round-off makes K indefinite ({e})") from None
        raise ModelError(f"{source}: the eigensolve failed ({type(e).__name__}: {e}); is every "
                         "DOF given mass, is the model free of zero-stiffness mechanisms, and "
                         "is its stiffness free of negative springs and direct input terms "
                         "(an indefinite K)?") from None


def _count_with_mass(massive: int, n: int, count: int) -> tuple[int, list[str]]:
    """``count`` clamped to the DOFs that carry mass, and the warning that says so: a pencil
    whose ``M`` has rank ``r`` has ``r`` finite frequencies (the massless DOFs are static), so
    more modes asked for were garbage near 1e9 Hz, with residual warnings and exit 0.
    ``massive``: the rank of ``M`` (:func:`reduction.eigen.mass_rank`) of ``n`` DOFs."""
    if not 0 < massive < count:
        return count, []
    return massive, [f"--count {count} is more than the {massive} DOFs that carry mass (the "
                     f"rank of M): the model has {massive} finite-frequency modes (its "
                     f"{n - massive} DOFs without mass of their own are static), all of them "
                     "listed"]


def _count_for(n: int, count: int, what: str) -> tuple[int, list[str]]:
    """``count`` clamped to the ``n`` DOFs of the model, and the warning that says so."""
    if count <= n:
        return count, []
    return n, [f"--count {count} is more than the {what}'s {n} DOFs: all {n} modes are listed"]


def _check_rigid_mass(comp, where: str) -> None:
    """After a failed eigensolve: a free component whose rigid-body motions carry no mass
    somewhere (a point mass without inertia turns at no cost) has a singular pencil there,
    ``K x = M x = 0``: an error saying so (the solve's message asked about every DOF's mass)."""
    if comp.supported or comp.rigid or not comp.M.nnz:
        return
    w = np.linalg.eigvalsh(comp.mass_properties()["Mrr"])
    lost = int(np.sum(w <= 1e-12 * max(float(w.max()), 1e-300)))
    if lost:
        raise ModelError(f"{where}: {lost} of the component's 6 rigid-body motions carry no mass "
                         "(a point mass without inertia, a beam with lumped mass turning about "
                         "its axis): there K x = M x = 0 and the eigenproblem is singular; give "
                         "those motions mass (rotary inertia, consistent mass)")


def _rigid_count(comp) -> int | None:
    """How many motions of the one-body ``comp`` its supports leave unstrained (6 when free;
    :func:`reduction.system.supported_rigid_motions`), for the rigid/flexible split
    (``eigen.modes(rigid_count=)``); ``None`` for a component of several bodies or a rigid
    one."""
    if comp.bodies != 1 or comp.rigid or not comp.K.nnz:
        return None
    from .system import supported_rigid_motions

    return int(supported_rigid_motions(comp).shape[1])


def _component_modes(args) -> dict:
    from fe.checks import check_component, check_modes
    from fe.io import read_component
    from fe.nastran import eigen_selection

    comp = read_component(args.model)
    report = check_component(comp)
    expected = report["expected_rigid_body_modes"]
    # the rank of M first: both clamps said --count 240 after --count 300 (the DOFs' clamp),
    # and then that 120 were listed
    from .eigen import mass_rank

    massive = mass_rank(comp.M)  # (once: a graph and block eigenvalues over the whole M)
    request = comp.notes.get("nastran", {}).get("eigen_request") if args.count is None else None
    asked = args.count if args.count is not None else DEFAULT_COUNT if request is None else \
        (request["nd"] or DEFAULT_COUNT) + (expected or 0)
    count, notes = _count_with_mass(massive, comp.n, asked)
    ceiling = massive or comp.n  # (the pencil's finite modes: never more asked for)
    if not notes or count >= comp.n:  # (every DOF with mass: the DOFs' clamp says it)
        count, notes = _count_for(comp.n, asked, "component")
    if expected is not None and count < min(expected, ceiling):
        # (as for a system: every rigid-body mode listed, never 3 of the 6 reported as all)
        notes.append(f"--count {count} is below the component's {expected} rigid-body modes "
                     f"({report['parts']} free part(s)): the {expected} rigid-body modes are "
                     "listed")
        count = min(expected, ceiling)
    if request is not None:  # (the clamps' notes speak of a --count the user did not give)
        notes = []
    _check_idle_dofs(comp, str(args.model))
    free = _rigid_count(comp)
    try:
        md, solver_warnings = _solve(comp.K, comp.M, count, args.frequency, str(args.model),
                                     free)
        while request is not None and count < ceiling:
            # (more modes until the deck's range or count is covered, as Nastran's Lanczos
            # goes on until it is)
            chosen, complete = eigen_selection(request, md.frequencies_hz)
            if complete:
                break
            count = min(2 * count, ceiling)
            md, solver_warnings = _solve(comp.K, comp.M, count, args.frequency,
                                         str(args.model), free)
    except ModelError:
        _check_rigid_mass(comp, str(args.model))
        raise
    check_modes(report, comp, md, free_motions=free if comp.supported else None)
    listed = np.arange(len(md.frequencies_hz))
    selected_by = None
    if request is not None:
        listed, complete = eigen_selection(request, md.frequencies_hz)
        selected_by = _describe_request(request)
        if request["nd"] is not None and len(listed) < request["nd"]:
            notes.append(f"{selected_by} asks for {request['nd']} modes: the model has "
                         f"{len(listed)} in its range")
        elif not len(listed):
            notes.append(f"{selected_by}: the model has no mode in its range")
    elif md.n_rigid == count < comp.n and (expected is None or expected > count):
        notes.append(f"all {count} modes asked for are rigid-body modes"
                     + (f" (the component has {expected})" if expected else "")
                     + ": ask for more (--count) to reach the flexible ones")
    report["warnings"] = (notes + solver_warnings + comp.notes.get("warnings", [])
                          + report["warnings"])
    extra = {"nastran": comp.notes["nastran"]} if "nastran" in comp.notes else {}
    return {
        "model": str(args.model), "kind": "component", "name": comp.name,
        "dofs": int(comp.n), "rigid_body_modes": int(np.sum(listed < md.n_rigid)),
        "frequencies_hz": [float(f) for f in md.frequencies_hz[listed]],
        "max_residual": float(np.max(md.residuals[listed])) if len(listed) else 0.0,
        **({"modes_selected_by": selected_by,
            "rigid_body_modes_of_model": int(md.n_rigid)} if selected_by else {}),
        **{k: report[k] for k in ("mass", "mass_xyz", "mass_axes", "center_of_mass",
                                  "center_of_mass_xyz", "inertia", "parts", "bodies", "supported",
                                  "expected_rigid_body_modes", "warnings") if k in report},
        "mass_properties": mass_properties(comp), **extra,
    }


def _check_idle_dofs(comp, where: str) -> None:
    """DOFs with neither mass nor stiffness (zero diagonals of both) leave the pencil singular
    whatever the shift: an error naming them. A connection's GRID whose rotations only a rod
    reaches was 'the stiffness is indefinite ... a negative spring' (fuzz round 16)."""
    from fe import DOF_NAMES

    idle = np.flatnonzero(~(comp.M.diagonal() > 0) & ~(np.abs(comp.K.diagonal()) > 0))
    if not len(idle):
        return
    node, slot = np.nonzero(np.isin(comp.dofs, idle))
    named = ", ".join(f"{comp.node_label(int(n))} {DOF_NAMES[k]}"
                      for n, k in list(zip(node, slot, strict=True))[:6])
    held = {int(c.node) for c in comp.connections.values()} & {int(n) for n in node}
    why = " (a [[connection]] keeps its node's six DOFs, which AUTOSPC would otherwise " \
        "remove)" if held else ""
    raise ModelError(f"{where}: {len(idle)} DOF(s) have neither mass nor stiffness: {named}"
                     f"{' ...' if len(idle) > 6 else ''}: nothing determines their motion{why}; "
                     "give them stiffness or mass, or support them")


def _describe_request(request: dict) -> str:
    """``EIGRL 10 (V1 = 0.1 Hz, V2 = 100 Hz, ND = 12)``, its blank fields left out."""
    eigr = request["card"] == "EIGR"
    names = {"v1": "F1", "v2": "F2"} if eigr else {"v1": "V1", "v2": "V2"}
    fields = [f"{names[k]} = {request[k]:g} Hz" for k in ("v1", "v2") if request[k] is not None]
    if request["nd"] is not None:
        fields.append(f"ND = {request['nd']}")
    if eigr and request.get("method"):  # (the fields as MSC's table reads them for the method)
        fields.insert(0, request["method"])
    return f"{request['card']} {request['id']}" + (f" ({', '.join(fields)})" if fields else "")


def mass_properties(comp) -> dict:
    """The grid point weight generator's answer: mass, centre of mass, inertia about it.

    ``inertia`` is the tensor ``J = int (|r|^2 I - r r^T) dm`` about the centre of mass: its
    off-diagonal entries are ``-int x y dm`` etc. (Nastran's GPWG prints the products of
    inertia ``I(S)`` with the opposite sign, its ``MO`` matrix the tensor itself). With
    ``PARAM,GRDPNT`` the 6x6 rigid-body mass matrix ``MO`` about that point is added.

    A deck's ``PARAM,WTMASS`` is taken out, as the GPWG prints its weights (WTMASS "does not
    affect ... mass properties calculated by the Grid Point Weight Generator"): ``wtmass`` says
    by how much the analysis mass (the component's ``mass``, which the modes see) differs.
    """
    mp = comp.mass_properties()
    wt = float(comp.notes.get("nastran", {}).get("wtmass", 1.0) or 1.0)
    if wt != 1.0:
        mp = {**mp, **{k: np.asarray(mp[k], float) / wt
                       for k in ("mass", "inertia", "mass_xyz", "Mrr") if k in mp}}
    out = {"mass": float(mp["mass"]), "center_of_mass": [float(x) for x in mp["center"]],
           "inertia": np.asarray(mp["inertia"], float).tolist(),
           "inertia_convention": "tensor about the centre of mass, basic axes: off-diagonal "
                                 "= -(product of inertia), e.g. J_xy = -int x y dm"}
    if not mp["isotropic"]:  # (scalar masses: GPWG's masses and centres by direction)
        from fe.checks import _rows

        out["mass_xyz"] = [float(x) for x in mp["mass_xyz"]]
        out["center_of_mass_xyz"] = _rows(mp["center_xyz"])
        if not np.allclose(mp["mass_axes"], np.eye(3)):
            out["mass_axes"] = _rows(mp["mass_axes"])
    g = comp.notes.get("grdpnt")
    if g is not None:
        from fe.component import rigid_motion

        Mrr = mp["Mrr"]
        # rigid motion about the point -> about the origin: t_O = t_P + theta x (O - P)
        S = rigid_motion(-np.asarray(g["point"], float)[None])
        out["reference_grid"] = g["grid"]
        out["reference_point"] = [float(x) for x in g["point"]]
        out["MO"] = (S.T @ Mrr @ S).tolist()
    if wt != 1.0:
        out["wtmass"] = wt
    return out


def _system_modes(args) -> dict:
    """A system's modes at one configuration (``reduction.study.system_modes``), with the
    rigid-body count and the eigensolver's problems turned into errors naming the file."""
    from . import eigen
    from .factor import FactorizationError
    from .io import read_system
    from .settings import parse_configuration
    from .study import system_modes

    with warnings.catch_warnings(record=True) as read:  # (the component files' own)
        warnings.simplefilter("always")
        system = read_system(args.model)
    config = parse_configuration(args.at, system.parameters, system.source) if args.at else None
    expected = system.expected_rigid()
    count = DEFAULT_COUNT if args.count is None else args.count
    notes = _messages(read)
    if expected is not None and count < expected:
        # the pseudo-static gain needs every rigid-body mode: list them all
        notes.append(f"--count {count} is below the system's {expected} rigid-body modes "
                     f"(6 x bodies - locked joint DOFs): the {expected} rigid-body modes are "
                     "listed")
        count = expected
    at = ", ".join(f"{k}={v:g}" for k, v in (config or {}).items()) or "all angles zero"
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            r = system_modes(system, config, count, args.frequency)
    except eigen.RigidBodyCountError as e:
        from .system import rigid_count_error

        raise rigid_count_error(system, config, e.found, e.expected) from None
    except (eigen.ScaleError, eigen.ModeMemoryError) as e:
        raise ModelError(f"{system.source}: at {at}: {e}") from None
    except (np.linalg.LinAlgError, FactorizationError) as e:  # (naming no part of the model;
        # PARDISO's zero pivot: a rigid body's centre 355 km off gave exit 3, 'a bug in epa')
        raise ModelError(f"{system.source}: at {at}: the assembled system could not be "
                         f"factorised ({e}): its mass or stiffness is numerically singular, e.g. "
                         "a mass or a centre of mass far from every node, or a component "
                         "without mass") from None
    except eigen.ModeAccuracyError as e:
        raise ModelError(f"{system.source}: at {at}: the eigensolver did not reach its accuracy: "
                         f"{e}") from None
    listed = len(r["frequencies_hz"])
    if listed < count and r["dofs_with_mass"] < min(count, r["dofs"]):
        notes.append(f"--count {count} is more than the {r['dofs_with_mass']} DOFs that carry "
                     f"mass: the system has {r['dofs_with_mass']} finite-frequency modes (its "
                     f"{r['dofs'] - r['dofs_with_mass']} massless DOFs are static), "
                     f"{listed} listed")
    elif listed < count:
        notes.append(f"--count {count}: the system has {r['dofs']} DOFs, {listed} modes are "
                     "listed")
    return {"model": str(args.model), "kind": "system", "name": system.name, **r,
            "warnings": notes + _messages(caught)}


def _table(r: dict) -> str:
    lines = [f"{r['name']} ({r['model']}): {r['dofs']} DOFs"]
    if r["kind"] == "component":
        c = ", ".join(f"{x:.6g}" for x in r["center_of_mass"])
        parts = f"{r['parts']} part" + ("s" if r["parts"] != 1 else "")
        state = "supported" if r["supported"] else "free"
        if "mass_xyz" in r:  # the mass differs by direction
            mass = "mass (x, y, z) (" + ", ".join(f"{x:.6g}" for x in r["mass_xyz"]) + ")"
            lines.append(f"{mass}, {parts}, {state}")
        else:
            lines.append(f"mass {r['mass']:.6g}, centre of mass ({c}), {parts}, {state}")
    if r["kind"] == "system":
        at = ", ".join(f"{k} = {v:g} deg" for k, v in r["at"].items()) or "all angles zero"
        lines.append(f"configuration: {at}")
    if "modes_selected_by" in r:
        # (the count among the modes listed, which the deck's range may start above)
        lines.append(f"rigid-body modes: {r['rigid_body_modes_of_model']} in the model, "
                     f"{r['rigid_body_modes']} of them listed")
        lines.append(f"modes as the deck's {r['modes_selected_by']} asks")
    else:
        lines.append(f"rigid-body modes: {r['rigid_body_modes']}")
    lines.append(" mode  frequency [Hz]")
    for i, f in enumerate(r["frequencies_hz"], start=1):
        tag = "  (rigid)" if i <= r["rigid_body_modes"] else ""
        lines.append(f"{i:5d}  {f:14.6g}{tag}")
    for out, row in r.get("pseudo_static_gain", {}).items():
        for inp, v in row.items():
            lines.append(f"pseudo-static gain {out} / {inp}: {v:.6e}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
