"""``reissner`` command line: run, check, plot, export, animate.

Exit codes: 0 done, 1 the simulation failed, the environment failed (disk full, permission denied; a
named message) or an internal error, 2 bad input (model file, options, results directory). Bad input never
prints a traceback; ``--debug`` shows one for internal errors.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2

log = logging.getLogger("reissner.cli")


class BadInput(Exception):
    """An input problem the user must fix (exit code 2)."""


class EnvironmentFailure(Exception):
    """The machine failed the command: a file that cannot be written (exit code 1, a named message)."""


def _cannot_write(exc: OSError, path) -> EnvironmentFailure:
    """``cannot write PATH: no space left on device`` for an OSError met writing ``path``."""
    reason = (exc.strerror or str(exc) or type(exc).__name__).lower()
    return EnvironmentFailure(f"cannot write {exc.filename or path}: {reason}")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors: usage + message, exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _integrator_names() -> list[str]:
    try:
        from reissner.integrators import INTEGRATORS

        return list(INTEGRATORS)
    except ImportError:  # pragma: no cover
        return []


def add_scheme_parameter_flags(parser: argparse.ArgumentParser) -> None:
    """One float flag per scheme parameter the registry declares (``--rho-inf`` for ``rho_inf``; the dest is
    the parameter's name), its help naming the schemes that take it with range and default."""
    try:
        from reissner.integrators import INTEGRATORS, accepted_parameters, parameter_names
    except ImportError:  # pragma: no cover
        return
    for name in parameter_names():
        uses: dict[str, list[str]] = {}
        for scheme, cls in INTEGRATORS.items():
            for p in accepted_parameters(cls):
                if p.name != name:
                    continue
                flag = p.flag
                if p is cls.RHO_INF:
                    note = f"instead of {' and '.join(q.name for q in cls.PARAMETERS)}"
                else:
                    note = "no default" if p.default is None else f"default {p.default:g}"
                uses.setdefault(f"{p.allowed}, {note}", []).append(scheme)
        text = "; ".join(f"{', '.join(schemes)}: {what}" for what, schemes in uses.items())
        parser.add_argument(flag, type=float, dest=name, metavar=name.upper(), help=text.replace("%", "%%"))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with its subcommands."""
    p = _Parser(prog="reissner", description="Nonlinear dynamics of planar geometrically exact beams.")
    p.add_argument("--version", action="store_true", help="print the package version and exit")
    _add_common_options(p, top=True)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    run = sub.add_parser("run", help="run the analysis of a model file", description="Run a model file.")
    run.add_argument("model", metavar="MODEL.toml")
    run.add_argument("--out", metavar="DIR", help="output directory (default: out/<model file stem>)")
    names = ", ".join(_integrator_names())
    run.add_argument(
        "--integrator",
        metavar="NAME",
        help=f"integrator, one of: {names}; its parameters below (docs/schemes.md)",
    )
    add_scheme_parameter_flags(run)
    run.add_argument("--dt", type=float, metavar="DT", help="time step (s)")
    run.add_argument("--t-end", type=float, metavar="T", help="end time (s)")
    run.add_argument("--save-every", type=int, metavar="K", help="store every K-th step")
    run.add_argument("--n-steps", type=int, metavar="N", help="static analysis: number of load steps")
    run.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    run.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the run in DIR from DIR/checkpoint.npz (bitwise the uninterrupted results)",
    )
    run.add_argument(
        "--checkpoint-every",
        type=int,
        metavar="K",
        help="write DIR/checkpoint.npz every K steps (a multiple of save_every; default: about one per 10 s "
        "of run, at least 100 steps apart)",
    )
    run.add_argument(
        "--max-cutbacks",
        type=int,
        metavar="N",
        help="halve a failing step at most N times (default 4; static kinds 8, arc length 10)",
    )
    check = sub.add_parser(
        "check",
        help="validate a model file and print its summary",
        description="Validate a model file as run does and print its summary (-q: only the verdict).",
    )
    for cmd in (run, check):  # check refuses what run refuses
        add_set_option(cmd)
        cmd.add_argument(
            "--allow-large",
            action="store_true",
            help="run even what the estimate says needs more memory, disk or time than there is",
        )

    check.add_argument("model", metavar="MODEL.toml")

    plot = sub.add_parser(
        "plot",
        help="(re)generate the figures from DIR/results.nc",
        description="(Re)generate the PNG figures of a run from DIR/results.nc.",
    )
    plot.add_argument("dir", metavar="DIR")
    plot.add_argument("--nodes", type=int, nargs="+", metavar="N", help="node indices for the histories")
    plot.add_argument("--elements", type=int, nargs="+", metavar="E", help="element indices for N, Q, M")
    plot.add_argument("--snapshots", type=int, metavar="K", help="number of deformed shapes")
    plot.add_argument("--times", type=float, nargs="+", metavar="T", help="times (s) of the deformed shapes")

    export = sub.add_parser(
        "export",
        help="export DIR/results.nc to other formats",
        description="Export DIR/results.nc to other formats (VTK for ParaView).",
    )
    export.add_argument("dir", metavar="DIR")
    export.add_argument("--vtk", action="store_true", help="VTK time series: DIR/results.pvd + DIR/vtk/*.vtu")
    export.add_argument("--every", type=int, default=1, metavar="K", help="every K-th stored step")

    anim = sub.add_parser(
        "animate",
        help="animate the motion stored in DIR/results.nc",
        description="Animate the motion stored in DIR/results.nc (GIF, or MP4 with ffmpeg).",
    )
    anim.add_argument("dir", metavar="DIR")
    anim.add_argument("--format", choices=("gif", "mp4"), default="gif", help="gif (default) or mp4 (ffmpeg)")
    anim.add_argument("--fps", type=int, default=20, help="frames per second (default 20)")
    anim.add_argument("--max-frames", type=int, default=150, help="at most this many frames (default 150)")
    anim.add_argument("--output", metavar="FILE", help="output file (default DIR/animation.gif|mp4)")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(f"reissner.cli.{name}").add_parser(sub)
    for parser in sub.choices.values():  # -v, -q, --debug before or after the subcommand
        _add_common_options(parser, top=False)
    return p


def _add_common_options(parser: argparse.ArgumentParser, top: bool) -> None:
    """-v, -q and --debug. On the subcommands their default is "not given", so that an option given
    before the subcommand is kept (argparse copies a subcommand's values over the top level's)."""
    kw = {} if top else {"default": argparse.SUPPRESS}
    parser.add_argument(
        "-v", "--verbose", action="count", help="log more (-v info, -vv debug)", **({"default": 0} | kw)
    )
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="errors only: no progress bar, summary or log messages",
        **({"default": False} | kw),
    )
    parser.add_argument(
        "--debug", action="store_true", help="show tracebacks of internal errors", **({"default": False} | kw)
    )


#: Subcommands that live in modules of their own: each has ``add_parser(subparsers)`` and ``run(args)``.
SUBCOMMAND_MODULES = ("spectral", "modes", "sweep")


# ================================================================================================ commands
def _load(path: str, overrides: dict | None = None, sets=None):
    from reissner.io.modelfile import load_model

    return load_model(path, overrides=overrides, sets=sets)


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable): any key of the model file, by its key path."""
    parser.add_argument(
        "--set",
        action="append",
        type=_key_value,
        default=[],
        dest="sets",
        metavar="KEY=VALUE",
        help="set a key of the model file, e.g. --set members[0].n_elements=40 --set sections.beam.EA=2e4 "
        "(VALUE as in TOML; repeatable)",
    )


def _key_value(text: str) -> tuple[str, object]:
    from reissner.io.modelfile import set_value

    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key.strip(), set_value(value.strip())


def _open(directory: str):
    from reissner.io.dataset import open_results

    return open_results(directory)


def cmd_check(args) -> int:
    from reissner.cli.console import model_summary, show, stdout

    mf = _load(args.model, sets=args.sets)
    estimate = _fits(mf, Path("out") / Path(args.model).stem, args.allow_large)  # what run refuses
    if not args.quiet:
        stdout.print(model_summary(mf, estimate))
    stdout.print(f"[green]OK[/]: {show(mf.source)} is a valid model file")
    return EXIT_OK


def _fits(mf, out: Path, allow_large: bool):
    """The run's :class:`~reissner.io.modelfile.RunEstimate`; bad input if it needs more memory, disk or
    time than there is, unless ``allow_large``."""
    from reissner.io.errors import ModelFileError
    from reissner.io.modelfile import estimate_run, resource_issues

    estimate = estimate_run(mf)
    issues = resource_issues(estimate, out)
    if issues and not allow_large:
        *first, (path, message) = issues
        raise ModelFileError(mf.source, [*first, (path, f"{message} (--allow-large runs it anyway)")])
    return estimate


def _overrides(args) -> dict:
    from reissner.integrators import parameter_names

    keys = ("integrator", *parameter_names(), "dt", "t_end", "save_every", "n_steps", "max_cutbacks")
    return {k: getattr(args, k) for k in keys if getattr(args, k) is not None}


def _file_attrs(mf, command: str) -> dict:
    import json

    o = mf.output
    attrs = {
        "model_file": str(mf.source),
        "model_sha256": mf.sha256,
        "command": command,
        "plot_nodes": list(o.nodes),
        "plot_elements": list(o.elements),
        "plot_node_labels": json.dumps(_node_labels(mf, o.nodes)),
        "snapshots": o.snapshots,
        "unit_system": mf.spec.unit_system,  # the units attributes of the results follow it
    }
    if o.snapshot_times is not None:
        attrs["snapshot_times"] = list(o.snapshot_times)
    loaded = sorted({load.node for load in mf.model.loads})
    if loaded:
        attrs["loaded_nodes"] = loaded
    return attrs


def _node_labels(mf, nodes) -> list[str]:
    names = {}
    for member in reversed(mf.model.members):
        names[member.end] = f"{member.name}.end"
        names[member.start] = f"{member.name}.start"
    return [names.get(n, "") for n in nodes]


def cmd_run(args) -> int:
    from reissner.cli.console import run_summary, static_summary, stderr, stdout

    mf = _load(args.model, _overrides(args), args.sets)
    if args.resume and args.out and Path(args.out) != Path(args.resume):
        raise BadInput(
            f"--out {args.out} and --resume {args.resume}: a resumed run continues in its own folder"
        )
    out = Path(args.resume or args.out or Path("out") / Path(args.model).stem)
    args.estimate = _fits(mf, out, args.allow_large)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"--out {out}: cannot create the output directory ({exc.strerror})") from None
    command = " ".join(["reissner", *sys.argv[1:]]) if sys.argv else "reissner run"
    attrs = _file_attrs(mf, command)
    from reissner.io.runlock import DirectoryLocked, RunLock

    try:  # one writer per output directory, for the whole run (docs/robustness.md)
        lock = RunLock(out, command).acquire()
    except DirectoryLocked as exc:
        raise BadInput(f"--out {out}: {exc}") from None
    try:
        if not args.resume:  # a fresh run: an earlier run's checkpoint, results and figures do not apply
            (out / "checkpoint.npz").unlink(missing_ok=True)
            _clear_previous(out)
        if mf.analysis.kind in STATIC_STATUS:
            _copy_model(args.model, out, args.sets)
            return _run_static(args, mf, out, attrs, static_summary, stdout)
        return _run_dynamic(args, mf, out, attrs, run_summary, stdout, stderr)
    finally:
        lock.release()


