"""Regression: the example models, every integrator and the static solvers reproduce the reference results.

``tests/data/reference_results.npz`` holds results recorded with reissner at commit 9ab6f7c by
``tests/data/record_reference_results.py`` (its docstring lists the cases and the settings). Each case is
run again here through the public API (:func:`reissner.load_model`, :func:`reissner.make_integrator`,
:func:`reissner.simulate`, ``ModelFile.analysis.solve_static``) and compared with the reference:

* saved times: the same number of saved steps, each time to 1e-12 s;
* energies, work, dissipation (and D_α, D_β) and the energy balance residual: to 1e-10 E_s, where the
  energy scale E_s is the largest of |T|, |V|, |V_g|, |E|, |W_ext|, |W_reactions| and D over the saved steps;
* momenta: (P_x, P_y) to 1e-10 (max |P| + E_s / v_s), H to 1e-10 (max |H| + r_s E_s / v_s), with v_s the
  largest translational speed and r_s the largest |x|, |y| over the saved steps;
* arrays (q, v, resultants and reactions at the final step, the history of one node; λ, arc lengths and the
  monitored displacement of a static path): to 1e-10 times the array's largest magnitude, plus 1e-15;
* Newton iterations: within one of the reference at every step (and in the mean);
* the status ("completed", or the reason a path stopped); a case whose scheme does not take the model still
  raises ValueError with the recorded message.

Each tolerance of a dynamic case is at least ``ROUNDOFF_FACTOR`` (100) times the round-off level recorded
with it: the largest difference between the reference run and one with the sparse linear solver. That level
is below the 1e-10 rules everywhere except for the resultants, reactions and final velocities of the stiff
pendulums (shear stiffness 100 EA, rigid links), whose shear forces, say, the positions fix only to about
1e-6 relative; another change of round-off alone (the numpy element kernel in place of the compiled one)
moves those by up to 5 times the recorded level. ``ROUNDOFF_FACTOR = 0`` applies the 1e-10 rules alone.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from reissner.analysis.result import SCALAR_VARIABLES

DATA = Path(__file__).resolve().parent / "data"


def _recorder():
    spec = importlib.util.spec_from_file_location(
        "record_reference_results", DATA / "record_reference_results.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REC = _recorder()
MANIFEST, REFERENCE = REC.load_reference(DATA / "reference_results.npz")
CASES = MANIFEST["cases"]

RTOL = 1e-10
FLOOR = 1e-15
ROUNDOFF_FACTOR = 100.0
ENERGY_SERIES = tuple(n for n in SCALAR_VARIABLES if n.startswith(("energy_", "work_", "dissipation")))
ENERGY_SCALE_SERIES = (
    "energy_kinetic",
    "energy_strain",
    "energy_gravity",
    "energy_total",
    "work_external",
    "work_reactions",
    "dissipation",
)
ARRAYS = ("q_node", "q_final", "v_final", "resultants_final", "reactions_final", "lam", "arc", "displacement")


def _check(problems: list, name: str, new, ref, tol: float, roundoff: float = 0.0) -> None:
    new, ref = np.asarray(new, dtype=float), np.asarray(ref, dtype=float)
    tol = max(tol, ROUNDOFF_FACTOR * roundoff)
    if new.shape != ref.shape:
        problems.append(f"{name}: shape {new.shape}, reference {ref.shape}")
        return
    err = float(np.abs(new - ref).max()) if ref.size else 0.0
    if not err <= tol:  # also catches NaN
        k = np.unravel_index(int(np.nanargmax(np.abs(new - ref))), ref.shape)
        problems.append(f"{name}: max |diff| {err:.3g} > tol {tol:.3g} (at {k}: {new[k]!r} vs {ref[k]!r})")


def _fields(out: dict) -> dict:
    fields = dict(out)
    fields.update(zip(out["series_names"], out["series"], strict=True))
    return fields


def test_manifest_matches_the_recorder():
    """The stored cases are those the recording script defines (re-record after changing it)."""
    keys = ("id", "kind", "file", "overrides", "integrator", "parameters", "simulate")
    stored = [{k: c.get(k) for k in keys} for c in CASES]
    defined = [{k: c.get(k) for k in keys} for c in REC.CASES]
    assert stored == defined
    assert MANIFEST["commit"] == "9ab6f7c"


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_reference_results(case):
    assert REC.file_sha256(case["file"]) == case["sha256"], (
        f"examples/{case['file']} changed since the reference was recorded"
    )
    if "refused" in case:
        with pytest.raises(ValueError, match=re.escape(case["refused"])):
            REC.run_case(case)
        return
    ref = REFERENCE[case["id"]]
    out = REC.run_case(case)
    new = _fields(out)
    noise = case.get("roundoff", {})
    problems: list[str] = []
    if out.get("status") != case.get("status"):
        problems.append(f"status {out.get('status')!r}, reference {case.get('status')!r}")
    if out["series_names"] != case["series_names"]:
        problems.append(f"series {out['series_names']}, reference {case['series_names']}")
    if out["series"].shape != ref["series"].shape:  # another number of saved steps: nothing to compare
        problems.append(f"series of shape {out['series'].shape}, reference {ref['series'].shape}")
        pytest.fail(f"{case['id']} differs from the reference:\n  " + "\n  ".join(problems))

    for name in ARRAYS:
        if name in ref:
            tol = RTOL * float(np.abs(ref[name]).max()) + FLOOR
            _check(problems, name, new[name], ref[name], tol, noise.get(name, 0.0))

    its, its_ref = new["newton_iterations"], ref["newton_iterations"]
    _check(problems, "newton_iterations (per step, within 1)", its, its_ref, 1.0)
    if "newton_iterations_mean" in case:
        _check(
            problems,
            f"newton_iterations_mean {out['newton_iterations_mean']:.4g} "
            f"(reference {case['newton_iterations_mean']:.4g})",
            out["newton_iterations_mean"],
            case["newton_iterations_mean"],
            1.0,
        )

    if case["kind"] == "dynamic":
        _check(problems, "time", new["time"], ref["time"], 1e-12)
        e_scale = max(float(np.abs(ref[k]).max()) for k in ENERGY_SCALE_SERIES)
        for name in ENERGY_SERIES:
            _check(problems, name, new[name], ref[name], RTOL * e_scale, noise[name])
        p_floor = e_scale / case["speed_max"]
        p_max = max(float(np.abs(ref[k]).max()) for k in ("momentum_x", "momentum_y"))
        for name in ("momentum_x", "momentum_y"):
            _check(problems, name, new[name], ref[name], RTOL * (p_max + p_floor), noise[name])
        h_max = float(np.abs(ref["angular_momentum"]).max())
        h_tol = RTOL * (h_max + case["reach_max"] * p_floor)
        h = "angular_momentum"
        _check(problems, h, new[h], ref[h], h_tol, noise[h])

    assert not problems, f"{case['id']} differs from the reference:\n  " + "\n  ".join(problems)
