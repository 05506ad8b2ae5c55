"""A child process that ends with its parent: the simulation workers and the report's drawing processes."""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent: int) -> None:
    """End this process when the parent process ``parent`` dies, even by kill -9.

    Linux: the kernel sends SIGKILL (prctl PR_SET_PDEATHSIG), at once and also while the worker is in
    compiled code. Elsewhere a daemon thread polls the parent pid (it runs between runs only: the
    compiled loop holds the GIL). A dead worker also closes its copy of the resource tracker's pipe,
    which is what lets the tracker exit.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="tsm-parent-watch").start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)
