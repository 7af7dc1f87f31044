"""Issue 17 "done when": Hypothesis drives the command line's numeric options with extreme
values (0, negatives, 1e-300, 1e300, inf, nan, huge integers, garbage strings, with and without
units) and asserts exit 0 or exit 2 with exactly one ``granex: error:`` line, never a traceback.

One option changes per example, the others keep a small valid run, so that an accepted value
costs at most a short simulation or analysis; the examples are derandomized (the same ones in
every run) and bounded per family to keep the module under a minute.
"""

from __future__ import annotations

import collections
import itertools
from importlib.resources import files

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from granex import cli

TAU = str(files("granex") / "data" / "example_tau.csv")

#: numbers a user (or a script) might pass by mistake
NUMBERS = ["0", "-0", "-1", "-1e300", "1e-300", "-1e-300", "1e300", "1e308", "1e400", "1e-400",
           "inf", "-inf", "nan", "NaN", str(10**30), str(-10**30), str(2**64), "5e-324"]
#: strings that are not numbers
GARBAGE = ["", " ", "abc", "1e", "--", "0x10", "1,2", "1..2", "nanHz", "1 2", "∞", "１"]


def _values(units: list[str]) -> st.SearchStrategy[str]:
    numbers = st.tuples(st.sampled_from(NUMBERS), st.sampled_from(units)).map("".join)
    return st.one_of(numbers, st.sampled_from(GARBAGE))


_counter = itertools.count()
#: (family, exit status) -> examples: printed with ``pytest -s`` (the counts in the issue note)
OUTCOMES: collections.Counter = collections.Counter()


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    d = tmp_path_factory.mktemp("extremes")
    rng = np.random.default_rng(1)
    np.save(d / "theta.npy", np.cumsum(rng.normal(0.0, 1e-4, 4000)))  # a random walk [rad]
    yield d
    print("\nCLI extremes, examples by (command, exit status):", dict(sorted(OUTCOMES.items())))


def _check(args: list[str]) -> None:
    res = CliRunner().invoke(cli.main, args)
    OUTCOMES[args[0], res.exit_code] += 1
    assert "Traceback" not in res.output, (args, res.output)
    assert res.exit_code in (0, 2), (args, res.exit_code, res.output, res.exception)
    lines = res.stderr.strip().splitlines()
    if res.exit_code == 2:
        assert len(lines) == 1, (args, res.stderr)
        assert lines[0].startswith("granex: error: "), (args, res.stderr)
    else:
        assert all(not line.startswith("granex: error") for line in lines), (args, res.stderr)


SETTINGS = dict(deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

SIMULATE = {"-a": ["", "um", "m", "nm"], "-f": ["", "Hz", "kHz"], "-d": ["", "s", "min", "d"],
            "--sample-rate": ["", "Hz"], "--seed": [""], "--jump": ["", "mrad"],
            "--sensor-noise": ["", "rad"]}


@settings(max_examples=100, **SETTINGS)
@given(data=st.data())
def test_simulate_numeric_options(scratch, data):
    option = data.draw(st.sampled_from(sorted(SIMULATE)))
    value = data.draw(_values(SIMULATE[option]))
    base = {"-a": "0.6um", "-f": "113Hz", "-d": "2s", "--seed": "1"}
    base[option] = value
    args = ["simulate", *itertools.chain.from_iterable(base.items()),
            "-o", str(scratch / f"s{next(_counter)}.nc")]
    _check(args)


ANALYZE = {"--sample-rate": ["", "Hz"], "--jump": ["", "rad", "mrad"], "--C": [""]}


@settings(max_examples=30, **SETTINGS)
@given(data=st.data())
def test_analyze_numeric_options(scratch, data):
    option = data.draw(st.sampled_from(sorted(ANALYZE)))
    value = data.draw(_values(ANALYZE[option]))
    base = {"--sample-rate": "113Hz"}
    base[option] = value
    args = ["analyze", str(scratch / "theta.npy"), *itertools.chain.from_iterable(base.items()),
            "--out", str(scratch / f"a{next(_counter)}")]
    _check(args)


@settings(max_examples=30, **SETTINGS)
@given(data=st.data())
def test_model_frequency_and_upsilon_range(scratch, data):
    out = str(scratch / f"m{next(_counter)}")
    if data.draw(st.booleans()):
        args = ["model", "--points", "5", "-f", data.draw(_values(["", "Hz"])), "--out", out]
    else:
        lo, hi = data.draw(_values([""])), data.draw(_values([""]))
        args = ["model", "--points", "5", "-f", "113Hz", "--upsilon-range", lo, hi,
                "--out", out]
    _check(args)


@settings(max_examples=20, **SETTINGS)
@given(laws=st.one_of(st.sampled_from(GARBAGE + NUMBERS + ["vft,,", ",", "vft,vft", "VFT"]),
                      st.text(max_size=12)))
def test_fit_laws_option(scratch, laws):
    if "\x00" in laws:
        laws = laws.replace("\x00", "")
    _check(["fit", TAU, "--laws", laws, "--out", str(scratch / f"f{next(_counter)}")])
