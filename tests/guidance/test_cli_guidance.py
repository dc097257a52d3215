"""``uavplan guidance`` (contract files, bad input) and the report's guidance section."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from experiments.cli import main

CHANNEL_KEYS = {"poles", "damping_ratio", "natural_frequency", "settling_time_linear", "settling_time_nonlinear"}


def test_fig3_writes_the_contract_files(tmp_path, capsys):
    out = tmp_path / "g"
    assert main(["guidance", "--case", "fig3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "on the path" in printed
    traj = pd.read_csv(out / "trajectory.csv")
    assert list(traj.columns) == ["t", "x", "y", "z", "psi", "theta", "phi", "eta"]
    assert traj["eta"].iloc[-1] == pytest.approx(1.0, abs=1e-3)
    lin = json.loads((out / "linearization.json").read_text())
    for ch in ("horizontal", "vertical"):
        assert CHANNEL_KEYS <= set(lin[ch])
        assert abs(lin[ch]["settling_time_nonlinear"] - lin[ch]["settling_time_linear"]) < 0.15 * lin[ch]["settling_time_linear"]
        assert all(p[0] < 0 for p in lin[ch]["poles"])
    assert CHANNEL_KEYS <= set(lin["level"]["horizontal"])
    f3 = json.loads((out / "fig3.json").read_text())
    assert f3["settling_time"] < 8.0
    for png in ("fig3_trajectory.png", "fig3_states.png", "step_responses.png"):
        assert (out / png).stat().st_size > 10_000


def test_sweep_and_compare_from_the_command_line(tmp_path):
    out = tmp_path / "both"
    assert main(["guidance", "--sweep", "--quick", "--compare-laws", "--out", str(out)]) == 0
    summary = pd.read_csv(out / "sweep" / "sweep.csv")
    assert len(summary) == 18 and summary["meets_limits"].any()
    rec = json.loads((out / "sweep" / "recommended.json").read_text())
    assert rec["deviation_margin_m"] > 0 and {"K1", "K2", "R1", "R2"} <= set(rec["gains"])
    for f in ("heatmap.png", "pole_map.png", "corners.png", "limits.md", "tracking.png", "tracking.md"):
        assert (out / "sweep" / f).exists()
    # the sweep carries over to the tracker of the rounded geometry: its deviation per gain set and the bound
    assert summary["track_dev"].notna().all()
    assert rec["tracking"]["deviation_margin_m"] <= 2.0 < rec["deviation_margin_m"]
    tracking = pd.read_csv(out / "sweep" / "tracking.csv")
    assert tracking["max_dev"].max() <= 2.0 and len(tracking) == 15
    lin = json.loads((out / "sweep" / "tracking_linearization.json").read_text())
    assert lin["left arc"]["horizontal"]["damping_ratio"] < lin["line"]["horizontal"]["damping_ratio"]
    laws = pd.read_csv(out / "laws" / "laws.csv")
    assert {"law", "rms_xtrack", "max_xtrack", "settle", "effort", "peak_eta"} <= set(laws.columns)
    assert len(laws) >= 5 and (out / "laws" / "laws.png").exists()


@pytest.mark.parametrize(
    "argv, word",
    [
        (["guidance"], "choose at least one"),
        (["guidance", "--case", "fig9"], "invalid choice"),
        (["guidance", "--case", "fig3", "--K1", "-3"], "K1"),
        (["guidance", "--case", "fig3", "--speed", "0"], "speed"),
        (["guidance", "--case", "fig3", "--dt", "2"], "dt"),
        (["guidance", "--case", "fig3", "--max-climb", "30"], "max-climb"),
        (["guidance", "--case", "fig3", "--max-bank", "90"], "max-bank"),
        (["guidance", "--compare-laws", "--quick"], "--quick"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, word, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]
    assert not (tmp_path / "x" / "trajectory.csv").exists()


def test_out_is_a_file_exits_2_without_traceback(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "guidance", "--case", "fig3", "--out", str(f)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_report_section_quick(tmp_path):
    from experiments.report_guidance import write_guidance_section

    md = write_guidance_section(tmp_path, quick=True)
    assert "Fig. 3" in md and "Recommended" in md and "deviation margin" in md
    assert "| law |" in md and "Ts nonlinear" in md
    import re

    links = re.findall(r"\]\((guidance/[^)]+)\)", md)
    assert len(links) >= 10
    for link in links:
        assert (tmp_path / link).exists(), link


def test_tuning_script_rejects_a_file_as_out(tmp_path, capsys):
    from experiments.guidance_tuning import main as tuning_main

    f = tmp_path / "file"
    f.write_text("x")
    assert tuning_main(["--out", str(f), "--quick"]) == 2
    assert "not a directory" in capsys.readouterr().err


@pytest.mark.slow
def test_tuning_script_runs_end_to_end(tmp_path):
    from experiments.guidance_tuning import main as tuning_main

    assert tuning_main(["--out", str(tmp_path), "--quick"]) == 0
    for f in ("fig3/trajectory.csv", "fig3/linearization.json", "sweep/recommended.json", "laws/laws.md"):
        assert (tmp_path / f).exists()
