"""Robustness: step cut-back, failure with kept results, checkpoint/resume bitwise, signals, determinism."""

import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import reissner
from reissner.analysis.checkpoint import Checkpoint
from reissner.analysis.simulate import StepControl
from reissner.model.library import flying_beam

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_cut_back_rescues_a_step_too_large(caplog):
    """B1 at Δt = 1 with EC and plain Newton (no continuation): Newton fails on some steps; halving completes
    them, energy stays conserved."""
    plain = reissner.NewtonOptions(continuation=False)
    with caplog.at_level(logging.WARNING, logger="reissner.analysis.simulate"):
        r = reissner.simulate(flying_beam(10), "energy-conserving", dt=1.0, t_end=15.0, newton=plain)
    assert r.status == "completed" and r.time[-1] == 15.0
    assert r.info["cutbacks"] > 0
    assert sum("cutting back" in rec.message for rec in caplog.records) == r.info["cutbacks"]
    np.testing.assert_allclose(np.diff(r.time), 1.0)  # the output stays on the requested grid
    E = r.energy_total[r.time >= 3.0]
    assert np.ptp(E) <= 1e-9 * E[0]
    with pytest.raises(reissner.SimulationError, match="failed"):
        reissner.simulate(
            flying_beam(10),
            "energy-conserving",
            dt=1.0,
            t_end=15.0,
            newton=plain,
            step_control=StepControl(0),
        )


def test_a_case_that_cannot_converge_stops_with_its_results(tmp_path):
    ck = tmp_path / "ck.npz"
    few = reissner.NewtonOptions(max_iterations=1, continuation=False)
    with pytest.raises(reissner.SimulationError, match=r"after 2 cut-backs \(down to dt = 0.025 s\)") as err:
        reissner.simulate(
            flying_beam(10),
            "energy-conserving",
            dt=0.1,
            t_end=5.0,
            newton=few,
            step_control=StepControl(2),
            checkpoint=ck,
        )
    partial = err.value.result
    assert partial.status == "failed" and partial.n_saved >= 1
    assert Checkpoint.load(ck).step == partial.step[-1] or Checkpoint.load(ck).step <= partial.step[-1]


def _run(stop_after=None, resume=None, ck=None, every=0, t_end=6.0):
    calls = {"n": 0}

    def should_stop():
        calls["n"] += 1
        return stop_after is not None and calls["n"] >= stop_after

    return reissner.simulate(
        flying_beam(10),
        reissner.EnergyDecaying(0.05, 0.1),
        dt=0.05,
        t_end=t_end,
        save_every=2,
        checkpoint=ck,
        checkpoint_every=every,
        resume=resume,
        should_stop=should_stop,
    )


def test_resume_is_bitwise_identical(tmp_path):
    full = _run()
    ck = tmp_path / "ck.npz"
    first = _run(stop_after=37, ck=ck, every=10)
    assert first.status == "interrupted"
    c = Checkpoint.load(ck)
    assert c.step == 36  # the last saved step before the interruption (save_every = 2)
    rest = _run(resume=c)
    assert rest.status == "completed" and rest.step[0] == 38
    k = np.searchsorted(full.step, rest.step[0])
    for name in ("q", "v", "resultants"):
        assert np.array_equal(getattr(full, name)[k:], getattr(rest, name)), name
    for name in reissner.analysis.result.SCALAR_VARIABLES:
        assert np.array_equal(full.series(name)[k:], rest.series(name)), name


def test_resume_refuses_another_run(tmp_path):
    ck = tmp_path / "ck.npz"
    _run(stop_after=5, ck=ck)
    c = Checkpoint.load(ck)
    with pytest.raises(ValueError, match="cannot resume: the checkpoint was made with dt"):
        reissner.simulate(
            flying_beam(10), reissner.EnergyDecaying(0.05, 0.1), dt=0.1, t_end=6.0, save_every=2, resume=c
        )
    with pytest.raises(ValueError, match="different model"):
        reissner.simulate(
            flying_beam(11), reissner.EnergyDecaying(0.05, 0.1), dt=0.05, t_end=6.0, save_every=2, resume=c
        )
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable reissner checkpoint"):
        Checkpoint.load(bad)


def test_two_runs_are_bitwise_identical():
    a, b = _run(t_end=3.0), _run(t_end=3.0)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.v, b.v)
    assert np.array_equal(a.energy_total, b.energy_total)


def _cli():
    exe = shutil.which("reissner")
    return [exe] if exe else [sys.executable, "-m", "reissner.cli.main"]


def _model_file(tmp_path):
    text = (EXAMPLES / "flying_spaghetti.toml").read_text()
    text = text.replace("dt = 0.1", "dt = 0.002").replace("save_every = 1", "save_every = 5")
    # 30 000 steps, about a second: still running when the test kills it
    text = text.replace("t_end = 15.0", "t_end = 60.0")
    path = tmp_path / "long.toml"
    path.write_text(text)
    return path


