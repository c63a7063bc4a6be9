"""Worker processes that never outlive the run that started them.

A pool's spawned worker that outlives its main process goes on solving and writes rows into a study
folder whose lock is already free, where a later run then reads them as its own. So:

- every pool worker starts with :func:`worker_initializer`: Ctrl-C is the main process's to handle,
  and the worker is killed the moment its parent dies (SIGKILL included), by Linux's parent-death
  signal (``prctl(PR_SET_PDEATHSIG)``), elsewhere by a thread that watches its parent's pid;
- SIGTERM to the main process is handled as Ctrl-C is (:func:`sigterm_as_interrupt`): it raises
  :class:`Terminated`, a ``KeyboardInterrupt``, so the code that stops the workers on Ctrl-C runs
  (the finished work kept), and the command exits 143;
- :func:`stop` ends a pool's workers at once instead of waiting for their tasks.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from types import FrameType
from typing import Any

#: prctl's option for the signal a process gets when its parent exits (linux/prctl.h)
_PR_SET_PDEATHSIG = 1
#: how often a worker without a parent-death signal looks for its parent, s
_WATCH_PERIOD = 0.2


class Terminated(KeyboardInterrupt):
    """SIGTERM to the main process, handled as Ctrl-C is; a command ends with :attr:`exit_code`."""

    exit_code = 143


def worker_initializer(parent: int) -> None:
    """In a spawned pool worker (``initializer=worker_initializer, initargs=(os.getpid(),)``): ignore
    Ctrl-C (the main process stops the workers) and die with ``parent``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    else:
        threading.Thread(target=_watch, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(_WATCH_PERIOD)
    os._exit(1)


def pool_options() -> dict[str, Any]:
    """The keyword arguments that give a ``ProcessPoolExecutor`` such workers (spawned, not forked)."""
    import multiprocessing

    return {
        "mp_context": multiprocessing.get_context("spawn"),
        "initializer": worker_initializer,
        "initargs": (os.getpid(),),
    }


def stop(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Terminate a pool's workers and cancel what is queued, then join it: with the workers gone this
    returns at once (a pool left to the interpreter's exit may write to its closed wakeup pipe)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside (in the main thread): SIGTERM raises :class:`Terminated` where the program is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
