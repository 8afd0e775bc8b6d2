"""Per-case metrics of a dynamic run, and the function a dask worker runs for one case.

Every case gets: ``wall_time`` (s, model build and run), ``steps`` done, ``newton_mean`` / ``newton_max``
iterations per step, ``energy_drift`` (J, E − E₀ − W_ext − W_reactions at the end: 0 for a conserving
scheme, −dissipation for a decaying one), ``energy_drift_max`` (J, its largest magnitude over the run),
``energy_drift_rel`` (that over the run's energy scale, the largest of kinetic, strain, gravity-range and
work), ``dissipation`` (J, the scheme's own D at the end), ``balance_residual_max`` (J, largest
|E − E₀ − W + D|), ``momentum_drift`` (kg m/s, largest change of the linear momentum from
``metrics.momentum_from``) and ``angular_momentum_drift``. Chosen elements add ``noise_N_*``, ``noise_Q_*``,
``noise_M_*`` (:func:`reissner.analysis.signals.high_frequency_rms`); chosen nodes at chosen times add
``ux_*_at_T`` / ``uy_*_at_T`` (m, displacement from the initial position).
"""

from __future__ import annotations

import logging
import math
import os
import re
import socket
import time
from typing import Any

import numpy as np

__all__ = ["run_case", "case_metrics", "resolve_node", "resolve_element", "ref_label", "CORE_METRICS"]

log = logging.getLogger(__name__)

#: Metrics every case has, in table order.
CORE_METRICS = (
    "wall_time",
    "steps",
    "n_steps",
    "newton_mean",
    "newton_max",
    "energy_drift",
    "energy_drift_max",
    "energy_drift_rel",
    "dissipation",
    "balance_residual_max",
    "momentum_drift",
    "angular_momentum_drift",
)

_MEMBER_PART = re.compile(r"^(?P<member>[A-Za-z_][A-Za-z0-9_\-]*)\.(?P<part>start|end|node\[(?P<k>-?\d+)\])$")
_MEMBER_ELEMENT = re.compile(r"^(?P<member>[A-Za-z_][A-Za-z0-9_\-]*)\.element\[(?P<k>-?\d+)\]$")


def ref_label(ref: str | int) -> str:
    """A column-name-safe label of a node or element reference: ``"beam.element[0]"`` → ``beam_element_0``."""
    return re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9]", "_", str(ref))).strip("_") or "x"


def resolve_node(model, ref: str | int) -> int:
    """Global node index of ``MEMBER.start``, ``MEMBER.end``, ``MEMBER.node[K]`` or an index."""
    if isinstance(ref, int):
        if not 0 <= ref < model.n_nodes:
            raise ValueError(f"node index must be in 0..{model.n_nodes - 1}, got {ref}")
        return ref
    m = _MEMBER_PART.match(ref)
    if not m:
        raise ValueError(
            f"unknown node reference {ref!r}: write MEMBER.start, MEMBER.end, MEMBER.node[K] or an index"
        )
    member = model.member(m["member"])
    if m["part"] == "start":
        return member.start
    if m["part"] == "end":
        return member.end
    k = int(m["k"])
    if not -len(member.nodes) <= k < len(member.nodes):
        raise ValueError(
            f"node index {k} in {ref!r} is out of range: the member has {len(member.nodes)} nodes"
        )
    return member.nodes[k]


def resolve_element(model, ref: str | int) -> int:
    """Global element index of ``MEMBER.element[K]`` or an index."""
    if isinstance(ref, int):
        if not 0 <= ref < model.n_elements:
            raise ValueError(f"element index must be in 0..{model.n_elements - 1}, got {ref}")
        return ref
    m = _MEMBER_ELEMENT.match(ref)
    if not m:
        raise ValueError(f"unknown element reference {ref!r}: write MEMBER.element[K] or an index")
    member = model.member(m["member"])
    k = int(m["k"])
    if not -len(member.elements) <= k < len(member.elements):
        raise ValueError(
            f"element index {k} in {ref!r} is out of range: the member has {len(member.elements)} elements"
        )
    return member.elements[k]


def _uniform_tail(time_: np.ndarray) -> int:
    """Number of leading samples with the common spacing (the last step may be shortened to land on t_end)."""
    n = time_.size
    if n >= 3:
        h = np.diff(time_)
        if abs(h[-1] - h[0]) > 1e-6 * abs(h[0]):
            return n - 1
    return n


