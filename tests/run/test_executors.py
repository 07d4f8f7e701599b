"""Threads per worker: set explicitly in every worker before it loads a library."""

import os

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
