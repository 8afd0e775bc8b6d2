"""What the figures say: axis labels with the results' units, legends with the model's names, round-off
drawn as such, rigid-body modes named; the figures of a run's records in memory equal those of its file;
``check`` does not import matplotlib or xarray."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import reissner.io as rio
from reissner.analysis import simulate
from reissner.io.dataset import open_results
from reissner.io.memory import Recorder, read_results
from reissner.io.netcdf import NetCDFWriter
from reissner.plotting.figures import element_names, make_figures, node_names

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ATTRS = {
    "plot_nodes": [0, 10],
    "plot_elements": [0, 5],
    "plot_node_labels": json.dumps(["beam.start", "beam.end"]),
    "loaded_nodes": [0],
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The flying spaghetti to t = 3 s, written to results.nc and recorded in memory at once (as
    ``reissner run`` does)."""
    out = tmp_path_factory.mktemp("fig")
    mf = rio.load_model(EXAMPLES / "flying_spaghetti.toml")
    writer = NetCDFWriter(out / "results.nc", attrs=ATTRS, model=mf.model)
    recorder = Recorder(attrs=ATTRS, model=mf.model)
    simulate(mf.model, "energy-conserving", dt=0.1, t_end=3.0, sinks=[writer, recorder], keep_in_memory=1)
    return out, recorder.results


def _axes(fig):
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def _lines(fig) -> list[tuple[str, np.ndarray, np.ndarray]]:
    return [
        (line.get_label(), np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float))
        for ax in fig.axes
        for line in ax.get_lines()
    ]


UNIT = r"\((s|m|rad|J|N|N m|kg m/s|kg m\$\^\{2\}\$/s)\)$"


def test_every_axis_is_labelled_with_its_unit(run):
    import re

    out, _ = run
    figs = make_figures(open_results(out))
    assert set(figs) == {"energy.png", "momentum.png", "displacements.png", "resultants.png", "shapes.png"}
    for name, fig in figs.items():
        for ax in _axes(fig):
            assert re.search(UNIT, ax.get_ylabel()), (name, ax.get_ylabel())
            shared_hidden = not ax.xaxis.get_label().get_visible() or not ax.get_xlabel()
            if ax is _axes(fig)[-1] or not shared_hidden:
                assert re.search(UNIT, ax.get_xlabel()), (name, ax.get_xlabel())


def test_labels_follow_the_units_the_file_records(run):
    """A file whose variables say mm and kN (a model in other consistent units) is labelled so."""
    _, data = run
    for name, unit in (("x", "mm"), ("theta", "rad"), ("N", "kN"), ("Q", "kN"), ("M", "kN mm")):
        data[name].attrs["units"] = unit
    try:
        figs = make_figures(data)
        ylabels = [ax.get_ylabel() for ax in figs["resultants.png"].axes]
        assert ylabels == ["axial force $N$ (kN)", "shear force $Q$ (kN)", "moment $M$ (kN mm)"]
        assert figs["displacements.png"].axes[0].get_ylabel() == "$u_x$ (mm)"
        assert figs["shapes.png"].axes[0].get_xlabel() == "$x$ (mm)"
    finally:
        for name, unit in (("x", "m"), ("theta", "rad"), ("N", "N"), ("Q", "N"), ("M", "N m")):
            data[name].attrs["units"] = unit


def test_legends_name_members_and_nodes(run):
    out, data = run
    assert element_names(data, [0, 5]) == ["beam element 0", "beam element 5"]
    assert node_names(data, [0, 10, 4]) == ["beam.start (node 0)", "beam.end (node 10)", "node 4"]
    figs = make_figures(data)
    labels = {line[0] for line in _lines(figs["resultants.png"])}
    assert {"beam element 0", "beam element 5"} <= labels
    assert {"beam.start (node 0)", "beam.end (node 10)"} <= {
        line[0] for line in _lines(figs["displacements.png"])
    }


def test_member_names_of_a_two_member_model(tmp_path):
    from reissner.io.memory import Results, Variable

    conn = np.array([[0, 1], [1, 2], [2, 3], [3, 4]])
    ds = Results(
        {
            "connectivity": Variable(conn, ("element", "end")),
            "element_member": Variable(
                np.array([0, 0, 1, 1]), ("element",), {"members": json.dumps(["link", "arm"])}
            ),
        },
        {},
    )
    assert element_names(ds, [0, 1, 2, 3]) == [
        "link element 0",
        "link element 1",
        "arm element 0",
        "arm element 1",
    ]
    assert node_names(ds, [0, 2, 4]) == ["link.start (node 0)", "link.end (node 2)", "arm.end (node 4)"]


def test_round_off_is_drawn_as_zero_with_its_bound(run):
    """The free flight's P_y is round-off (≈1e-14 kg m/s against P_x = 20 kg m/s): drawn as zero, its bound
    in the legend, not as a signal with a 1e-14 offset."""
    _, data = run
    fig = make_figures(data)["momentum.png"]
    (py,) = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("$P_y$")]
    assert "round-off" in py.get_label()
    assert not np.any(py.get_ydata())
    px = [line for line in fig.axes[0].get_lines() if line.get_label() == "$P_x$"]
    assert px and np.max(np.abs(px[0].get_ydata())) > 1


