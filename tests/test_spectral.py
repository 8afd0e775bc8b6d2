"""Spectral analysis from the code (docs/theory.md §6): the oscillator model, ρ∞ against the closed forms,
accuracy at small Ω, the generalized-α family against its textbook amplification matrix, outputs and CLI."""

import argparse
import json

import numpy as np
import pytest

from reissner.analysis import spectral
from reissner.analysis.spectral import (
    amplification_matrix,
    oscillator_model,
    rho_infinity,
    spectral_properties,
)
from reissner.assembly import Assembly
from reissner.cli import spectral as cli_spectral
from reissner.integrators import (
    HHT,
    EnergyConserving,
    EnergyDecaying,
    GamsViscous,
    GeneralizedAlpha,
    Midpoint,
    Newmark,
    Trapezoidal,
)


def test_oscillator_is_an_exact_linear_oscillator():
    k, m, L = 3.0, 2.0, 0.7
    model = oscillator_model(stiffness=k, mass=m, length=L)
    asm = Assembly(model)
    q0, _ = model.initial_state()
    assert asm.free.tolist() == [3]  # x of node 1 only
    assert asm.mass.toarray()[3, 3] == m
    for u in (-0.5, 1e-3, 0.3, 2.0):  # far beyond small strains: the axial strain is exactly u/L
        q = q0.copy()
        q[3] += u
        f, out = asm.internal(q)
        assert f[3] == pytest.approx(k * u, rel=1e-14)
        K = out.tangent[0]
        assert K[3, 3] == pytest.approx(k, rel=1e-14)
        assert asm.strain_energy(q) == pytest.approx(0.5 * k * u * u, rel=1e-14)


def test_ec_amplification_is_the_cayley_transform():
    """EC (= mid-point = trapezoidal for the linear oscillator): A = (I − ΩJ/2)⁻¹(I + ΩJ/2)."""
    for W in (1e-3, 0.3, 2.0, 50.0):
        J = np.array([[0.0, 1.0], [-1.0, 0.0]]) * W / 2
        exact = np.linalg.solve(np.eye(2) - J, np.eye(2) + J)
        for integ in (EnergyConserving(), Midpoint(), Trapezoidal()):
            np.testing.assert_allclose(amplification_matrix(integ, W), exact, rtol=0, atol=1e-12)


ED_PARAMETERS = [(0.0, 0.0), (0.1, 0.1), (0.0, 0.1), (0.2, 0.0), (0.05, 0.2), (0.25, 0.25), (0.5, 0.1)]


def _ed_closed(a, b):
    return max(abs(1 - 2 * a) / (1 + 2 * a), abs(1 - 2 * b) / (1 + 2 * b))


@pytest.mark.parametrize("alpha, beta", ED_PARAMETERS)
def test_rho_inf_energy_decaying(alpha, beta):
    integ = EnergyDecaying(alpha, beta)
    lam = np.linalg.eigvals(amplification_matrix(integ, 1e6))
    assert abs(np.abs(lam).max() - _ed_closed(alpha, beta)) <= 1e-6
    assert abs(rho_infinity(integ) - integ.rho_inf) <= 1e-6


def test_rho_inf_ec_and_gams():
    assert abs(rho_infinity(EnergyConserving()) - 1.0) <= 1e-6
    assert abs(np.abs(np.linalg.eigvals(amplification_matrix(EnergyConserving(), 1e6))).max() - 1) <= 1e-12
    for c in (0.05, 0.5):  # the β = 0 root tends to −1 whatever c
        assert abs(rho_infinity(GamsViscous(c)) - 1.0) <= 1e-6


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8, 1.0])
def test_rho_inf_generalized_alpha(rho):
    """All three eigenvalues tend to −ρ∞: a triple, defective root at Ω = ∞, so each eigenvalue at Ω = 1e6
    is still ~Ω^(−2/3) ≈ 1e-4 away from it (a property of the scheme, not of the code); their mean, which
    converges like Ω⁻², gives ρ∞ to 1e-6."""
    integ = GeneralizedAlpha(rho)
    lam = np.linalg.eigvals(amplification_matrix(integ, 1e6))
    assert lam.size == 3
    assert abs(-lam.mean().real - rho) <= 1e-6
    assert abs(rho_infinity(integ) - rho) <= 1e-6
    assert np.abs(lam + rho).max() <= 3e-4  # each root near −ρ∞ (the Ω^(−2/3) splitting)


@pytest.mark.parametrize("alpha", [0.0, -0.05, -0.1, -0.2, -0.3, -1.0 / 3.0])
def test_rho_inf_hht(alpha):
    integ = HHT(hht_alpha=alpha)
    expected = (1 + alpha) / (1 - alpha)
    assert abs(rho_infinity(integ) - expected) <= 1e-6
    if alpha > -0.3:  # simple roots: the plain spectral radius at 1e6 is already converged
        lam = np.linalg.eigvals(amplification_matrix(integ, 1e6))
        assert abs(np.abs(lam).max() - expected) <= 1e-6
    assert HHT(rho_inf=expected).hht_alpha == pytest.approx(alpha, abs=1e-15)


@pytest.mark.parametrize("beta, gamma", [(0.25, 0.5), (0.3025, 0.6), (0.5, 0.5), (0.4, 0.7)])
def test_rho_inf_newmark(beta, gamma):
    assert abs(rho_infinity(Newmark(beta, gamma)) - Newmark(beta, gamma).rho_inf) <= 1e-6


