"""An option is taken by its whole name only: argparse's prefix matching took ``--beta 10``
for ``--beta-deg 10`` and ``--alpha 0.05`` (meant in radians) for ``--alpha-deg 0.05``,
silently; the unit is part of the name."""

from __future__ import annotations

import argparse
import json

from dmpmanifold import cli
from dmpmanifold.cli import main


def test_an_option_without_its_unit_is_refused_naming_the_whole_option(capsys):
    assert main(["simulate", "--R-m", "0.6", "--beta", "10", "--h-m", "0.9", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "required: --beta-deg" in err  # before, a throw at beta 10 deg was printed, status 0
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9", "--trial", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "unrecognized arguments: --trial 2; did you mean --trials?" in err
    # the whole name plans as before
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["meta"]["beta_deg"] == 10.0


def test_an_ambiguous_or_unknown_prefix_names_every_candidate_or_none(capsys):
    assert main(["fit", "--data", "train.csv", "--out", "m", "--input", "r_m"]) == 2
    assert "did you mean --input-groups or --inputs?" in capsys.readouterr().err
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9", "--bogus"]) == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments: --bogus" in err and "did you mean" not in err


def test_no_parser_of_the_command_line_takes_abbreviations():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert [name for name, p in {"": parser, **sub.choices}.items() if p.allow_abbrev] == []
