"""The units the results record follow the model file's ``unit_system``: UDUNITS spellings of SI (the
default) or of N-mm-s-tonne, none on the dimensional variables of a model in unnamed consistent units; the
figures' labels, modes.nc and the sweep labels follow them; a bad system is named."""

from __future__ import annotations

import re
from pathlib import Path

import netCDF4
import pytest

from reissner.analysis.result import UNITS
from reissner.cli.main import EXIT_BAD_INPUT, main
from reissner.io import results_schema as R

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: (variable, SI, N-mm-s-tonne, consistent) as results.nc records them (None: no units attribute).
EXPECTED = [
    ("time", "s", "s", None),
    ("x", "m", "mm", None),
    ("x0", "m", "mm", None),
    ("vx", "m/s", "mm/s", None),
    ("theta", "rad", "rad", "rad"),
    ("omega", "rad/s", "rad/s", None),
    ("N", "N", "N", None),
    ("M", "N m", "N mm", None),
    ("energy_total", "J", "N mm", None),
    ("work_external", "J", "N mm", None),
    ("momentum_x", "kg m/s", "t mm/s", None),
    ("angular_momentum", "kg m^2/s", "t mm^2/s", None),
    ("step", "1", "1", "1"),
    ("newton_iterations", "1", "1", "1"),
]


def model_file(tmp_path: Path, system: str | None) -> Path:
    text = (EXAMPLES / "flying_spaghetti.toml").read_text()
    if system is not None:
        text = f"unit_system = {system!r}\n" + text
    path = tmp_path / f"beam_{system}.toml"
    path.write_text(text)
    return path


def run(tmp_path: Path, system: str | None, *extra: str) -> Path:
    out = tmp_path / f"out_{system}"
    code = main(["run", str(model_file(tmp_path, system)), "--out", str(out), "-q", "--t-end", "1", *extra])
    assert code == 0
    return out


def test_si_spellings_are_those_of_the_results_table():
    for name, unit in UNITS.items():
        assert R.units(name) == unit, name


@pytest.mark.parametrize("system, column", [(None, 1), ("SI", 1), ("N-mm-s-tonne", 2), ("consistent", 3)])
def test_results_file_units_follow_the_unit_system(tmp_path, system, column):
    out = run(tmp_path, system, "--no-plots")
    with netCDF4.Dataset(out / "results.nc") as ds:
        assert ds.getncattr("unit_system") == (system or "SI")
        for row in EXPECTED:
            name, unit = row[0], row[column]
            assert getattr(ds[name], "units", None) == unit, (system, name)


def test_a_bad_unit_system_is_named(tmp_path, capsys):
    code = main(["check", str(model_file(tmp_path, "mm"))])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "unit_system must be 'SI', 'N-mm-s-tonne' or 'consistent', got 'mm'" in " ".join(err.split())


def test_figure_labels_follow_the_unit_system(tmp_path):
    from reissner.io.dataset import open_results
    from reissner.plotting.figures import make_figures

    for system, length, moment, energy in (
        ("N-mm-s-tonne", "(mm)", "(N mm)", "(N mm)"),
        ("consistent", "", "", ""),
    ):
        figs = make_figures(open_results(run(tmp_path, system, "--no-plots")))
        ylabels = [ax.get_ylabel() for ax in figs["displacements.png"].axes]
        assert ylabels[:2] == [f"$u_x$ {length}".strip(), f"$u_y$ {length}".strip()], system
        assert ylabels[2] == r"$\theta$ (rad)"
        assert figs["resultants.png"].axes[2].get_ylabel() == f"moment $M$ {moment}".strip()
        assert any(ax.get_ylabel().endswith(energy) for ax in figs["energy.png"].axes if ax.get_ylabel())
        time_label = figs["energy.png"].axes[-1].get_xlabel()
        assert time_label == ("time $t$ (s)" if system != "consistent" else "time $t$")
        for fig in figs.values():  # no SI unit anywhere
            for ax in fig.axes:
                assert not re.search(r"\((m|J|N m|kg m/s)\)", ax.get_xlabel() + ax.get_ylabel())


def test_the_figures_run_draws_follow_it_too(tmp_path):
    """``reissner run`` draws from its records in memory: the same labels as from the file."""
    out = run(tmp_path, "N-mm-s-tonne")
    assert (out / "displacements.png").is_file()
    from reissner.io.memory import read_results

    data = read_results(out)
    assert data["x"].attrs["units"] == "mm" and data.attrs["unit_system"] == "N-mm-s-tonne"


