"""Reproduce the seed paper's swinging-pendulum comparison (docs/benchmarks.md B3, as reconstructed).

    python examples/seed_paper.py --out DIR [--quick]

Runs the pendulum (and its rigid-link-plus-hinge variant) with the energy-conserving scheme (EC), the
energy-decaying scheme (ED), the Gams-type viscosity reconstruction and, where available, ED2; writes
``DIR/seed_displacement.png`` (horizontal displacement of the mass), ``DIR/seed_forces.png`` (N, Q, M of the
element at the pin), and ``DIR/seed_table.csv`` / ``DIR/seed_table.md`` with, per scheme, the
high-frequency RMS of N, Q and M (content above the resolved limit 1/(2πΔt)), the energy lost and the
largest displacement difference from EC relative to its range. ED against the viscosity at equal
low-frequency damping over several Δt (claim (3)): ``examples/seed_damping_study.py``.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

import reissner
from reissner.analysis.signals import high_frequency_rms, resolved_cutoff
from reissner.model.library import swinging_pendulum

#: (label, registry name, parameters). ED at ρ∞ = 2/3 (α = β = 0.1); the viscosity with c = α + β has the
#: same low-frequency damping ratio of elastic modes, ξ ≈ (α + β)Ω/2 = cΩ/2.
SCHEMES = [
    ("EC", "energy-conserving", {}),
    ("ED α=β=0.1", "energy-decaying", {"alpha": 0.1, "beta": 0.1}),
    ("Gams-type c=0.2", "gams-viscous", {"c": 0.2}),
    ("ED2 ρ∞=0.5", "energy-decaying-2", {"rho_inf": 0.5}),
]


def run_case(rigid_link: bool, n_elements: int, dt: float, t_end: float) -> dict:
    model = swinging_pendulum(n_elements, rigid_link=rigid_link)
    beam = model.member("beam")
    first = (model.member("link") if rigid_link else beam).elements[0]
    runs = {}
    for label, name, params in SCHEMES:
        if name not in reissner.INTEGRATORS:
            continue
        integrator = reissner.make_integrator(name, **params)
        wall = time.perf_counter()
        r = reissner.simulate(model, integrator, dt=dt, t_end=t_end)
        wall = time.perf_counter() - wall
        runs[label] = {
            "time": r.time,
            "ux": r.q[:, beam.end, 0] - r.q[0, beam.end, 0],
            "NQM": r.resultants[:, first].T,
            "energy_lost": -(r.energy_total[-1] - r.energy_total[0]),
            "newton": r.info["newton_iterations_mean"],
            "wall": wall,
        }
    ec = runs["EC"]
    for run in runs.values():
        run["noise"] = [high_frequency_rms(run["time"], s) for s in run["NQM"]]
        run["dux"] = float(np.abs(run["ux"] - ec["ux"]).max() / np.ptp(ec["ux"]))
    return runs


def write_table(cases: dict, out: Path, dt: float) -> None:
    rows = []
    for case, runs in cases.items():
        ec = runs["EC"]["noise"]
        for label, run in runs.items():
            rows.append(
                {
                    "case": case,
                    "scheme": label,
                    "noise_N": run["noise"][0],
                    "noise_Q": run["noise"][1],
                    "noise_M": run["noise"][2],
                    "EC/scheme noise N": ec[0] / run["noise"][0],
                    "EC/scheme noise Q": ec[1] / run["noise"][1],
                    "max |Δu_x| / range": run["dux"],
                    "energy lost (J)": run["energy_lost"],
                    "Newton its/step": run["newton"],
                    "wall (s)": run["wall"],
                }
            )
    with open(out / "seed_table.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    keys = list(rows[0])
    lines = [
        f"High-frequency RMS above 1/(2πΔt) = {resolved_cutoff(dt):.1f} Hz of the resultants of the element "
        "at the pin (N in N, Q in N, M in N m).",
        "",
        "| " + " | ".join(keys) + " |",
        "|" + "---|" * len(keys),
    ]
    for row in rows:
        cells = [f"{v:.3g}" if isinstance(v, float) else str(v) for v in row.values()]
        lines.append("| " + " | ".join(cells) + " |")
    (out / "seed_table.md").write_text("\n".join(lines) + "\n")


def plot(cases: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"EC": "0.55", "ED α=β=0.1": "C3", "Gams-type c=0.2": "C0", "ED2 ρ∞=0.5": "C2"}
    fig, axes = plt.subplots(1, len(cases), figsize=(5.5 * len(cases), 3.6), squeeze=False)
    for ax, (case, runs) in zip(axes[0], cases.items(), strict=True):
        for label in ("EC", "ED α=β=0.1", "ED2 ρ∞=0.5"):
            if label in runs:
                ls = "-" if label == "EC" else "--"
                ax.plot(runs[label]["time"], runs[label]["ux"], ls, color=colors[label], lw=1.4, label=label)
        ax.set(xlabel="time t (s)", ylabel="horizontal displacement of the mass $u_x$ (m)", title=case)
        ax.grid(alpha=0.3)
        ax.legend(frameon=False)
    fig.tight_layout()
    fig.savefig(out / "seed_displacement.png", dpi=150)
    plt.close(fig)

    names = ("axial force N (N)", "shear force Q (N)", "bending moment M (N m)")
    fig, axes = plt.subplots(3, len(cases), figsize=(5.5 * len(cases), 7.5), squeeze=False, sharex=True)
    for col, (case, runs) in enumerate(cases.items()):
        for row in range(3):
            ax = axes[row, col]
            for label, run in runs.items():
                if label == "ED2 ρ∞=0.5":
                    continue
                ax.plot(run["time"], run["NQM"][row], color=colors[label], lw=0.9, label=label)
            ax.set_ylabel(names[row])
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(f"{case}: element at the pin")
                ax.legend(frameon=False, fontsize=8)
        axes[2, col].set_xlabel("time t (s)")
    fig.tight_layout()
    fig.savefig(out / "seed_forces.png", dpi=150)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/seed"))
    parser.add_argument("--quick", action="store_true", help="T = 0.5 s (for tests)")
    parser.add_argument("--elements", type=int, default=10)
    parser.add_argument("--dt", type=float, default=2e-3)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t_end = 0.5 if args.quick else 2.0
    cases = {
        "pendulum": run_case(False, args.elements, args.dt, t_end),
        "rigid link + hinge": run_case(True, args.elements, args.dt, t_end),
    }
    write_table(cases, args.out, args.dt)
    plot(cases, args.out)
    print((args.out / "seed_table.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
