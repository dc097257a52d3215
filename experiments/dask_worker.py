"""The Dask worker plugin of the harness (imported only with ``--executor dask``).

A ``LocalCluster`` started by :class:`experiments.harness.DaskExecutor` runs its nannies
in the sweep's own process and starts each worker process from a thread that lives as
long as that worker, so the sweep's process is every worker's parent. ``distributed``
already ends a worker whose parent is gone (a thread waiting on a pipe, which needs the
GIL); :class:`ExitWithParent` adds the kernel's parent-death signal and the harness's
watchdog (:func:`experiments.harness.exit_with_parent`), also in workers that a nanny
restarts.
"""

from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin

from .harness import exit_with_parent

__all__ = ["ExitWithParent"]


class ExitWithParent(WorkerPlugin):
    """Make each worker exit when the process ``parent_pid`` is no longer its parent.

    Parameters
    ----------
    parent_pid : int
        The pid of the process that holds the ``LocalCluster`` (``os.getpid()`` there).
    """

    name = "uavplan-exit-with-parent"

    def __init__(self, parent_pid: int) -> None:
        self.parent_pid = int(parent_pid)

    def setup(self, worker) -> None:  # noqa: D401 - Dask's hook
        """Called by Dask in each worker process when the plugin is registered or the worker starts."""
        exit_with_parent(self.parent_pid)
