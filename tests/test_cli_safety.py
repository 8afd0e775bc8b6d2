"""The command line on hostile input and a failing environment: bounded memory over long runs, exit 2 with
a key path for every bad input (never "internal error"), a named exit-1 message when the disk or the
permissions fail, names and paths printed as written (no rich markup, control characters visible), and
``check`` refusing what ``run`` refuses."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from reissner.cli.main import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASE = (EXAMPLES / "flying_spaghetti.toml").read_text()


def model(tmp_path: Path, *edits: tuple[str, str], name: str = "m.toml") -> Path:
    """The flying beam's model file with ``(old, new)`` text replacements (each must apply)."""
    text = BASE
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


SHORT = ("t_end = 15.0", "t_end = 0.5")


# ================================================================================================ memory
def test_cli_keeps_no_records_in_memory(tmp_path, capsys, monkeypatch):
    """The CLI streams records to results.nc: the run's Result holds the last record only, and the summary
    still shows the first-step values (from the RunSummary sink)."""
    import xarray as xr

    import reissner.analysis as analysis

    seen = {}
    original = analysis.simulate

    def spy(*args, **kwargs):
        seen["kwargs"] = kwargs
        seen["result"] = original(*args, **kwargs)
        return seen["result"]

    monkeypatch.setattr(analysis, "simulate", spy)
    path = model(tmp_path, ("t_end = 15.0", "t_end = 20.0"))
    code, out, err = cli(capsys, "run", path, "--out", tmp_path / "o", "--no-plots")
    assert code == EXIT_OK, err
    assert seen["kwargs"]["keep_in_memory"] == 1
    assert seen["result"].n_saved == 1
    with xr.open_dataset(tmp_path / "o" / "results.nc") as ds:
        assert ds.sizes["time"] == 201
    assert "0 → 375.9 J" in out and "(0, 0) → (20," in out  # E₀ and P₀ of step 0, not of the last step


def test_run_summary_sink_matches_the_result():
    """RunSummary's running values are what the in-memory Result gives for the same records."""
    import reissner
    from reissner.cli.console import RunSummary
    from reissner.io import parse_model

    mf = parse_model(BASE.replace("t_end = 15.0", "t_end = 5.0"))
    summary = RunSummary()
    r = reissner.simulate(mf.model, "energy-conserving", dt=0.1, t_end=5.0, sinks=[summary])
    assert summary.n_saved == r.n_saved
    for name in ("energy_total", "momentum_x", "angular_momentum", "work_external"):
        assert summary.first[name] == r.series(name)[0]
        assert summary.last[name] == r.series(name)[-1]
    assert summary.max_residual == np.abs(r.series("energy_balance_residual")).max()
    assert summary.energy_scale == r.energy_scale
    assert summary.time == r.time[-1]


