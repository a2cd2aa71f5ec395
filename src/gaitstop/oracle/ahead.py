"""Plans computed ahead over many inputs: serially, or on a Dask LocalCluster, with a progress bar.

The recovery library and the stop table each ask a slow solver about many
independent inputs; :func:`map_ahead` runs them in this process or on worker
processes, one shared (large) argument sent to every worker once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from gaitstop.errors import SettingError


def map_ahead(
    function: Callable,
    shared: object,
    jobs: Sequence[tuple],
    *,
    workers: int = 1,
    progress: bool = True,
    unit: str = "job",
) -> list:
    """``[function(shared, *job) for job in jobs]``, in order.

    Parameters
    ----------
    function : callable
        Importable by worker processes (a module-level function).
    shared : object
        The first argument of every call (scattered to each worker once).
    jobs : sequence of tuple
        The remaining arguments of each call.
    workers : int
        1: in this process; more: a Dask LocalCluster of that many processes
        (one thread each, no dashboard).
    progress : bool
        A progress bar on stderr.
    unit : str
        The bar's name of a job.

    Raises
    ------
    SettingError
        ``workers`` is not a whole number >= 1.
    """
    from tqdm import tqdm

    if not (isinstance(workers, int | np.integer) and workers >= 1):
        raise SettingError("workers", workers, "a whole number >= 1")
    results: list = [None] * len(jobs)
    with tqdm(total=len(jobs), unit=unit, disable=not progress) as bar:
        if workers == 1:
            for index, job in enumerate(jobs):
                results[index] = function(shared, *job)
                bar.update(1)
            return results
        from distributed import Client, LocalCluster, as_completed

        with (
            LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster,
            Client(cluster) as client,
        ):
            scattered = client.scatter(shared, broadcast=True)
            futures = {
                client.submit(function, scattered, *job, pure=False): index
                for index, job in enumerate(jobs)
            }
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                bar.update(1)
    return results