def _copy_model(model: str, out: Path, sets=()) -> None:
    """DIR/model.toml: the model file as given, or with ``--set`` the file the sets make (its comments
    lost, a first line naming the file and the sets)."""
    try:
        if not sets:
            shutil.copyfile(model, out / "model.toml")
            return
        import tomllib

        from reissner.io.modelfile import apply_sets
        from reissner.io.tomlwrite import dumps

        data = apply_sets(tomllib.loads(Path(model).read_text(encoding="utf-8")), list(sets), model)
        given = " ".join(f"--set {k}={v!r}" for k, v in sets)
        (out / "model.toml").write_text(f"# {model} with {given}\n" + dumps(data), encoding="utf-8")
    except shutil.SameFileError:
        pass
    except OSError as exc:
        raise _cannot_write(exc, out / "model.toml") from None


def _run_dynamic(args, mf, out: Path, attrs: dict, run_summary, stdout, stderr) -> int:
    import math
    import signal

    from reissner.analysis import SimulationError, simulate
    from reissner.analysis.checkpoint import Checkpoint
    from reissner.analysis.simulate import StepControl
    from reissner.cli.console import RunProgress, RunSummary, show
    from reissner.io.netcdf import NetCDFWriter

    a = mf.analysis
    ckpt_path = out / "checkpoint.npz"
    resume = None
    # the normalised model file (its prose aside) and the options that change results, checked on resume
    spec = mf.spec.model_dump(mode="json", warnings=False, exclude={"description", "units"})
    inputs = {"model_file": spec, "max_cutbacks": args.max_cutbacks}
    if args.resume:
        try:
            resume = Checkpoint.load(ckpt_path)
            resume.check_inputs(inputs)
        except ValueError as exc:
            raise BadInput(f"--resume {args.resume}: {exc}") from None
    _copy_model(args.model, out, args.sets)
    every = args.checkpoint_every
    if every is None:  # about one checkpoint per 10 s of stepping, and at least 100 steps apart
        est = getattr(args, "estimate", None)
        per_step = est.seconds / est.n_steps if est is not None and est.n_steps and est.seconds > 0 else 0.0
        steps = max(100, int(10.0 / per_step) if per_step > 0 else 100)
        every = a.save_every * max(1, math.ceil(steps / a.save_every))
    if every < 0:
        raise BadInput(f"--checkpoint-every must be >= 0, got {every}")
    control = a.step_control() if args.max_cutbacks is None else _step_control(StepControl, args.max_cutbacks)
    writer = NetCDFWriter(out / "results.nc", attrs=attrs, model=mf.model, sync_every=mf.output.sync_every)
    summary = RunSummary()  # the records go to the file; the summary keeps running values only
    sinks = [writer, summary]
    if not args.no_plots and resume is None:  # the figures from memory, not from the file read back
        from reissner.io.memory import Recorder

        sinks.append(Recorder(attrs=attrs, model=mf.model))
    n_steps = max(1, math.ceil(a.t_end / a.dt - 1e-9))
    verbose = not args.quiet
    wall0 = time.perf_counter()
    failed = None
    stop = {"signal": None}

    def on_signal(signum, frame):  # finish the current step, checkpoint, close the file
        stop["signal"] = signum

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with RunProgress(n_steps, a.t_end, enabled=verbose, unit_system=mf.spec.unit_system) as progress:
            result = simulate(
                mf.model,
                a.make_integrator(),
                dt=a.dt,
                t_end=a.t_end,
                save_every=a.save_every,
                newton=a.newton_options(),
                sinks=sinks,
                keep_in_memory=1,
                output_warning_bytes=math.inf,  # the CLI estimated and checked the output (_fits)
                progress=progress,
                step_control=control,
                should_stop=lambda: stop["signal"] is not None,
                checkpoint=ckpt_path,
                checkpoint_every=every,
                resume=resume,
                checkpoint_inputs=inputs,
                poll="chunk",  # the bar and Ctrl-C need no Python per step
            )
    except SimulationError as exc:
        failed, result = str(exc), exc.result
    except ValueError as exc:
        writer.close("failed", str(exc))
        raise BadInput(f"{mf.source}: {exc}") from None
    except OSError as exc:
        _close_failed(writer, exc)
        raise _cannot_write(exc, writer.path) from None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    wall = time.perf_counter() - wall0
    if result.status == "interrupted":
        stderr.print(
            f"[yellow]{show(result.message)}[/]; continue with: "
            f"{show(resume_command(getattr(args, 'argv', None) or ['run', args.model], out))}",
            soft_wrap=True,
        )
        return 128 + int(stop["signal"] or signal.SIGINT)
    status = "failed" if failed else "completed"
    if not args.no_plots and summary.n_saved:
        _plots(out, notice=True, data=sinks[2].results if len(sinks) > 2 else None)
    if verbose:
        stdout.print(run_summary(summary, result.info, wall, out, status, mf.spec.unit_system))
    if failed:
        stderr.print(f"[red]simulation failed[/]: {show(failed)}", soft_wrap=True)
        return EXIT_FAILED
    return EXIT_OK


