"""One executor interface (``concurrent.futures.Executor``) for every stage.

* serial (``workers <= 1``): runs each task when submitted, in this process;
* a local process pool (``workers = N``, spawn context: no fork after torch/GL imports), kept
  for the next stage inside :func:`keep_workers`;
* Dask distributed: ``scheduler="tcp://host:8786"`` connects to a cluster,
  ``local_cluster=True`` starts an in-process ``LocalCluster`` (``pip install 'lgnprep[dask]'``).
  ``Client.get_executor()`` is itself a ``concurrent.futures.Executor``.
"""

import contextlib
import os
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from multiprocessing import get_context

from lgnprep.errors import LgnprepError

#: The thread pools a worker's libraries size from the environment: libigl (winding numbers,
#: distances), OpenMP (embree, pymeshlab), the BLAS behind numpy, and PyTorch's.
#: Thread-pool sizes read from the environment: libigl, OpenMP, BLAS, numexpr, and Mesa's
#: llvmpipe (the software OpenGL of the RGB image).
THREAD_VARIABLES = ("IGL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMEXPR_NUM_THREADS", "LP_NUM_THREADS")


def cores():
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def threads_per_worker(workers, threads=0):
    """Threads each worker uses: ``threads`` when given (> 0), else the cores shared out
    (``cores // workers``, at least 1: one per worker when there are as many workers as cores)."""
    return int(threads) if threads and threads > 0 else max(1, cores() // max(1, workers))


def limit_threads(threads):
    """Size every library's thread pool to ``threads`` in this process. Environment variables
    take effect where a library has not started its pool yet (a fresh worker: this is its
    initializer); PyTorch's is set directly if it is loaded."""
    for name in THREAD_VARIABLES:
        os.environ[name] = str(threads)
    import sys

    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)


#: The local process pools kept while :func:`keep_workers` is active, by (workers, threads).
_KEPT = None


@contextlib.contextmanager
def keep_workers():
    """Within this block, a local process pool is started once and handed to every stage that
    asks for the same workers and threads (``lgnprep run``'s data stages: a spawned worker
    spends about a second importing before its first task); shut down when the block ends.
    Nested blocks share the outer one's pools."""
    global _KEPT
    if _KEPT is not None:
        yield
        return
    _KEPT = {}
    try:
        yield
    finally:
        pools, _KEPT = _KEPT, None
        for pool in pools.values():
            pool.shutdown()


def _process_pool(workers, threads):
    return ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=limit_threads,
                               initargs=(threads,))


class SerialExecutor(Executor):
    """Runs every task at submission, in this process (deterministic order, easy to debug)."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(error)
        return future


@contextlib.contextmanager
def make_executor(workers=1, scheduler=None, local_cluster=False, processes=False, threads=0):
    """Context manager yielding an Executor (see the module docstring). ``threads``: per local
    worker (:func:`threads_per_worker`; the default shares the cores out), set in each worker
    before it imports anything; the serial executor sets them in this process when given."""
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
        if threads and threads > 0:
            limit_threads(int(threads))
        yield SerialExecutor()
    elif _KEPT is not None:
        key = (workers, threads_per_worker(workers, threads))
        if key not in _KEPT:
            _KEPT[key] = _process_pool(*key)
        yield _KEPT[key]
    else:
        with _process_pool(workers, threads_per_worker(workers, threads)) as pool:
            yield pool


def as_finished(executor, tasks, progress=None):
    """Submit ``tasks`` (``[(label, fn, args), ...]``) and yield ``(label, future)`` as each
    finishes; the caller takes ``future.result()``. With the serial executor each task runs as
    it is submitted, so it is yielded at once and the next is submitted only then: a progress
    line comes after every task, not after all of them. ``progress``: a
    :class:`~lgnprep.run.progress.Progress`, told which labels are in hand."""
    pending, submitting = {}, []
    if progress is not None:
        progress.working(lambda: submitting + [label for future, label in list(pending.items())
                                               if _running(future)])
    for label, fn, args in tasks:
        submitting[:] = [label]
        future = executor.submit(fn, *args)
        submitting[:] = []
        if future.done() and isinstance(executor, SerialExecutor):
            yield label, future
        else:
            pending[future] = label
    for future in as_completed(list(pending)):
        label = pending.pop(future)
        yield label, future


def _running(future):
    try:
        return future.running()
    except Exception:  # noqa: BLE001 - a Dask future may not tell
        return False
