"""What the client makes of a finished batch task (no cluster needed)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from granex.sweep._batch import BatchReport
from granex.sweep._loop import _outcome


def _report(**kw):
    base = dict(index=3, points=4, done=1, failed=0, kept=3, kept_failed=1, reused=0,
                failures=[], n_failures=0, seconds=0.1)
    return BatchReport(**{**base, **kw})


@pytest.mark.parametrize("retry_failed", [False, True])
def test_points_kept_by_a_rerun_attempt_count_as_computed_in_a_plain_run(retry_failed):
    plan = SimpleNamespace(retry_failed=retry_failed)
    future = SimpleNamespace(status="finished")
    out = _outcome(future, _report(), plan, 3, 4, killed_worker=RuntimeError)
    assert out.status == "stored" and out.index == 3 and out.points == 4
    r = out.report
    if retry_failed:  # kept points were stored by an earlier run: skipped, as reported
        assert (r.done, r.failed, r.kept, r.kept_failed) == (1, 0, 3, 1)
    else:  # the batch held nothing when the run began: an earlier attempt of it stored them
        assert (r.done, r.failed, r.kept, r.kept_failed) == (3, 1, 0, 0)
    assert r.done + r.failed + r.kept == 4