#: What a run and the commands after it write into its directory: a new run removes them first, so that a
#: directory never holds the files of two runs.
RUN_FILES = (
    "results.nc",
    "energy.png",
    "momentum.png",
    "displacements.png",
    "resultants.png",
    "shapes.png",
    "path.png",
    "results.pvd",
    "animation.gif",
    "animation.mp4",
)


def _clear_previous(out: Path) -> None:
    """Remove the files of a previous run from ``out`` (:data:`RUN_FILES`, ``vtk/results_*.vtu``)."""
    for path in [*(out / name for name in RUN_FILES), *sorted(out.glob("vtk/results_*.vtu"))]:
        try:
            path.unlink(missing_ok=True)
        except OSError as exc:
            raise _cannot_write(exc, path) from None


def _close_failed(writer, exc: OSError) -> None:
    """Mark the results file failed if it can still be written (not when the disk is full)."""
    try:
        writer.close("failed", f"cannot write: {exc}")
    except Exception:  # noqa: BLE001 - the file stays "running", as after a kill
        pass


def _step_control(cls, n: int):
    try:
        return cls(n)
    except ValueError as exc:
        raise BadInput(f"--max-cutbacks: {exc}") from None


#: The static analysis kinds and what the spinner says while they run.
STATIC_STATUS = {
    "static": "static load stepping: {a.n_steps} steps",
    "static-arclength": "static path by arc length",
    "static-displacement": "static path by displacement control: {a.n_steps} steps",
}


