"""Record the regression reference of reissner's time stepping and static path following.

The values in ``reference_results.npz`` (next to this file) were recorded with reissner at commit 9ab6f7c and
are the regression reference: ``tests/test_reference_results.py`` runs every case below again through the
public API and requires the same results to 1e-10 relative (the exact rules are in that test's docstring).

Cases (:data:`CASES`, ids ``<example stem>/<integrator or analysis kind>``):

* the example model files of ``examples/``, loaded with :func:`reissner.load_model` and run as
  ``reissner run`` runs them, with ``t_end`` shortened by a load-time override (the command line's
  ``--t-end``) to a few dozen or a hundred steps of the file's ``dt``: the flying beam (dt = 0.1 s, 30 steps,
  to t = 3 s, past the end of its load pulse at 2.5 s), the spin-up (dt = 0.04 s, 50 steps), the swinging
  pendulum, the pendulum with a rigid link and the pendulum with spring-loaded joints (dt = 2 ms, 100 steps
  each);
* the flying beam and the three pendulums with every integrator of :data:`reissner.INTEGRATORS`
  (:data:`INTEGRATOR_NAMES`) at its default parameters (:func:`reissner.make_integrator` with no parameters), plus the pendulums with the
  file's own energy-decaying parameters (``…/file``). A model a scheme does not take is recorded as
  ``refused``: the run raises ValueError, and the first words of its message are kept;
* the flying beam with the energy-conserving scheme step by step (``batched=False``), and with the
  energy-decaying scheme saving every 4th step to t_end = 3.05 s (a shortened last step);
* the static examples in full (load stepping, displacement control, arc length), solved by
  ``ModelFile.analysis.solve_static`` as ``reissner run`` solves them.

Every dynamic run uses the file's Newton options and step control. Stored per dynamic case: the saved
times and the scalar series of :data:`SERIES` at every saved step (``series``), q of the file's first
``[output]`` node at every saved step (``q_node``), at the final step q, v, the resultants (N, Q, M) and the
reactions of all nodes, and in the manifest the largest translational speed and the largest |x|, |y| over
the saved steps (scales for the tolerances), the mean number of Newton iterations per step, the status and
the integrator's name and parameters, and ``roundoff``: for each array and series the largest difference
between this run and a second one with the sparse linear solver (:func:`roundoff`), the round-off level of
the results. Per static case: λ and the Newton iterations at every step (for a
path also its arc lengths and the monitored displacement, and its status), q of the first output node at
every step, q and the resultants at the last step.

Layout of the file: ``manifest`` is a JSON text (the cases with their plain values, the versions of Python,
numpy and numba, and the sha256 of each example file's parsed content); every array is stored under ``<case id>|<field>``;
:func:`load_reference` reads it back.

Cases recorded again after an intended change of their results are listed in :data:`RERECORDED` with the
reason; ``--update ID …`` runs those cases with the current code and replaces them in the file.

Record again (from the repository root)::

    python tests/data/record_reference_results.py [--out PATH]
    python tests/data/record_reference_results.py --update flying_spaghetti/hht
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
import tomllib
from pathlib import Path

import numpy as np

import reissner
from reissner import load_model, make_integrator, simulate
from reissner.analysis.result import SCALAR_VARIABLES

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parents[1] / "examples"
DEFAULT_OUT = HERE / "reference_results.npz"
COMMIT = "9ab6f7c"
_PULSE = (
    "the pulse's end at t = 2.5 s falls on a time node; the time grid t_k = k Δt computed from k and the jump "
    "rule (end-point loads are the limits from inside the step; the Newmark family's acceleration jumps with "
    "the load) give the exact impulse: P_x after the pulse is 20 (was 19.59–19.64, off by ≈ ½ΔtF)"
)
#: Cases recorded again after an intended change of their results: id -> reason.
_SPRINGS = (
    "the energy-momentum and energy-decaying-2 schemes take springs (their own spring forces, "
    "docs/theory.md §3b, §4b): recorded where the run was refused before"
)
_CONVERGED = (
    "Newton's round-off floor is computed from the sums made (it was an estimate ∝ EA/L_min that accepted "
    "residuals above rtol·F) and the energy-exact schemes also test their step's energy error: the results "
    "are now those of the same run at rtol 1e-14 (bitwise for all but generalized-alpha, 3e-15 of q), "
    "the recorded ones were 1e-12 to 2e-9 of q and up to 1e-7 of v off them"
)
_STATIC = (
    "Newton's round-off floor from the sums made: at λ = 0.7 the former floor accepted a residual above "
    "rtol·F after 4 iterations (q of the output node 6e-6 off); it now converges in 6"
)
_ARCLENGTH = (
    "Newton's round-off floor from the sums made: step 17 converges in 4 iterations instead of 5, so that "
    "the arc-length rule (arc ∝ desired/actual iterations) takes longer arcs from there: the same "
    "equilibrium path at other points (limit load 18.79 either way)"
)
_NEWMARK_PREDICTOR = (
    _CONVERGED + "; and the Newmark family's predictor is Δq = Δt v_n (was Δt v_n + ½Δt² a_n, whose a_n "
    "carries the stiff modes): q moves by 3–5e-11, v by 4–10e-9 of its range, this stiff pendulum's "
    "round-off (the same runs at rtol 1e-14 moved as much with the predictor)"
)
RERECORDED = {
    **{f"flying_spaghetti/{name}": _PULSE for name in ("trapezoidal", "newmark", "hht", "generalized-alpha")},
    **{f"spring_joint_pendulum/{name}": _SPRINGS for name in ("energy-momentum", "energy-decaying-2")},
    **{f"swinging_pendulum/{name}": _CONVERGED for name in ("trapezoidal", "file")},
    **{f"swinging_pendulum/{name}": _NEWMARK_PREDICTOR for name in ("newmark", "hht", "generalized-alpha")},
    **{
        f"swinging_pendulum_link/{name}": _CONVERGED
        for name in ("energy-conserving", "energy-decaying", "trapezoidal", "gams-viscous", "energy-momentum")
    },
    "swinging_pendulum_link/file": _CONVERGED,
    "spin_up/energy-conserving": _CONVERGED,
    "mattiasson/static": _STATIC,
    "lee_frame/static-arclength": _ARCLENGTH,
}

#: Per-step scalar series of a dynamic run (names of ``reissner.Result`` attributes; the manifest stores
#: the names each case was recorded with).
SERIES = SCALAR_VARIABLES

#: The integrators of ``reissner.INTEGRATORS`` at the recorded commit, in registry order.
INTEGRATOR_NAMES = (
    "energy-conserving",
    "energy-decaying",
    "midpoint",
    "trapezoidal",
    "newmark",
    "hht",
    "generalized-alpha",
    "gams-viscous",
    "energy-momentum",
    "energy-decaying-2",
)

#: Dynamic examples run with every integrator: file, overrides of its [analysis] table, whether the file's
#: own integrator parameters (which differ from the defaults) make a case of their own.
EVERY_INTEGRATOR = (
    ("flying_spaghetti.toml", {"t_end": 3.0}, False),
    ("swinging_pendulum.toml", {"t_end": 0.2}, True),
    ("swinging_pendulum_link.toml", {"t_end": 0.2}, True),
    ("spring_joint_pendulum.toml", {"t_end": 0.2}, False),
)

#: Static examples, run in full: file, analysis kind.
STATIC = (
    ("rollup.toml", "static"),
    ("mattiasson.toml", "static"),
    ("lee_frame_displacement.toml", "static-displacement"),
    ("lee_frame.toml", "static-arclength"),
)


def _cases() -> list[dict]:
    """The recorded cases. ``integrator`` None: the file's integrator and parameters; otherwise the named
    integrator with ``parameters`` (empty: its defaults). ``simulate``: further keyword arguments."""
    cases = []

    def dynamic(cid, file, overrides, integrator=None, parameters=None, **simulate_kw):
        cases.append(
            {
                "id": cid,
                "kind": "dynamic",
                "file": file,
                "overrides": overrides,
                "integrator": integrator,
                "parameters": parameters or {},
                "simulate": simulate_kw,
            }
        )

    for file, overrides, own in EVERY_INTEGRATOR:
        stem = Path(file).stem
        for name in INTEGRATOR_NAMES:
            dynamic(f"{stem}/{name}", file, overrides, name)
        if own:
            dynamic(f"{stem}/file", file, overrides)
    dynamic("spin_up/energy-conserving", "spin_up.toml", {"t_end": 2.0})
    dynamic(
        "flying_spaghetti/energy-conserving-per-step",
        "flying_spaghetti.toml",
        {"t_end": 3.0},
        "energy-conserving",
        batched=False,
    )
    dynamic(
        "flying_spaghetti/energy-decaying-save4-short-last-step",
        "flying_spaghetti.toml",
        {"t_end": 3.05, "save_every": 4},
        "energy-decaying",
    )
    for file, kind in STATIC:
        cases.append({"id": f"{Path(file).stem}/{kind}", "kind": "static", "file": file, "overrides": {}})
    return cases


CASES = _cases()


def file_sha256(file: str) -> str:
    """sha256 of the example's content (its parsed TOML, keys sorted): comments and layout do not count."""
    with open(EXAMPLES / file, "rb") as fh:
        content = tomllib.load(fh)
    return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()


