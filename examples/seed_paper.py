"""Reproduce the seed paper's Figs. 2 and 3 on its four-bar mechanism (reconstructed), and the pendulum B3.

    python examples/seed_paper.py --out DIR [--quick] [--elements N] [--dt DT]

Cases: ``seed_four_bar()`` (the paper's swinging four-bar, geometry reconstructed; docs/seed-paper.md) and
``swinging_pendulum()`` (docs/benchmarks.md B3), and the four-bar with the mass at the coupler's mid-node
(``--elements`` even). Schemes: the energy-conserving scheme (EC), the energy-decaying
scheme (ED, α = β = 0.1), the Gams-type viscosity (ED with α = c = 0.2, β = 0) and ED2 (ρ∞ = 0.5). Writes

- ``DIR/seed_displacement.png``: Fig. 2, the horizontal displacement of the mass, EC and ED overlaid, and
  below it each scheme's difference from EC (the curves above cannot be told apart);
- ``DIR/seed_forces.png`` (four-bar, the coupler's element at B), ``DIR/seed_forces_four_bar_mid.png`` (the
  variant, same element) and ``DIR/seed_forces_pendulum.png`` (the element at the pin): Fig. 3, N, Q and M
  with the four schemes (left), and the running RMS of their high-frequency part on a log axis (right),
  where the schemes separate;
- ``DIR/seed_table.csv`` / ``DIR/seed_table.md``: per case and scheme the RMS and the noise of N, Q and M, the
  ratio EC/scheme, the largest displacement difference from EC relative to its range, the energy lost and
  EC's energy error, relative to ``Result.energy_scale``.

Noise (``reissner.analysis.signals.high_frequency_rms``): the RMS over the record of y − lowpass(y), lowpass a
zero-phase 4th-order Butterworth filter (forward-backward, ``sosfiltfilt``) at the resolved limit
f_c = 1/(2πΔt) (79.6 Hz at Δt = 2 ms): a mode with ωΔt > 1 is not resolved by the step, so what a scheme
shows of it is an artefact of the scheme. ``--quick``: T = 0.5 s (for tests).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

import reissner
from reissner.analysis.signals import high_frequency_rms, low_pass, resolved_cutoff
from reissner.model.library import seed_four_bar, swinging_pendulum

#: (label, registry name, parameters). ED at ρ∞ = 2/3 (α = β = 0.1); the viscosity with c = α + β has the
#: same low-frequency damping ratio of elastic modes, ξ ≈ (α + β)Ω/2 = cΩ/2.
SCHEMES = [
    ("EC", "energy-conserving", {}),
    ("ED α=β=0.1", "energy-decaying", {"alpha": 0.1, "beta": 0.1}),
    ("Gams-type c=0.2", "gams-viscous", {"c": 0.2}),
    ("ED2 ρ∞=0.5", "energy-decaying-2", {"rho_inf": 0.5}),
]
#: Drawing style per scheme: EC underneath, wide and light; the others on top, thinner. ED and the viscosity
#: coincide where both are smooth: their dashes alternate (the viscosity's offset by one dash) so both show.
STYLE = {
    "EC": {"color": "0.6", "lw": 2.2, "ls": "-", "zorder": 1},
    "ED α=β=0.1": {"color": "C3", "lw": 1.1, "ls": (0, (4, 4)), "zorder": 4},
    "Gams-type c=0.2": {"color": "C0", "lw": 1.1, "ls": (4, (4, 4)), "zorder": 3},
    "ED2 ρ∞=0.5": {"color": "C2", "lw": 1.0, "ls": (0, (1, 1.5)), "zorder": 2},
}
NAMES = ("axial force N (N)", "shear force Q (N)", "bending moment M (N m)")


def cases(n_elements: int) -> dict:
    """Case name → (model, node of the mass, element whose resultants are shown, its description)."""
    four_bar = seed_four_bar(n_elements)
    coupler = four_bar.member("coupler")
    variant = seed_four_bar(n_elements, mass_at="coupler-mid")
    mid = variant.member("coupler")
    pendulum = swinging_pendulum(n_elements)
    beam = pendulum.member("beam")
    return {
        "four-bar": (four_bar, coupler.end, coupler.elements[0], "coupler, element at B"),
        "four-bar, mass mid-coupler": (variant, mid.nodes[n_elements // 2], mid.elements[0], "coupler at B"),
        "pendulum": (pendulum, beam.end, beam.elements[0], "element at the pin"),
    }


def run_case(model, mass_node: int, element: int, dt: float, t_end: float) -> dict:
    """Every scheme of :data:`SCHEMES` on one model; per scheme the time (s), u_x of the mass (m), N, Q, M
    of ``element`` [3, nt] (N, N, N m), the noise of each, energies (J) and the wall time (s)."""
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
            "ux": r.q[:, mass_node, 0] - r.q[0, mass_node, 0],
            "NQM": r.resultants[:, element].T,
            "energy_lost": -(r.energy_total[-1] - r.energy_total[0]),
            "energy_error": float(np.abs(r.energy_total - r.energy_total[0]).max()),
            "energy_scale": r.energy_scale,
            "newton": r.info["newton_iterations_mean"],
            "wall": wall,
        }
    ec = runs["EC"]
    for run in runs.values():
        run["rms"] = [float(np.sqrt(np.mean(s**2))) for s in run["NQM"]]
        run["noise"] = [high_frequency_rms(run["time"], s) for s in run["NQM"]]
        run["dux"] = float(np.abs(run["ux"] - ec["ux"]).max() / np.ptp(ec["ux"]))
    return runs


def write_table(results: dict, out: Path, dt: float) -> None:
    rows = []
    for case, runs in results.items():
        ec = runs["EC"]["noise"]
        for label, run in runs.items():
            row = {"case": case, "scheme": label}
            for k, q in enumerate("NQM"):
                row[f"RMS {q}"] = run["rms"][k]
                row[f"noise {q}"] = run["noise"][k]
            for k, q in enumerate("NQM"):
                row[f"EC/scheme {q}"] = ec[k] / run["noise"][k]
            row["max |Δu_x| / range"] = run["dux"]
            row["energy lost / scale"] = run["energy_lost"] / run["energy_scale"]
            row["max |E - E0| / scale"] = run["energy_error"] / run["energy_scale"]
            row["energy scale (J)"] = run["energy_scale"]
            row["Newton its/step"] = run["newton"]
            row["wall (s)"] = run["wall"]
            rows.append(row)
    with open(out / "seed_table.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    keys = list(rows[0])
    lines = [
        "Noise: RMS of y − lowpass(y), 4th-order zero-phase Butterworth at 1/(2πΔt) = "
        f"{resolved_cutoff(dt):.1f} Hz (Δt = {dt:g} s), of N (N), Q (N) and M (N m) of the four-bars' "
        "coupler element at B, the pendulum's at the pin; energies relative to Result.energy_scale.",
        "",
        "| " + " | ".join(keys) + " |",
        "|" + "---|" * len(keys),
    ]
    for row in rows:
        cells = [f"{v:.3g}" if isinstance(v, float) else str(v) for v in row.values()]
        lines.append("| " + " | ".join(cells) + " |")
    (out / "seed_table.md").write_text("\n".join(lines) + "\n")


def running_rms(t: np.ndarray, y: np.ndarray, dt: float, window: float) -> np.ndarray:
    """RMS of the high-frequency part of y (above 1/(2πΔt)) over a sliding window (s)."""
    hf = y - low_pass(t, y, resolved_cutoff(dt))
    n = max(1, int(round(window / dt)))
    return np.sqrt(np.convolve(hf**2, np.ones(n) / n, mode="same"))


def plot(results: dict, info: dict, out: Path, dt: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Fig. 2: u_x of the mass, EC and ED overlaid; below, each scheme minus EC (they overlap above)
    fig, axes = plt.subplots(2, len(results), figsize=(5.6 * len(results), 5.4), squeeze=False, sharex="col")
    for col, (case, runs) in enumerate(results.items()):
        ax = axes[0, col]
        for label in ("EC", "ED α=β=0.1"):
            ax.plot(runs[label]["time"], runs[label]["ux"], label=label, **STYLE[label])
        ax.set(ylabel="$u_x$ of the mass (m)", title=f"{case}: horizontal displacement of the mass")
        ax.legend(loc="best", fontsize=8)
        ax = axes[1, col]
        ec = runs["EC"]["ux"]
        for label, run in runs.items():
            if label != "EC":
                ax.plot(run["time"], run["ux"] - ec, label=label, **STYLE[label])
        ax.set(xlabel="time t (s)", ylabel="$u_x - u_x^{EC}$ (m)")
        ax.legend(loc="best", fontsize=8)
        for a in axes[:, col]:
            a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "seed_displacement.png", dpi=150)
    plt.close(fig)

    # Fig. 3: N, Q, M (left) and their high-frequency running RMS on a log axis (right)
    window = 25 * dt
    for case, runs in results.items():
        name = {"four-bar": "seed_forces.png", "pendulum": "seed_forces_pendulum.png"}.get(
            case, "seed_forces_four_bar_mid.png"
        )
        fig, axes = plt.subplots(3, 2, figsize=(11, 7.8), sharex=True)
        for row in range(3):
            for label, run in runs.items():
                axes[row, 0].plot(run["time"], run["NQM"][row], label=label, **STYLE[label])
                rr = running_rms(run["time"], run["NQM"][row], dt, window)
                axes[row, 1].semilogy(run["time"], np.maximum(rr, 1e-30), label=label, **STYLE[label])
            axes[row, 0].set_ylabel(NAMES[row])
            axes[row, 1].set_ylabel(f"high-frequency RMS of {'NQM'[row]} ({('N', 'N', 'N m')[row]})")
            for a in axes[row]:
                a.grid(alpha=0.3, which="both")
        axes[0, 0].set_title(f"{case}, {info[case]}: resultants")
        axes[0, 1].set_title(
            f"content above 1/(2πΔt) = {resolved_cutoff(dt):.0f} Hz, RMS over {window * 1e3:.0f} ms (log)"
        )
        axes[0, 0].legend(loc="best", fontsize=8, ncol=2)
        axes[0, 1].legend(loc="lower right", fontsize=8, ncol=2)
        for a in axes[2]:
            a.set_xlabel("time t (s)")
        fig.tight_layout()
        fig.savefig(out / name, dpi=150)
        plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/seed"))
    parser.add_argument("--quick", action="store_true", help="T = 0.5 s (for tests)")
    parser.add_argument("--elements", type=int, default=10, help="elements of the flexible member")
    parser.add_argument("--dt", type=float, default=2e-3, help="time step (s)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t_end = 0.5 if args.quick else 2.0
    results, info = {}, {}
    for case, (model, mass_node, element, what) in cases(args.elements).items():
        results[case] = run_case(model, mass_node, element, args.dt, t_end)
        info[case] = what
    write_table(results, args.out, args.dt)
    plot(results, info, args.out, args.dt)
    print((args.out / "seed_table.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