def _run_static(args, mf, out: Path, attrs: dict, static_summary, stdout) -> int:
    """Run a static analysis, streaming each converged step to ``results.nc`` (docs/robustness.md)."""
    import signal

    from reissner.cli.console import show, stderr
    from reissner.io.netcdf import StaticWriter
    from reissner.solvers.newton import NewtonFailure

    a = mf.analysis
    overrides = {}
    if args.max_cutbacks is not None:
        if args.max_cutbacks < 0:
            raise BadInput(f"--max-cutbacks: must be >= 0, got {args.max_cutbacks}")
        overrides["max_cutbacks"] = args.max_cutbacks
    # the planned number of steps (a path's results file records the steps made when it is closed)
    planned = a.n_steps if a.kind == "static" else a.path.get("n_steps", a.path.get("max_steps", 200))
    writer = StaticWriter(
        out / "results.nc",
        info={"n_steps": planned, "analysis": a.kind},
        attrs=attrs,
        model=mf.model,
        sync_every=mf.output.sync_every,
    )
    stop = {"signal": None}

    def on_signal(signum, frame):  # finish the current step, close the file
        stop["signal"] = signum

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    wall0 = time.perf_counter()
    failed = None
    try:
        with stderr.status(STATIC_STATUS[a.kind].format(a=a), spinner="dots") if not args.quiet else _null():
            static = a.solve_static(
                mf.model,
                on_step=writer.write_step,
                should_stop=lambda: stop["signal"] is not None,
                **overrides,
            )
    except NewtonFailure as exc:
        failed, static = str(exc), getattr(exc, "result", None)  # the steps computed, if any
    except ValueError as exc:
        writer.close("failed", str(exc))
        raise BadInput(f"{mf.source}: {exc}") from None
    except OSError as exc:
        _close_failed(writer, exc)
        raise _cannot_write(exc, writer.path) from None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    wall = time.perf_counter() - wall0
    try:
        if static is None:
            writer.close("failed", failed)
            stderr.print(f"[red]static analysis failed[/]: {show(failed)}", soft_wrap=True)
            return EXIT_FAILED
        ns = len(static.lam)
        if static.status == "interrupted":
            message = f"interrupted after {ns - 1} steps at lambda = {float(static.lam[-1]):.6g}"
            writer.close("interrupted", message)
            stderr.print(f"[yellow]static analysis {message}[/]; results so far in {show(out)}")
            return 128 + int(stop["signal"] or signal.SIGINT)
        if failed:
            writer.close("failed", failed)
        else:
            writer.close("completed", f"{ns - 1} load steps to lambda = {float(static.lam[-1]):.6g}")
    except OSError as exc:
        raise _cannot_write(exc, writer.path) from None
    if not args.no_plots and _plots(out, notice=True) is not None:
        if getattr(static, "monitor", None) is not None:
            from reissner.analysis.arclength import plot_path
            from reissner.io.memory import read_results

            units = read_results(out)["path_displacement"].attrs.get("units", "")  # none: unnamed units
            label = _node_labels(mf, [static.monitor[0]])[0] or None
            plot_path(static, out / "path.png", title=mf.model.name, node_label=label, unit=units)
    if not args.quiet:
        stdout.print(static_summary(static, mf.model, wall, out, mf.output.nodes))
    if failed:
        stderr.print(f"[red]static analysis failed[/]: {show(failed)}", soft_wrap=True)
        return EXIT_FAILED
    return EXIT_OK


