"""Where a sweep runs: a local cluster of worker processes, or a dask.distributed cluster a lab
already has (``tcp://HOST:PORT``). One thread per worker process: the model is NumPy-bound."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from benchrig.errors import InputError

#: How long to wait for an existing scheduler before giving up.
CONNECT_TIMEOUT_S = 10.0


def default_workers() -> int:
    """Worker processes of a local cluster: one per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def distributed() -> Any:
    """The ``distributed`` package (imported late: it is heavy; typed ``Any``: it is untyped)."""
    import distributed as dd

    return dd


@contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: on ``scheduler`` if given, else on a local cluster of
    ``workers`` processes (default: one per core), closed (workers too) on every exit path."""
    dd = distributed()
    if scheduler is not None:
        try:
            client = dd.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as err:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({err})") from err
        try:
            yield client
        finally:
            client.close()
        return
    cluster = dd.LocalCluster(
        n_workers=workers or default_workers(),
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = dd.Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def worker_count(client: Any) -> int:
    """Workers the client's scheduler has now."""
    return len(client.nthreads())