def _data(path):
    import xarray as xr

    with xr.open_dataset(path) as ds:
        names = [k for k in ds.variables if "time" in ds[k].dims]
        return {k: ds[k].values.copy() for k in names}


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM])
def test_cli_kill_and_resume_reproduce_the_uninterrupted_run(tmp_path, how):
    model = _model_file(tmp_path)
    ref = tmp_path / "ref"
    done = subprocess.run(
        [*_cli(), "run", str(model), "--out", str(ref), "--quiet", "--no-plots"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*_cli(), "run", str(model), "--out", str(out), "--quiet", "--no-plots", "--checkpoint-every", "50"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.time() + 120
    while not (out / "checkpoint.npz").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be interrupted")
    os.kill(proc.pid, how)
    proc.wait(timeout=60)
    expected = -signal.SIGKILL if how == signal.SIGKILL else 128 + signal.SIGTERM
    assert proc.returncode == expected, proc.stderr.read().decode()
    partial = _data(out / "results.nc")
    assert 0 < len(partial["time"]) < len(_data(ref / "results.nc")["time"])
    resumed = subprocess.run(
        [*_cli(), "run", str(model), "--resume", str(out), "--quiet", "--no-plots"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert resumed.returncode == 0, resumed.stderr
    a, b = _data(ref / "results.nc"), _data(out / "results.nc")
    assert set(a) == set(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_continuation_solves_the_large_step_that_newton_misses():
    """B1 with EC at Δt = 0.5: Newton from the predictor fails on some steps; continuation in the step
    length solves the same Δt-step equations (no cut-back), and energy stays conserved to 1e-10."""
    from reissner.integrators import State

    model = flying_beam(10)
    plain = reissner.NewtonOptions(continuation=False)
    with pytest.raises(reissner.SimulationError):
        reissner.simulate(
            model, "energy-conserving", dt=0.5, t_end=100.0, newton=plain, step_control=StepControl(0)
        )
    tight = reissner.NewtonOptions(rtol=1e-11)  # the drift scales with the tolerance (test_flying_beam)
    r = reissner.simulate(
        model, "energy-conserving", dt=0.5, t_end=100.0, newton=tight, step_control=StepControl(0)
    )
    assert r.status == "completed" and r.info["cutbacks"] == 0
    E = r.energy_total[r.time >= 2.5]
    assert np.ptp(E) <= 1e-10 * E[0]
    # the continued step solves the full-step equations: its residual at Δt is converged
    asm = reissner.assembly.Assembly(model)
    k = int(np.argmax(r.newton_iterations))
    state = State(r.time[k - 1], r.q[k - 1].ravel(), r.v[k - 1].ravel())
    fun = reissner.EnergyConserving().residual(asm, state, 0.5)
    R, _, scale = fun(r.q[k].ravel()[asm.free], False)
    assert np.abs(R).max() <= 1e-10 * scale


def test_output_size_warning_and_bounded_memory(caplog):
    with caplog.at_level(logging.WARNING, logger="reissner.analysis.simulate"):
        reissner.simulate(flying_beam(4), "energy-conserving", dt=0.1, t_end=2.0, output_warning_bytes=1e3)
    assert any("GB of output" in rec.message for rec in caplog.records)
    r = reissner.simulate(flying_beam(4), "energy-conserving", dt=0.1, t_end=2.0, keep_in_memory=3)
    assert r.n_saved == 3 and r.time[-1] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="keep_in_memory must be an integer >= 1"):
        reissner.simulate(flying_beam(4), "energy-conserving", dt=0.1, t_end=1.0, keep_in_memory=0)


def test_a_body_that_travels_far_still_converges():
    """The residual's round-off grows with the coordinates; the convergence floor follows the current
    configuration, so a beam thrown 25 km from the origin converges as it did at the start."""

    model = flying_beam(10)
    for n in range(model.n_nodes):
        model.set_initial_velocity(n, vx=1000.0)
    plain = reissner.NewtonOptions(continuation=False)
    r = reissner.simulate(
        model,
        "energy-conserving",
        dt=0.1,
        t_end=25.0,
        newton=plain,
        step_control=StepControl(0),
        save_every=10,
    )
    assert r.status == "completed" and r.q[-1, :, 0].min() > 2.4e4
    assert r.info["newton_iterations_max"] <= 6


def test_the_printed_resume_command_keeps_the_overrides(tmp_path):
    """An interrupted run prints the command that continues it, with its overrides (pasting a command
    without them would be refused: the checkpoint's inputs differ); run as printed, it completes."""
    import shlex

    from reissner.cli.main import resume_command

    argv = ["run", "m.toml", "--out", "o d", "--dt", "0.01", "--integrator=energy-decaying", "--alpha", "0.1"]
    assert shlex.split(resume_command(argv, Path("o d"))) == [
        "reissner", "run", "m.toml", "--dt", "0.01", "--integrator=energy-decaying", "--alpha", "0.1",
        "--resume", "o d",
    ]  # fmt: skip
    model = _model_file(tmp_path)
    out = tmp_path / "run"
    overrides = ["--t-end", "12.0", "--integrator", "energy-decaying", "--alpha", "0.05", "--beta", "0.02"]
    proc = subprocess.Popen(
        [*_cli(), "run", str(model), "--out", str(out), *overrides, "--no-plots", "--checkpoint-every", "50"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while not (out / "checkpoint.npz").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be interrupted")
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    command = " ".join(err.split("continue with:")[1].split())
    words = shlex.split(command)
    assert words[0] == "reissner" and words[-2:] == ["--resume", str(out)] and "--out" not in words
    assert all(o in words for o in overrides)
    resumed = subprocess.run([*_cli(), *words[1:], "-q"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