class _null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def resume_command(argv: Sequence[str], out: Path) -> str:
    """The command that continues an interrupted run: its own arguments (model, overrides, options) with
    ``--out`` and any ``--resume`` replaced by ``--resume OUT``, quoted for a POSIX shell."""
    import shlex

    kept: list[str] = []
    skip = False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("--out", "--resume"):
            skip = True
            continue
        if a.startswith(("--out=", "--resume=")):
            continue
        kept.append(a)
    return shlex.join(["reissner", *kept, "--resume", str(out)])


def _plots(directory: Path, notice: bool = False, data=None) -> list[Path] | None:
    """The figures of a run into ``directory``: of ``data`` (the run's results in memory,
    :class:`reissner.io.memory.Results`), else of ``directory``'s results file read with netCDF4 (no
    xarray). With ``notice``, a missing matplotlib is a notice and None, not an error: the run's results
    are written."""
    try:
        from reissner.plotting import plot_all

        if data is None:
            from reissner.io.memory import read_results

            data = read_results(directory)
        return plot_all(data, directory)
    except ModuleNotFoundError as exc:
        from reissner.io.errors import missing_extra

        hint = missing_extra(exc)
        if not notice or hint is None:
            raise
        from reissner.cli.console import show, stderr

        stderr.print(
            f"[yellow]no figures[/]: {show(hint)} (results in {show(directory)}; --no-plots skips them)",
            soft_wrap=True,
        )
        return None


