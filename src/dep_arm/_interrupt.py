"""Long native calls that Ctrl-C and SIGTERM can still stop.

A compiled kernel holds the main thread inside native code for as long as it runs (with ``--steps
1000000000``, hours), and Python only runs signal handlers between bytecodes of the main thread:
Ctrl-C waited for the kernel. The kernels release the GIL (``nogil``), so :func:`interruptible` runs
one in a worker thread while the main thread waits in short slices; a signal then raises in the main
thread at once (the CLI removes its partial files and exits; the worker is abandoned with the
process). Imports nothing heavy.

Whether a worker still computes is this module's own count, not ``Thread.is_alive()``: in Python
3.11 a ``join`` interrupted by a signal handler's exception marks the thread stopped while it still
runs (the interrupted acquire of its state lock releases that lock), so ``is_alive()`` said False,
the CLI skipped its fast exit, and the interpreter shut down slowly around a computing kernel. The
wait here is an Event's, whose interruption changes nothing about the worker.
"""

from __future__ import annotations

import sys
import threading

#: Seconds between the main thread's checks for a signal while a worker runs.
WAIT_SLICE_S = 0.05

_running = 0
_count_lock = threading.Lock()
_abandoned = False


def abandon_process() -> None:
    """Note that this process left work behind (a sweep's Ray killed mid-task): it must end with os._exit,
    not wait for an orderly interpreter shutdown."""
    global _abandoned
    _abandoned = True


def _started() -> None:
    global _running
    with _count_lock:
        _running += 1


def _finished() -> None:
    global _running
    with _count_lock:
        _running -= 1


def interruptible(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, run so that a signal to the main thread interrupts the wait for it."""
    if threading.current_thread() is not threading.main_thread():
        return fn(*args, **kwargs)
    outcome: dict = {}
    finished = threading.Event()
    # numba's thread count is per thread: the worker runs on the caller's (a sweep task's --threads).
    numba = sys.modules.get("numba")
    threads = numba.get_num_threads() if numba is not None else None

    def work():
        try:
            if threads is not None:
                numba.set_num_threads(threads)
            outcome["value"] = fn(*args, **kwargs)
        except BaseException as error:  # handed to the caller below
            outcome["error"] = error
        finally:
            _finished()
            finished.set()

    worker = threading.Thread(target=work, name="dep_arm-kernel", daemon=True)
    _started()
    try:
        worker.start()
    except BaseException:
        # A signal can land while start() waits for the new thread to come up; if it came up, its
        # own finally counts it out when it ends (counting it out here said "not running" while it ran).
        if worker.ident is None:
            _finished()
        raise
    while not finished.wait(WAIT_SLICE_S):
        pass
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def workers_running() -> bool:
    """Whether an abandoned worker is still computing, or :func:`abandon_process` was called (the process
    must then end with os._exit)."""
    with _count_lock:
        return _running > 0 or _abandoned
