"""The mission studies of issue 11, run outside ``uavplan report`` into a store the report reads.

``python -m experiments.mission_studies STUDY [--workers N] [--seeds A-B] [--planners P,Q]
[--resume [--redo SEEDS] | --explain] [--out DIR]``
runs one named study (:data:`STUDIES`) and writes ``DIR/STUDY.csv`` (one row per
mission, :data:`COLUMNS`) and ``DIR/STUDY.json`` (the command line, git commit, date,
wall time, and whether the study is complete), atomically through :mod:`experiments.io`
after every mission (a study cut short leaves the missions done, ``complete: false``).
With ``--explain`` it also writes, once complete, the explanation files of
:mod:`experiments.mission_explain` from the missions as they were flown (one flight per
mission instead of a second one: for the long scale missions).
``DIR`` defaults to ``results/mission/studies``. :func:`read_study` reads a study back.

Every mission is the flyable mission (initial budget 10 s) of ``paper(seed)``
with the planner seeded by ``seed``, flown with the study's planner (:data:`BASE_PLANNER`
unless it names others; the ``planners`` study names several); the scale studies fly
:func:`experiments.scenarios.scaled_scenario` to the end (every UAV home, or the
mission's own time limit), so their rows are clean only when the whole mission is. A study with
``switches`` turns those :class:`~experiments.mission.MissionConfig` fields on (the
``-candidate`` studies: every switch, the candidate next default mission; the
``-recheck-flight`` and ``-loiter-room`` studies, :data:`RECHECK_FLIGHT` and
:data:`LOITER_ROOM`: every base study flown with that one switch; the ``-room-recheck``
studies, :data:`ROOM_RECHECK`, with both).

A study does not follow the mission's defaults: its planners are named (the base studies
fly :data:`BASE_PLANNER`) and every switch it does not turn on has its value in
:data:`STUDY_BASE`, so that a store keeps meaning what it measured when a default changes.
:func:`flies_default` says which of a study's planners fly today's default mission.
"""

from __future__ import annotations

import argparse
import dataclasses
import concurrent.futures as cf
import datetime as _dt
import multiprocessing
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from .io import write_csv, write_json
from .mission.config import MISSION_PLANNER
from .scenarios import MISSION_DEFAULTS, MISSION_SWITCHES
from .script_args import ScriptParser

__all__ = ["Study", "STUDIES", "STUDY_BASE", "BASE_PLANNER", "mission_switches", "flies_default", "RECHECK_FLIGHT", "LOITER_ROOM", "ROOM_RECHECK", "COLUMNS", "LEGACY_PLANNER", "mission_row", "explained_row", "fly_task", "task_row", "study_tasks", "git_commit", "run_study",
           "read_study", "summarise", "main"]

#: The columns of a study's CSV (scale rows also fill ``n_uavs``, ``sim_s``, ``wall_per_sim_s``).
COLUMNS = (
    "study", "planner", "seed", "run", "clock", "rate", "n_uavs", "status", "clean", "collisions", "separation_losses",
    "out_of_bounds_m", "min_clearance_m", "replans", "unavoidable", "unavoidable_forced", "unavoidable_defects",
    "fallbacks", "no_fallback", "mean_length_m", "mean_arrival_s", "sim_s", "wall_s", "wall_per_sim_s",
)


#: The switches of every study's mission before the study's own: the flyable mission as the
#: studies began (every switch added since then off). A new switch joins here, off.
STUDY_BASE = {
    "give_way": False, "base_flown_tubes": False, "improve_flight": True, "share_sensing": True,
    "recheck_flight": False, "loiter_room": False,
}
if set(STUDY_BASE) != set(MISSION_SWITCHES):
    raise ImportError(f"STUDY_BASE names {sorted(STUDY_BASE)}, the mission's switches are {sorted(MISSION_SWITCHES)}")
#: The planner of the base studies (the mission's planner when they were flown).
BASE_PLANNER = "pso-paper-params"