def cmd_plot(args) -> int:
    from reissner.cli.console import stdout

    ds = _open(args.dir)
    for name, values, size in (
        ("--nodes", args.nodes, ds.sizes["node"]),
        ("--elements", args.elements, ds.sizes["element"]),
    ):
        for v in values or ():
            if not 0 <= v < size:
                raise BadInput(f"{name}: index {v} is out of range 0..{size - 1}")
    if args.snapshots is not None and args.snapshots < 1:
        raise BadInput(f"--snapshots must be >= 1, got {args.snapshots}")
    from reissner.plotting import plot_all

    paths = plot_all(
        ds,
        Path(args.dir),
        nodes=args.nodes,
        elements=args.elements,
        snapshot_times=args.times,
        snapshots=args.snapshots,
    )
    for p in paths:
        stdout.print(f"wrote {p}")
    return EXIT_OK


def cmd_export(args) -> int:
    from reissner.cli.console import stdout

    if not args.vtk:
        raise BadInput("export: choose a format (--vtk)")
    if args.every < 1:
        raise BadInput(f"--every must be >= 1, got {args.every}")
    from reissner.io.vtk import export_vtk

    pvd = export_vtk(_open(args.dir), Path(args.dir), every=args.every)
    stdout.print(f"wrote {pvd} (open it in ParaView)")
    return EXIT_OK


