"""B3 damping study: ED against the Gams-type viscosity at equal low-frequency damping, over the time step.

    python examples/seed_damping_study.py --out DIR [--quick]

The seed paper's claim (3): energy decay (ED, α, β) filters the noise of the resultants better than Gams et
al.'s viscosity-type dissipation (here the labelled reconstruction ``gams-viscous``, c). Equal low-frequency
damping is defined from the library's spectral analysis (``reissner.analysis.spectral``, one step of each
scheme's own code on the 1-dof oscillator): for each model and Δt, c is the root of

    ξ_gams(Ω₁; c) = ξ_ED(α, β)(Ω₁),    Ω₁ = ω₁ Δt,

with ω₁ the first elastic mode of the model (``modal_analysis`` about the reference; the rigid-body modes
have ω = 0). Both schemes' ξ(Ω) depend on α + β and αβ only, and agree to O(αβ Ω²), so c ≈ α + β.

For each case (the pendulum and its rigid-link-plus-hinge variant) and each Δt, EC, ED and the matched
viscosity run to T; the element at the pin gives N, Q, M. Noise is the content above the resolved limit
1/(2πΔt) of that Δt (``reissner.analysis.signals``), as an RMS over the whole record and over the late window
t ≥ T/2 (after the release transient). Δt changes the band, so across Δt only ratios at equal Δt are
compared (viscosity/ED, EC/scheme). The displacement of the mass is compared with EC at Δt = 0.5 ms.

Writes ``DIR/seed_damping.csv`` (one row per run), ``DIR/seed_damping.md`` (one row per case and Δt) and
``DIR/seed_damping.png`` (spectral curves with the models' modes, the noise ratios over Δt, the displacement
error over Δt, and the late residual of N at the largest Δt).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
import scipy.optimize

import reissner
from reissner.analysis.signals import low_pass, resolved_cutoff
from reissner.analysis.spectral import spectral_properties
from reissner.model.library import swinging_pendulum

ALPHA, BETA = 0.1, 0.1
DTS = (2e-3, 5e-3, 10e-3, 20e-3)
DT_REF = 5e-4
T_END = 2.0
CASES = {"pendulum": False, "rigid link + hinge": True}
SCHEMES = ("EC", "ED", "viscous")
RESULTANTS = ("N", "Q", "M")


def elastic_frequencies(model, count: int = 4) -> np.ndarray:
    """The lowest elastic circular frequencies ω (rad/s) of ``model`` about its reference (rigid modes, ω ≈ 0,
    dropped); at most 2 per node (ARPACK wants fewer modes than free dofs)."""
    omega = reissner.modal_analysis(model, count=min(count, 2 * model.n_nodes)).omega
    return omega[omega > 1.0]


def damping_ratio(integrator, Omega: float) -> float:
    """ξ of ``integrator`` at Ω = ωΔt, from the library's step on the 1-dof oscillator."""
    return float(spectral_properties(integrator, [Omega]).damping_ratio[0])


def matched_c(alpha: float, beta: float, Omega: float) -> float:
    """The viscosity c whose damping ratio at Ω equals that of ED(α, β): ξ_gams(Ω; c) = ξ_ED(Ω)."""
    target = damping_ratio(reissner.EnergyDecaying(alpha, beta), Omega)
    s = alpha + beta
    return float(
        scipy.optimize.brentq(
            lambda c: damping_ratio(reissner.GamsViscous(c), Omega) - target, 0.5 * s, 1.5 * s, xtol=1e-12
        )
    )


def schemes(c: float, alpha: float = ALPHA, beta: float = BETA) -> dict:
    return {
        "EC": reissner.EnergyConserving(),
        "ED": reissner.EnergyDecaying(alpha, beta),
        "viscous": reissner.GamsViscous(c),
    }