@dataclass(frozen=True)
class Study:
    """A named study: what every mission of it is flown with.

    Attributes
    ----------
    name : str
    seeds : tuple of int
        The scenario and planner seeds (for ``scale``: the sizes' scenario seed 0, one per size).
    clock : str
        ``"evaluations"``, ``"wall"`` or ``"cpu"``.
    rate : float, optional
        Evaluations per simulated second (the evaluation clock).
    runs : int
        Repetitions of each seed (the wall clock differs from run to run).
    sizes : tuple of int
        Numbers of UAVs (the scale study); empty for the paper's 5-UAV mission.
    initial_budget_s : float, s
        Budget of each initial plan (the report's 10 s).
    planners : tuple of str
        The planners each seed is flown with (default: :data:`BASE_PLANNER`).
    switches : tuple of str
        Boolean :class:`~experiments.mission.MissionConfig` fields set to True in every
        mission (:data:`experiments.scenarios.MISSION_SWITCHES` off in :data:`STUDY_BASE`);
        the others have their :data:`STUDY_BASE` values.
    """

    name: str
    seeds: tuple[int, ...]
    clock: str = "evaluations"
    rate: float | None = 5000.0
    runs: int = 1
    sizes: tuple[int, ...] = ()
    initial_budget_s: float = 10.0
    planners: tuple[str, ...] = (BASE_PLANNER,)
    switches: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.planners or len(set(self.planners)) != len(self.planners):
            raise ValueError(f"planners: expected distinct planner names, got {self.planners!r}")
        off = [k for k in MISSION_SWITCHES if not STUDY_BASE[k]]
        unknown = sorted(set(self.switches) - set(off))
        if unknown:
            raise ValueError(f"switches: unknown {unknown}; known (off in STUDY_BASE): {', '.join(off)}")

    @property
    def mission_switches(self) -> dict[str, bool]:
        """Every switch of the study's missions: :data:`STUDY_BASE` with :attr:`switches` on."""
        return mission_switches(self.switches)


def mission_switches(switches: Sequence[str]) -> dict[str, bool]:
    """Every switch of a study mission with ``switches`` on: :data:`STUDY_BASE` with those on."""
    return {k: STUDY_BASE[k] or k in switches for k in MISSION_SWITCHES}


def flies_default(study: Study, planner: str) -> bool:
    """Whether ``study``'s missions flown with ``planner`` are today's default mission (the
    mission's planner, :data:`~experiments.mission.config.MISSION_PLANNER`, with the
    default switches, :data:`~experiments.scenarios.MISSION_DEFAULTS`)."""
    return planner == MISSION_PLANNER and study.mission_switches == MISSION_DEFAULTS


#: The switches of an earlier candidate default mission (every switch then off by default).
CANDIDATE = ("give_way", "base_flown_tubes", "recheck_flight")


#: The studies issue 11 asks for.
STUDIES = {
    s.name: s for s in (
        Study("rate5000", tuple(range(100)), rate=5000.0, planners=(BASE_PLANNER, "pso+nlp")),
        Study("rate50000", tuple(range(100)), rate=50000.0),
        Study("rate500000", tuple(range(20)), rate=500000.0),
        Study("wall", (0,), clock="wall", rate=None, runs=5),
        Study("cpu", tuple(range(20)), clock="cpu", rate=None),
        Study("scale", (0,), sizes=(10, 20, 50, 100)),
        Study("planners", tuple(range(20)), planners=("pso+nlp", "pso", "pso-paper-params", "pso-paper")),
        Study("rate50000-give-way", tuple(range(100)), rate=50000.0, switches=("give_way",)),
        Study("rate5000-candidate", tuple(range(100)), rate=5000.0, planners=(BASE_PLANNER, "pso+nlp"), switches=CANDIDATE),
        Study("rate50000-candidate", tuple(range(100)), rate=50000.0, switches=CANDIDATE),
        Study("scale-candidate", (0,), sizes=(10, 20, 50, 100), switches=CANDIDATE),
    )
}


def _with_switch(switch: str, extra_planner: str | None = None, *, also: tuple[str, ...] = (),
                 suffix: str | None = None) -> tuple[Study, ...]:
    """Every base study (no switches) flown with ``switch`` (and ``also``) on, named
    ``STUDY-switch-name`` (or ``STUDY-suffix``); a study of the base planner alone gets
    ``extra_planner`` beside it."""
    def planners(s: Study) -> tuple[str, ...]:
        return s.planners if extra_planner is None or len(s.planners) > 1 else (BASE_PLANNER, extra_planner)

    tail = switch.replace("_", "-") if suffix is None else suffix
    return tuple(dataclasses.replace(s, name=f"{s.name}-{tail}", switches=(switch, *also),
                                     planners=planners(s)) for s in STUDIES.values() if not s.switches)


