"""Set-up of the embedded cluster's worker processes (a Dask preload module).

A Ctrl-C in a terminal reaches every process of its process group, the embedded cluster's
workers too, and so does a SIGTERM or SIGHUP sent to the group (a job scheduler stopping the
job, a terminal closing). The workers ignore them: the sweep's own process handles them (cancels
the batches, closes the cluster, which stops each worker through Dask's nanny, by SIGKILL if it
does not stop at once, and prints one line), and a worker that died of one first would print
Dask's tracebacks on the way. A worker whose sweep process is gone exits (Dask watches the parent).
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker=None) -> None:
    """Called by Dask in each worker process when it starts."""
    if threading.current_thread() is threading.main_thread():
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            if hasattr(signal, name):
                signal.signal(getattr(signal, name), signal.SIG_IGN)
