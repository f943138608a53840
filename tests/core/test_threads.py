"""core.threads: worker pools are not nested (a job on a worker thread runs its own blocks serially)."""

import threading

import pytest

from blender_manifold_bezier.core import threads

pytestmark = pytest.mark.numpy_only


def test_a_job_on_a_worker_thread_gets_no_pool_of_its_own(monkeypatch):
    monkeypatch.setattr(threads, "THREADS", 2)
    assert threads.workers(10) == 2  # on the caller's thread: a pool

    def job(_item):
        inner = threads.run(lambda _x: threading.current_thread().name, range(4))
        return threading.current_thread().name, threads.workers(10), inner

    results = threads.run(job, range(2))
    outer_names = {name for name, _count, _inner in results}
    assert all(name != threading.main_thread().name for name in outer_names)
    assert [count for _name, count, _inner in results] == [1, 1]
    # the nested run stayed on the worker thread that called it
    assert all(set(inner) == {name} for name, _count, inner in results)
    assert threads.workers(10) == 2  # and the caller's thread is not marked


def test_results_keep_their_order(monkeypatch):
    monkeypatch.setattr(threads, "THREADS", 2)
    assert threads.run(lambda x: x * x, range(7)) == [x * x for x in range(7)]
