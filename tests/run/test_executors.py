"""Threads per worker: set explicitly in every worker before it loads a library."""

import os

import pytest

from lgnprep.run.executors import THREAD_VARIABLES, cores, make_executor, threads_per_worker


def _thread_settings():
    return {name: os.environ.get(name) for name in THREAD_VARIABLES}


def test_threads_default_to_the_cores_shared_out():
    assert threads_per_worker(1) == cores()
    assert threads_per_worker(2) == max(1, cores() // 2)
    assert threads_per_worker(64) == 1
    assert threads_per_worker(2, threads=3) == 3


def test_every_worker_gets_its_thread_count_before_it_imports_anything():
    with make_executor(2, threads=1) as pool:
        seen = [pool.submit(_thread_settings).result() for _ in range(4)]
    assert all(settings == {name: "1" for name in THREAD_VARIABLES} for settings in seen)
    with make_executor(2, threads=3) as pool:
        assert pool.submit(_thread_settings).result()["IGL_NUM_THREADS"] == "3"


def _pid_after_a_moment():
    import time

    time.sleep(0.2)  # long enough that both workers take one
    return os.getpid()


def test_kept_workers_serve_every_stage_of_a_run_and_stop_after_it():
    from lgnprep.run.executors import keep_workers

    with keep_workers():
        with make_executor(2, threads=1) as pool:
            first = {f.result() for f in [pool.submit(_pid_after_a_moment) for _ in range(4)]}
        with make_executor(2, threads=1) as again:  # the next stage
            assert again is pool
            second = {f.result() for f in [again.submit(_pid_after_a_moment) for _ in range(4)]}
            with keep_workers():  # nested: the outer block's pools
                with make_executor(2, threads=1) as inner:
                    assert inner is pool
        with make_executor(2, threads=3) as other:  # other threads: another pool
            assert other is not pool
            assert other.submit(_thread_settings).result()["IGL_NUM_THREADS"] == "3"
        assert first == second and len(first) == 2 and os.getpid() not in first
    with pytest.raises(RuntimeError, match="shutdown"):  # stopped with the block
        pool.submit(os.getpid)
    with make_executor(2, threads=1) as fresh:  # outside: a new pool per call, as before
        assert fresh is not pool
        assert not {fresh.submit(_pid_after_a_moment).result() for _ in range(2)} & first