def make_case_integrator(case: dict, analysis):
    """The integrator of a dynamic case, built by :func:`reissner.make_integrator`."""
    if case["integrator"] is None:
        return make_integrator(analysis.integrator, **analysis.integrator_parameters)
    return make_integrator(case["integrator"], **case["parameters"])


def run_case(case: dict, solver: str | None = None) -> dict:
    """Run one case through the public API: {field: value}, each value a numpy array (``series`` [k, nt]
    holds the per-step series named by ``series_names``), a float or a string. ``solver`` (dynamic cases):
    the linear solver of :func:`reissner.simulate` instead of its default. A scheme that does not take the
    model raises ValueError, as ``reissner.simulate`` does."""
    mf = load_model(EXAMPLES / case["file"], overrides=case["overrides"])
    a = mf.analysis
    node = mf.output.nodes[0]  # the file's first [output] node
    if case["kind"] == "static":
        s = a.solve_static(mf.model)
        names = ["lam", "newton_iterations"]
        rows = [s.lam, s.newton_iterations]
        out = {}
        if hasattr(s, "arc"):  # a path: arc length or displacement control
            names += ["arc", "displacement"]
            rows += [s.arc, s.displacement]
            out["status"] = s.status
        out.update(
            {
                "series_names": names,
                "series": np.array(rows, dtype=float),
                "q_node": s.q[:, node],
                "q_final": s.q[-1],
                "resultants_final": s.resultants[-1],
            }
        )
        return out
    integrator = make_case_integrator(case, a)
    r = simulate(
        mf.model,
        integrator,
        dt=a.dt,
        t_end=a.t_end,
        save_every=a.save_every,
        newton=a.newton_options(),
        step_control=a.step_control(),
        **case["simulate"],
        **({} if solver is None else {"solver": solver}),
    )
    q, v = r.q, r.v
    return {
        "series_names": ["time", *SERIES],
        "series": np.array([r.time, *(r.series(name) for name in SERIES)]),
        "q_node": q[:, node],
        "q_final": q[-1],
        "v_final": v[-1],
        "resultants_final": r.resultants[-1],
        "reactions_final": r.reactions[-1],
        "speed_max": float(np.abs(v[:, :, :2]).max()),
        "reach_max": float(np.abs(q[:, :, :2]).max()),
        "newton_iterations_mean": float(r.info["newton_iterations_mean"]),
        "status": r.status,
        "integrator_name": integrator.name,
        "integrator_parameters": integrator.parameters,
    }


