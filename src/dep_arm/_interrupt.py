"""Long native calls that Ctrl-C and SIGTERM can still stop.

A compiled kernel holds the main thread inside native code for as long as it runs (with ``--steps
1000000000``, hours), and Python only runs signal handlers between bytecodes of the main thread:
Ctrl-C waited for the kernel. The kernels release the GIL (``nogil``), so :func:`interruptible` runs
one in a worker thread while the main thread waits in short slices; a signal then raises in the main
thread at once (the CLI removes its partial files and exits; the worker is abandoned with the
process). Imports nothing heavy.
"""

from __future__ import annotations

import threading

#: Seconds between the main thread's checks for a signal while a worker runs.
WAIT_SLICE_S = 0.05


def interruptible(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, run so that a signal to the main thread interrupts the wait for it."""
    if threading.current_thread() is not threading.main_thread():
        return fn(*args, **kwargs)
    outcome: dict = {}

    def work():
        try:
            outcome["value"] = fn(*args, **kwargs)
        except BaseException as error:  # handed to the caller below
            outcome["error"] = error

    worker = threading.Thread(target=work, name="dep_arm-kernel", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(WAIT_SLICE_S)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def workers_running() -> bool:
    """Whether an abandoned worker is still computing (the process must then end with os._exit)."""
    return any(t.name == "dep_arm-kernel" and t.is_alive() for t in threading.enumerate())