def cmd_animate(args) -> int:
    from reissner.cli.console import stdout
    from reissner.plotting.animation import animate, ffmpeg_available

    if args.format == "mp4" and not ffmpeg_available():
        raise BadInput("--format mp4 needs ffmpeg, which is not on the PATH; use --format gif")
    if args.fps < 1 or args.max_frames < 1:
        raise BadInput("--fps and --max-frames must be >= 1")
    ds = _open(args.dir)
    path = Path(args.output) if args.output else Path(args.dir) / f"animation.{args.format}"
    if path.suffix.lower() != f".{args.format}":
        raise BadInput(f"--output {path}: the file name must end in .{args.format}")
    if args.quiet:
        animate(ds, path, fps=args.fps, max_frames=args.max_frames)
    else:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        from reissner.cli.console import stderr

        columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with Progress(*columns, console=stderr, transient=True) as bar:
            task = bar.add_task(f"writing {path.name}: frames", total=None)
            animate(
                ds,
                path,
                fps=args.fps,
                max_frames=args.max_frames,
                progress=lambda done, total: bar.update(task, completed=done, total=total),
            )
    stdout.print(f"wrote {path}")
    return EXIT_OK


COMMANDS = {
    "run": cmd_run,
    "check": cmd_check,
    "plot": cmd_plot,
    "export": cmd_export,
    "animate": cmd_animate,
}
for _name in SUBCOMMAND_MODULES:
    COMMANDS[_name] = importlib.import_module(f"reissner.cli.{_name}").run


# ==================================================================================================== main
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``reissner`` command; returns the exit code."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv
    if args.version:
        from reissner.io.netcdf import package_version

        print(f"reissner {package_version()}")
        return EXIT_OK
    if not args.command:
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    level = logging.WARNING - 10 * min(args.verbose, 2)
    if getattr(args, "quiet", False):
        level = logging.ERROR  # --quiet: errors only
    handler = logging.StreamHandler(sys.stderr)
    from reissner.cli.console import VisibleFormatter

    handler.setFormatter(VisibleFormatter("%(levelname)s %(name)s: %(message)s"))
    logging.basicConfig(level=level, handlers=[handler])
    from reissner.io.errors import ModelFileError, ResultsFileError

    try:
        return COMMANDS[args.command](args)
    except (ModelFileError, ResultsFileError, BadInput) as exc:
        _error(str(exc))
        return EXIT_BAD_INPUT
    except EnvironmentFailure as exc:
        _error(str(exc))
        return EXIT_FAILED
    except OSError as exc:  # the environment, outside the output paths handled above
        _error(f"{exc.filename or type(exc).__name__}: {(exc.strerror or str(exc)).lower()}")
        return EXIT_FAILED
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except Exception as exc:  # an internal error: a short message, the traceback only with --debug
        from reissner.io.errors import missing_extra

        hint = missing_extra(exc) if isinstance(exc, ModuleNotFoundError) else None
        if hint is not None:  # an optional package: say which extra installs it
            _error(str(exc) if "pip install" in str(exc) else hint)
            return EXIT_FAILED
        if args.debug:
            raise
        _error(f"internal error ({type(exc).__name__}): {exc}\n(run with --debug for the traceback)")
        return EXIT_FAILED


def _error(text: str) -> None:
    try:
        from reissner.cli.console import show, stderr

        stderr.print(f"[bold red]error[/]: {show(text)}", highlight=False, soft_wrap=True)
    except ImportError:  # pragma: no cover - rich missing
        print(f"error: {text}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
