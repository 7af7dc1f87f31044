"""One local Dask cluster (2 single-threaded worker processes) shared by the sweep tests."""

from __future__ import annotations

import logging

import pytest
from click.testing import CliRunner

distributed = pytest.importorskip("distributed")

SPEC = """\
kind = "{kind}"
root_seed = 1
output = "store"
[fixed]
f_s = 113.0
[axes]
a_s = {{ start = 1e-8, stop = 2e-6, num = {num}, log = true }}
parent = ["gaussian", "laplace"]
"""


@pytest.fixture(scope="session")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address="127.0.0.1:0", memory_limit="1GiB", silence_logs=logging.ERROR)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


@pytest.fixture(scope="session")
def sweep_spec():
    """``sweep_spec(num, kind="model")``: a sweep file's text, ``num`` amplitudes (log-spaced
    1e-8 .. 2e-6 m) x 2 parents at f_s = 113 Hz, its store ``store`` beside it."""
    return lambda num, kind="model": SPEC.format(kind=kind, num=num)


@pytest.fixture(scope="session")
def invoke_sweep():
    """``invoke_sweep(*args)``: ``granex sweep ARGS`` through click's CliRunner."""
    from granex.sweep import sweep_command

    def invoke(*args):
        return CliRunner().invoke(sweep_command, [str(a) for a in args], catch_exceptions=False)

    return invoke


@pytest.fixture
def model_batch_calls(monkeypatch):
    """The number of points of each call the sweep's batch evaluator makes of the model
    kind's vectorised function (``granex.sweep.kinds.model_batch``), in order."""
    from granex.sweep import _batch, kinds

    calls = []
    real = kinds.model_batch

    def counting(columns, seeds):
        calls.append(len(seeds))
        return real(columns, seeds)

    monkeypatch.setitem(_batch.__dict__, "_resolve", lambda ref: (kinds.model_point, counting))
    return calls
