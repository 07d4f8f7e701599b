"""One executor interface (``concurrent.futures.Executor``) for every stage.

* serial (``workers <= 1``): runs each task when submitted, in this process;
* a local process pool (``workers = N``, spawn context: no fork after torch/GL imports);
* Dask distributed: ``scheduler="tcp://host:8786"`` connects to a cluster,
  ``local_cluster=True`` starts an in-process ``LocalCluster`` (``pip install 'lgnprep[dask]'``).
  ``Client.get_executor()`` is itself a ``concurrent.futures.Executor``.
"""

import contextlib
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from multiprocessing import get_context

from lgnprep.errors import LgnprepError


class SerialExecutor(Executor):
    """Runs every task at submission, in this process (deterministic order, easy to debug)."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(error)
        return future


@contextlib.contextmanager
def make_executor(workers=1, scheduler=None, local_cluster=False, processes=False):
    """Context manager yielding an Executor (see the module docstring)."""
    if scheduler or local_cluster:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise LgnprepError("Dask is not installed: pip install 'lgnprep[dask]' (dask[distributed])")
        if scheduler:
            client = Client(scheduler)
            cluster = None
        else:
            cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=processes,
                                   dashboard_address=None)
            client = Client(cluster)
        try:
            yield client.get_executor(pure=False)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    elif workers <= 1:
        yield SerialExecutor()
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            yield pool
