"""A sweep never reads, writes or deletes what granex did not make, nor deletes results unasked.

Through the ``granex sweep`` command on the session's cluster: a doctored manifest.
"""

from __future__ import annotations

import json
import shutil

import pytest
from click.testing import CliRunner

from granex.sweep import open_results, sweep_command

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


def invoke(*args):
    return CliRunner().invoke(sweep_command, [str(a) for a in args], catch_exceptions=False)


def tree(path):
    """Every file under ``path`` but the lock: relative path -> bytes."""
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*"))
            if p.is_file() and p.name != ".lock"}


@pytest.fixture
def made(client, tmp_path):
    """A complete store of 11 amplitudes x 2 parents, and its spec file (written for 6)."""
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC.format(kind="model", num=11))
    result = invoke(spec, "--scheduler", client.scheduler.address, "--no-progress")
    assert result.exit_code == 0, result.output
    spec.write_text(SPEC.format(kind="model", num=6))  # 6 of the 11 amplitudes
    return spec, tmp_path / "store", client.scheduler.address


def test_group_names_in_a_doctored_manifest_are_refused_before_anything(made, tmp_path):
    spec, store, address = made
    manifest = json.loads((store / "sweep.json").read_text())
    group = store / manifest["group"]["name"]
    victim = tmp_path / "victim"  # a user's copy of a results group, outside the store
    shutil.copytree(group, victim)
    (victim / "mine.txt").write_text("mine")
    before = tree(victim)
    spec.write_text(SPEC.format(kind="model", num=21))  # a grown grid: a new group
    old = dict(manifest["group"], name=manifest["group"]["name"])
    entry = {"name": "", "sweep": manifest["sweep"], "granex_version":
             manifest["granex_version"], "schema": old["schema"], "batch_size": 1}
    doctored = [
        ({**manifest, "group": {**old, "name": "../victim"}}, "'group.name'"),
        ({**manifest, "group": {**old, "name": str(victim)}}, "'group.name'"),
        ({**manifest, "previous": [{**entry, "name": str(victim)}]}, "'previous[0].name'"),
        ({**manifest, "previous": [{**entry, "name": "grid-0123456789abcdef.zarr/../.."}]},
         "'previous[0].name'"),
        ({**manifest, "previous": [5]}, "'previous[0]'"),
        ({**manifest, "previous": [{"name": "grid-0123456789abcdef.zarr"}]},
         "'previous[0].sweep'"),
        ({**manifest, "previous": [{**entry, "name": manifest["group"]["name"]}]},
         "'previous'"),
        ({**manifest, "group": {**old, "schema": [["../../x", "<f8", []]]}}, "'group.schema'"),
        ({**manifest, "sweep": {**manifest["sweep"], "axes": {"../a_s": [1.0]}}},
         "'sweep.axes'"),
    ]
    for text, key in doctored:
        (store / "sweep.json").write_text(json.dumps(text))
        stored = tree(store)
        result = invoke(spec, "--scheduler", address, "--no-progress")
        assert result.exit_code == 2, (key, result.output)
        assert result.stderr.count("\n") == 1 and key in result.stderr, result.stderr
        assert "Traceback" not in result.output
        assert tree(victim) == before and tree(store) == stored, key
        with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
            open_results(store)