def test_dissipation_gets_its_own_panel(run):
    from reissner.io.memory import Results, Variable

    _, data = run
    variables = dict(data.variables)
    d = 1e-3 * np.linspace(0.0, 1.0, data.sizes["time"])
    variables["dissipation"] = Variable(d, ("time",), {"units": "J"})
    fig = make_figures(Results(variables, data.attrs))["energy.png"]
    assert len(fig.axes) == 3 and fig.axes[1].get_ylabel() == "dissipation $D$ (J)"
    assert np.allclose(fig.axes[1].get_lines()[0].get_ydata(), d)
    assert len(make_figures(data)["energy.png"].axes) == 2  # none without dissipation


def test_figures_from_memory_equal_those_from_the_file(run):
    """``reissner run`` draws its records in memory, ``reissner plot`` the file: the same lines, labels and
    titles."""
    out, data = run
    from_file = make_figures(open_results(out))
    from_memory = make_figures(data)
    also_file = make_figures(read_results(out))
    assert set(from_file) == set(from_memory) == set(also_file)
    for name in from_file:
        for other in (from_memory, also_file):
            a, b = _lines(from_file[name]), _lines(other[name])
            assert len(a) == len(b), name
            for (la, xa, ya), (lb, xb, yb) in zip(a, b, strict=True):
                assert la == lb, name
                np.testing.assert_array_equal(xa, xb)
                np.testing.assert_array_equal(ya, yb)
            assert [ax.get_ylabel() for ax in from_file[name].axes] == [
                ax.get_ylabel() for ax in other[name].axes
            ]
            assert from_file[name].get_suptitle() == other[name].get_suptitle()


def test_rigid_body_modes_are_named():
    from reissner.analysis.modal import modal_analysis, mode_title, modes_figure, rigid_body_modes

    model = rio.load_model(EXAMPLES / "flying_spaghetti.toml").model  # unsupported: three rigid-body modes
    res = modal_analysis(model, count=5)
    assert list(rigid_body_modes(res)) == [True, True, True, False, False]
    assert mode_title(res, 0).startswith("mode 1: rigid-body mode")
    assert "ω = " in mode_title(res, 3) and "rad/s" in mode_title(res, 3)
    fig = modes_figure(res, model)
    assert [ax.get_title().split(":")[1].strip().startswith("rigid-body") for ax in fig.axes] == [
        True, True, True, False, False,
    ]  # fmt: skip
    assert all(ax.get_xlabel() == "$x$ (m)" and ax.get_ylabel() == "$y$ (m)" for ax in fig.axes)


def test_sweep_labels_are_human():
    from reissner.sweeps._outputs import column_label

    assert column_label("analysis.beta") == r"$\beta$"
    assert column_label("analysis.dt") == r"time step $\Delta t$ (s)"
    assert column_label("noise_Q_beam_element_0") == "high-frequency rms of $Q$, beam element 0 (N)"
    assert column_label("ux_beam_end_at_0.5") == "$u_x$ of beam.end at $t$ = 0.5 s (m)"
    assert column_label("disp_error_beam_end").startswith("displacement error of beam.end")
    assert column_label("energy_drift_rel") == "largest |energy drift| / energy scale"


#: What ``reissner check`` needs none of: the figures, reading results, sweeps, the sparse solvers.
NOT_FOR_CHECK = ("matplotlib", "xarray", "pandas", "dask", "distributed", "netCDF4", "scipy.sparse")


def test_check_does_not_import_matplotlib_xarray_dask_or_scipy_sparse():
    code = (
        "import sys\n"
        "from reissner.cli.main import main\n"
        f"code = main(['check', {str(EXAMPLES / 'flying_spaghetti.toml')!r}, '-q'])\n"
        f"print(code, sorted(m for m in {NOT_FOR_CHECK!r} if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "0 []"


def test_importing_the_package_loads_none_of_its_parts():
    """``import reissner`` (and ``reissner.io``) imports the names of the package when first used."""
    code = (
        "import sys\n"
        "import reissner, reissner.io\n"
        "print(sorted(m for m in ('numba', 'scipy', 'pydantic', 'reissner.analysis') if m in sys.modules))\n"
        "print(reissner.simulate.__module__, reissner.Model.__name__, reissner.__version__ != '')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines() == ["[]", "reissner.analysis.simulate Model True"]


def test_a_run_without_figures_does_not_import_matplotlib_or_xarray(tmp_path):
    code = (
        "import sys\n"
        "from reissner.cli.main import main\n"
        f"code = main(['run', {str(EXAMPLES / 'flying_spaghetti.toml')!r}, '-q', '--no-plots', '--t-end', '0.5',"
        f" '--out', {str(tmp_path / 'o')!r}])\n"
        "print(code, sorted(m for m in ('matplotlib', 'xarray', 'pandas') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "0 []"


def test_animation_reports_progress_and_fits_the_motion(run, tmp_path):
    from PIL import Image

    from reissner.plotting.animation import animate

    _, data = run
    calls = []
    gif = animate(
        data, tmp_path / "a.gif", max_frames=6, progress=lambda done, total: calls.append((done, total))
    )
    assert calls == [(k, 6) for k in range(1, 7)]
    with Image.open(gif) as im:
        assert im.n_frames == 6
        width, height = im.size
    # the height follows the motion's aspect ratio (x, y spans with 5 % padding), within 2.4–7 in
    x, y = data["x"].values, data["y"].values
    pad = 0.05 * max(np.ptp(x), np.ptp(y))
    expected = np.clip(0.82 * 6.0 * (np.ptp(y) + 2 * pad) / (np.ptp(x) + 2 * pad) + 1.3, 2.4, 7.0) / 6.0
    assert abs(height / width - expected) < 0.01
