"""Atomic file output: a result file is either complete or absent, never half-written.

Every failure to write (a read-only mount, a full disk, a path under a regular file)
is an :class:`OutputError` naming the path and the reason, which the command line
reports in one line with exit status 2. :func:`ensure_out_dir` checks that ``--out``
can be written before a command starts its work, and :func:`remove_if_left_empty`
takes away the folders a failing command created and left empty.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator

__all__ = [
    "OutputError",
    "atomic_path",
    "write_text",
    "write_json",
    "write_csv",
    "save_figure",
    "ensure_out_dir",
    "first_missing",
    "remove_if_left_empty",
]


class OutputError(OSError, ValueError):
    """A result file or output folder that cannot be written; the message names the path and the reason.

    An ``OSError`` (it is one) and a ``ValueError``, so that callers that reported a bad ``--out``
    as a ``ValueError`` before it existed keep doing so.
    """


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


@contextlib.contextmanager
def _writing(path: Path) -> Iterator[None]:
    """Turn an ``OSError`` raised while writing ``path`` into an :class:`OutputError`."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {_reason(exc)}") from exc


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    Any ``OSError`` (in creating the folder, the temporary file, in the caller's writing
    or in the rename) is raised as an :class:`OutputError` naming ``path``.
    """
    target = Path(path)
    with _writing(target):
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp" + target.suffix, dir=target.parent)
        os.close(fd)
        tmp_path = Path(tmp)
        try:
            yield tmp_path
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600 files; results are for sharing
            os.replace(tmp_path, target)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp_path.unlink()
            raise


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    return str(o)


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as indented JSON (non-finite floats become ``null``)."""
    def clean(x: Any) -> Any:
        if isinstance(x, float) and (x != x or x in (float("inf"), float("-inf"))):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    return write_text(path, json.dumps(clean(data), indent=2, default=_default) + "\n")


def write_csv(path: str | os.PathLike[str], frame: Any, **kwargs: Any) -> Path:
    """Write a pandas DataFrame to CSV atomically (no index by default)."""
    kwargs.setdefault("index", False)
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, **kwargs)
    return Path(path)


def save_figure(path: str | os.PathLike[str], fig: Any, **kwargs: Any) -> Path:
    """Save a matplotlib figure atomically and close it."""
    import matplotlib.pyplot as plt

    kwargs.setdefault("dpi", 120)
    kwargs.setdefault("bbox_inches", "tight")
    target = Path(path)
    try:
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format=target.suffix.lstrip(".") or "png", **kwargs)
    finally:
        plt.close(fig)
    return target


def ensure_out_dir(path: str | os.PathLike[str]) -> Path:
    """Create the output folder (and parents) and check that a file can be written in it.

    Commands call it after validating their input and before any work, so that an
    unwritable ``--out`` fails at once, not after the planner ran.

    Raises
    ------
    OutputError
        If ``path`` is a file, cannot be created (a parent is a regular file, a
        read-only mount, no permission) or is not writable.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"--out {p}: exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {p}: cannot create the folder: {_reason(exc)}") from exc
    try:
        fd, probe = tempfile.mkstemp(prefix=".uavplan-probe-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"--out {p}: not writable: {_reason(exc)}") from exc
    return p


def first_missing(path: str | os.PathLike[str]) -> Path | None:
    """The outermost folder of ``path`` that does not exist yet (``path`` itself or a parent), or None."""
    p = Path(path).absolute()
    missing = None
    for q in (p, *p.parents):
        if q.exists():
            break
        missing = q
    return missing


def remove_if_left_empty(path: str | os.PathLike[str], top: Path | None) -> None:
    """Remove ``path`` and its parents up to ``top`` (from :func:`first_missing`, taken before the
    command ran) where they are empty folders: what a failing command created and left empty."""
    if top is None:
        return
    p = Path(path).absolute()
    for q in (p, *p.parents):
        if not (q == top or top in q.parents):
            return
        with contextlib.suppress(OSError):  # not empty, not a folder, gone: leave it
            q.rmdir()
        if q == top:
            return


def run_writers(writers: list[Callable[[], Any]]) -> None:
    """Run output writers in order (each is atomic on its own)."""
    for w in writers:
        w()