#: ``recheck_flight``, the switch the scale study asks for, flown on every study's missions
#: (``STUDY-recheck-flight``): what making it the default would change, study by study.
RECHECK_FLIGHT = _with_switch("recheck_flight")
#: ``loiter_room`` flown on every study's missions (``STUDY-loiter-room``), with ``pso+nlp``
#: beside the mission's planner (it is the planner the switch was built for): the studies a
#: default mission with both would need.
LOITER_ROOM = _with_switch("loiter_room", "pso+nlp")
#: The next candidate default mission, the default with ``recheck_flight`` too
#: (``STUDY-room-recheck``): the 20-UAV scale mission flies under the standoff without it.
ROOM_RECHECK = _with_switch("loiter_room", "pso+nlp", also=("recheck_flight",), suffix="room-recheck")
STUDIES.update({s.name: s for s in RECHECK_FLIGHT + LOITER_ROOM + ROOM_RECHECK})


def mission_row(task: tuple) -> dict:
    """Fly one mission of a study (a picklable task ``(study name, planner, seed, run, clock,
    rate, n_uavs, initial budget, switches)``, ``n_uavs`` 0 for the paper's mission) and return its row (:data:`COLUMNS`)."""
    return task_row(task, fly_task(task))


def explained_row(task: tuple) -> tuple[dict, pd.DataFrame]:
    """Fly one mission of a study (``task`` as in :func:`mission_row`): its row and its
    episodes of unavoidable situations (:func:`experiments.mission.unavoidable.episodes`)."""
    from .mission.unavoidable import episodes

    log = fly_task(task)
    return task_row(task, log), episodes(log.unavoidable, log.trajectories, log.scenario)


def fly_task(task: tuple):
    """The :class:`~experiments.mission.MissionLog` of one mission of a study (``task`` as in :func:`mission_row`)."""
    from .mission import Clock, run_mission
    from .scenarios import paper, scaled_scenario

    name, planner, seed, run, clock, rate, n_uavs, initial_s, switches = task
    kw: dict = {"initial_budget_s": float(initial_s), **mission_switches(switches)}
    if clock == "evaluations":
        kw["evaluation_rate"] = float(rate)
    else:
        kw["clock"] = Clock(clock)
    sc = scaled_scenario(int(n_uavs), int(seed)) if n_uavs else paper(int(seed))
    return run_mission(sc, planner, seed=int(seed), **kw)


def task_row(task: tuple, log) -> dict:
    """The study row (:data:`COLUMNS`) of ``task``'s mission ``log``."""
    name, planner, seed, run, clock, rate, *_ = task
    s = log.summary
    arrived = [u for u in s["uavs"] if u["reached_goal"]]
    ev = log.events
    init = float(ev.loc[ev["kind"] == "plan", "planner_s"].sum())
    return {
        "study": name, "planner": planner, "seed": int(seed), "run": int(run), "clock": clock, "rate": rate, "n_uavs": s["n_uavs"],
        "status": s["status"], "clean": bool(s["clean"]), "collisions": s["collisions"],
        "separation_losses": s["separation_losses"], "out_of_bounds_m": s["out_of_bounds_m"],
        "min_clearance_m": s["min_clearance_m"], "replans": s["replans"], "unavoidable": s["unavoidable"],
        "unavoidable_forced": s["unavoidable_forced"], "unavoidable_defects": s["unavoidable_defects"],
        "fallbacks": s["fallbacks"], "no_fallback": s["no_fallback"],
        "mean_length_m": float(np.mean([u["path_length_m"] for u in arrived])) if arrived else float("nan"),
        "mean_arrival_s": float(np.mean([u["arrival_time_s"] for u in arrived])) if arrived else float("nan"),
        "sim_s": s["sim_time_s"], "wall_s": s["wall_s"],
        # the scale table's measure: simulation and planner wall time per simulated second, without the initial plans
        "wall_per_sim_s": (s["sim_wall_s"] + s["planner_wall_s"] - init) / max(s["sim_time_s"], 1e-9),
    }


def study_tasks(study: Study, seeds: Sequence[int] | None = None) -> list[tuple]:
    """The picklable tasks of ``study`` (:func:`mission_row`), for its seeds or ``seeds``."""
    chosen = study.seeds if seeds is None else tuple(seeds)
    sizes = study.sizes or (0,)
    runs = range(1 if study.sizes else study.runs)
    return [(study.name, p, s, r, study.clock, study.rate, n, study.initial_budget_s, study.switches)
            for p in study.planners for n in sizes for s in chosen for r in runs]


