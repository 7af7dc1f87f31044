"""Every registered coupling and parent through every command that takes it (model, simulate).

The choices come from the registries (:data:`granex.model.COUPLINGS`,
:data:`granex.evt.PARENTS`), not from a list here, so a new coupling or parent is driven
through the commands as soon as it is registered: a copy of a word list that forgets it (a
``--coupling`` choice, an evaluator that drops ``f_s``) fails here. The sweep kinds are driven
in ``tests/sweep/test_every_choice.py``.
"""

from __future__ import annotations

import dataclasses
import itertools
import json

import pytest

from granex import cli, evt, model

#: what a coupling needs besides its name (an assumption of this test: a new coupling that
#: needs another parameter fails below until it is added here)
COUPLING_FLAGS = {"rate": ["--rate", "2kHz"]}
#: a valid value of each parent shape (the shape names come from the parent's fields)
SHAPE_VALUES = {"beta": "0.9", "nu": "5"}


def material_cases() -> list[tuple[str, str]]:
    """(coupling, parent) pairs covering every coupling and every parent at least once."""
    couplings, parents = list(model.COUPLINGS), list(evt.PARENTS)
    size = max(len(couplings), len(parents))
    return list(itertools.islice(zip(itertools.cycle(couplings), itertools.cycle(parents)),
                                 size))


def shapes(parent: str) -> dict[str, str]:
    """A valid value of each shape the parent takes (its dataclass fields)."""
    return {f.name: SHAPE_VALUES[f.name] for f in dataclasses.fields(evt.PARENTS[parent])
            if f.init}


def material_flags(coupling: str, parent: str) -> list[str]:
    flags = ["--coupling", coupling, *COUPLING_FLAGS.get(coupling, []), "--parent", parent]
    for name, value in shapes(parent).items():
        flags += [f"--{name}", value]
    return flags


def test_the_cases_cover_every_registered_coupling_and_parent():
    cases = material_cases()
    assert {c for c, _ in cases} == set(model.COUPLINGS)
    assert {p for _, p in cases} == set(evt.PARENTS)


@pytest.mark.parametrize(("coupling", "parent"), material_cases())
def test_model_command_takes_every_coupling_and_parent(run_cli, tmp_path, coupling, parent):
    out = tmp_path / "m"
    res = run_cli("model", *material_flags(coupling, parent), "-f", "113Hz", "--points", "5",
                  "--out", str(out))
    assert res.exit_code == 0, res.output
    record = json.loads((out / "model.json").read_text())
    material = record["material"]
    assert (material["coupling"], material["parent"]) == (coupling, parent)
    for name, value in shapes(parent).items():
        assert material[f"parent_{name}"] == pytest.approx(float(value))


@pytest.mark.parametrize(("coupling", "parent"), material_cases())
def test_simulate_command_takes_every_coupling_and_parent(run_cli, tmp_path, coupling, parent):
    xr = pytest.importorskip("xarray")
    path = tmp_path / "s.nc"
    res = run_cli("simulate", "-a", "0.6um", "-f", "113Hz", "-d", "1s", "--seed", "1",
                  *material_flags(coupling, parent), "-o", str(path))
    assert res.exit_code == 0, res.output
    ds = xr.load_dataset(path)
    assert ds.sizes["time"] == 113
    assert (ds.attrs["model_coupling"], ds.attrs["model_parent"]) == (coupling, parent)


def test_every_command_of_the_table_loads_with_its_own_one_line_help():
    # granex --help shows the table's one-line helps without importing the commands: each is
    # the first line of the command's own help
    for name, (path, short) in cli.group.COMMANDS.items():
        command = cli.main.get_command(None, name)
        assert command.name == name, path
        if name == "sweep" and "not installed" in (command.help or ""):
            continue  # no Dask here: the command says what to install instead
        assert command.help.splitlines()[0].strip() == short, name


def test_model_command_prints_its_json_warnings_on_stderr(run_cli, tmp_path):
    # the asymptotic methods leave their validity near the elastic threshold: model.json
    # lists the warnings, stderr says the same, once each
    out = tmp_path / "m"
    res = run_cli("model", "--coupling", "walk", "-f", "113Hz", "--points", "5", "--out", str(out))
    assert res.exit_code == 0, res.output
    warnings = json.loads((out / "model.json").read_text())["warnings"]
    assert warnings and any("outside its validity" in w for w in warnings)
    assert res.stderr.splitlines() == [f"granex: warning: {w}" for w in warnings]
    assert "warning" not in res.stdout.lower()


def test_model_command_prints_each_number_with_its_unit(run_cli, tmp_path):
    # the paper form tau = A exp[B / (Upsilon - Upsilon0)]: A in s, B and Upsilon0 in m^1/2
    res = run_cli("model", "-f", "113Hz", "--points", "5", "--out", str(tmp_path / "m"))
    assert res.exit_code == 0, res.output
    line = res.stdout.splitlines()[0]
    assert " s, B = " in line and " m^1/2, Upsilon0 = " in line, line


def test_a_warning_the_json_lacks_is_printed_once_with_those_it_lists(capsys):
    # one channel: the command prints its JSON's warnings, and a granex warning the workflow
    # emitted that the list lacks (it would otherwise be lost), each once
    import warnings

    from granex.cli.group import echo_warnings
    from granex.errors import DegenerateFitWarning, PoorFitWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.warn("the listed one", PoorFitWarning, stacklevel=1)
        warnings.warn("only   emitted", DegenerateFitWarning, stacklevel=1)
    echo_warnings([{"code": "PoorFitWarning", "message": "the listed one"}], caught)
    assert capsys.readouterr().err.splitlines() == ["granex: warning: the listed one",
                                                    "granex: warning: only emitted"]
