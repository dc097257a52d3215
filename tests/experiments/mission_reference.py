"""Record or compare the mission's reference outcomes (the bit-identity check of the mission split).

The reference is the consistency study of the report's mission section: ``paper(seed)``
flown with the mission's default planner on the evaluation clock (5000 evaluations per
simulated second, 10 s initial budget, the report's clearance). Per seed it keeps the
summary (without its wall-clock fields), every event (without ``planner_s``, the
planner's wall time) and a SHA-256 of the trajectories (the float64 array, row order).

Usage (SEEDS such as ``0-49`` or ``0,3,7``; WORKERS processes)::

    python tests/experiments/mission_reference.py record OUT.json [SEEDS [WORKERS]]
    python tests/experiments/mission_reference.py compare REF.json [SEEDS [WORKERS]]
    python tests/experiments/mission_reference.py compare-digest tests/experiments/data/mission_reference_digest.json 0-49 2

``compare`` needs the full outcomes (``record``); ``compare-digest`` the committed
digest (per seed: status, replans, min clearance, arrival times, path lengths and the
SHA-256 of summary, events and trajectories). The committed digest was recorded from
commit 2045c43 (the single-module mission) with :func:`as_now` applied.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys

import numpy as np

from experiments.scenarios import MISSION_SWITCHES

#: Summary keys measured on the wall clock (they differ from run to run).
WALL_KEYS = ("wall_s", "planner_wall_s", "sim_wall_s")
#: Measures added to the summary after the reference was recorded (computed from the
#: trajectories, which the reference hashes bit for bit; the held fallback's counts are None in polyline missions).
ADDED_MEASURES = ("out_of_bounds_m", "clean", "fallbacks", "no_fallback")
RATE = 5000.0
INITIAL_S = 10.0


def _clean(x):
    if isinstance(x, float):
        return None if math.isnan(x) else ("inf" if x == math.inf else ("-inf" if x == -math.inf else x))
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        return _clean(x.item())
    return x


def trajectory_hash(frame) -> str:
    """SHA-256 of the trajectories: the columns t, uav, x, ... as float64, row by row."""
    return hashlib.sha256(np.ascontiguousarray(frame.to_numpy(dtype=float)).tobytes()).hexdigest()


def outcome(log) -> dict:
    """The deterministic part of a mission log: summary, events and trajectory hash."""
    summary = {k: v for k, v in log.summary.items() if k not in WALL_KEYS + ADDED_MEASURES}
    summary["uavs"] = [{k: v for k, v in u.items() if k not in ADDED_MEASURES} for u in summary["uavs"]]
    events = log.events.drop(columns=["planner_s"])
    rows = [[_clean(v) for v in r] for r in events.itertuples(index=False, name=None)]
    return {"summary": _clean(summary), "events": rows, "trajectories_sha256": trajectory_hash(log.trajectories)}


def normalise(out: dict) -> dict:
    """``out`` as it reads back from JSON (tuples as lists, keys as strings)."""
    return json.loads(json.dumps(out, sort_keys=True))


#: The output changes made after the split (issue 10's hygiene; issue 11: two summary fields), applied to a
#: reference recorded before them: UAVs are named ``uav0``, ``uav1``, ... in event
#: details (they were ``UAV 0``). Nothing else of an outcome may differ.
_UAV_NAME = re.compile(r"UAV (\d+)")
#: Summary fields added later (the classification of unavoidable situations, the turn radius and the longest
#: wait at the base, None in the polyline mission).
_LATER_SUMMARY = ("unavoidable_forced", "unavoidable_defects", "turn_radius_m", "max_departure_delay_s")
#: The mission switches recorded in the summary later: all of them (False: off, as every mission then flew).
_LATER_SWITCHES = MISSION_SWITCHES


def as_now(ref: dict) -> dict:
    """A reference outcome recorded before the renaming, with its event details renamed."""
    col = 3  # EVENT_COLUMNS without planner_s: t, uav, kind, detail, ...
    events = [[*r[:col], _UAV_NAME.sub(r"uav\1", r[col]), *r[col + 1:]] for r in ref["events"]]
    # later summary fields: the classification of unavoidable situations (flyable missions only)
    summary = {**ref["summary"], **{k: None for k in _LATER_SUMMARY}, **{k: False for k in _LATER_SWITCHES}}
    # a later per-UAV field: the departure time (0: every UAV of those missions left at once)
    summary["uavs"] = [{**u, "departure_time_s": 0.0} for u in summary["uavs"]]
    return {**ref, "events": events, "summary": summary}


def digest(out: dict) -> dict:
    """The committed per-seed digest of an outcome."""
    out = normalise(out)
    # the digest was recorded before the later summary fields (see as_now): left out of its hash
    sm = {k: v for k, v in out["summary"].items() if k not in _LATER_SUMMARY + _LATER_SWITCHES}
    sm["uavs"] = [{k: v for k, v in u.items() if k != "departure_time_s"} for u in sm["uavs"]]

    def sha(x) -> str:
        return hashlib.sha256(json.dumps(x, sort_keys=True).encode()).hexdigest()

    return {
        "status": sm["status"], "replans": sm["replans"], "min_clearance_m": sm["min_clearance_m"],
        "arrival_time_s": [u["arrival_time_s"] for u in sm["uavs"]],
        "path_length_m": [u["path_length_m"] for u in sm["uavs"]],
        "summary_sha256": sha(sm), "events_sha256": sha(out["events"]),
        "trajectories_sha256": out["trajectories_sha256"],
    }


def fly(seed: int):
    """One mission of the study, as the report's mission section flies it."""
    from experiments.mission import default_clearance, run_mission
    from experiments.scenarios import paper
    from guidance import Gains, UAVParams

    # the polyline mission the reference was recorded with (the legacy options)
    return run_mission(paper(int(seed)), "pso-paper-params", seed=int(seed), evaluation_rate=RATE,
                       initial_budget_s=INITIAL_S, clearance=default_clearance(Gains(), UAVParams(V=12.0)), flyable=False)


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def _one(seed: int) -> dict:
    return outcome(fly(seed))


def main(argv: list[str]) -> int:
    mode, path = argv[0], argv[1]
    seeds = _seeds(argv[2]) if len(argv) > 2 else list(range(50))
    workers = int(argv[3]) if len(argv) > 3 else 1
    if workers > 1:
        import concurrent.futures as cf
        import multiprocessing

        with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            got = dict(zip(seeds, pool.map(_one, seeds)))
    else:
        got = {s: _one(s) for s in seeds}
    if mode == "record":
        with open(path, "w") as fh:
            json.dump({str(s): got[s] for s in seeds}, fh, indent=None, sort_keys=True)
        print(f"recorded {len(seeds)} seeds in {path}")
        return 0
    ref = json.load(open(path))
    if mode == "compare-digest":
        bad = [s for s in seeds if digest(got[s]) != ref[str(s)]]
    else:
        bad = [s for s in seeds if normalise(got[s]) != as_now(ref[str(s)])]
    print(f"compared {len(seeds)} seeds: {len(seeds) - len(bad)} identical" + (f", different: {bad}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