def test_sweep_labels_follow_it():
    from reissner.sweeps._outputs import column_label

    assert column_label("analysis.dt", "N-mm-s-tonne") == r"time step $\Delta t$ (s)"
    assert column_label("noise_M_beam_element_0", "N-mm-s-tonne").endswith("(N mm)")
    assert column_label("ux_beam_end_at_0.5", "consistent") == "$u_x$ of beam.end at $t$ = 0.5"
    assert column_label("energy_drift", "consistent") == "energy drift $E - E_0 - W$ at the end"


def test_modes_file_and_figure_follow_it(tmp_path):
    pytest.importorskip("xarray")
    from reissner.analysis.modal import modal_analysis, modes_figure, modes_to_dataset
    from reissner.io.modelfile import load_model

    model = load_model(EXAMPLES / "flying_spaghetti.toml").model
    result = modal_analysis(model, count=4)
    si = modes_to_dataset(result, model)
    mm = modes_to_dataset(result, model, attrs={"unit_system": "N-mm-s-tonne"})
    free = modes_to_dataset(result, model, attrs={"unit_system": "consistent"})
    assert si["reference_xy"].attrs["units"] == "m" and si["omega"].attrs["units"] == "rad s-1"
    assert mm["reference_xy"].attrs["units"] == "mm" and mm["frequency"].attrs["units"] == "Hz"
    assert "units" not in free["reference_xy"].attrs and "units" not in free["omega"].attrs
    assert free.attrs["unit_system"] == "consistent"
    ax = modes_figure(result, model, unit_system="N-mm-s-tonne").axes[0]
    assert ax.get_xlabel() == "$x$ (mm)"
    ax = modes_figure(result, model, unit_system="consistent").axes[-1]
    assert ax.get_xlabel() == "$x$" and "rad/s" not in ax.get_title()


@pytest.mark.parametrize("system, length", [("N-mm-s-tonne", "mm"), ("consistent", None)])
def test_a_static_path_file_and_its_figure_follow_it(tmp_path, system, length):
    """Lee's frame by arc length, a few steps: the streamed static file and path.png."""
    model = tmp_path / "lee.toml"
    model.write_text(f"unit_system = {system!r}\n" + (EXAMPLES / "lee_frame.toml").read_text())
    out = tmp_path / "out"
    assert main(["run", str(model), "--out", str(out), "-q", "--set", "analysis.max_steps=4"]) == 0
    with netCDF4.Dataset(out / "results.nc") as ds:
        assert ds.getncattr("unit_system") == system
        for name in ("x", "path_displacement", "x0"):
            assert getattr(ds[name], "units", None) == length, name
        assert ds["theta"].units == "rad" and ds["load_factor"].units == "1"
    assert (out / "path.png").is_file()


def test_the_run_summary_follows_it(tmp_path, capsys):
    model = str(model_file(tmp_path, "N-mm-s-tonne"))
    assert main(["run", model, "--out", str(tmp_path / "o"), "--t-end", "1", "--no-plots"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "N mm (external work W =" in text and "t mm/s" in text and "t mm²/s" in text
    assert " J " not in text and "kg m" not in text


@pytest.mark.parametrize(
    "system, present, absent",
    [
        (
            None,
            ("10 kg", "EI = 100 N m²", "ρA = 1 kg/m", "M = -80 N m ×", "dt = 0.1 s"),
            (" t ", " N mm", "t/mm"),
        ),
        ("N-mm-s-tonne", ("10 t", "EI = 100 N mm²", "ρA = 1 t/mm", "M = -80 N mm ×"), ("kg", "N m²")),
        (
            "consistent",
            ("│ 10 (members 10,", "EI = 100,", "dt = 0.1,"),
            ("kg", " t ", " N m", " N mm", " s,"),
        ),
    ],
)
def test_check_summary_follows_it(tmp_path, system, present, absent):
    """``reissner check``'s summary gives the model's masses, section properties, loads and steps in its
    unit system (none named in consistent units)."""
    from rich.console import Console

    from reissner.cli.console import model_summary
    from reissner.io.modelfile import load_model

    console = Console(width=400, record=True)
    console.print(model_summary(load_model(model_file(tmp_path, system))))
    text = " ".join(console.export_text().split())
    for unit in present:
        assert unit in text, (unit, text)
    for unit in absent:
        assert unit not in text, (unit, text)


def test_modes_table_names_no_time_unit_in_consistent_units(tmp_path, capsys):
    for system, head in (("SI", "omega (rad/s)"), ("consistent", "omega (rad/time)")):
        out = tmp_path / f"modes_{system}"
        assert main(["modes", str(model_file(tmp_path, system)), "--out", str(out), "--no-plots"]) == 0
        assert head in capsys.readouterr().out