def run(model, integrator, dt: float, t_end: float) -> dict:
    """One run; the history of u_x of the mass and N, Q, M of the element at the pin, or where it failed."""
    rigid = any(m.name == "link" for m in model.members)
    beam = model.member("beam")
    first = (model.member("link") if rigid else beam).elements[0]
    reached = [0.0]
    wall = time.perf_counter()
    try:
        r = reissner.simulate(
            model, integrator, dt=dt, t_end=t_end, progress=lambda s, n, t, i, e: reached.__setitem__(0, t)
        )
    except (reissner.SimulationError, np.linalg.LinAlgError) as exc:
        return {"failed_at": reached[0], "error": type(exc).__name__}
    E = r.energy_total
    return {
        "time": r.time,
        "ux": r.q[:, beam.end, 0] - r.q[0, beam.end, 0],
        "NQM": r.resultants[:, first].T,
        "energy_lost": float(E[0] - E[-1]),
        "energy_error": float(np.abs(E - E[0]).max()),
        "D_alpha": float(r.series("dissipation_alpha")[-1]),
        "D_beta": float(r.series("dissipation_beta")[-1]),
        "newton": float(r.info["newton_iterations_mean"]),
        "wall": time.perf_counter() - wall,
    }


def noise(t: np.ndarray, y: np.ndarray, dt: float, late: bool) -> float:
    """RMS of the content above 1/(2πΔt): over the whole record, or over t ≥ T/2 (filtered on the whole)."""
    rest = y - low_pass(t, y, resolved_cutoff(dt))
    if late:
        rest = rest[t >= 0.5 * t[-1] - 1e-9]
    return float(np.sqrt(np.mean(rest**2)))


def measure(runs: dict, reference: dict, dt: float) -> None:
    """Add the noise measures and the displacement differences (from the reference and from EC at the same
    Δt) to each successful run."""
    for run in runs.values():
        if "failed_at" in run:
            continue
        t = run["time"]
        run["noise"] = [noise(t, y, dt, late=False) for y in run["NQM"]]
        run["noise_late"] = [noise(t, y, dt, late=True) for y in run["NQM"]]
        ref = np.interp(t, reference["time"], reference["ux"])
        run["dux_ref"] = float(np.abs(run["ux"] - ref).max() / np.ptp(reference["ux"]))
        if "failed_at" not in runs["EC"]:
            run["dux_ec"] = float(np.abs(run["ux"] - runs["EC"]["ux"]).max() / np.ptp(runs["EC"]["ux"]))


def study(
    dts=DTS, n_elements: int = 10, t_end: float = T_END, dt_ref: float = DT_REF, cases=CASES
) -> tuple[list[dict], dict]:
    """All runs: rows [one per case, Δt and scheme] and the histories {(case, dt): {scheme: run}}."""
    rows, histories = [], {}
    for case, rigid in cases.items():
        model = swinging_pendulum(n_elements, rigid_link=rigid)
        omega1 = float(elastic_frequencies(model)[0])
        reference = run(model, reissner.EnergyConserving(), dt_ref, t_end)
        for dt in dts:
            c = matched_c(ALPHA, BETA, omega1 * dt)
            runs = {name: run(model, integ, dt, t_end) for name, integ in schemes(c).items()}
            measure(runs, reference, dt)
            histories[case, dt] = runs
            for name, r in runs.items():
                row = {
                    "case": case,
                    "dt": dt,
                    "omega1": omega1,
                    "Omega1": omega1 * dt,
                    "c": c,
                    "scheme": name,
                }
                row["failed_at"] = r.get("failed_at", "")
                for k, key in enumerate(RESULTANTS):
                    row[f"noise_{key}"] = r["noise"][k] if "noise" in r else np.nan
                    row[f"late_noise_{key}"] = r["noise_late"][k] if "noise" in r else np.nan
                for key in ("dux_ref", "dux_ec", "energy_lost", "energy_error", "D_alpha", "D_beta"):
                    row[key] = r.get(key, np.nan)
                row["newton"], row["wall"] = r.get("newton", np.nan), r.get("wall", np.nan)
                rows.append(row)
    return rows, histories


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def summary(rows: list[dict]) -> list[dict]:
    """One row per case and Δt: the matched c, the viscosity/ED noise ratios (whole record and late window),
    EC/ED, the displacement differences from the reference and the energy each loses."""
    out = []
    keys = sorted({(r["case"], r["dt"]) for r in rows}, key=lambda k: (list(CASES).index(k[0]), k[1]))
    for case, dt in keys:
        by = {r["scheme"]: r for r in rows if r["case"] == case and r["dt"] == dt}
        ec, ed, vi = by["EC"], by["ED"], by["viscous"]
        s = {"case": case, "Δt (ms)": 1e3 * dt, "Ω₁": ed["Omega1"], "c": ed["c"]}
        for key in ("N", "Q") + (("M",) if case == "pendulum" else ()):
            s[f"visc/ED {key}"] = vi[f"noise_{key}"] / ed[f"noise_{key}"]
        for key in ("N", "Q") + (("M",) if case == "pendulum" else ()):
            s[f"visc/ED {key}, late"] = vi[f"late_noise_{key}"] / ed[f"late_noise_{key}"]
        s["EC/ED N, Q"] = (
            f"{ec['noise_N'] / ed['noise_N']:.3g}, {ec['noise_Q'] / ed['noise_Q']:.3g}"
            if not ec["failed_at"]
            else f"EC fails at t = {ec['failed_at']:.2f} s"
        )
        s["Δu_x/range EC, ED, visc"] = ", ".join(
            "—" if np.isnan(r["dux_ref"]) else f"{r['dux_ref']:.2g}" for r in (ec, ed, vi)
        )
        s["EC energy error (J)"] = ec["energy_error"]
        s["lost ED: D_α + D_β (J)"] = f"{ed['D_alpha']:.2g} + {ed['D_beta']:.2g}"
        s["lost visc (J)"] = vi["energy_lost"]
        out.append(s)
    return out


