"""Spectral analysis of a time integrator, computed from the library's own code (docs/theory.md §6).

The model problem ``ü + ω² u = 0`` is built as a Reissner model (:func:`oscillator_model`): one element
from (0, 0) to (L, 0), node 0 clamped, node 1 with y and θ fixed, a point mass m at node 1, rhoA = rhoI = 0
and EA = k·L. Its one free dof is the axial displacement u of node 1; the axial strain is exactly u/L for
any u (the element stays straight and unrotated), so the internal force is exactly k·u and the model is an
exact linear oscillator with ω = √(k/m). One step of an integrator's own :meth:`~Integrator.step` from each
unit initial state gives a column of the amplification matrix ``A(Ω)``, ``Ω = ωΔt``: 2×2 on (u, v), or
3×3 on (u, v, a) for schemes that carry accelerations in ``State.extra`` (the Newmark family).

From the eigenvalues λ of A: the spectral radius ρ = max |λ|; from the principal (complex) eigenvalue λ_p
with arg λ_p > 0, the algorithmic damping ratio ``ξ = −ln|λ_p| / arg λ_p`` and the relative period error
``Ω / arg λ_p − 1`` (NaN where the eigenvalues are real, i.e. past the bifurcation of an overdamped scheme).

Outputs: :func:`spectral_study` (an ``xarray.Dataset`` over scheme × Ω), :func:`write_tables` (CSV and
netCDF) and :func:`plot_spectral` (the three-panel figure). xarray and matplotlib are imported lazily.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

from reissner.assembly.assembler import Assembly
from reissner.integrators.base import Integrator, State
from reissner.model._validate import check_positive
from reissner.model.model import Model
from reissner.model.section import Section
from reissner.solvers.newton import NewtonOptions

__all__ = [
    "oscillator_model",
    "linear_frequencies",
    "amplification_matrix",
    "SpectralProperties",
    "spectral_properties",
    "rho_infinity",
    "scheme_label",
    "spectral_study",
    "write_tables",
    "plot_spectral",
    "DEFAULT_OMEGAS",
]

log = logging.getLogger(__name__)

#: Ω = ωΔt from 1e-3 to 1e3, 25 points per decade.
DEFAULT_OMEGAS = np.logspace(-3.0, 3.0, 151)

_NEWTON = NewtonOptions(rtol=1e-12)


def oscillator_model(stiffness: float = 1.0, mass: float = 1.0, length: float = 1.0) -> Model:
    """The one-dof linear oscillator as a Reissner model (module docstring): stiffness k (N/m), point mass
    m (kg), element length L (m); EA = k·L, and GA = EI/L² = EA (they do not act: y and θ are fixed)."""
    check_positive("stiffness", stiffness)
    check_positive("mass", mass)
    check_positive("length", length)
    m = Model("linear oscillator (spectral analysis)")
    n0 = m.add_node(0.0, 0.0)
    n1 = m.add_node(length, 0.0)
    EA = stiffness * length
    m.add_element(n0, n1, Section(EA=EA, GA=EA, EI=EA * length**2, rhoA=0.0, rhoI=0.0))
    m.fix(n0)
    m.fix(n1, ("y", "theta"))
    m.add_point_mass(n1, mass=mass)
    return m


def linear_frequencies(model: Model, q: np.ndarray | None = None) -> np.ndarray:
    """Circular frequencies ω (rad/s) [n_free] of the model linearised at configuration q [n_dofs] (default
    the reference configuration), ascending: ``K φ = ω² M φ`` on the free dofs with the static tangent K.
    Dense: for small models (choosing a step with ω_max·Δt < 1, tests)."""
    asm = Assembly(model)
    if q is None:
        q, _ = model.initial_state()
    _, out = asm.internal(np.asarray(q, dtype=float), tangent=True)
    K = asm.global_matrix(out.tangent).toarray()
    free = asm.free
    w2 = scipy.linalg.eigh(K[np.ix_(free, free)], asm.mass.toarray()[np.ix_(free, free)], eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None))


class _Oscillator:
    """The oscillator's assembly and the integrator's state layout: (u, v, extra arrays…) on the free dof."""

    def __init__(self, integrator: Integrator):
        self.model = oscillator_model()
        self.asm = Assembly(self.model)
        self.q_ref, v0 = self.model.initial_state()
        (self.dof,) = self.asm.free
        self.integrator = integrator
        start = integrator.init(self.asm, State(0.0, self.q_ref.copy(), v0))
        n = self.asm.n_dofs
        self.extra = dict(start.extra)
        self.keys = sorted(  # q_lo: the compensation of q, part of q, not a state component of its own
            k for k, x in start.extra.items() if isinstance(x, np.ndarray) and x.shape == (n,) and k != "q_lo"
        )

    @property
    def size(self) -> int:
        return 2 + len(self.keys)

    def state(self, z: np.ndarray) -> State:
        q = self.q_ref.copy()
        q[self.dof] += z[0]
        v = np.zeros_like(q)
        v[self.dof] = z[1]
        extra = dict(self.extra)
        for i, k in enumerate(self.keys):
            x = np.zeros_like(q)
            x[self.dof] = z[2 + i]
            extra[k] = x
        return State(0.0, q, v, extra)

    def vector(self, s: State) -> np.ndarray:
        d = self.dof
        u = s.q[d] - self.q_ref[d] + (s.extra["q_lo"][d] if "q_lo" in s.extra else 0.0)
        return np.array([u, s.v[d], *(s.extra[k][d] for k in self.keys)])

    def matrix(self, Omega: float, newton: NewtonOptions) -> np.ndarray:
        # ω = 1 (k = m = 1), so Δt = Ω and the state (u, v, a) is already in units of (u, ωu, ω²u).
        A = np.empty((self.size, self.size))
        for j in range(self.size):
            z = np.zeros(self.size)
            z[j] = 1.0
            new, _ = self.integrator.step(self.asm, self.state(z), float(Omega), newton)
            A[:, j] = self.vector(new)
        return A


def amplification_matrix(
    integrator: Integrator, Omega: float, newton: NewtonOptions | None = None
) -> np.ndarray:
    """Amplification matrix A(Ω) [k, k] of ``integrator`` on the oscillator with ω = 1 and Δt = Ω, from one
    step of the integrator's own code per unit initial state; state order (u, v, then the arrays of
    ``State.extra`` in key order, e.g. the acceleration a), so k = 2 or 3."""
    check_positive("Omega", Omega)
    return _Oscillator(integrator).matrix(Omega, _NEWTON if newton is None else newton)


@dataclass(frozen=True)
class SpectralProperties:
    """Spectral quantities of one scheme against Ω = ωΔt [n]: eigenvalues [n, k] (complex) of A(Ω);
    spectral_radius [n]; damping_ratio ξ [n] and period_error (T̄/T − 1) [n] from the principal eigenvalue
    (NaN where it is real); principal [n] complex."""

    omega: np.ndarray
    eigenvalues: np.ndarray
    spectral_radius: np.ndarray
    damping_ratio: np.ndarray
    period_error: np.ndarray
    principal: np.ndarray


def _principal(lam: np.ndarray) -> complex:
    """The eigenvalue with positive argument (the physical root pair); NaN if all are real."""
    cplx = lam[lam.imag > 1e-12 * np.maximum(np.abs(lam), 1e-300)]
    if cplx.size == 0:
        return complex(np.nan, np.nan)
    return complex(cplx[np.argmax(np.abs(cplx))])


def spectral_properties(
    integrator: Integrator, omegas: Sequence[float] | np.ndarray = DEFAULT_OMEGAS
) -> SpectralProperties:
    """Spectral radius, damping ratio and period error of ``integrator`` at each Ω in ``omegas`` [n]."""
    omegas = np.asarray(omegas, dtype=float)
    check_positive("omegas", omegas)
    osc = _Oscillator(integrator)
    lam = np.array([np.linalg.eigvals(osc.matrix(W, _NEWTON)) for W in omegas]).astype(complex)
    lam = np.take_along_axis(lam, np.argsort(-np.abs(lam), axis=1), axis=1)
    principal = np.array([_principal(row) for row in lam])
    arg = np.angle(principal)
    with np.errstate(invalid="ignore", divide="ignore"):
        xi = -np.log(np.abs(principal)) / arg
        period = omegas / arg - 1.0
    return SpectralProperties(omegas, lam, np.abs(lam).max(axis=1), xi, period, principal)


def rho_infinity(integrator: Integrator, Omega: float = 1e6, cluster: float = 1e-3) -> float:
    """High-frequency spectral radius measured from the code: ρ(A(Ω)) at a large Ω.

    Eigenvalues closer to each other than ``cluster`` are replaced by their mean before taking the largest
    modulus. Where the limit Ω → ∞ has a multiple, defective eigenvalue (generalized-α: all three tend to
    −ρ∞; HHT at α = −⅓), the single eigenvalues split from it like Ω^(−2/3) (1e-4 at Ω = 1e6) while the
    cluster mean converges like Ω⁻², as the matrix entries do; for simple eigenvalues this changes nothing.
    """
    lam = np.linalg.eigvals(amplification_matrix(integrator, Omega)).astype(complex)
    groups: list[list[complex]] = []
    for x in lam:
        for g in groups:
            if min(abs(x - y) for y in g) < cluster:
                g.append(x)
                break
        else:
            groups.append([x])
    return float(max(abs(np.mean(g)) for g in groups))


def scheme_label(integrator: Integrator) -> str:
    """Registry name with parameters, e.g. ``generalized-alpha(rho_inf=0.8)``."""
    params = ", ".join(f"{k}={v:.4g}" for k, v in integrator.parameters.items())
    return f"{integrator.name or type(integrator).__name__}({params})" if params else integrator.name


def spectral_study(integrators: Sequence[Integrator], omegas: Sequence[float] | np.ndarray = DEFAULT_OMEGAS):
    """``xarray.Dataset`` over (scheme, Omega) with spectral_radius, damping_ratio, period_error and the
    principal eigenvalue (principal_real, principal_imag); all dimensionless. The ``scheme`` coordinate holds
    :func:`scheme_label`; ``parameters`` the JSON of each scheme's parameters; attribute ``rho_inf_measured``
    per scheme is :func:`rho_infinity` at Ω = 1e6."""
    import xarray as xr

    omegas = np.asarray(omegas, dtype=float)
    props = [spectral_properties(integ, omegas) for integ in integrators]
    labels = [scheme_label(integ) for integ in integrators]
    if len(set(labels)) != len(labels):
        raise ValueError(f"the schemes must differ, got the labels {labels}")
    dims = ("scheme", "Omega")
    stack = lambda name: np.array([getattr(p, name) for p in props])  # noqa: E731
    principal = stack("principal")
    ds = xr.Dataset(
        {
            "spectral_radius": (
                dims,
                stack("spectral_radius"),
                {"long_name": "spectral radius ρ", "units": "1"},
            ),
            "damping_ratio": (dims, stack("damping_ratio"), {"long_name": "damping ratio ξ", "units": "1"}),
            "period_error": (
                dims,
                stack("period_error"),
                {"long_name": "relative period error", "units": "1"},
            ),
            "principal_real": (dims, principal.real, {"units": "1"}),
            "principal_imag": (dims, principal.imag, {"units": "1"}),
            "rho_inf_measured": (
                ("scheme",),
                np.array([rho_infinity(integ) for integ in integrators]),
                {"long_name": "spectral radius at Omega = 1e6 (cluster mean)", "units": "1"},
            ),
            "parameters": (("scheme",), np.array([json.dumps(i.parameters) for i in integrators])),
        },
        coords={
            "scheme": ("scheme", np.array(labels), {"long_name": "integrator"}),
            "Omega": ("Omega", omegas, {"long_name": "Ω = ω Δt", "units": "1"}),
        },
        attrs={
            "title": "spectral analysis of reissner integrators (docs/theory.md §6)",
            "model": "one-dof linear oscillator built as a Reissner model, omega = 1, dt = Omega",
        },
    )
    log.info("spectral study of %d schemes at %d values of Omega", len(labels), omegas.size)
    return ds


def write_tables(ds, out_dir: str | Path, stem: str = "spectral") -> list[Path]:
    """Write the study as ``<stem>.csv`` (long format: scheme, Omega, spectral_radius, damping_ratio,
    period_error) and ``<stem>.nc`` (netCDF) in ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"{stem}.csv"
    cols = ["spectral_radius", "damping_ratio", "period_error"]
    ds[cols].to_dataframe().reset_index()[["scheme", "Omega", *cols]].to_csv(
        csv, index=False, float_format="%.10g"
    )
    nc = out / f"{stem}.nc"
    ds.to_netcdf(nc)
    return [csv, nc]


