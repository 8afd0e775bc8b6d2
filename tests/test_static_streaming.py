"""Static analyses stream their steps to results.nc as they converge: the file of a completed run is the
dataset of the returned result; a SIGKILLed run leaves a readable file with the steps synced before; SIGINT
and SIGTERM stop after the current step with status interrupted (exit 130, 143); a failed run keeps its
steps with status failed. Kills and signals land deterministically through REISSNER_CRASH_AT."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import reissner
from reissner.analysis.arclength import solve_arclength, solve_displacement_control
from reissner.cli.main import EXIT_OK, main
from reissner.io import open_results, parse_model
from reissner.io.dataset import static_to_dataset

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ROLLUP = EXAMPLES / "rollup.toml"
LEE = EXAMPLES / "lee_frame.toml"


def _model(tmp_path: Path, source: Path, *edits: tuple[str, str]) -> Path:
    """``source`` with the results synced every 2 steps and the ``(old, new)`` text replacements."""
    text = source.read_text().replace("[output]", "[output]\nsync_every = 2", 1)
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / source.name
    path.write_text(text)
    return path


def _run(model: Path, out: Path, crash: str) -> tuple[int, str]:
    env = dict(os.environ)
    env["REISSNER_CRASH_AT"] = crash
    cmd = [
        sys.executable,
        "-m",
        "reissner.cli.main",
        "run",
        str(model),
        "--out",
        str(out),
        "--no-plots",
        "-q",
    ]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    return proc.returncode, proc.stderr


def _static_vars(ds) -> dict:
    return {k: ds[k].values for k in ds.variables if "step" in ds[k].dims}


# ======================================================================================= Python API hooks
def test_on_step_and_should_stop_of_the_solvers():
    """on_step sees every step of the returned result as it converges; should_stop ends the analysis after
    the step it is polled on, with status interrupted."""
    mf = parse_model(ROLLUP.read_text())
    end = mf.model.members[0].end
    calls = {
        "static": lambda **kw: reissner.solve_static(mf.model, n_steps=8, **kw),
        "arclength": lambda **kw: solve_arclength(mf.model, monitor=(end, "theta"), max_steps=10, **kw),
        "displacement": lambda **kw: solve_displacement_control(mf.model, end, "theta", 6.0, n_steps=8, **kw),
    }
    for name, call in calls.items():
        seen = []
        full = call(on_step=seen.append)
        assert full.status != "interrupted"
        assert [s.index for s in seen] == list(range(len(full.lam))), name
        np.testing.assert_array_equal([s.lam for s in seen], full.lam)
        np.testing.assert_array_equal(np.array([s.q for s in seen]), full.q)
        np.testing.assert_array_equal(np.array([s.resultants for s in seen]), full.resultants)
        if name != "static":
            np.testing.assert_array_equal([s.arc for s in seen], full.arc)
            np.testing.assert_array_equal([s.displacement for s in seen], full.displacement)
        seen.clear()
        part = call(on_step=seen.append, should_stop=lambda: len(seen) > 3)
        assert part.status == "interrupted" and len(part.lam) == len(seen) == 4, name
        np.testing.assert_array_equal(part.q, full.q[:4])


def test_streamed_static_file_is_the_dataset_of_the_result(tmp_path, capsys):
    """The CLI's streamed file holds what static_to_dataset makes of the Python call's result."""
    mf = parse_model(ROLLUP.read_text())
    assert main(["run", str(ROLLUP), "--out", str(tmp_path / "o"), "--no-plots", "-q"]) == EXIT_OK
    ref = static_to_dataset(reissner.solve_static(mf.model, n_steps=8), mf.model)
    ds = open_results(tmp_path / "o")
    assert ds.attrs["status"] == "completed" and int(ds.attrs["n_records"]) == 9
    assert int(ds.attrs["n_steps"]) == 8 and ds.attrs["message"] == ref.attrs["message"]
    assert set(ds.variables) == set(ref.variables) and "load_factor" in ds.coords
    for name in ref.variables:
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)
        assert ds[name].dims == ref[name].dims and ds[name].attrs["units"] == ref[name].attrs["units"]


# ============================================================================================ kills, signals
@pytest.mark.parametrize("source", [ROLLUP, LEE], ids=["static", "arclength"])
def test_sigkilled_static_run_leaves_its_synced_steps(source, tmp_path, caplog):
    """Killed at its 5th step written (synced every 2): the file says running, holds 4 valid steps — those of
    the uninterrupted run — and the reader warns that the writer died."""
    model = _model(tmp_path, source)
    code, err = _run(model, tmp_path / "killed", "write:5")
    assert code == -9, err
    with caplog.at_level(logging.WARNING):
        ds = open_results(tmp_path / "killed")
    assert "stopped without closing it" in caplog.text
    assert ds.attrs["status"] == "running" and ds.sizes["step"] == 4
    assert main(["run", str(model), "--out", str(tmp_path / "full"), "--no-plots", "-q"]) == EXIT_OK
    full = _static_vars(open_results(tmp_path / "full"))
    for name, values in _static_vars(ds).items():
        np.testing.assert_array_equal(values, full[name][:4], err_msg=name)


@pytest.mark.parametrize(
    "source, signame, code", [(ROLLUP, "INT", 130), (LEE, "INT", 130), (ROLLUP, "TERM", 143)]
)
def test_signal_stops_a_static_run_after_the_current_step(source, signame, code, tmp_path):
    """SIGINT (SIGTERM) while the 3rd step is written: the run stops after it, status interrupted, exit
    130 (143), the 3 steps in the file."""
    model = _model(tmp_path, source)
    got, err = _run(model, tmp_path / "o", f"write:3:{signame}")
    assert got == code, err
    assert "interrupted after 2 steps" in err
    ds = open_results(tmp_path / "o")
    assert ds.attrs["status"] == "interrupted" and ds.sizes["step"] == 3
    assert ds.attrs["message"].startswith("interrupted after 2 steps at lambda = ")
    assert np.all(np.isfinite(ds["x"].values))


def test_failed_arclength_run_keeps_its_steps(tmp_path, capsys):
    """A path whose step fails (here: a Newton budget of one iteration, no cut-back) closes the file with
    status failed, the reference state kept."""
    model = _model(
        tmp_path, LEE, ("max_steps = 200", "max_steps = 200\nmax_cutbacks = 0\nnewton.max_iterations = 1")
    )
    code = main(["run", str(model), "--out", str(tmp_path / "o"), "--no-plots", "-q"])
    err = capsys.readouterr().err
    assert code == 1 and "static analysis failed" in err
    ds = open_results(tmp_path / "o")
    assert ds.attrs["status"] == "failed" and "arc-length step" in ds.attrs["message"]
    assert ds.sizes["step"] >= 1 and ds["load_factor"].values[0] == 0.0
    assert int(ds.attrs["n_steps"]) == ds.sizes["step"] - 1