def _cell(key: str, value) -> str:
    if not isinstance(value, float):
        return str(value)
    if np.isnan(value):
        return "—"
    return f"{value:.4f}" if key == "c" else f"{value:.3g}"


def write_markdown(table: list[dict], path: Path, wall: float) -> None:
    lines = []
    for case in CASES:
        part = [s for s in table if s["case"] == case]
        if not part:
            continue
        keys = [k for k in part[0] if k != "case"]
        lines += [f"**{case}**", "", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        for s in part:
            cells = [_cell(k, s[k]) for k in keys]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(f"Study run time {wall:.0f} s.")
    path.write_text("\n".join(lines) + "\n")


def plot(rows: list[dict], histories: dict, out: Path, n_elements: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    dts = sorted({r["dt"] for r in rows})
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5), layout="constrained")
    # (a), (b): spectral radius and damping ratio; ticks at the pendulum's modes ωΔt for each Δt
    W = np.logspace(-2, 4, 145)
    c = float(np.median([r["c"] for r in rows]))
    spec = {
        f"ED α={ALPHA:g}, β={BETA:g}": spectral_properties(reissner.EnergyDecaying(ALPHA, BETA), W),
        f"viscosity c={c:.4g}": spectral_properties(reissner.GamsViscous(c), W),
    }
    omega = elastic_frequencies(swinging_pendulum(n_elements), count=20)
    # ED solid and wide underneath, the viscosity dashed on top: they coincide for Ω ≲ 6
    for (label, p), color, style in zip(
        spec.items(), ("C3", "C0"), ({"lw": 2.4, "ls": "-"}, {"lw": 1.2, "ls": "--"}), strict=True
    ):
        axes[0, 0].semilogx(W, p.spectral_radius, color=color, label=label, **style)
        axes[0, 1].loglog(W, p.damping_ratio, color=color, label=label, **style)
    for i, dt in enumerate(dts):
        color, Om = f"C{i + 4}", omega * dt
        axes[0, 0].plot(
            Om,
            np.full_like(Om, 0.6 - 0.03 * i),
            "|",
            color=color,
            ms=8,
            label=f"pendulum modes ωΔt, Δt = {dt * 1e3:g} ms",
        )
        axes[0, 1].axvline(Om[0], color=color, ls=":", lw=1.2)
    axes[0, 0].set(xlabel="Ω = ωΔt", ylabel="spectral radius ρ", title="spectral radius (1-dof oscillator)")
    axes[0, 0].set_ylim(0.45, 1.02)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    axes[0, 1].set(xlabel="Ω = ωΔt", ylabel="damping ratio ξ", title="damping ratio (dotted: Ω₁ = ω₁Δt)")
    axes[0, 1].legend(fontsize=8)
    # (c): displacement difference from the reference
    ax = axes[0, 2]
    # case by line style and marker (pendulum solid, filled circles; rigid link dashed, open squares)
    for case, ls, mk, mfc in zip(CASES, ("-", "--"), ("o", "s"), (None, "none"), strict=True):
        for scheme, color in (("EC", "0.4"), ("ED", "C3"), ("viscous", "C0")):
            sel = [r for r in rows if r["case"] == case and r["scheme"] == scheme and not r["failed_at"]]
            ax.loglog(
                [1e3 * r["dt"] for r in sel],
                [r["dux_ref"] for r in sel],
                ls,
                marker=mk,
                mfc=mfc,
                color=color,
                label=f"{scheme}, {case}",
            )
    ax.set(xlabel="Δt (ms)", ylabel="max |u_x − u_x,ref| / range", title="mass displacement vs EC at 0.5 ms")
    ax.legend(fontsize=7)
    # (d), (e): viscosity/ED noise ratios over Δt
    for ax, case in zip(axes[1, :2], CASES, strict=True):
        for k, key in enumerate(RESULTANTS[: 3 if case == "pendulum" else 2]):
            # window by line style and marker: whole record dashed, open circles; t ≥ T/2 solid, squares
            for late, style, mk, mfc in ((False, "--", "o", "none"), (True, "-", "s", None)):
                col = f"{'late_' if late else ''}noise_{key}"
                ed = [r for r in rows if r["case"] == case and r["scheme"] == "ED"]
                vi = [r for r in rows if r["case"] == case and r["scheme"] == "viscous"]
                ratio = [v[col] / e[col] for v, e in zip(vi, ed, strict=True)]
                ax.loglog(
                    [1e3 * r["dt"] for r in ed],
                    ratio,
                    style,
                    marker=mk,
                    mfc=mfc,
                    color=f"C{k}",
                    # N, Q, M from wide to thin: Q and M nearly coincide on the pendulum
                    lw=2.6 - 0.8 * k,
                    ms=8 - 2 * k,
                    zorder=2 + k,
                    label=f"{key}, {'t ≥ T/2' if late else 'whole record'}",
                )
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_yticks([0.5, 1, 2, 5, 10], ["0.5", "1", "2", "5", "10"])
        ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set(
            xlabel="Δt (ms)",
            ylabel="noise viscosity / noise ED",
            title=f"{case}: > 1 where ED filters better",
        )
        ax.legend(fontsize=7)
    # (f): the late residual of N at the largest Δt, pendulum
    ax = axes[1, 2]
    dt = dts[-1]
    limit = 0.06  # N; EC's residual is larger and clipped (its RMS is in the legend)
    for scheme, color, z in (("EC", "0.6", 1), ("viscous", "C0", 2), ("ED", "C3", 3)):
        r = histories["pendulum", dt][scheme]
        t, y = r["time"], r["NQM"][0]
        hf = y - low_pass(t, y, resolved_cutoff(dt))
        rms = float(np.sqrt(np.mean(hf**2)))
        label = f"{scheme} (RMS {rms:.2g} N{', clipped' if np.abs(hf).max() > limit else ''})"
        ax.plot(t, hf, color=color, lw=0.9, label=label, zorder=z)
    ax.set(
        xlabel="time t (s)",
        ylabel="N − low-pass(N) (N)",
        ylim=(-limit, limit),
        title=f"pendulum, Δt = {dt * 1e3:g} ms: N above {resolved_cutoff(dt):.1f} Hz",
    )
    ax.legend(fontsize=8)
    for a in (axes[0, 2], axes[1, 0], axes[1, 1]):
        a.set_xticks([1e3 * dt for dt in dts], [f"{1e3 * dt:g}" for dt in dts])
        a.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    for a in axes.flat:
        a.grid(True, which="both", alpha=0.3)
    fig.savefig(out / "seed_damping.png", dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/seed_damping"))
    parser.add_argument("--quick", action="store_true", help="Δt = 5, 20 ms, T = 1 s, 6 elements (for tests)")
    parser.add_argument("--elements", type=int, default=10)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter()
    if args.quick:
        rows, histories = study((5e-3, 20e-3), 6, 1.0, 1e-3)
        n = 6
    else:
        rows, histories = study(n_elements=args.elements)
        n = args.elements
    wall = time.perf_counter() - wall
    write_csv(rows, args.out / "seed_damping.csv")
    table = summary(rows)
    write_markdown(table, args.out / "seed_damping.md", wall)
    plot(rows, histories, args.out, n)
    print((args.out / "seed_damping.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