def _textbook_generalized_alpha(W, am, af, b, g):
    """A(Ω) of the linear oscillator (ω = 1, Δt = Ω) on (u, v, a), written out by hand."""
    A = np.zeros((3, 3))
    for j in range(3):
        u0, v0, a0 = np.eye(3)[j]
        c = (1 - am) + W**2 * (1 - af) * b
        a1 = -(am * a0 + (1 - af) * (u0 + W * v0 + W**2 * (0.5 - b) * a0) + af * u0) / c
        u1 = u0 + W * v0 + W**2 * ((0.5 - b) * a0 + b * a1)
        v1 = v0 + W * ((1 - g) * a0 + g * a1)
        A[:, j] = [u1, v1, a1]
    return A


@pytest.mark.parametrize(
    "integ", [GeneralizedAlpha(0.0), GeneralizedAlpha(0.7), HHT(-0.2), Newmark(0.3, 0.6)]
)
def test_newmark_family_matches_the_textbook_matrix(integ):
    for W in (1e-2, 0.5, 3.0, 1e3):
        ref = _textbook_generalized_alpha(W, integ.alpha_m, integ.alpha_f, integ.beta, integ.gamma)
        np.testing.assert_allclose(amplification_matrix(integ, W), ref, rtol=1e-9, atol=1e-10)


def test_accuracy_at_small_omega():
    """EC: no damping, period error Ω²/12; ED: ξ ≈ (α + β)Ω/2 (first order); generalized-α: ξ = O(Ω³)."""
    W = np.array([1e-3, 3e-3, 1e-2, 3e-2])
    ec = spectral_properties(EnergyConserving(), W)
    assert np.abs(ec.damping_ratio).max() <= 1e-10
    np.testing.assert_allclose(ec.period_error, W**2 / 12, rtol=1e-3)
    a, b = 0.05, 0.1
    ed = spectral_properties(EnergyDecaying(a, b), W)
    np.testing.assert_allclose(ed.damping_ratio, (a + b) * W / 2, rtol=0.05)
    W3 = np.array([1e-2, 3e-2, 1e-1])  # below, ξ ~ Ω³ is at the round-off level of |λ|
    ga = spectral_properties(GeneralizedAlpha(0.5), W3)
    slope = np.polyfit(np.log(W3), np.log(ga.damping_ratio), 1)[0]
    assert abs(slope - 3.0) <= 0.1
    np.testing.assert_array_less(ga.spectral_radius, 1.0)


def test_overdamped_roots_have_no_period():
    p = spectral_properties(EnergyDecaying(0.25, 0.25), [1e3])
    assert np.isnan(p.damping_ratio[0]) or p.damping_ratio[0] > 0
    p = spectral_properties(GeneralizedAlpha(0.0), [1e3])
    assert p.spectral_radius[0] < 0.02


def test_study_tables_and_figure(tmp_path):
    import xarray as xr

    omegas = np.logspace(-2, 2, 9)
    ds = spectral.spectral_study([EnergyConserving(), GeneralizedAlpha(0.5)], omegas)
    assert ds["spectral_radius"].shape == (2, 9)
    paths = spectral.write_tables(ds, tmp_path)
    back = xr.open_dataset(paths[1])
    np.testing.assert_allclose(back["spectral_radius"].values, ds["spectral_radius"].values)
    assert json.loads(str(back["parameters"].values[1])) == {"rho_inf": 0.5}
    back.close()
    lines = paths[0].read_text().splitlines()
    assert lines[0] == "scheme,Omega,spectral_radius,damping_ratio,period_error"
    assert len(lines) == 1 + 2 * 9
    fig = spectral.plot_spectral(ds, tmp_path / "spectral.png")
    assert fig.stat().st_size > 10_000


def test_cli_subcommand(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="reissner")
    sub = parser.add_subparsers(dest="command")
    cli_spectral.add_parser(sub)
    args = parser.parse_args(
        [
            "spectral",
            "--integrator",
            "energy-conserving",
            "--integrator",
            "generalized-alpha:rho_inf=0.5",
            "--points",
            "7",
            "--out",
            str(tmp_path),
        ]
    )
    assert args.func(args) == 0
    for name in ("spectral.csv", "spectral.nc", "spectral.png"):
        assert (tmp_path / name).exists()
    out = capsys.readouterr().out
    assert "generalized-alpha(rho_inf=0.5)" in out
    bad = parser.parse_args(["spectral", "--integrator", "generalised-alpha", "--out", str(tmp_path)])
    assert bad.func(bad) == 2
    assert "did you mean" in capsys.readouterr().err


def test_cli_default_schemes_include_em_and_ed2(tmp_path, capsys):
    """The command that makes docs/figures/spectral.png (``reissner spectral --out DIR``), on 3 points."""
    parser = argparse.ArgumentParser(prog="reissner")
    sub = parser.add_subparsers(dest="command")
    cli_spectral.add_parser(sub)
    args = parser.parse_args(["spectral", "--points", "3", "--out", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "energy-momentum" in out and "energy-decaying-2(" in out
    assert (tmp_path / "spectral.png").stat().st_size > 10_000
