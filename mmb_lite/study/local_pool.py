"""``--jobs N``: the runs of a study in worker processes on this machine."""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterable, Iterator

from .worker import lost, run_cell


def _watch_driver(pid: int) -> None:
    """Worker initializer: exit when the driver is gone (``kill -9`` of the driver leaves no orphans)."""
    def watch():
        while True:
            time.sleep(1.0)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:
                pass
    threading.Thread(target=watch, daemon=True, name="mmb-lite-driver-watch").start()


class LocalPool:
    """``jobs`` worker processes on this machine, at most ``jobs`` runs in flight.

    A worker that dies (``kill -9``, out of memory) breaks the pool: the runs then in
    flight are recorded as failed, a new pool takes the rest.
    """

    name = "local pool"

    def __init__(self, jobs: int | None = None):
        self.jobs = max(1, int(jobs or os.cpu_count() or 1))

    def __enter__(self) -> "LocalPool":
        return self

    def __exit__(self, *exc) -> None:
        pass

    def describe(self) -> str:
        return f"{self.jobs} local process{'es' if self.jobs > 1 else ''}"

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.jobs, initializer=_watch_driver, initargs=(os.getpid(),))

    def run(self, tasks: Iterable[dict], work: Callable[[dict], dict] | None = None) -> Iterator[dict]:
        """The outcome of ``work(task)`` (default :func:`run_cell`) for every task, as they finish."""
        work = work or run_cell
        todo = list(tasks)[::-1]
        inflight: dict = {}
        pool = self._pool()
        try:
            while todo or inflight:
                while todo and len(inflight) < self.jobs:
                    t = todo.pop()
                    inflight[pool.submit(work, t)] = t
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                finished = [(fut, inflight.pop(fut)) for fut in done]
                broken = any(isinstance(fut.exception(), BrokenProcessPool) for fut, _ in finished)
                # refill the freed workers before the driver reads and tabulates the results,
                # so that no worker waits for the driver
                while not broken and todo and len(inflight) < self.jobs:
                    t = todo.pop()
                    inflight[pool.submit(work, t)] = t
                for fut, t in finished:
                    if isinstance(fut.exception(), BrokenProcessPool):
                        yield lost(t, "the worker process died (killed, or out of memory)")
                    else:
                        yield fut.result()
                if broken:
                    for t in inflight.values():
                        yield lost(t, "the worker process died (killed, or out of memory)")
                    inflight.clear()
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = self._pool()
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
