"""No false alarms: the energy-exact schemes never trigger the energy-creation warning on the shipped
examples (the energy scale is the largest energy that flows, not |E| ≈ 0 of a body released from rest), and
``--quiet`` silences warnings."""

import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import reissner

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXACT = ("energy-conserving", "energy-decaying", "energy-momentum", "energy-decaying-2", "gams-viscous")
DYNAMIC = [
    p.name for p in sorted(EXAMPLES.glob("*.toml")) if reissner.load_model(p).analysis.kind == "dynamic"
]


@pytest.mark.parametrize("scheme", EXACT)
@pytest.mark.parametrize("file", DYNAMIC)
def test_energy_exact_schemes_raise_no_energy_warning_on_the_examples(file, scheme, caplog):
    mf = reissner.load_model(EXAMPLES / file)
    a = mf.analysis
    newton = a.newton_options()
    try:
        integrator = reissner.make_integrator(scheme)
        with caplog.at_level(logging.WARNING, logger="reissner"):
            r = reissner.simulate(mf.model, integrator, dt=a.dt, t_end=min(a.t_end, 60 * a.dt), newton=newton)
    except ValueError as exc:  # a model the scheme does not take (named in docs/schemes.md)
        assert scheme in str(exc)
        return
    assert not [rec for rec in caplog.records if "energy balance residual" in rec.getMessage()]
    assert np.abs(r.energy_balance_residual).max() <= 1e-8 * r.energy_scale


def test_the_energy_scale_is_the_largest_energy_that_flows():
    """A pendulum released from rest: E stays ≈ 0, T and V_g do not; the scale is theirs."""
    mf = reissner.load_model(EXAMPLES / "swinging_pendulum.toml")
    r = reissner.simulate(mf.model, "energy-conserving", dt=mf.analysis.dt, t_end=40 * mf.analysis.dt)
    assert np.abs(r.energy_total).max() < 1e-6 * r.energy_scale
    assert r.energy_scale == max(
        np.abs(r.energy_kinetic).max(),
        np.abs(r.energy_gravity).max(),
        np.abs(r.energy_strain).max(),
        np.abs(r.work_external).max(),
    )


def test_quiet_silences_warnings(tmp_path):
    """A run that warns (Newton limited to 2 iterations: every step is cut back, each cut-back logged as a
    warning) prints them on stderr, and nothing under --quiet."""
    text = (EXAMPLES / "flying_spaghetti.toml").read_text()
    file = tmp_path / "tight.toml"
    file.write_text(text.replace("max_iterations = 25", "max_iterations = 2\ncontinuation = false"))
    args = [sys.executable, "-m", "reissner.cli.main", "run", str(file), "--t-end", "0.5", "--no-plots"]
    loud = subprocess.run([*args, "--out", str(tmp_path / "a")], capture_output=True, text=True)
    quiet = subprocess.run([*args, "--out", str(tmp_path / "b"), "--quiet"], capture_output=True, text=True)
    assert quiet.returncode == loud.returncode == 0, loud.stderr
    assert "WARNING" in loud.stderr and "cutting back" in loud.stderr
    assert quiet.stderr == ""
