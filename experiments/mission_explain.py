"""Every unavoidable situation of a mission study, explained.

``python -m experiments.mission_explain STUDY [--workers N] [--out DIR] [--update-store]`` reads the store
``DIR/STUDY.csv`` of :mod:`experiments.mission_studies`, flies again each of its missions
with an unavoidable situation or a check without a held fallback, checks that it ends
exactly as stored (status, replans, unavoidable situations, clearance, lengths: the store
is of this code; with ``--update-store``
the new outcomes replace the stored ones instead), and writes
``DIR/STUDY-unavoidable.csv``: one row per episode (:func:`experiments.mission.unavoidable.episodes`:
its mechanism, the facts behind it, and the distance to the threat actually flown),
with ``planner, seed, run, n_uavs`` first, and a sidecar ``.json`` (command, commit, date).
Only studies on the evaluation clock can be flown again exactly; a wall- or CPU-clock
mission explains its own situations in its ``unavoidable.csv`` (``uavplan mission``).
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as _dt
import math
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Sequence

import pandas as pd

from .script_args import ScriptParser
from .io import write_csv, write_json
from .mission.unavoidable import EPISODE_COLUMNS
from .mission_studies import STUDIES, Study, explained_row, git_commit, read_study, study_tasks

__all__ = ["explain_task", "explain_study", "acted", "write_explanation", "REPRODUCED", "KEY_COLUMNS", "SUFFIX", "StoreMismatch", "main"]

#: The store columns a mission flown again must reproduce exactly (everything but timings).
REPRODUCED = ("status", "clean", "collisions", "separation_losses", "out_of_bounds_m", "min_clearance_m", "replans",
              "unavoidable", "unavoidable_defects", "fallbacks", "no_fallback", "mean_length_m", "mean_arrival_s")
#: What ``STUDY`` is followed by in the names of its explanation files (``STUDY-unavoidable.csv``, ``.json``).
SUFFIX = "-unavoidable"
#: The columns that name a mission in ``STUDY-unavoidable.csv``.
KEY_COLUMNS = ("planner", "seed", "run", "n_uavs")


class StoreMismatch(RuntimeError):
    """A mission flown again did not end as its store says (the store is of other code)."""


def explain_task(task: tuple) -> tuple[dict, pd.DataFrame]:
    """Fly one study mission (``task`` as in :func:`experiments.mission_studies.mission_row`):
    its study row and its episodes of unavoidable situations."""
    return explained_row(task)


def acted(row: dict) -> bool:
    """Whether the contingency acted in a study mission (its row): an unavoidable situation
    or a check at which the UAV held no fallback. These are the missions explained."""
    return int(row["unavoidable"]) > 0 or int(row["no_fallback"]) > 0


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        fa, fb = float(a), float(b)
        return fa == fb or (math.isnan(fa) and math.isnan(fb))
    return a == b


def _row_key(study: Study, row: dict) -> tuple:
    """A stored row's mission as its task names it: planner, seed, run, size (0 for the paper's mission)."""
    return row["planner"], int(row["seed"]), int(row["run"]), int(row["n_uavs"]) if study.sizes else 0


def _task_key(task: tuple) -> tuple:
    return task[1], int(task[2]), int(task[3]), int(task[6])


def _flown_again(study: Study, frame: pd.DataFrame) -> list[tuple[tuple, dict]]:
    """The tasks of ``study`` whose stored row has an unavoidable situation or a check at
    which the UAV held no fallback (the missions the contingency acted in), with that row."""
    stored = {_row_key(study, r): r for r in frame.to_dict("records")}
    out = []
    for task in study_tasks(study):
        r = stored.get(_task_key(task))
        if r is not None and acted(r):
            out.append((task, r))
    return out


def explain_study(study: Study, out_dir: Path, *, workers: int = 1, argv: Sequence[str] = (),
                  update: bool = False) -> pd.DataFrame:
    """Explain the unavoidable situations of ``study``'s store in ``out_dir`` and write
    ``STUDY-unavoidable.csv`` (and ``.json``) there.

    The missions flown again are those with an unavoidable situation or a check without
    a held fallback. With ``update``, they replace their rows in the store instead of
    having to match them (after a change that acts only there: a mission with neither
    never reaches it, so its stored row stays that of this code); the store's sidecar then
    records the commit and how many rows changed.

    Raises
    ------
    ValueError
        The study is not on the evaluation clock, or has no store.
    StoreMismatch
        A mission flown again did not end as stored.
    """
    if study.clock != "evaluations":
        raise ValueError(f"study {study.name!r} is on the {study.clock} clock: its missions cannot be flown again "
                         "exactly (each wall- or CPU-clock mission writes its own unavoidable.csv)")
    store = Path(out_dir) / f"{study.name}.csv"
    if not store.is_file():
        raise ValueError(f"no store {store}: run python -m experiments.mission_studies {study.name} first")
    frame, stored_meta = read_study(store)
    todo = _flown_again(study, frame)
    w0 = time.perf_counter()
    results = _fly_all([t for t, _ in todo], workers)
    changed = 0
    for (task, stored), (row, _) in zip(todo, results):
        diff = [c for c in REPRODUCED if not _same(row[c], stored[c])]
        changed += bool(diff)
        if diff and not update:
            raise StoreMismatch(f"{study.name}: {task[1]} seed {task[2]} (n_uavs {task[6]}) does not end as stored in "
                                f"{', '.join(f'{c} ({row[c]!r} != {stored[c]!r})' for c in diff)}: rerun the study")
    if update:
        _update_store(store, frame, stored_meta, study, todo, [row for row, _ in results], changed)
    return write_explanation(out_dir, study, [(task, row, ep) for (task, _), (row, ep) in zip(todo, results)],
                             command=" ".join(["python -m experiments.mission_explain", *argv]),
                             store_commit=stored_meta.get("commit", "unknown"), wall_s=time.perf_counter() - w0,
                             update=update, changed=changed)


def write_explanation(out_dir: Path, study: Study, explained: Sequence[tuple[tuple, dict, pd.DataFrame]], *,
                      command: str, store_commit: str, wall_s: float, update: bool = False, changed: int = 0,
                      with_study: bool = False) -> pd.DataFrame:
    """Write ``DIR/STUDY-unavoidable.csv`` (the episodes of the ``explained`` missions, each
    ``(task, row, episodes)``, keyed by :data:`KEY_COLUMNS`) and its sidecar ``.json``
    (``command``, commit, ``store_commit``, date, missions, ``update``, ``changed``,
    ``with_study``: explained as the study flew them, not flown again); returns the episodes."""
    parts = []
    for task, row, ep in explained:
        keys = dict(zip(KEY_COLUMNS, (task[1], int(task[2]), int(task[3]), int(row["n_uavs"]))))
        parts.append(ep.assign(**keys)[list(KEY_COLUMNS) + list(EPISODE_COLUMNS)])
    out = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=list(KEY_COLUMNS) + list(EPISODE_COLUMNS))
    write_csv(Path(out_dir) / f"{study.name}{SUFFIX}.csv", out)
    write_json(Path(out_dir) / f"{study.name}{SUFFIX}.json", {
        "study": study.name, "command": command, "commit": git_commit(), "store_commit": store_commit,
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "missions": len(explained),
        "update": bool(update), "changed": int(changed), "with_study": bool(with_study),
        "episodes": len(out), "situations": int(out["situations"].sum()) if len(out) else 0, "wall_s": float(wall_s)})
    return out


def _update_store(store: Path, frame: pd.DataFrame, meta: dict, study: Study, todo: list, rows: list[dict],
                  changed: int) -> None:
    """Write ``rows`` (the missions of ``todo`` flown again) over their stored rows."""
    index = {_row_key(study, r): i for i, r in enumerate(frame.to_dict("records"))}
    frame = frame.copy()
    for (task, _), row in zip(todo, rows):
        i = index[_task_key(task)]
        for c, v in row.items():
            frame.at[frame.index[i], c] = v
    write_csv(store, frame)
    updates = list(meta.get("updated", [])) + [{"commit": git_commit(), "missions": len(rows), "changed": changed,
                                                "why": "missions with an unavoidable situation or "
                                                "a check without a held fallback flown again"}]
    write_json(store.with_suffix(".json"), {**meta, "updated": updates})


def _fly_all(tasks: list[tuple], workers: int) -> list[tuple[dict, pd.DataFrame]]:
    if workers == 1 or len(tasks) <= 1:
        return [explain_task(t) for t in tasks]
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx) as pool:
        return list(pool.map(explain_task, tasks))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ScriptParser(prog="python -m experiments.mission_explain", description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=sorted(STUDIES))
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--out", type=Path, default=Path("results/mission/studies"), help="the store directory")
    ap.add_argument("--update-store", action="store_true",
                    help="write the missions flown again over their stored rows instead of requiring them to match "
                    "(after a change that acts only in unavoidable situations)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error("--workers: must be >= 1")
    try:
        out = explain_study(STUDIES[args.study], args.out, workers=args.workers, argv=argv, update=args.update_store)
    except (ValueError, StoreMismatch) as exc:
        ap.exit(2, f"python -m experiments.mission_explain: error: {exc}\n")
    if len(out):
        print(out.groupby(["planner", "mechanism"]).agg(episodes=("uav", "size"), situations=("situations", "sum"),
                                                         kept=("kept", "sum")).reset_index().to_string(index=False))
    else:
        print(f"{args.study}: no unavoidable situation")
    return 0


if __name__ == "__main__":
    sys.exit(main())