#: The linear solver of the second run of each dynamic case that measures the round-off level.
ROUNDOFF_SOLVER = "sparse"


def roundoff(out: dict, other: dict) -> dict:
    """The largest |difference| of each array and each per-step series between two runs of one case that
    differ only in round-off (the default: a banded linear solver and, for the energy-conserving and
    energy-decaying schemes, the compiled Newton step; the other: the sparse solver, which takes the
    step-by-step Newton loop): the level below which the results are not determined by the model."""
    diff = {}
    for key, value in out.items():
        if isinstance(value, np.ndarray) and key != "series":
            diff[key] = float(np.abs(other[key] - value).max())
    for name, a, b in zip(out["series_names"], out["series"], other["series"], strict=True):
        diff[name] = float(np.abs(b - a).max())
    return diff


def record(path: Path) -> dict:
    """Run every case and write ``path``; returns the manifest. Arrays go to ``<case id>|<field>``, plain
    values to the case's entry of the manifest."""
    if tuple(reissner.INTEGRATORS) != INTEGRATOR_NAMES:
        raise SystemExit(
            f"INTEGRATOR_NAMES {INTEGRATOR_NAMES} is not the registry {tuple(reissner.INTEGRATORS)}"
        )
    arrays = {}
    cases = []
    for case in CASES:
        entry = dict(case)
        entry["sha256"] = file_sha256(case["file"])
        try:
            out = run_case(case)
        except ValueError as exc:
            entry["refused"] = " ".join(str(exc).split()[:6])
            cases.append(entry)
            print(f"{case['id']:60s} refused: {exc}")
            continue
        for key, value in out.items():
            if isinstance(value, np.ndarray):
                arrays[f"{case['id']}|{key}"] = value
            else:
                entry[key] = value
        if case["kind"] == "dynamic":
            entry["roundoff"] = roundoff(out, run_case(case, solver=ROUNDOFF_SOLVER))
        cases.append(entry)
        print(f"{case['id']:60s} {entry.get('status', 'completed')}: {out['series'].shape[1]} records")
    manifest = {
        "description": "reissner regression reference (tests/data/record_reference_results.py)",
        "commit": COMMIT,
        "reissner": reissner.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": _numba_version(),
        "cases": cases,
    }
    np.savez_compressed(path, manifest=np.array(json.dumps(manifest, indent=1)), **arrays)
    return manifest


