"""At least 15 distinct bad model files: each exits with code 2 and a short message naming the key path,
never a traceback. The subprocesses run concurrently to keep the suite fast."""

from __future__ import annotations

import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASE = (EXAMPLES / "flying_spaghetti.toml").read_text()
DC_BASE = (EXAMPLES / "lee_frame_displacement.toml").read_text()

# name: (replace this, with that, text that the message must contain)
CASES = {
    "missing_key": ("n_elements = 10\n", "", "members[0].n_elements is required"),
    "wrong_type": ("EA = 1.0e4", 'EA = "1e4"', "sections.beam.EA must be a number, got '1e4'"),
    "negative_stiffness": ("EI = 100.0", "EI = -100.0", "sections.beam.EI must be > 0, got -100.0"),
    "unknown_node_reference": ('node = "beam.start"', 'node = "beam.tip"', "loads[0].node: unknown node reference"),
    "unknown_member": ('node = "beam.start"', 'node = "bean.start"', "did you mean 'beam'"),
    "zero_length_member": ("end = [0.0, 8.0]", "end = [6.0, 0.0]", "members[0] has zero length"),
    "dt_not_positive": ("dt = 0.1", "dt = 0.0", "analysis.dt must be > 0, got 0.0"),
    "unknown_integrator": ('"energy-conserving"', '"runge-kutta"', "analysis.integrator must be one of"),
    "unknown_key": ("rhoI = 10.0", "rhoi = 10.0", "sections.beam.rhoi is not a known key; did you mean 'rhoI'?"),
    "malformed_toml": ("[analysis]", "[analysis", "is not valid TOML"),
    "unknown_section": ('section = "beam"', 'section = "steel"', "members[0].section: unknown section 'steel'"),
    "bad_time_function": ('kind = "pulse"', 'kind = "square"', "time_functions.pulse.kind must be one of"),
    "time_function_range": ("t_end = 2.5", "t_end = -2.5", "time_functions.pulse.t_end must be > t_start"),
    "point_not_a_pair": ("start = [6.0, 0.0]", "start = [6.0]", "members[0].start must be a point [x, y]"),
    "n_elements_zero": ("n_elements = 10", "n_elements = 0", "members[0].n_elements must be >= 1, got 0"),
    "t_end_missing": ("t_end = 15.0\n", "", "analysis.t_end is required"),
    "parameter_not_taken": ("save_every = 1", "save_every = 1\nalpha = 0.2", "analysis.alpha"),
    "newton_unknown_option": ("rtol = 1e-10", "tol = 1e-10", "analysis.newton.tol is not a known key"),
    "static_with_dt": ('kind = "dynamic"', 'kind = "static"', 'is only used by a dynamic analysis'),
    "unknown_member_kind": ('name = "beam"\n', 'name = "beam"\nkind = "spline"\n', "members[0].kind must be one of"),
    "nan_value": ("fx = 8.0", "fx = nan", "loads[0].fx must be a finite number"),
    "element_out_of_range": ('"beam.element[5]"', '"beam.element[10]"', "output.elements[1]: element index 10"),
    "hinge_needs_a_node": ("section = \"beam\"\n", "section = \"beam\"\nstart_hinge = true\n",
                           "members[0].start_hinge: needs members[0].start to be a node reference"),
    "distributed_unknown_member": ("[analysis]", "[[distributed_loads]]\nmember = \"bean\"\nqy = -1.0\n\n[analysis]",
                                   "distributed_loads[0].member: unknown member 'bean'; did you mean 'beam'?"),
    "prescribed_bad_dof": ("[analysis]", "[[prescribed]]\nnode = \"beam.end\"\ndof = \"z\"\ntime_function = \"pulse\"\n\n[analysis]",
                           "prescribed[0].dof must be 'x', 'y' or 'theta', got 'z'"),
    "arclength_key_in_dynamic": ("save_every = 1", "save_every = 1\narc_length = 1.0",
                                 'arc_length is only used by a path-following analysis'),
    "gravity_not_a_pair": ("units = ", "gravity = [0.0]\nunits = ", "gravity must be"),
    "rho_inf_out_of_range": ('integrator = "energy-conserving"', 'integrator = "energy-decaying"\nrho_inf = 2.0',
                             "analysis.rho_inf must be in [0, 1], got 2.0"),
    "displacement_key_in_dynamic": ("save_every = 1", "save_every = 1\ntarget = -1.0",
                                    'analysis.target is only used by a displacement-control analysis '
                                    '(kind = "static-displacement"), got -1.0 (allowed with kind = "dynamic": '),
}

# the same for kind = "static-displacement" (examples/lee_frame_displacement.toml)
DC_CASES = {
    "dc_target_zero": ("target = -58.0", "target = 0.0", "analysis.target must be nonzero"),
    "dc_unknown_control_node": ('control = "beam1.end"', 'control = "beam1.tip"',
                                "analysis.control: unknown node reference 'beam1.tip'"),
    "dc_control_dof_z": ('control_dof = "y"', 'control_dof = "z"',
                         "analysis.control_dof must be 'x', 'y' or 'theta', got 'z'"),
    "dc_fixed_control_dof": ('control = "beam1.end"', 'control = "column.start"',
                             "analysis.control_dof must be a free dof: 'y' of node 0 ('column.start') is fixed by a support"),
    "dc_arclength_key": ("n_steps = 29", "n_steps = 29\nmax_steps = 29",
                         'analysis.max_steps is only used by a path-following analysis (kind = "static-arclength"), '
                         "got 29; did you mean 'n_steps'? (allowed with kind = \"static-displacement\": control, "),
    "dc_target_missing": ("target = -58.0\n", "", 'analysis.target is required for a displacement-control '
                          'analysis (kind = "static-displacement")'),
}
ALL_CASES = {**{name: (BASE, *case) for name, case in CASES.items()},
             **{name: (DC_BASE, *case) for name, case in DC_CASES.items()}}


def _run(path: Path) -> subprocess.CompletedProcess:
    exe = shutil.which("reissner")
    cmd = [exe] if exe else [sys.executable, "-m", "reissner.cli.main"]
    return subprocess.run([*cmd, "run", str(path), "--out", str(path.with_suffix(""))],
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad")
    paths = {}
    for name, (base, old, new, _) in ALL_CASES.items():
        assert old in base, name
        paths[name] = folder / f"{name}.toml"
        paths[name].write_text(base.replace(old, new, 1))
    with ThreadPoolExecutor(max_workers=3) as pool:
        procs = dict(zip(paths, pool.map(_run, paths.values()), strict=True))
    return paths, procs


def test_at_least_15_cases():
    assert len(CASES) >= 15


@pytest.mark.parametrize("name", sorted(ALL_CASES))
def test_bad_model_exits_2_with_key_path(outcomes, name):
    paths, procs = outcomes
    proc = procs[name]
    expected = ALL_CASES[name][3]
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    text = " ".join(proc.stderr.split())  # undo terminal wrapping
    assert expected in text, proc.stderr
    assert paths[name].name in text  # the message names the file
    assert len(proc.stderr.strip().splitlines()) <= 6  # short
    assert not (paths[name].with_suffix("") / "results.nc").exists()


def test_missing_model_file(tmp_path):
    proc = _run(tmp_path / "absent.toml")
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr
