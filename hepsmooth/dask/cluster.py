"""The Dask client of a partitioned run: the caller's, or a ``LocalCluster`` started here.

A cluster started here runs its worker processes with SIGINT ignored (the preload
:mod:`hepsmooth.dask.worker_setup`) and their logging at errors only, so that Ctrl-C in a
terminal (which signals the whole process group) interrupts the client alone and the client
closes the workers; and when the run is interrupted, the teardown's expected noise
(``CommClosedError`` lines, asyncio's "Task exception was never retrieved") is not
printed: the caller sees its own one-line message (issue 26 item 14).
"""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import signal
from collections.abc import Iterator
from typing import Any

#: Loggers that report a cluster's teardown after an interruption.
TEARDOWN_LOGGERS = ("distributed", "asyncio", "tornado")
#: The workers started here log errors only: their warnings are about tasks that the
#: client cancelled (an interrupted run), which the client reports itself.
WORKER_ENVIRONMENT = {"DASK_LOGGING__DISTRIBUTED": "error"}
WORKER_PRELOAD = "hepsmooth.dask.worker_setup"


@contextlib.contextmanager
def local_client(client: Any, workers: int) -> Iterator[Any]:
    """``client`` itself, or a ``distributed.Client`` of a new ``LocalCluster`` of
    ``workers`` single-threaded worker processes, closed on exit."""
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    quiet = _Quiet(TEARDOWN_LOGGERS)
    try:
        with _worker_environment(WORKER_ENVIRONMENT), _sigint_blocked():
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", preload=[WORKER_PRELOAD])  # fmt: skip
    except BaseException as exc:
        if not isinstance(exc, Exception):  # interrupted while starting: the half-started
            quiet.start()  # cluster is closed at exit, noisily; it stays quiet until then
        raise
    try:
        with cluster, Client(cluster) as c:
            try:
                yield c
            except BaseException:
                quiet.start()  # before the client and the cluster close
                raise
    finally:
        if quiet.on:
            gc.collect()  # asyncio reports unretrieved task errors when they are collected
            quiet.stop()


@contextlib.contextmanager
def _worker_environment(env: dict[str, str]) -> Iterator[None]:
    """``env`` set while the worker processes start (they inherit it), then restored."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update({k: v for k, v in env.items() if saved[k] is None})  # the caller's win
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    """SIGINT blocked (held pending, not lost) while the cluster starts: the threads and
    processes started meanwhile inherit the block, so a worker process cannot be stopped
    by Ctrl-C while it imports (before its preload ignores SIGINT); on exit a Ctrl-C that
    came meanwhile is delivered here."""
    if not hasattr(signal, "pthread_sigmask"):  # not on Windows
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class _Quiet:
    """Loggers silenced from :meth:`start` to :meth:`stop` (their levels then restored)."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.loggers = [logging.getLogger(n) for n in names]
        self.levels = [lg.level for lg in self.loggers]
        self.on = False

    def start(self) -> None:
        self.on = True
        for lg in self.loggers:
            lg.setLevel(logging.CRITICAL + 1)

    def stop(self) -> None:
        for lg, level in zip(self.loggers, self.levels, strict=True):
            lg.setLevel(level)
        self.on = False
