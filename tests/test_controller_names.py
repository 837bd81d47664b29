"""``--controller NAMES`` and ``resolve_controllers`` (issue 19): one duplicate rule in
every command and in the API. The aliases ``all`` and ``both`` expand to their laws;
a law named twice after the expansion is refused."""

from __future__ import annotations

import pytest

import gyroctl
from gyroctl.check import check_design
from gyroctl.cli import EXIT_USAGE, main
from gyroctl.errors import ParameterError
from gyroctl.studies.compare import compare
from gyroctl.studies.operation import allan_study, rate_bandwidth

REPEATED = {"both,all": "'adaptive' twice: in 'both' and in 'all'",
            "all,adaptive": "'adaptive' twice: in 'all' and as 'adaptive'",
            "adaptive,adaptive": "'adaptive' twice",
            "both,sliding": "'sliding' twice: in 'both' and as 'sliding'",
            "all,all": "'adaptive' twice",
            "sliding, both": "'sliding' twice: as 'sliding' and in 'both'"}

COMMANDS = {
    "design-check": ["design-check"],
    "simulate": ["simulate", "--out", "{out}"],
    "compare": ["compare", "--out", "{out}"],
    "monte-carlo": ["monte-carlo", "--out", "{out}"],
    "bandwidth": ["bandwidth", "--out", "{out}"],
    "allan": ["allan", "--out", "{out}"],
}


@pytest.mark.parametrize("names", sorted(REPEATED))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_refuses_a_law_named_twice(capsys, tmp_path, command, names):
    out = tmp_path / "out"
    argv = [a.format(out=out) for a in COMMANDS[command]]
    code = main([*argv, "--preset", "benchmark", "--controller", names])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE, err
    assert err.startswith("gyroctl: error: --controller: each controller once") \
        and err.count("\n") == 1, err
    assert REPEATED[names] in err
    assert not out.exists()


@pytest.mark.parametrize("names", sorted(REPEATED))
def test_the_api_refuses_a_law_named_twice(names, raises_field):
    with raises_field(ParameterError, "controllers"):
        gyroctl.resolve_controllers(names)
    with raises_field(ParameterError, "controllers"):
        gyroctl.resolve_controllers([n.strip() for n in names.split(",")])


@pytest.mark.parametrize("study", ["check_design", "compare", "monte_carlo", "bandwidth",
                                   "allan"])
def test_the_studies_refuse_a_law_named_twice(benchmark, raises_field, study):
    call = {"check_design": lambda c: check_design(benchmark, c),
            "compare": lambda c: compare(benchmark, ("nominal",), controllers=c),
            "monte_carlo": lambda c: gyroctl.monte_carlo(benchmark, c, 1),
            "bandwidth": lambda c: rate_bandwidth(benchmark, c, frequencies_hz=[2000.0]),
            "allan": lambda c: allan_study(benchmark, c, t_final=100.0)}[study]
    with raises_field(ParameterError, "controllers"):
        call("both,all")


def test_what_is_accepted():
    everything = gyroctl.controller_names()
    assert gyroctl.resolve_controllers("all") == everything
    assert gyroctl.resolve_controllers("both") == ("adaptive", "sliding")
    assert gyroctl.resolve_controllers(" sliding , adaptive ") == ("sliding", "adaptive")
    others = [n for n in everything if n not in ("adaptive", "sliding")]
    if others:
        assert gyroctl.resolve_controllers(["both", *others]) == ("adaptive", "sliding",
                                                                  *others)