def git_commit(root: Path | None = None) -> str:
    """The commit of the code in ``root`` (default this repository), with ``-dirty`` when a
    tracked file outside ``results/`` differs from it (the stores a study writes are
    results, not code: a store updated in the tree does not make the next one dirty);
    ``"unknown"`` outside a git repository."""
    cwd = Path(__file__).resolve().parents[1] if root is None else Path(root)
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True, cwd=cwd)
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=True,
                             cwd=cwd).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"],
                               capture_output=True, text=True, cwd=top).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _key(planner: str, seed: int, run: int, n_uavs: int) -> tuple:
    return (str(planner), int(seed), int(run), int(n_uavs))


def _stored_rows(frame: pd.DataFrame, study: Study, tasks: list[tuple]) -> dict[int, dict]:
    """The rows of a stored ``frame`` of ``study`` that answer ``tasks`` (by planner, seed,
    run and size, flown with the same clock and rate), by task index."""
    if list(frame.columns) != list(COLUMNS):
        return {}
    stored = {_key(r["planner"], r["seed"], r["run"], r["n_uavs"] if study.sizes else 0): r
              for r in frame.to_dict("records")}
    out = {}
    for k, (_, planner, seed, run, clock, rate, n_uavs, *_) in enumerate(tasks):
        r = stored.get(_key(planner, seed, run, n_uavs))
        if r is not None and r["clock"] == clock and (rate is None or float(r["rate"]) == float(rate)):
            out[k] = r
    return out