def update(path: Path, ids: list[str]) -> None:
    """Run the cases ``ids`` (each listed in :data:`RERECORDED`) with the current code and replace them in
    the file ``path``; their manifest entries note the reason."""
    with np.load(path) as data:
        manifest = json.loads(str(data["manifest"]))
        arrays = {k: data[k] for k in data.files if k != "manifest"}
    by_id = {c["id"]: c for c in CASES}
    for cid in ids:
        if cid not in RERECORDED:
            raise SystemExit(f"{cid!r} is not in RERECORDED: give the reason for recording it again there")
        case = by_id[cid]
        out = run_case(case)
        entry = dict(case, sha256=file_sha256(case["file"]), rerecorded=RERECORDED[cid])
        arrays = {k: v for k, v in arrays.items() if not k.startswith(f"{cid}|")}
        for key, value in out.items():
            if isinstance(value, np.ndarray):
                arrays[f"{cid}|{key}"] = value
            else:
                entry[key] = value
        entry["roundoff"] = roundoff(out, run_case(case, solver=ROUNDOFF_SOLVER))
        manifest["cases"] = [entry if c["id"] == cid else c for c in manifest["cases"]]
        print(f"{cid:60s} recorded again")
    np.savez_compressed(path, manifest=np.array(json.dumps(manifest, indent=1)), **arrays)


def load_reference(path: Path = DEFAULT_OUT) -> tuple[dict, dict]:
    """(manifest, {case id: {field: array}}) of a stored reference file, each row of ``series`` also under
    its own name."""
    with np.load(path) as data:
        manifest = json.loads(str(data["manifest"]))
        arrays: dict[str, dict] = {c["id"]: {} for c in manifest["cases"]}
        for key in data.files:
            if key != "manifest":
                cid, name = key.split("|")
                arrays[cid][name] = data[key]
    for case in manifest["cases"]:
        fields = arrays[case["id"]]
        for name, row in zip(case.get("series_names", ()), fields.get("series", ()), strict=True):
            fields[name] = row
    return manifest, arrays


def _numba_version() -> str:
    try:
        import numba

        return numba.__version__
    except ImportError:  # pragma: no cover
        return "none"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output file (default {DEFAULT_OUT})")
    p.add_argument("--update", nargs="+", metavar="ID", help="record these cases again (see RERECORDED)")
    args = p.parse_args(argv)
    if args.update:
        update(args.out, args.update)
        return 0
    manifest = record(args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes, {len(manifest['cases'])} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
