"""Where route jobs run: in line (the headless loop, a lockstep stack) or on one thread of their own
(a planner that drives on while a route is planned). Both hand back a ``concurrent.futures.Future``,
so the mission supervisor treats them alike. Pure Python: no rclpy."""

from __future__ import annotations

import itertools
import queue
import threading
from concurrent.futures import Future


class InlineWorker:
    """Runs each job at once, in the caller's thread: the future it returns is already done."""

    inline = True

    def submit(self, fn, *args, background: bool = False, **kwargs) -> Future:
        future: Future = Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # handed to whoever reads the future, as an executor does
            future.set_exception(exc)
        return future

    def shutdown(self, timeout: float = 10.0) -> None:
        pass


class RouteThread:
    """One daemon thread that runs route jobs in turn and hands back Futures; a ``background`` job
    (building the route optimiser's problems) runs only when no other job waits.

    Not a ThreadPoolExecutor: the interpreter joins its workers at exit without a bound, and a route
    solve can take several seconds of IPOPT (more on a loaded machine). :meth:`shutdown` drops the
    jobs not started and waits a bounded time for the running one (a process that exits while this
    thread is inside CasADi crashes). The jobs are pure computations; dropping one loses nothing.
    """

    inline = False

    def __init__(self) -> None:
        self._jobs: queue.PriorityQueue = queue.PriorityQueue()
        self._order = itertools.count()
        self._thread = threading.Thread(target=self._run, name="route", daemon=True)
        self._thread.start()

    def submit(self, fn, *args, background: bool = False, **kwargs) -> Future:
        future: Future = Future()
        self._jobs.put((1 if background else 0, next(self._order), (future, fn, args, kwargs)))
        return future

    def shutdown(self, timeout: float = 10.0) -> None:
        """Drop the jobs not started and wait (at most ``timeout`` s) for the running one: a process
        that exits with this thread inside CasADi crashes."""
        self._jobs.put((-1, next(self._order), None))
        self._thread.join(timeout)

    def _run(self) -> None:
        while (item := self._jobs.get()[2]) is not None:
            future, fn, args, kwargs = item
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(*args, **kwargs))
            except BaseException as exc:  # handed to whoever reads the future, as an executor does
                future.set_exception(exc)
