"""Time outside stepping of ``reissner run``: the flying beam (N = 10) with a record every step.

    python benchmarks/cli_output.py [--steps 10000] [--repeat 3] [--out DIR]

Runs ``reissner run examples/flying_spaghetti.toml --no-plots --quiet --t-end <steps·dt> --save-every 1``
(dt = 0.1 s from the file) through :func:`reissner.cli.main.main` in this process: once to import the
package and load numba's cached kernels (the cache must be warm: run it once beforehand after a change of
a kernel), then ``--repeat`` times, of which the best is kept. For each run:

- total: the wall time of ``main`` (model file read and validated, estimate, results file created,
  stepping, records, summary, file closed);
- compile: ``info["compile_time"]`` (the step kernels compiled or loaded before the first chunk);
- stepping: ``info["chunk_time"]``, the time inside the compiled loop's calls;
- outside = total − compile − stepping: every record's measures, forces, buffering and netCDF writes,
  progress and stop polling, and the fixed cost of reading the model and creating the file;

and prints outside / stepping. The first run's numbers (imports inside ``main`` included) are printed too.

Measured (2-core machine shared with other work, load average 1–1.7, warm cache, best of 3, 10 000 steps,
10 001 records; "before": the code whose records went to the sinks one by one, stepping timed around
``ChunkRunner.run``):

    code                         total      stepping               outside        per record  outside/stepping
    records one by one (before)  1.56 s     0.247 s (24.7 µs/step)  1.32 s         130 µs      5.3
    records per chunk (after)    0.27–0.29 s  0.23–0.24 s (23–24)  0.036–0.044 s  1.7–2.5 µs  0.16–0.18

(compile 0.001 s in both: the kernels are in memory after the first run.)

Of the 36–44 ms left, about 20 ms do not depend on the records (``--steps 100``: 19 ms; before 35 ms):
the parser, the model file read and validated, the results file created (header through the netCDF
library), the final checkpoint (with its fsync). The first run in a process adds the imports done inside
``main`` and loading the kernels from numba's cache (0.3 s). A whole process (``reissner run ... --no-plots``
from the shell) takes 2.0–2.3 s, 3.3 s before; the package import (numba, scipy, pydantic, netCDF4) is
most of the difference between that and ``total``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "examples" / "flying_spaghetti.toml"


def one_run(out: Path, steps: int, dt: float = 0.1) -> dict:
    """One ``reissner run``: total, compile, stepping and outside (s)."""
    import reissner.analysis as analysis
    from reissner.cli.main import main
    from reissner.solvers.driver import ChunkRunner

    seen = {"chunks": 0.0}
    simulate = analysis.simulate
    run = ChunkRunner.run

    def timed(self, *args, **kwargs):  # stepping of code older than info["chunk_time"]
        t = time.perf_counter()
        try:
            return run(self, *args, **kwargs)
        finally:
            seen["chunks"] += time.perf_counter() - t

    def keep(*args, **kwargs):
        result = simulate(*args, **kwargs)
        seen["info"] = result.info
        return result

    analysis.simulate = keep  # the command imports it from reissner.analysis when it runs
    ChunkRunner.run = timed
    try:
        argv = ["run", str(MODEL), "--out", str(out), "--no-plots", "--quiet"]
        argv += ["--t-end", repr(steps * dt), "--save-every", "1"]
        t0 = time.perf_counter()
        code = main(argv)
        total = time.perf_counter() - t0
    finally:
        analysis.simulate = simulate
        ChunkRunner.run = run
    if code != 0:
        raise SystemExit(f"reissner run exited with {code}")
    info = seen["info"]
    compile_time, stepping = float(info["compile_time"]), float(info.get("chunk_time", seen["chunks"]))
    outside = total - compile_time - stepping
    return {
        "total": total,
        "compile": compile_time,
        "stepping": stepping,
        "outside": outside,
        "ratio": outside / stepping,
        "steps": int(info["steps_done"]),
    }


def _line(name: str, r: dict) -> str:
    return (
        f"{name:<8} total {r['total']:.3f} s, compile {r['compile']:.3f} s, stepping {r['stepping']:.3f} s "
        f"({1e6 * r['stepping'] / r['steps']:.1f} µs/step), outside {r['outside']:.3f} s: "
        f"outside/stepping = {r['ratio']:.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", help="output directory (default: a temporary one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp) / "flying_spaghetti"
        first = one_run(out, args.steps)
        print(_line("first", first))
        runs = [one_run(out, args.steps) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["total"])
        print(_line("best", best))


if __name__ == "__main__":
    main()
