"""Results and resume that cannot lose or mix data: a SIGKILL at each phase of a resume leaves a run that
resumes bitwise to the uninterrupted one; a checkpoint of other inputs, or altered, is refused; one writer
per output directory; a truncated or incomplete results.nc is detected."""

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest

import reissner
from reissner.analysis.checkpoint import Checkpoint
from reissner.cli.main import main
from reissner.io.dataset import open_results
from reissner.io.errors import ResultsFileError
from reissner.io.netcdf import file_state
from reissner.model.library import flying_beam
from reissner.model.timefunctions import RectangularPulse

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: 30 steps of B1, every one stored, a checkpoint every 5 steps: the file syncs at records 5, 10, ...
RUN = ["--quiet", "--no-plots", "--checkpoint-every", "5"]


def _model(tmp_path: Path, t_end: float = 3.0, name: str = "b1.toml", **replace: str) -> Path:
    text = (EXAMPLES / "flying_spaghetti.toml").read_text().replace("t_end = 15.0", f"t_end = {t_end}")
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def _cli(*args, crash: str | None = None, **kw) -> subprocess.Popen:
    env = dict(os.environ)
    env.pop("REISSNER_CRASH_AT", None)
    if crash:
        env["REISSNER_CRASH_AT"] = crash
    cmd = [sys.executable, "-m", "reissner.cli.main", *map(str, args)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _run(*args, crash: str | None = None) -> tuple[int, str]:
    proc = _cli(*args, crash=crash)
    _, err = proc.communicate(timeout=240)
    return proc.returncode, err


def _records(path: Path) -> dict:
    """Every time-dependent variable of the file's valid records."""
    ds = open_results(path)
    return {k: ds[k].values for k in ds.variables if "time" in ds[k].dims}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("reference")
    model = _model(tmp)
    assert main(["run", str(model), "--out", str(tmp / "ref"), *RUN]) == 0
    return model, _records(tmp / "ref" / "results.nc")


def _assert_same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        assert a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def _assert_resumable(out: Path) -> None:
    """The checkpoint loads and the valid records of the file hold its step."""
    ckpt = Checkpoint.load(out / "checkpoint.npz")
    state = file_state(out / "results.nc")
    assert state.problem() is None and state.n_valid <= state.n_stored
    assert ckpt.step in _records(out / "results.nc")["step"]


def test_sigkill_at_every_phase_of_a_resume_resumes_bitwise(reference, tmp_path):
    model, ref = reference
    out = tmp_path / "run"
    code, err = _run("run", model, "--out", out, *RUN, crash="write:13")  # step 12 written, not synced
    assert code == -signal.SIGKILL, err
    assert Checkpoint.load(out / "checkpoint.npz").step == 10
    assert (out / ".reissner.lock.json").exists()  # the killed run's sidecar stays: it must not block
    _assert_resumable(out)
    # before the append, after the valid count is set back, during the append (unsynced and synced
    # records), and after the last record before the file is closed
    for phase in ("resume-opened", "resume-truncated", "write:3", "sync-records:2", "write:9", "close"):
        before = Checkpoint.load(out / "checkpoint.npz").step
        code, err = _run("run", model, "--resume", out, *RUN, crash=phase)
        assert code == -signal.SIGKILL, (phase, err)
        _assert_resumable(out)
        assert Checkpoint.load(out / "checkpoint.npz").step >= before
        ds = open_results(out)
        assert ds.attrs["status"] == "running"
    assert main(["run", str(model), "--resume", str(out), *RUN]) == 0
    _assert_same(ref, _records(out / "results.nc"))
    with netCDF4.Dataset(out / "results.nc") as ds:  # nothing left past the valid records either
        assert ds.dimensions["time"].size == ds.n_records == len(ref["time"])
        assert ds.status.rstrip() == "completed"


def test_resume_memory_does_not_hold_the_kept_records(reference, tmp_path, monkeypatch):
    """The writer reads O(log n) single values of ``step`` on resume, never the records."""
    model, ref = reference
    out = tmp_path / "run"
    code, _ = _run("run", model, "--out", out, *RUN, crash="write:22")
    assert code == -signal.SIGKILL
    reads = []
    real = netCDF4.Variable.__getitem__

    def spy(self, key):
        reads.append((self.name, key))
        return real(self, key)

    monkeypatch.setattr(netCDF4.Variable, "__getitem__", spy)
    assert main(["run", str(model), "--resume", str(out), *RUN]) == 0
    monkeypatch.undo()
    assert reads and all(name == "step" and isinstance(key, int | np.integer) for name, key in reads)
    assert len(reads) <= 8
    _assert_same(ref, _records(out / "results.nc"))


def test_changed_inputs_are_refused_on_resume(reference, tmp_path, capsys):
    model, _ = reference
    out = tmp_path / "run"
    assert main(["run", str(model), "--out", str(out), *RUN]) == 0
    before = (out / "results.nc").read_bytes()
    longer = _model(tmp_path, name="longer.toml", **{"t_end = 2.5": "t_end = 2.6"})
    looser = _model(tmp_path, name="looser.toml", **{"rtol = 1e-10": "rtol = 1e-9"})
    for changed, what in ((longer, "time_functions.pulse.t_end"), (looser, "analysis.newton.rtol")):
        capsys.readouterr()
        assert main(["run", str(changed), "--resume", str(out), *RUN]) == 2
        err = capsys.readouterr().err
        assert "cannot resume" in err and what in err, err
    assert main(["run", str(model), "--resume", str(out), *RUN, "--max-cutbacks", "2"]) == 2
    assert "max_cutbacks" in capsys.readouterr().err
    assert (out / "results.nc").read_bytes() == before  # a refused resume touches nothing
    assert (out / "model.toml").read_text() == model.read_text()


def _library_run(tmp_path, **kw):
    base = dict(dt=0.05, t_end=1.0, save_every=2)
    return reissner.simulate(
        kw.pop("model", None) or flying_beam(4),
        kw.pop("integrator", reissner.EnergyDecaying(0.05, 0.1)),
        **{**base, **kw},
    )


def test_library_resume_refuses_other_time_functions_newton_options_and_parameters(tmp_path):
    ck = tmp_path / "ck.npz"
    _library_run(tmp_path, checkpoint=ck, checkpoint_every=10)
    c = Checkpoint.load(ck)
    pulse = flying_beam(4)
    load = pulse.loads[0]
    pulse.loads[0] = type(load)(load.node, load.components, RectangularPulse(0.0, 2.6))
    with pytest.raises(ValueError, match=r"different model \(its time_functions differ\)"):
        _library_run(tmp_path, model=pulse, resume=c)
    with pytest.raises(ValueError, match=r"newton.*changed: newton.rtol"):
        _library_run(tmp_path, newton=reissner.NewtonOptions(rtol=1e-9), resume=c)
    with pytest.raises(ValueError, match=r"changed: parameters\."):
        _library_run(tmp_path, integrator=reissner.EnergyDecaying(0.05, 0.2), resume=c)
    with pytest.raises(ValueError, match=r"changed: n_steps|changed: t_end"):
        _library_run(tmp_path, t_end=1.1, resume=c)
    assert _library_run(tmp_path, resume=c).status == "completed"


def test_altered_checkpoints_are_refused(tmp_path):
    ck = tmp_path / "ck.npz"
    _library_run(tmp_path, checkpoint=ck, checkpoint_every=10)
    good = Checkpoint.load(ck)
    # edited in place (velocities, or the sums in the meta), the stored sha256 no longer matches
    with np.load(ck, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    edited = dict(arrays, v=arrays["v"] * 1.001)
    np.savez(tmp_path / "edited.npz", **edited)
    with pytest.raises(ValueError, match="integrity check failed"):
        Checkpoint.load(tmp_path / "edited.npz")
    meta = json.loads(str(arrays["meta"]))
    meta["sums"]["work"] = float("nan")
    np.savez(tmp_path / "nan.npz", **dict(arrays, meta=np.array(json.dumps(meta))))
    with pytest.raises(ValueError, match="integrity check failed"):
        Checkpoint.load(tmp_path / "nan.npz")
    # re-hashed (written through Checkpoint.save), non-finite values and wrong shapes are named
    bad = Checkpoint(**{**good.__dict__, "sums": {**good.sums, "work": float("nan")}})
    with pytest.raises(ValueError, match="sum 'work' = nan is not a finite number"):
        Checkpoint.load(bad.save(tmp_path / "nan2.npz"))
    bad = Checkpoint(**{**good.__dict__, "v": np.where(np.arange(good.v.size) == 3, np.inf, good.v)})
    with pytest.raises(ValueError, match="array 'v' holds 1 non-finite values"):
        Checkpoint.load(bad.save(tmp_path / "inf.npz"))
    short = Checkpoint.load(Checkpoint(**{**good.__dict__, "q": good.q[:-3]}).save(tmp_path / "short.npz"))
    with pytest.raises(ValueError, match=r"checkpoint array 'q' has shape \(\d+,\), this run needs"):
        _library_run(tmp_path, resume=short)
    # a scheme state without the compensation row q_lo (another scheme's, or an older version's)
    assert "q_lo" in good.extra
    extra = {k: a for k, a in good.extra.items() if k != "q_lo"}
    old_kind = Checkpoint.load(Checkpoint(**{**good.__dict__, "extra": extra}).save(tmp_path / "old.npz"))
    with pytest.raises(ValueError, match=r"lacks array 'extra__q_lo'.*run again without resuming"):
        _library_run(tmp_path, resume=old_kind)


def test_a_second_run_into_a_locked_out_exits_2_and_the_first_is_intact(reference, tmp_path, capsys):
    model, ref = reference
    out = tmp_path / "run"
    first = _cli("run", model, "--out", out, *RUN)
    sidecar = out / ".reissner.lock.json"
    deadline = time.time() + 120
    while not sidecar.exists() and first.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    os.kill(first.pid, signal.SIGSTOP)  # holds the lock while the second run tries
    try:
        other = _model(tmp_path, name="other.toml", **{"fx = 8.0": "fx = 9.0"})
        capsys.readouterr()
        assert main(["run", str(other), "--out", str(out), *RUN]) == 2
        err = capsys.readouterr().err
        assert f"pid {first.pid}" in err and "in use by another reissner run" in err, err
        assert main(["run", str(other), "--resume", str(out), *RUN]) == 2
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, err = first.communicate(timeout=240)
    assert first.returncode == 0, err
    _assert_same(ref, _records(out / "results.nc"))
    assert (out / "model.toml").read_text() == model.read_text()
    assert not sidecar.exists()
    assert main(["run", str(model), "--out", str(out), *RUN]) == 0  # released: the next run goes


def _small_file(tmp_path) -> Path:
    out = tmp_path / "small"
    model = _model(tmp_path)
    assert main(["run", str(model), "--out", str(out), *RUN]) == 0
    return out


def test_a_truncated_results_file_is_refused(tmp_path, capsys):
    out = _small_file(tmp_path)
    path = out / "results.nc"
    full = path.read_bytes()
    for cut in (len(full) - 8, len(full) // 2, 200):
        path.write_bytes(full[:cut])
        with pytest.raises(ResultsFileError, match="truncated"):
            open_results(out)
        capsys.readouterr()
        assert main(["plot", str(out)]) == 2
        assert main(["export", str(out), "--vtk"]) == 2
        assert "truncated" in capsys.readouterr().err
    path.write_bytes(full)
    assert open_results(out).sizes["time"] == 31


def test_records_past_the_valid_count_and_a_dead_writer_are_reported(tmp_path, caplog):
    out = _small_file(tmp_path)
    with netCDF4.Dataset(out / "results.nc", "a") as ds:  # as a killed run leaves it
        ds.setncattr("n_records", np.int32(12))
        ds.setncattr("status", "running".ljust(16))
    with caplog.at_level(logging.WARNING, logger="reissner.io.dataset"):
        ds = open_results(out)
    assert ds.sizes["time"] == 12 and ds["step"].values[-1] == 11
    text = " ".join(r.getMessage() for r in caplog.records)
    assert "19 records after them" in text and "stopped without closing it" in text
    with netCDF4.Dataset(out / "results.nc", "a") as ds:
        ds.setncattr("n_records", np.int32(40))
    with pytest.raises(ResultsFileError, match="40 valid records but stores only 31"):
        open_results(out)
