"""Every registered sweep kind with every coupling and parent, through ``granex sweep``.

The kinds come from :data:`granex.sweep.POINT_KINDS`, the couplings and parents from the
model's registries (the cases of ``tests/cli/test_every_choice.py``), so a copy of a
parameter list that forgets one (the batch evaluator of kind "model" once dropped ``f_s``,
failing every point with the rate coupling) fails here. The sweeps run on the shared test
cluster (``--scheduler``), each point through its kind's batch evaluator where it has one.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from granex.sweep import POINT_KINDS, open_results, sweep_command

from ..cli.test_every_choice import COUPLING_FLAGS, material_cases, shapes

#: a valid value of each parameter a kind requires
REQUIRED_VALUES = {"a_s": "6e-7", "f_s": "113.0", "duration": "1.0"}
#: the values of COUPLING_FLAGS in a sweep file (SI)
COUPLING_PARAMETERS = {"rate": {"rate": "2000.0"}}
#: kinds without the extreme-event material (their own tests drive them: tests/dem)
NO_MATERIAL = {"dem"}


def material_kinds() -> list[str]:
    return sorted(k for k, kind in POINT_KINDS.items()
                  if kind.parameters is None or "coupling" in kind.parameters)


def test_every_kind_is_driven_here_or_has_no_material():
    assert set(COUPLING_PARAMETERS) == set(COUPLING_FLAGS)
    assert set(material_kinds()) | NO_MATERIAL == set(POINT_KINDS)


@pytest.mark.parametrize("kind", material_kinds())
@pytest.mark.parametrize(("coupling", "parent"), material_cases())
def test_sweep_kind_takes_every_coupling_and_parent(client, tmp_path, kind, coupling, parent):
    """Two replicates of one point: a batch of two, evaluated in one vectorised call."""
    required = POINT_KINDS[kind].required
    fixed = {"parent": f'"{parent}"', **COUPLING_PARAMETERS.get(coupling, {}),
             **shapes(parent), **{k: v for k, v in REQUIRED_VALUES.items() if k in required}}
    spec = tmp_path / "s.toml"
    spec.write_text(f'kind = "{kind}"\nroot_seed = 1\nreplicates = 2\n'
                    f'output = "{tmp_path / "store"}"\n[fixed]\n'
                    + "".join(f"{k} = {v}\n" for k, v in fixed.items())
                    + f'[axes]\ncoupling = ["{coupling}"]\n')
    res = CliRunner().invoke(sweep_command, [str(spec), "--scheduler",
                                             client.scheduler.address, "--no-progress"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "2 done, 0 failed" in res.output, res.output
    ds = open_results(tmp_path / "store")
    floats = [v for v in ds.data_vars if ds[v].dtype.kind == "f"]
    # +inf is honest (an elastic point, an unbounded error), NaN would be a bug
    assert floats and not any(np.isnan(ds[v].values).any() for v in floats), ds
