"""The campaign's trials on a Dask cluster (a dask.distributed Client).

The campaign fails (:class:`.trials.CampaignError`) when the scheduler has had no worker
(or has not answered) for ``no_worker_timeout_s``, or when the client loses the
connection; a trial whose worker fails becomes an "error" row.
"""

from __future__ import annotations

import time

from .rows import error_row
from .trials import CampaignError, run_trial


def run_dask(client, tasks, emit, no_worker_timeout_s: float) -> None:
    """Run the tasks on the client's cluster; CampaignError when the scheduler has had no
    worker (or has not answered) for no_worker_timeout_s seconds."""
    from distributed import as_completed as dask_completed

    futures = {client.submit(run_trial, task, pure=False): task for task in tasks}
    pending = dask_completed(list(futures))
    poll_s = min(1.0, max(0.05, no_worker_timeout_s / 5))
    alone_since, checked = None, 0.0
    while not pending.is_empty():
        ready = pending.next_batch(block=False)
        for future in ready:
            if future.cancelled():  # the client cancels every future when it loses the link
                raise CampaignError("the Dask client lost the connection to the scheduler")
            emit(_result_orerror_row(future, futures[future]))
        if ready:
            continue
        now = time.monotonic()
        if now - checked >= poll_s:
            checked = now
            workers = _dask_workers(client, poll_s)
            if workers:
                alone_since = None
            else:
                alone_since = now if alone_since is None else alone_since
                if now - alone_since >= no_worker_timeout_s:
                    raise CampaignError(("the Dask scheduler has had no worker" if workers == 0
                                         else "the Dask scheduler has not answered")
                                        + f" for {no_worker_timeout_s:g} s")
        time.sleep(min(0.05, poll_s))


def _dask_workers(client, timeout_s: float) -> int | None:
    """The number of workers the scheduler has, None when it does not answer in time."""
    try:
        return len(client.nthreads(callback_timeout=timeout_s))
    except Exception:  # noqa: BLE001 (a lost scheduler: OSError, TimeoutError, CommClosed)
        return None


def _result_orerror_row(future, task) -> dict:
    """The future's row, or an "error" row when the worker itself failed (e.g. died)."""
    try:
        return future.result()
    except Exception as error:  # noqa: BLE001
        return error_row(task, error)


