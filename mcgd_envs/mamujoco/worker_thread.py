"""A second thread that runs one job on request, for stepping half of the worlds at a time.

``mujoco.mj_step`` runs without the GIL, so two threads each stepping their own worlds use two
cores. The hand-over uses two bare locks rather than a ``ThreadPoolExecutor``: waking a thread
is the cost that matters at the scale of one step (on the 2-core machines this suite targets a
lock round trip takes ~50 us, an executor's submit/result ~100 us).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable


class WorkerThread:
    """Runs ``job()`` in a daemon thread each time :meth:`start` is called.

    The thread holds ``job`` only weakly (pass a bound method: ``weakref.WeakMethod`` keeps it),
    so an owner that is garbage collected without :meth:`close` is not kept alive by it.

    >>> worker = WorkerThread(lambda: None)
    >>> worker.start(); worker.wait(); worker.close()
    """

    def __init__(self, job: Callable[[], None]):
        self._job = weakref.WeakMethod(job) if hasattr(job, "__self__") else lambda: job
        self._go = threading.Lock()
        self._go.acquire()
        self._done = threading.Lock()
        self._done.acquire()
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._serve, daemon=True, name="mujoco-worlds")
        self._thread.start()

    def start(self) -> None:
        """Lets the thread run the job once; pair every call with :meth:`wait`."""
        self._go.release()

    def wait(self) -> None:
        """Blocks until the job has run; re-raises its exception, if any."""
        self._done.acquire()
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def close(self) -> None:
        """Ends the thread (idempotent)."""
        if not self._closed:
            self._closed = True
            self._go.release()
            self._thread.join()

    def _serve(self) -> None:
        while True:
            self._go.acquire()
            job = self._job()
            if self._closed or job is None:
                return
            try:
                job()
            except BaseException as error:  # handed to the waiting thread
                self._error = error
            self._done.release()
