"""A Dask worker preload (``LocalCluster(preload=[__name__])``): SIGINT ignored in the
worker process, so that Ctrl-C in a terminal, which signals the whole process group,
interrupts the client alone; the client then closes its workers (``dask.cluster``)."""

from __future__ import annotations

import signal
import threading


def dask_setup(worker: object) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
