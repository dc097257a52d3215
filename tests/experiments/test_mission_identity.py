"""The mission split changes no outcome: seeds 0-2 of the report's consistency study
(evaluation clock, 5000 evaluations per simulated second) against a fixture recorded
with the single-module mission (commit 2045c43) by ``tests/experiments/mission_reference.py``:
the summary (without wall-clock fields), every event (without the planner's wall time)
and a SHA-256 of the trajectories, bit for bit. The one later output change, UAVs named
``uav0`` in event details, is applied to the fixture (``mission_reference.as_now``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mission_reference import as_now, fly, normalise, outcome

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_consistency_study_seed_is_bit_identical_to_the_single_module_mission(seed):
    ref = as_now(json.loads((DATA / "mission_reference_seeds_0-2.json").read_text())[str(seed)])
    got = normalise(outcome(fly(seed)))
    assert got["trajectories_sha256"] == ref["trajectories_sha256"]
    assert got["summary"] == ref["summary"]
    assert len(got["events"]) == len(ref["events"])
    for a, b in zip(got["events"], ref["events"]):
        assert a == b


def test_the_digest_agrees_with_the_fixture():
    # the 50-seed digest (checked by 'mission_reference.py compare-digest') holds the same seeds
    ref = json.loads((DATA / "mission_reference_seeds_0-2.json").read_text())
    dig = json.loads((DATA / "mission_reference_digest.json").read_text())
    assert len(dig) == 50
    for seed in ("0", "1", "2"):
        assert dig[seed]["trajectories_sha256"] == ref[seed]["trajectories_sha256"]
        assert dig[seed]["replans"] == ref[seed]["summary"]["replans"]
