"""Dask clients: a local cluster on this machine, or a connection to an existing scheduler."""
from __future__ import annotations

import contextlib
from typing import Iterator

LOCAL_HOST = "127.0.0.1"


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, n_workers: int = 2) -> Iterator["Client"]:
    """A Dask client for the duration of a ``with`` block.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:port``). Without it a local cluster is
        started: ``n_workers`` worker processes of one thread each (the runs are CPU-bound
        Python), scheduler and workers on 127.0.0.1, closed again on exit.
    n_workers : int
        Workers of the local cluster.

    Yields
    ------
    distributed.Client
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                      host=LOCAL_HOST, dashboard_address=f"{LOCAL_HOST}:0") as cluster, \
            Client(cluster) as client:
        yield client