def case_metrics(result, model, metrics: dict) -> tuple[dict[str, float], dict[str, dict]]:
    """Metrics of one :class:`reissner.Result` (complete or partial) and the displacement histories of the
    chosen nodes (t, ux, uy). ``metrics`` is the sweep's ``[metrics]`` table as a dict."""
    from reissner.analysis.signals import high_frequency_rms

    info = result.info
    out: dict[str, float] = {
        "steps": float(info.get("steps_done", max(result.n_saved - 1, 0))),
        "n_steps": float(info.get("n_steps", math.nan)),
        "newton_mean": float(info.get("newton_iterations_mean", math.nan)),
        "newton_max": float(info.get("newton_iterations_max", math.nan)),
    }
    histories: dict[str, dict] = {}
    if result.n_saved == 0:
        return out, histories
    t = result.time
    s = result.series
    E, W, Wr = s("energy_total"), s("work_external"), s("work_reactions")
    drift = E - E[0] - W - Wr
    scale = result.energy_scale
    out["energy_drift"] = float(drift[-1])
    out["energy_drift_max"] = float(np.max(np.abs(drift)))
    out["energy_drift_rel"] = out["energy_drift_max"] / scale
    out["dissipation"] = float(s("dissipation")[-1])
    out["balance_residual_max"] = float(np.max(np.abs(s("energy_balance_residual"))))
    k0 = int(np.searchsorted(t, float(metrics.get("momentum_from", 0.0)) - 1e-12))
    if k0 < t.size:
        P = np.column_stack([s("momentum_x"), s("momentum_y")])[k0:]
        h = s("angular_momentum")[k0:]
        out["momentum_drift"] = float(np.max(np.linalg.norm(P - P[0], axis=1)))
        out["angular_momentum_drift"] = float(np.max(np.abs(h - h[0])))
    else:
        out["momentum_drift"] = out["angular_momentum_drift"] = math.nan
    n_uniform = _uniform_tail(t)
    res = result.resultants
    for ref in metrics.get("elements", []):
        e = resolve_element(model, ref)
        lab = ref_label(ref)
        for c, name in enumerate("NQM"):
            if n_uniform < 16:  # a run that stopped early: too short to filter
                out[f"noise_{name}_{lab}"] = math.nan
                continue
            try:
                value = high_frequency_rms(t[:n_uniform], res[:n_uniform, e, c], metrics.get("noise_cutoff"))
            except ValueError as exc:  # too few samples, or a cut-off above Nyquist
                log.warning("noise of %s of %s not measured: %s", name, ref, exc)
                value = math.nan
            out[f"noise_{name}_{lab}"] = value
    q = result.q
    for ref in metrics.get("nodes", []):
        n = resolve_node(model, ref)
        lab = ref_label(ref)
        ux, uy = q[:, n, 0] - q[0, n, 0], q[:, n, 1] - q[0, n, 1]
        for when in metrics.get("times", []):
            inside = t[0] - 1e-12 <= when <= t[-1] + 1e-12
            out[f"ux_{lab}_at_{when:g}"] = float(np.interp(when, t, ux)) if inside else math.nan
            out[f"uy_{lab}_at_{when:g}"] = float(np.interp(when, t, uy)) if inside else math.nan
        histories[lab] = {"t": t.tolist(), "ux": ux.tolist(), "uy": uy.tolist()}
    return out, histories


def run_case(task: dict[str, Any]) -> dict[str, Any]:
    """Run one case (what each dask task does); never raises.

    ``task``: ``id``, ``label``, ``role``, ``parameters``, ``base`` (:meth:`BaseSpec.payload`), ``metrics``
    (the ``[metrics]`` table), ``histories`` (keep the chosen nodes' displacement histories),
    ``keep_results`` (return the full results as netCDF bytes under ``"netcdf"``). Returns the case's record:
    ``status`` "completed", "failed" (the run stopped: partial metrics) or "error" (the case could not be
    built or run: ``message`` says why), ``metrics``, ``histories`` and where and when it ran.
    """
    from reissner.analysis.simulate import SimulationError, simulate
    from reissner.io.errors import ModelFileError
    from reissner.sweeps._spec import RECORD_VERSION, build_case

    record: dict[str, Any] = {
        "record_version": RECORD_VERSION,
        "id": task["id"],
        "label": task["label"],
        "role": task.get("role", "case"),
        "parameters": task["parameters"],
        "status": "error",
        "message": "",
        "metrics": {},
        "histories": {},
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    wall0 = time.perf_counter()
    try:
        model, analysis = build_case(task["base"], task["parameters"])
        if analysis.kind != "dynamic":
            raise ValueError('sweeps run dynamic analyses: analysis.kind must be "dynamic"')
        try:
            result = simulate(
                model,
                analysis.make_integrator(),
                dt=analysis.dt,
                t_end=analysis.t_end,
                save_every=analysis.save_every,
                newton=analysis.newton_options(),
                step_control=analysis.step_control(),
            )
        except SimulationError as exc:
            result = exc.result
        metrics, histories = case_metrics(result, model, task["metrics"])
        record["status"] = "completed" if result.status == "completed" else "failed"
        record["message"] = result.message
        record["metrics"] = metrics
        if task.get("histories"):
            record["histories"] = histories
        if task.get("keep_results"):
            from reissner.io.dataset import result_to_dataset

            attrs = {"sweep_case": task["id"], "sweep_parameters": _json(task["parameters"])}
            record["netcdf"] = bytes(result_to_dataset(result, attrs=attrs, model=model).to_netcdf())
    except (ModelFileError, ValueError, TypeError, ArithmeticError, np.linalg.LinAlgError) as exc:
        record["message"] = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # noqa: BLE001 - a sweep goes on: any failure of one case is its record
        log.exception("case %s raised", task["id"])
        record["message"] = f"{type(exc).__name__}: {exc}"
    record["metrics"]["wall_time"] = time.perf_counter() - wall0
    return record


def _json(value) -> str:
    import json

    return json.dumps(value, sort_keys=True)