def run_study(study: Study, out_dir: Path, *, workers: int = 1, seeds: Sequence[int] | None = None,
              argv: Sequence[str] = (), resume: bool = False, redo: Sequence[int] = (),
              explain: bool = False) -> pd.DataFrame:
    """Run ``study`` (its missions in ``workers`` processes) and write its store files.

    With ``resume``, the missions already in the store (same planner, seed, run, size,
    clock and rate) are kept and only the others are flown; the sidecar then records
    how many were reused and the commit of the store they came from. The seeds in
    ``redo`` are flown again even when stored (every planner, run and size of them: a
    change of the code that reaches only those missions), and the sidecar lists them.
    With ``explain``, the complete study also writes the files of
    :func:`experiments.mission_explain.write_explanation` from the missions as flown.

    Raises
    ------
    ValueError
        If ``redo`` is given without ``resume``, or ``explain`` with ``resume`` (the kept
        missions were not flown here: explain them with :mod:`experiments.mission_explain`).

    Returns
    -------
    pandas.DataFrame
        One row per mission (:data:`COLUMNS`), in the order of the tasks.
    """
    if redo and not resume:
        raise ValueError("redo: only with resume (the other missions are kept from the store)")
    if explain and resume:
        raise ValueError("explain: not with resume (the kept missions are not flown here; "
                         "run python -m experiments.mission_explain after the study)")
    tasks = study_tasks(study, seeds)
    meta = {"study": study.name, "command": " ".join(["python -m experiments.mission_studies", *argv]),
            "commit": git_commit(), "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "workers": int(workers), "missions": len(tasks), "switches": list(study.switches)}
    rows: dict[int, dict] = {}
    store = Path(out_dir) / f"{study.name}.csv"
    if resume and store.is_file():
        frame, stored_meta = read_study(store)
        again = {int(s) for s in redo}
        rows = {k: r for k, r in _stored_rows(frame, study, tasks).items() if int(tasks[k][2]) not in again}
        if rows:
            meta["reused"] = {"missions": len(rows), "from_commit": stored_meta.get("commit", "unknown")}
        if redo:
            meta["redone_seeds"] = sorted(int(s) for s in redo)
    todo = [(k, t) for k, t in enumerate(tasks) if k not in rows]
    episodes: dict[int, pd.DataFrame] = {}
    fly = explained_row if explain else mission_row
    w0 = time.perf_counter()

    def done(k: int, result) -> None:
        if explain:
            rows[k], episodes[k] = result
        else:
            rows[k] = result

    def save(complete: bool) -> pd.DataFrame:
        frame = pd.DataFrame([rows[k] for k in sorted(rows)], columns=list(COLUMNS))
        write_csv(out_dir / f"{study.name}.csv", frame, index=False)
        write_json(out_dir / f"{study.name}.json", {**meta, "complete": complete, "done": len(rows),
                                                    "wall_s": time.perf_counter() - w0})
        return frame

    if workers == 1 or len(todo) <= 1:
        for k, task in todo:
            done(k, fly(task))
            save(False)
    else:
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
            futures = {pool.submit(fly, task): k for k, task in todo}
            for fut in cf.as_completed(futures):
                done(futures[fut], fut.result())
                save(False)
    frame = save(True)
    if explain:
        from .mission_explain import acted, write_explanation

        explained = [(tasks[k], rows[k], episodes[k]) for k in sorted(rows) if acted(rows[k])]
        write_explanation(out_dir, study, explained, command=meta["command"], store_commit=meta["commit"],
                          wall_s=time.perf_counter() - w0, with_study=True)
    return frame


#: The planner of the stores written before studies named their planner (the mission's
#: default then, the only planner those studies flew).
LEGACY_PLANNER = BASE_PLANNER


def read_study(path: str | Path) -> tuple[pd.DataFrame, dict]:
    """A study's rows (:data:`COLUMNS`) and its sidecar (``path`` is the CSV); a store
    without the ``planner`` column gets :data:`LEGACY_PLANNER`."""
    import json

    p = Path(path)
    frame = pd.read_csv(p)
    if "planner" not in frame:
        frame.insert(1, "planner", LEGACY_PLANNER)
    return frame, json.loads(p.with_suffix(".json").read_text())


def _seeds(text: str) -> list[int]:
    try:
        if "-" in text:
            a, b = (int(x) for x in text.split("-", 1))
            if a < 0 or b < a:
                raise ValueError
            return list(range(a, b + 1))
        return [int(x) for x in text.split(",") if int(x) >= 0]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seeds as A-B or a,b,c (integers >= 0), got {text!r}") from None


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ScriptParser(prog="python -m experiments.mission_studies", description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=sorted(STUDIES))
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--seeds", type=_seeds, default=None, help="seeds instead of the study's own (A-B or a,b,c)")
    ap.add_argument("--planners", default=None, help="comma-separated planners instead of the study's own")
    ap.add_argument("--out", type=Path, default=Path("results/mission/studies"))
    ap.add_argument("--resume", action="store_true",
                    help="keep the missions already in the store (same planner, seed, run, size, clock, rate)")
    ap.add_argument("--redo", type=_seeds, default=(),
                    help="with --resume: fly these seeds again even when stored (A-B or a,b,c)")
    ap.add_argument("--explain", action="store_true",
                    help="also write STUDY-unavoidable.csv (python -m experiments.mission_explain) from the missions "
                    "as flown, instead of flying them again (not with --resume)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error("--workers: must be >= 1")
    if args.redo and not args.resume:
        ap.error("--redo: only with --resume")
    if args.explain and args.resume:
        ap.error("--explain: not with --resume (the kept missions are not flown; run mission_explain after)")
    study = STUDIES[args.study]
    if args.planners is not None:
        from planners.registry import available

        names = tuple(p.strip() for p in args.planners.split(",") if p.strip())
        unknown = [p for p in names if p not in available()]
        if not names or unknown:
            ap.error(f"--planners: unknown planner(s) {unknown or args.planners!r}; known: {', '.join(available())}")
        study = dataclasses.replace(study, planners=names)
    args.out.mkdir(parents=True, exist_ok=True)
    frame = run_study(study, args.out, workers=args.workers, seeds=args.seeds, argv=argv, resume=args.resume,
                      redo=args.redo, explain=args.explain)
    print(summarise(frame).to_string(index=False))
    return 0


def summarise(frame: pd.DataFrame) -> pd.DataFrame:
    """One line per (study, planner, n_uavs): missions, clean, collisions, separation losses, worst
    out-of-bounds, minimum clearance, replans per mission, unavoidable (forced, defects),
    fallbacks, missions without a fallback at some check, mean length and arrival, wall time."""
    g = frame.groupby(["study", "planner", "n_uavs"], sort=False)
    return g.agg(
        missions=("seed", "size"), clean=("clean", "sum"), collisions=("collisions", "sum"),
        separation_losses=("separation_losses", "sum"), out_of_bounds_m=("out_of_bounds_m", "max"),
        min_clearance_m=("min_clearance_m", "min"), replans=("replans", "mean"), unavoidable=("unavoidable", "sum"),
        forced=("unavoidable_forced", "sum"), defects=("unavoidable_defects", "sum"), fallbacks=("fallbacks", "sum"),
        no_fallback=("no_fallback", "sum"), mean_length_m=("mean_length_m", "mean"),
        mean_arrival_s=("mean_arrival_s", "mean"), wall_s=("wall_s", "sum"), wall_per_sim_s=("wall_per_sim_s", "mean"),
    ).reset_index()


if __name__ == "__main__":
    sys.exit(main())
