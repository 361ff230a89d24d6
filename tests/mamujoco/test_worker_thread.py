"""The worker thread runs its job once per start, hands back errors and ends on close."""

from __future__ import annotations

import gc
import threading

import pytest

from mcgd_envs.mamujoco.worker_thread import WorkerThread


class Counter:
    def __init__(self):
        self.count = 0
        self.thread_names = set()

    def bump(self):
        self.count += 1
        self.thread_names.add(threading.current_thread().name)


def test_each_start_runs_the_job_once_in_the_worker():
    counter = Counter()
    worker = WorkerThread(counter.bump)
    for expected in range(1, 4):
        worker.start()
        worker.wait()
        assert counter.count == expected
    assert counter.thread_names == {"mujoco-worlds"}
    worker.close()
    worker.close()  # idempotent


def test_an_error_in_the_job_is_raised_by_wait_and_the_worker_keeps_serving():
    class Failing:
        calls = 0

        def run(self):
            self.calls += 1
            if self.calls == 1:
                raise ValueError("boom")

    job = Failing()
    worker = WorkerThread(job.run)
    worker.start()
    with pytest.raises(ValueError, match="boom"):
        worker.wait()
    worker.start()
    worker.wait()
    assert job.calls == 2
    worker.close()


def test_the_thread_does_not_keep_its_owner_alive():
    counter = Counter()
    worker = WorkerThread(counter.bump)
    del counter
    gc.collect()
    worker.start()  # the job's owner is gone: the thread ends instead of running it
    worker._thread.join(timeout=5)
    assert not worker._thread.is_alive()
