"""SIGTERM ends a command like Ctrl-C: the file being written is removed, one line, status 143."""

from __future__ import annotations

import os
import signal
import time

import pytest

import experiments.cli as cli
import experiments.commands.guidance as guidance_command
from experiments.io import atomic_path


def _sigterm_self() -> None:
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5.0)  # the handler raises long before
    raise AssertionError("SIGTERM was not turned into an exception")


def test_sigterm_while_writing_leaves_neither_the_file_nor_its_temporary(tmp_path):
    target = tmp_path / "figure.png"
    with pytest.raises(cli.Terminated):
        with cli.terminate_as_exception():
            with atomic_path(target) as tmp:
                tmp.write_bytes(b"half a figure")
                _sigterm_self()
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # restored on the way out


def test_a_terminated_command_says_so_in_one_line_with_status_143(tmp_path, monkeypatch, capsys):
    out = tmp_path / "new" / "out"

    def run(args):  # the command: writes part of a result, then is terminated
        with atomic_path(out / "result.json") as tmp:
            tmp.write_text("{")
            _sigterm_self()

    monkeypatch.setattr(guidance_command, "run", run)
    code = cli.main(["guidance", "--case", "fig3", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 143
    assert err == ["uavplan guidance: terminated"]
    assert list(tmp_path.iterdir()) == []  # the folders it created and left empty are gone too
