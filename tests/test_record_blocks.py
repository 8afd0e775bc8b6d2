"""The compiled loop's records handed to the sinks a chunk at a time (RecordBlock), the chunk-wise polling of
the callbacks, and the results file's records written as one block per sync."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import reissner
from reissner.analysis.result import SCALAR_VARIABLES
from reissner.io.dataset import open_results
from reissner.io.netcdf import NetCDFWriter, file_state

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def example(name: str) -> reissner.Model:
    from reissner.io.modelfile import load_model

    return load_model(EXAMPLES / f"{name}.toml").model


def flying_beam() -> reissner.Model:
    return example("flying_spaghetti")


class PerRecord:
    """A sink with ``write`` only: it receives the block's records one by one."""

    def __init__(self):
        self.records = []

    def open(self, info):
        self.info = info

    def write(self, record):
        self.records.append(record)

    def close(self, status, message=""):
        self.status = status


def _same(a, b) -> None:
    assert a.step == b.step and a.time == b.time
    for name in ("q", "v", "resultants", "reactions", "support_forces", "hinge_forces"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.scalars == b.scalars


@pytest.mark.parametrize("name", ["flying_spaghetti", "seed_four_bar"])  # the second: hinges, supports
def test_block_records_equal_the_step_by_step_records(name):
    model = example(name)
    kw = dict(dt=0.05, t_end=3.0, save_every=3)
    blocks, steps = PerRecord(), PerRecord()
    reissner.simulate(model, "energy-conserving", sinks=[blocks], **kw)
    reissner.simulate(model, "energy-conserving", sinks=[steps], batched=False, **kw)
    assert len(blocks.records) == len(steps.records) == 60 // 3 + 1
    for a, b in zip(blocks.records, steps.records, strict=True):
        _same(a, b)


def test_the_results_file_holds_the_records_bitwise(tmp_path):
    model = flying_beam()
    writer = NetCDFWriter(tmp_path / "results.nc", model=model, sync_every=7)
    result = reissner.simulate(model, "energy-conserving", dt=0.1, t_end=5.0, sinks=[writer])
    state = file_state(writer.path)
    assert state.n_valid == state.n_stored == result.n_saved == 51 and state.status == "completed"
    with open_results(tmp_path) as ds:
        np.testing.assert_array_equal(ds["time"].values, result.time)
        np.testing.assert_array_equal(ds["step"].values, result.step)
        np.testing.assert_array_equal(ds["x"].values, result.q[:, :, 0])
        np.testing.assert_array_equal(ds["omega"].values, result.v[:, :, 2])
        np.testing.assert_array_equal(ds["M"].values, result.resultants[:, :, 2])
        for name in SCALAR_VARIABLES:
            np.testing.assert_array_equal(ds[name].values, result.series(name), err_msg=name)


def test_poll_chunk_calls_back_once_per_chunk_and_stops_at_its_end():
    model = flying_beam()
    calls = []
    result = reissner.simulate(
        model, "energy-conserving", dt=0.1, t_end=200.0, poll="chunk", progress=lambda *a: calls.append(a)
    )
    assert result.status == "completed"
    assert 2 <= len(calls) < 200 and calls[-1][0] == 2000  # not every step; the last one seen
    assert [c[0] for c in calls] == sorted(c[0] for c in calls)
    polls = []
    stopped = reissner.simulate(
        model,
        "energy-conserving",
        dt=0.1,
        t_end=200.0,
        poll="chunk",
        should_stop=lambda: polls.append(1) or True,
    )
    assert stopped.status == "interrupted" and len(polls) == 1
    assert stopped.step[-1] == calls[0][0]  # stopped at the end of the first chunk, its records kept
    with pytest.raises(ValueError, match="poll must be"):
        reissner.simulate(model, "energy-conserving", dt=0.1, t_end=1.0, poll="record")
