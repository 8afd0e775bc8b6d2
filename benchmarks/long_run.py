"""A 1e6-step run of a small model at constant memory (docs/robustness.md).

    python benchmarks/long_run.py [--steps 1000000] [--out DIR]

Model: B1 with 2 elements, EC, Δt = 0.01, results streamed to DIR/results.nc every 1 000 steps with
``keep_in_memory = 1``. The peak RSS is sampled every 5 % of the run; a run at constant memory shows the same
RSS from the first sample to the last. Appends its table to benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import platform
import resource
import subprocess
import tempfile
import time
from pathlib import Path

import reissner
from reissner.io.netcdf import NetCDFWriter
from reissner.model.library import flying_beam


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--no-record", action="store_true", help="do not append to RESULTS.md")
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="reissner-long-"))
    model = flying_beam(2)
    dt = 0.01
    samples = []
    every = max(1, args.steps // 20)
    t0 = time.perf_counter()

    def progress(step, n, t, its, energy):
        if step % every == 0:
            samples.append((step, rss_mb(), time.perf_counter() - t0))

    writer = NetCDFWriter(out / "results.nc", sync_every=10)
    r = reissner.simulate(
        model,
        "energy-conserving",
        dt=dt,
        t_end=args.steps * dt,
        save_every=1000,
        sinks=[writer],
        keep_in_memory=1,
        progress=progress,
    )
    wall = time.perf_counter() - t0
    first, last = samples[0][1], samples[-1][1]
    peak = max(s[1] for s in samples)
    lines = [
        f"steps {args.steps}, status {r.status}, wall {wall:.1f} s ({wall / args.steps * 1e6:.1f} µs/step), "
        f"Newton {r.info['newton_iterations_mean']:.2f}/step",
        f"RSS at 5 %: {first:.1f} MB, at 100 %: {last:.1f} MB, peak of samples {peak:.1f} MB "
        f"(growth {last - first:+.2f} MB)",
        f"results file {(out / 'results.nc').stat().st_size / 2**20:.1f} MB",
    ]
    print("\n".join(lines))
    if not args.no_record:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent
        ).stdout.strip()
        machine = f"{platform.machine()}, {platform.processor() or 'cpu'}, Python {platform.python_version()}"
        with open(Path(__file__).parent / "RESULTS.md", "a") as fh:
            fh.write(
                f"\n## Long run at constant memory (benchmarks/long_run.py), commit {commit}, {machine}\n\n"
            )
            fh.write("\n".join(f"- {line}" for line in lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
