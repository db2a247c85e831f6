"""Where the points of a study run: a ``dask.distributed`` client.

By default a :class:`distributed.LocalCluster` on this machine: one worker process per core, one
thread per worker, and one BLAS thread per worker (:data:`ONE_BLAS_THREAD`, set in
``distributed.nanny.pre-spawn-environ`` so that each worker process has it before NumPy loads:
parallelism comes from the processes, and a result does not depend on the BLAS thread count). Or an
existing cluster, by its scheduler address (``tcp://HOST:PORT``) or a ``distributed.Client``; its
workers need dynopt_lite installed.

Dask is an optional dependency (the ``sweep`` extra); :func:`require_dask` imports it and raises an
ImportError naming the extra when it is absent.
"""

from __future__ import annotations

import contextlib
import logging
import os

#: The extra that installs Dask, as the error message names it.
INSTALL_HINT = 'pip install "dynopt-lite[sweep]"'
#: Environment of every worker process of the default cluster.
ONE_BLAS_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

__all__ = ["INSTALL_HINT", "ONE_BLAS_THREAD", "require_dask", "open_client", "worker_count"]


def require_dask():
    """The ``distributed`` module, or an ImportError that names the extra to install."""
    try:
        import dask  # noqa: F401
        import distributed
    except ImportError as err:
        raise ImportError(f"parameter studies run on Dask, which is not installed: {INSTALL_HINT}") from err
    return distributed


def worker_count() -> int:
    """Cores of this machine available to this process (the default number of workers)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def open_client(client=None, scheduler: str | None = None, workers: int | None = None):
    """A ``distributed.Client`` for the study, closed on exit when opened here.

    Parameters
    ----------
    client : distributed.Client, optional
        Used as is (not closed).
    scheduler : str, optional
        Address of a running scheduler, e.g. ``"tcp://10.0.0.5:8786"``.
    workers : int, optional
        Worker processes of the default LocalCluster (default :func:`worker_count`).
    """
    distributed = require_dask()
    if client is not None and scheduler is not None:
        raise ValueError("give client or scheduler, not both")
    if client is not None:
        if not isinstance(client, distributed.Client):
            raise TypeError(f"client must be a distributed.Client; got {type(client).__name__}")
        yield client
        return
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler:
            raise TypeError(f"scheduler must be an address such as 'tcp://HOST:8786'; got {scheduler!r}")
        try:
            own = distributed.Client(scheduler, timeout="10s")
        except OSError as err:
            raise ValueError(f"scheduler: cannot connect to {scheduler!r}: {err}") from None
        try:
            yield own
        finally:
            own.close()
        return
    import dask

    count = worker_count() if workers is None else workers
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"workers must be an integer >= 1; got {workers!r}")
    with dask.config.set({"distributed.nanny.pre-spawn-environ": dict(ONE_BLAS_THREAD)}):
        cluster = distributed.LocalCluster(
            n_workers=count,
            threads_per_worker=1,
            processes=True,
            env=dict(ONE_BLAS_THREAD),
            dashboard_address=":0",  # any free port: several studies may run on one machine
            silence_logs=logging.ERROR,
        )
    try:
        with distributed.Client(cluster) as own:
            yield own
    finally:
        cluster.close()
