"""``reissner modes``: natural frequencies and mode shapes of a model file.

    reissner modes MODEL.toml [--count K] [--about reference|static] [--out DIR] [--static-steps N]

Linearises the model about its stress-free reference or, with ``--about static``, about the static
equilibrium under its loads (prestress counts; the file's static settings ``n_steps``, ``load_time`` and
``newton`` are used when its analysis is static), and writes DIR/modes.csv (mode, ω² (rad²/s²), ω (rad/s),
f (Hz)), DIR/modes.nc (the same with the mode shapes, dims mode × node × dof) and DIR/modes.png; prints the
table. Wiring in ``main.py``: add ``"modes"`` to ``SUBCOMMAND_MODULES`` (``add_parser`` also sets
``func=run``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from reissner.cli.console import help_text

__all__ = ["add_parser", "run"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``modes`` subcommand to an ``argparse`` subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "modes",
        help="natural frequencies and mode shapes about the reference or a static equilibrium",
        description=help_text(__doc__),
    )
    p.add_argument("model", metavar="MODEL.toml")
    p.add_argument("--count", type=int, default=6, metavar="K", help="number of modes (default 6)")
    p.add_argument(
        "--about",
        choices=("reference", "static"),
        default="reference",
        help="linearise about the reference (default) or the static equilibrium under the loads",
    )
    p.add_argument("--static-steps", type=int, metavar="N", help="load steps of the static solve")
    p.add_argument("--out", metavar="DIR", help="output directory (default: out/<model file stem>-modes)")
    p.add_argument("--no-plots", action="store_true", help="do not write DIR/modes.png")
    from reissner.cli.main import add_set_option

    add_set_option(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit code (0 done, 1 the static solve failed, 2 bad input)."""
    from reissner.analysis.modal import modal_analysis, modes_to_dataset, plot_modes, write_modes_csv
    from reissner.io.modelfile import load_model
    from reissner.io.results_schema import quantity_units
    from reissner.solvers.newton import NewtonFailure

    try:
        mf = load_model(args.model, sets=getattr(args, "sets", None), analysis_optional=True)
        a = mf.analysis
        static = a.kind == "static"
        steps = args.static_steps or (a.n_steps if static and a.n_steps else 10)
        result = modal_analysis(
            mf.model,
            count=args.count,
            about=args.about,
            static_steps=steps,
            newton=a.newton_options(),
            time=a.load_time if static else None,
        )
    except NewtonFailure as exc:
        print(f"reissner modes: static equilibrium failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except ValueError as exc:  # ModelFileError is a ValueError
        print(f"reissner modes: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(args.out) if args.out else Path("out") / f"{Path(args.model).stem}-modes"
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_modes_csv(result, out / "modes.csv")]
    units = mf.spec.unit_system
    attrs = {"source": mf.source, "source_sha256": mf.sha256, "unit_system": units}
    ds = modes_to_dataset(result, mf.model, attrs=attrs)
    ds.to_netcdf(out / "modes.nc")
    paths.append(out / "modes.nc")
    if not args.no_plots:
        paths.append(plot_modes(result, mf.model, out / "modes.png", unit_system=units))
    print(f"{mf.model.name}: {result.count} modes about the {result.about} configuration")
    timed = quantity_units("time", units) is not None  # "consistent" names no time unit
    heads = ("omega (rad/s)", "f (Hz)") if timed else ("omega (rad/time)", "f (1/time)")
    print(f"{'mode':>4}  {heads[0]:>16}  {heads[1]:>16}")
    for k in range(result.count):
        print(f"{k + 1:>4}  {result.omega[k]:>16.9g}  {result.frequency[k]:>16.9g}")
    for p in paths:
        print(f"wrote {p}")
    return EXIT_OK
