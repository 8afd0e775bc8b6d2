"""Run a sweep on dask.distributed: one task per case, a record per case on disk, skip what is done.

Layout of the output folder::

    OUT/sweep.toml            copy of the sweep file
    OUT/cases/<id>.json       one record per case (parameters, status, message, metrics, histories)
    OUT/cases/<id>.nc         the case's full results (with keep_results = true)
    OUT/sweep.parquet, OUT/sweep.csv, OUT/sweep.nc, OUT/*.png   (see reissner.sweeps._outputs)

Records are written by this process (the client) as results arrive, so workers need no access to OUT; a
record is written to a temporary name and renamed, so an interrupted sweep leaves only whole records. A case
whose record says "completed" or "failed" (a deterministic outcome of the run) is not run again; "error"
(the case could not run, e.g. a worker died) is retried.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reissner.sweeps._metrics import run_case
from reissner.sweeps._spec import Case, Sweep

__all__ = ["run_sweep", "SweepRun", "read_record", "DONE_STATUSES"]

log = logging.getLogger(__name__)

#: Statuses of a record that a re-run keeps.
DONE_STATUSES = ("completed", "failed")


@dataclass
class SweepRun:
    """What :func:`run_sweep` returns: the table of the cases and what was written.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per case: its id, label, role and series, the varied parameters, status, message,
        wall time (s), step counts and the metrics.
    paths : list of pathlib.Path
        The table files and figures written (empty with ``write=False``).
    records : dict of str to dict
        The record of each case (what ``OUT/cases/<id>.json`` holds), by case id.
    run : int
        Cases run by this call.
    skipped : int
        Cases found done in ``out`` and not run again.
    wall_time : float
        Wall time of the whole sweep (s).
    n_workers : int
        Dask workers used; 0: the cases ran in this process.
    counts : dict of str to int, optional
        Cases by status: "completed", "failed", "error".
    """

    table: Any
    paths: list[Path]
    records: dict[str, dict]
    run: int
    skipped: int
    wall_time: float
    n_workers: int
    counts: dict[str, int] = field(default_factory=dict)


def read_record(path: Path) -> dict | None:
    """The record at ``path``, or None if it is missing or unreadable."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _write_record(folder: Path, record: dict) -> None:
    data = record.pop("netcdf", None)
    if data is not None:
        tmp = folder / f".{record['id']}.nc.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, folder / f"{record['id']}.nc")
    tmp = folder / f".{record['id']}.json.tmp"
    tmp.write_text(json.dumps(record, indent=1, default=float))
    os.replace(tmp, folder / f"{record['id']}.json")


def _task(sweep: Sweep, case: Case) -> dict:
    return {
        "id": case.id,
        "label": case.label,
        "role": case.role,
        "parameters": case.parameters,
        "base": sweep.base.payload(),
        "metrics": sweep.metrics.model_dump(mode="json"),
        "histories": sweep.reference is not None,
        "keep_results": sweep.keep_results,
    }


def _done(folder: Path, case: Case, keep_results: bool) -> dict | None:
    rec = read_record(folder / f"{case.id}.json")
    if rec is None or rec.get("status") not in DONE_STATUSES:
        return None
    if keep_results and not (folder / f"{case.id}.nc").exists():
        return None
    return rec