def _peak_rss_mib(path: Path, out: Path) -> float:
    """Peak resident memory (MiB) of ``reissner run`` as a subprocess (``wait4``'s ru_maxrss)."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    cmd = [sys.executable, "-m", "reissner.cli.main", "run", str(path), "--out", str(out), "--no-plots", "-q"]
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    assert proc.returncode == 0, proc.stderr.read().decode()
    proc.stderr.close()
    return usage.ru_maxrss / 1024


@pytest.mark.slow
def test_long_cli_run_has_bounded_memory(tmp_path):
    """1e5 steps (25 001 stored records) from the command line take at most 30 MiB more than 1e4 steps
    (2 501 records): the CLI keeps no records (kept, they would add about 2.4 kB each, ≈ 54 MiB)."""
    se = ("save_every = 1", "save_every = 4")
    short = model(tmp_path, ("t_end = 15.0", "t_end = 1000.0"), se, name="short.toml")
    long = model(tmp_path, ("t_end = 15.0", "t_end = 10000.0"), se, name="long.toml")
    rss_short = _peak_rss_mib(short, tmp_path / "short")
    rss_long = _peak_rss_mib(long, tmp_path / "long")
    assert rss_long - rss_short <= 30, (rss_short, rss_long)


# ============================================================================================= bad input
BAD_INPUT = {
    "dt_too_small": (("dt = 0.1", "dt = 1e-150"), "analysis.t_end must be at most 2147483647 steps"),
    "dt_underflows": (("dt = 0.1", "dt = 1e-300"), "analysis.dt must be >= 1.5e-154 s"),
    "t_end_huge": (("t_end = 15.0", "t_end = 1e300"), "got t_end = 1e+300 s = 1e+301 steps"),
    "save_every_huge": (
        ("save_every = 1", "save_every = 100000000000000000000"),
        "analysis.save_every must be <= 2147483647, got 100000000000000000000",
    ),
    "too_many_elements": (
        ("n_elements = 10", "n_elements = 2000000"),
        "members[0].n_elements must be <= 1000000, got 2000000",
    ),
    "nested_5000": (
        ("units = ", f"deep = {'[' * 5000}{']' * 5000}\nunits = "),
        "nests arrays or tables too deeply (at most 16 levels)",
    ),
    "nested_20": (
        ("units = ", f"deep = {'[' * 20}{']' * 20}\nunits = "),
        "deep[0][0][0][0][0][0][0][0][0][0][0][0][0][0][0][0]: nests arrays or tables too deeply",
    ),
    "run_takes_years": (("dt = 0.1", "dt = 1e-5"), "analysis.t_end: the run takes about"),
}


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("case", BAD_INPUT)
def test_bad_input_exits_2_in_check_and_run(case, command, tmp_path, capsys):
    edit, message = BAD_INPUT[case]
    edits = [edit]
    if case == "run_takes_years":  # 1.5e6 steps of 10⁵ elements: about a year
        edits.append(("n_elements = 10", "n_elements = 100000"))
    path = model(tmp_path, *edits)
    args = ["--out", tmp_path / "o", "--no-plots"] if command == "run" else []
    code, out, err = cli(capsys, command, path, *args)
    assert code == EXIT_BAD_INPUT, (out, err)
    text = " ".join(err.split())
    assert message in text and "internal error" not in text
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_estimate_refusal_is_overridable(tmp_path, capsys, monkeypatch):
    import reissner.io.modelfile as mf

    monkeypatch.setattr(mf, "available_memory", lambda: 1e8)
    path = model(tmp_path, SHORT)
    code, _, err = cli(capsys, "check", path)
    assert code == EXIT_BAD_INPUT
    assert "members: the model needs about" in err and "--allow-large runs it anyway" in " ".join(err.split())
    code, out, err = cli(capsys, "check", path, "--allow-large")
    assert code == EXIT_OK, err
    assert "estimate" in out and "5 steps (6 stored)" in out


def test_check_abbreviates_a_long_table(tmp_path, capsys):
    n = 100_000
    times = ", ".join(f"{0.001 * k:g}" for k in range(n))
    table = f'[time_functions.tab]\nkind = "table"\ntimes = [{times}]\nvalues = [{times}]\n\n'
    path = model(
        tmp_path, ("[[members]]", table + "[[members]]"), ('time_function = "pulse"', 'time_function = "tab"')
    )
    code, out, err = cli(capsys, "check", path)
    assert code == EXIT_OK, err
    assert len(out) < 10_000
    assert f"({n} entries)" in out


def test_long_library_message_is_cut(tmp_path, capsys):
    n = 10_000
    times = ", ".join("1.0" for _ in range(n))  # not increasing: the library quotes the whole array
    table = f'[time_functions.tab]\nkind = "table"\ntimes = [{times}]\nvalues = [{times}]\n\n'
    path = model(tmp_path, ("[[members]]", table + "[[members]]"))
    code, _, err = cli(capsys, "check", path)
    assert code == EXIT_BAD_INPUT
    assert "time_functions.tab" in err and "times must be strictly increasing" in err and len(err) < 1000


# =========================================================================================== environment
def test_disk_full_is_a_named_failure(tmp_path, capsys, monkeypatch):
    from reissner.io.netcdf import _RecordFile

    write = _RecordFile.write

    def full(self, first, records):  # the disk fills after 3 records
        if first + len(records) > 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        write(self, first, records)

    monkeypatch.setattr(_RecordFile, "write", full)
    out = tmp_path / "o"
    code, _, err = cli(capsys, "run", model(tmp_path, SHORT), "--out", out, "--no-plots", "-q")
    assert code == EXIT_FAILED
    text = " ".join(err.split())
    assert f"cannot write {out / 'results.nc'}: no space left on device" in text
    assert "internal error" not in text


def test_unwritable_output_directory_is_a_named_failure(tmp_path, capsys, monkeypatch):
    """An existing --out that cannot be written (read-only; injected, as root may write anywhere)."""
    import shutil

    def denied(src, dst, *a, **k):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(dst))

    monkeypatch.setattr(shutil, "copyfile", denied)
    out = tmp_path / "o"
    out.mkdir()
    code, _, err = cli(capsys, "run", model(tmp_path, SHORT), "--out", out, "--no-plots")
    assert code == EXIT_FAILED
    text = " ".join(err.split())
    assert f"cannot write {out / 'model.toml'}: permission denied" in text
    assert "internal error" not in text


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_output_directory(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    out.chmod(0o555)
    try:
        code, _, err = cli(capsys, "run", model(tmp_path, SHORT), "--out", out, "--no-plots")
    finally:
        out.chmod(0o755)
    assert code == EXIT_FAILED and "permission denied" in err and "internal error" not in err


# ================================================================================================ markup
NAMES = {
    "closing_tag": ("beam [/bold] test", "beam [/bold] test"),
    "style_word": ("cantilever [steel]", "cantilever [steel]"),
    "escape_char": ("tip \\u001b[31mred", "tip \\x1b[31mred"),
}


@pytest.mark.parametrize("case", NAMES)
def test_names_are_printed_as_written(case, tmp_path, capsys, monkeypatch):
    name, shown = NAMES[case]
    path = model(tmp_path, ('name = "flying spaghetti (B1)"', f'name = "{name}"'), SHORT)
    code, out, err = cli(capsys, "check", path)
    assert code == EXIT_OK, err
    assert shown in out and "\x1b" not in out
    monkeypatch.chdir(tmp_path)  # a short output path, which the summary table shows on one line
    code, out, err = cli(capsys, "run", path, "--out", "o [red]", "--no-plots")
    assert code == EXIT_OK, err
    assert shown in out and "o [red]" in out and "\x1b" not in out + err


# =========================================================================================== static runs
ROLLUP = EXAMPLES / "rollup.toml"


def test_failed_static_run_keeps_its_steps_and_no_stale_files(tmp_path, capsys, monkeypatch):
    """A load stepping that fails after two steps writes those steps (status failed); the previous run's
    files in the directory are gone first."""
    import xarray as xr

    import reissner.analysis.static as static

    out = tmp_path / "o"
    text = ROLLUP.read_text().replace("n_steps = 8", "n_steps = 8\nmax_cutbacks = 0")
    path = tmp_path / "rollup.toml"
    path.write_text(text)
    assert cli(capsys, "run", path, "--out", out)[0] == EXIT_OK
    (out / "animation.gif").write_bytes(b"GIF89a")  # as `reissner animate` leaves it
    solve, calls = static.newton_solve, []

    def fails_third(*args, **kwargs):
        calls.append(1)
        if len(calls) > 2:
            raise static.NewtonFailure("injected failure", None)
        return solve(*args, **kwargs)

    monkeypatch.setattr(static, "newton_solve", fails_third)
    code, stdout, err = cli(capsys, "run", path, "--out", out, "--no-plots")
    assert code == EXIT_FAILED
    assert "static load step to λ = 0.375 failed" in err and "injected failure" in err
    assert "2 to λ = 0.25" in stdout
    with xr.open_dataset(out / "results.nc") as ds:  # streamed: status padded, as in a dynamic file
        assert ds.attrs["status"].rstrip() == "failed" and "λ = 0.375" in ds.attrs["message"]
        assert ds["load_factor"].values.tolist() == [0.0, 0.125, 0.25]
        assert int(ds.attrs["n_records"]) == 3 and int(ds.attrs["n_steps"]) == 2
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith(".reissner.lock"))
    assert files == ["model.toml", "results.nc"]  # no stale figures


@pytest.mark.parametrize("kind", ["arclength", "displacement"])
def test_failed_path_carries_its_steps(kind, monkeypatch):
    """A path that stops on a failed step raises NewtonFailure carrying the converged steps."""
    import reissner.analysis.arclength as arc
    from reissner.io import parse_model

    mf = parse_model(ROLLUP.read_text())
    correct, calls = arc._Path.correct, []

    def fails_third(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > 2:
            raise arc.NewtonFailure("injected failure", None)
        return correct(self, *args, **kwargs)

    monkeypatch.setattr(arc._Path, "correct", fails_third)
    end = mf.model.members[0].end
    with pytest.raises(arc.NewtonFailure, match="injected failure") as caught:
        if kind == "arclength":
            arc.solve_arclength(mf.model, monitor=(end, "theta"), max_cutbacks=0)
        else:
            arc.solve_displacement_control(mf.model, end, "theta", 6.0, n_steps=8, max_cutbacks=0)
    r = caught.value.result
    assert len(r.lam) == 3 and r.q.shape[0] == 3 and r.monitor == (end, "theta")
    assert "injected failure" in r.status


def test_check_refuses_a_path_without_loads(tmp_path, capsys):
    """run would stop on it ("the reference load is zero"): check says so first."""
    text = (EXAMPLES / "lee_frame_displacement.toml").read_text()
    start = text.index("[[loads]]")
    end = text.index("[", start + len("[[loads]]"))
    path = tmp_path / "noload.toml"
    path.write_text(text[:start] + text[end:])
    for command in ("check", "run"):
        code, _, err = cli(capsys, command, path, *(["--out", tmp_path / "o"] if command == "run" else []))
        assert code == EXIT_BAD_INPUT
        assert "loads must hold a load for a displacement-control analysis" in err


def test_max_cutbacks_option_is_bounded(tmp_path, capsys):
    code, _, err = cli(
        capsys, "run", model(tmp_path, SHORT), "--out", tmp_path / "o", "--max-cutbacks", "1000"
    )
    assert code == EXIT_BAD_INPUT
    assert (
        "analysis.max_cutbacks must be <= 30, got 1000 (given on the command line as --max-cutbacks)" in err
    )
