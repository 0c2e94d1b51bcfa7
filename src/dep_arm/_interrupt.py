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

A process that ends on a signal (the CLI, :func:`end_at_once_on_signal`) ends with ``os._exit``
(:func:`end_process`): an orderly interpreter shutdown around numba, pinocchio and Ray took 0.3-0.4 s
on a loaded machine, and Ray's own teardown could crash and change the exit code. Its exit code is the
first signal's (:func:`note_signal`, :func:`first_signal`), whatever happens after it; what the
library left running (a sweep's local Ray) is killed by the hooks it registered
(:func:`abandon_process`), right before the exit and after every line and file is written.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable

#: Seconds between the main thread's checks for a signal while a worker runs.
WAIT_SLICE_S = 0.05
#: The worker thread's name, also the operating system's (``top -H``, /proc/PID/task/*/comm on Linux).
WORKER_NAME = "dep_arm-kernel"

_running = 0
_count_lock = threading.Lock()
_abandoned = False
_at_once = False
_kill_hooks: list[Callable[[], None]] = []
_first_signal: int | None = None


def end_at_once_on_signal() -> None:
    """Declare that this process ends with :func:`end_process` after SIGINT or SIGTERM (the CLI does):
    the library then skips the teardown that only a process living on needs (Ray's orderly stop)."""
    global _at_once
    _at_once = True


def ends_at_once() -> bool:
    """Whether this process ends with :func:`end_process` after a signal (:func:`end_at_once_on_signal`)."""
    return _at_once


def note_signal(signum: int) -> None:
    """Record a SIGINT or SIGTERM as it arrives; the first one decides how the process ends."""
    global _first_signal
    if _first_signal is None:
        _first_signal = int(signum)


def first_signal() -> int | None:
    """The first signal :func:`note_signal` recorded, or None."""
    return _first_signal


def abandon_process(kill: Callable[[], None] | None = None) -> None:
    """Note that this process left work behind (a sweep's Ray mid-task): it must end with os._exit, not
    wait for an orderly interpreter shutdown; ``kill`` (quick, no waiting) stops that work right before."""
    global _abandoned
    _abandoned = True
    if kill is not None:
        _kill_hooks.append(kill)


def end_process(code: int) -> None:
    """Run the kill hooks, then ``os._exit(code)``: nothing between them can change the code."""
    for kill in _kill_hooks:
        try:
            kill()
        except BaseException:  # a process already gone, a second signal: the exit goes on
            pass
    os._exit(code)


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
            _name_native_thread(WORKER_NAME)
            if threads is not None:
                numba.set_num_threads(threads)
            outcome["value"] = fn(*args, **kwargs)
        except BaseException as error:  # handed to the caller below
            outcome["error"] = error
        finally:
            _finished()
            finished.set()

    worker = threading.Thread(target=work, name=WORKER_NAME, daemon=True)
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


def _name_native_thread(name: str) -> None:
    """The calling thread's name as the operating system shows it (Linux; nothing elsewhere): which
    thread computes is then visible from outside, e.g. to wait until a search runs before signalling it."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None).prctl(15, name.encode()[:15], 0, 0, 0)  # 15: PR_SET_NAME
    except (OSError, AttributeError):
        pass


def workers_running() -> bool:
    """Whether an abandoned worker is still computing, or :func:`abandon_process` was called (the process
    must then end with os._exit)."""
    with _count_lock:
        return _running > 0 or _abandoned