def _lost(case: Case, exc: BaseException) -> dict:
    return {
        "id": case.id,
        "label": case.label,
        "role": case.role,
        "parameters": case.parameters,
        "status": "error",
        "message": f"the task did not return: {type(exc).__name__}: {exc}",
        "metrics": {},
        "histories": {},
    }


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    n_workers: int | None = None,
    serial: bool = False,
    progress: Callable[[int, int, dict], None] | None = None,
    write: bool = True,
    on_cluster: Callable[[str, str | None], None] | None = None,
) -> SweepRun:
    """Run the cases of ``sweep`` not yet done in ``out`` and write the table, netCDF and figures.

    Each case is a dask task (or, with ``serial=True``, a call in this process); its record is written to
    ``out/cases/<id>.json`` as it finishes, and a case whose record is already there is skipped. A case
    that fails is recorded with its status and message, and the sweep goes on.

    Parameters
    ----------
    sweep : Sweep
        The sweep (:func:`load_sweep`, :func:`parse_sweep`).
    out : str or pathlib.Path
        Output folder; created if missing.
    client : dask.distributed.Client, optional
        Run the cases on this client.
    scheduler : str, optional
        Without ``client``: the address of a running scheduler, e.g. ``"tcp://host:8786"``.
    n_workers : int, optional
        Without ``client`` and ``scheduler``: a new ``LocalCluster`` of this many single-threaded worker
        processes (default: one per core), closed at the end.
    serial : bool, default False
        Run the cases one after another in this process, without dask.
    progress : callable, optional
        ``progress(done, total, record)`` is called as each case finishes (skipped cases first).
    write : bool, default True
        Write the table files and figures; False skips them (the records are always written).
    on_cluster : callable, optional
        ``on_cluster(scheduler_address, dashboard_url)`` is called once the cluster is up (the URL is
        None without bokeh).

    Returns
    -------
    SweepRun
        The table (one row per case), the paths written, the records, the counts and the wall time (s).

    Raises
    ------
    ImportError
        If the cases are to run on dask and dask.distributed is not installed (the ``sweep`` extra).

    Examples
    --------
    Two values of the energy-decaying scheme's α on a small flying beam, in this process:

    >>> import pathlib, tempfile
    >>> from reissner.sweeps import parse_sweep, run_sweep
    >>> sweep = parse_sweep('''
    ... [base]
    ... library = "flying_beam"
    ... arguments = { n_elements = 4 }
    ... analysis = { integrator = "energy-decaying", dt = 0.1, t_end = 0.5 }
    ... [grid]
    ... "analysis.alpha" = [0.0, 0.2]
    ... ''')
    >>> run = run_sweep(sweep, pathlib.Path(tempfile.mkdtemp()), serial=True, write=False)
    >>> run.run, run.skipped, run.n_workers
    (2, 0, 0)
    >>> run.table[["analysis.alpha", "status"]].to_dict("list")
    {'analysis.alpha': [0.0, 0.2], 'status': ['completed', 'completed']}
    """
    from reissner.sweeps._outputs import build_table, write_outputs

    out = Path(out)
    folder = out / "cases"
    folder.mkdir(parents=True, exist_ok=True)
    src = Path(sweep.source)
    if src.is_file() and src.resolve() != (out / "sweep.toml").resolve():
        shutil.copyfile(src, out / "sweep.toml")
    wall0 = time.perf_counter()
    cases = sweep.all_cases
    records: dict[str, dict] = {}
    todo: list[Case] = []
    for case in cases:
        rec = _done(folder, case, sweep.keep_results)
        if rec is None:
            todo.append(case)
        else:
            records[case.id] = rec
    total, skipped = len(cases), len(records)
    log.info("sweep %r: %d cases, %d done before, %d to run", sweep.name, total, skipped, len(todo))
    done = 0
    for rec in list(records.values()):
        done += 1
        if progress is not None:
            progress(done, total, rec)

    def finish(rec: dict) -> None:
        nonlocal done
        _write_record(folder, rec)
        records[rec["id"]] = rec
        done += 1
        if rec["status"] != "completed":
            log.warning("case %s (%s) %s: %s", rec["id"], rec["label"], rec["status"], rec["message"])
        if progress is not None:
            progress(done, total, rec)

    workers = 0
    if todo and serial:
        for case in todo:
            finish(run_case(_task(sweep, case)))
    elif todo:
        workers = _run_dask(sweep, todo, finish, client, scheduler, n_workers, on_cluster)
    wall = time.perf_counter() - wall0
    table = build_table(sweep, records)
    paths = write_outputs(table, sweep, out) if write else []
    counts = {s: int((table["status"] == s).sum()) for s in ("completed", "failed", "error")}
    log.info("sweep %r done in %.1f s: %s", sweep.name, wall, counts)
    return SweepRun(table, paths, records, len(todo), skipped, wall, workers, counts)


def _dashboard(client) -> str | None:
    """The dashboard's URL, or None without bokeh (dask serves no dashboard then)."""
    import importlib.util

    return client.dashboard_link if importlib.util.find_spec("bokeh") is not None else None


def _run_dask(sweep: Sweep, todo: list[Case], finish, client, scheduler, n_workers, on_cluster=None) -> int:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # the optional dependency
        raise ImportError(
            "sweeps run on dask.distributed: pip install 'reissner[sweep]' (or dask[distributed] pyarrow)"
        ) from exc
    own_cluster = own_client = None
    if client is None:
        if scheduler:
            client = own_client = Client(scheduler)
        else:
            own_cluster = LocalCluster(
                n_workers=n_workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                # a free port: the scheduler's HTTP server (and the dashboard, with bokeh) never clashes
                dashboard_address=":0",
            )
            client = own_client = Client(own_cluster)
    try:
        workers = len(client.scheduler_info().get("workers", {}))
        if on_cluster is not None:
            on_cluster(client.scheduler.address, _dashboard(client))
        log.info("running %d cases on %s (%d workers)", len(todo), client.scheduler.address, workers)
        futures = {}
        for case in todo:
            f = client.submit(run_case, _task(sweep, case), key=f"reissner-case-{case.id}", pure=False)
            futures[f.key] = (f, case)
        try:
            for f in as_completed([f for f, _ in futures.values()]):
                case = futures[f.key][1]
                try:
                    rec = f.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker, a cancelled task: record it
                    rec = _lost(case, exc)
                finish(rec)
        except BaseException:
            client.cancel([f for f, _ in futures.values()])
            raise
        return workers
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
