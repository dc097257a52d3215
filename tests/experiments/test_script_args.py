"""The ``python -m experiments.*`` scripts end a bad argument as ``uavplan`` does: one
line on stderr and exit status 2, without argparse's usage block."""

from __future__ import annotations

import importlib

import pytest

from experiments.script_args import ScriptParser

SCRIPTS = ("curvature_study", "first_call", "guidance_tuning", "mission_explain", "mission_studies", "pso_tuning",
           "reference_costs", "report_suite")


def test_an_error_is_one_line_and_status_2(capsys):
    ap = ScriptParser(prog="python -m experiments.x")
    ap.add_argument("--n", type=int, required=True)
    with pytest.raises(SystemExit) as exc:
        ap.parse_args(["--n", "many"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err == "python -m experiments.x: error: argument --n: invalid int value: 'many'\n"


@pytest.mark.parametrize("name", SCRIPTS)
def test_every_script_rejects_an_unknown_argument_in_one_line(name, capsys):
    module = importlib.import_module(f"experiments.{name}")
    with pytest.raises(SystemExit) as exc:
        module.main(["--no-such-option"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and "error:" in err and "usage" not in err


def test_a_check_after_parsing_is_one_line_too(capsys):
    from experiments import mission_studies

    with pytest.raises(SystemExit) as exc:
        mission_studies.main(["rate5000", "--workers", "0"])
    assert exc.value.code == 2 and capsys.readouterr().err == (
        "python -m experiments.mission_studies: error: --workers: must be >= 1\n")