#: Line styles cycled over the schemes of :func:`plot_spectral`, from wide to thin, each with its own dash:
#: several schemes coincide (ρ = 1 of the conservative ones; ξ and the period error at small Ω), and drawn
#: this way each remains visible where it lies on another.
_LINESTYLES = ("-", (0, (6, 3)), (0, (3, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (8, 2, 1, 2, 1, 2)))


def plot_spectral(ds, path: str | Path, period_omega_max: float = 2.0) -> Path:
    """The three-panel figure of a :func:`spectral_study` against Ω = ωΔt: spectral radius (log Ω); damping
    ratio ξ (log–log, where positive: ξ = 0 of the conservative schemes and ξ at the round-off level, ξΩ <
    1e-12, are not drawn); and the period error divided by Ω², (T̄/T − 1)/Ω², for Ω ≤ ``period_omega_max``,
    where the schemes separate (the trapezoidal family tends to 1/12, a scheme of two half-steps to 1/48;
    on log–log axes all lie on Ω²/c lines that cannot be told apart). Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 5.0), layout="constrained")
    W = ds["Omega"].values
    labels = [str(x) for x in ds["scheme"].values]
    n = len(labels)
    for i, label in enumerate(labels):
        sel = ds.sel(scheme=label)
        style = {
            "color": f"C{i % 10}",
            "ls": _LINESTYLES[i % len(_LINESTYLES)],
            "lw": 3.2 - 2.2 * i / max(n - 1, 1),  # the first drawn is the widest and lies underneath
            "zorder": 2 + i,
        }
        axes[0].semilogx(W, sel["spectral_radius"].values, label=label, **style)
        xi = sel["damping_ratio"].values.copy()
        # not drawn: ξ whose 1 − |λ| ≈ ξΩ is at the round-off level of the computed |λ| (~1e-12)
        xi[~(xi * W > 1e-12)] = np.nan
        axes[1].loglog(W, xi, **style)
        resolved = W <= period_omega_max
        axes[2].semilogx(W[resolved], sel["period_error"].values[resolved] / W[resolved] ** 2, **style)
    axes[0].set(xlabel="Ω = ωΔt", ylabel="spectral radius ρ", ylim=(-0.02, 1.05), title="spectral radius")
    axes[1].set(xlabel="Ω = ωΔt", ylabel="damping ratio ξ", title="algorithmic damping (ξ > 0 shown)")
    axes[2].set(
        xlabel="Ω = ωΔt",
        ylabel="(T̄/T − 1) / Ω²",
        title=f"relative period error over Ω², Ω ≤ {period_omega_max:g}",
    )
    axes[2].axhline(1 / 12, color="0.3", lw=0.6, ls=":")
    axes[2].axhline(1 / 48, color="0.3", lw=0.6, ls=":")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.legend(loc="outside lower center", ncol=min(n, 4), fontsize=8, frameon=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
